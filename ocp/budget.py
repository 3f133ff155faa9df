"""A time budget over a run of solves, and what the running solve is doing.

Inside :func:`monitored`, every Ipopt solver that :meth:`ocp.problem.MultiPhaseProblem.solver`
builds carries an iteration callback (CasADi's ``iteration_callback``, called once per Ipopt
iteration, iteration 0 included).  It counts the iterations of the running attempt, reports
them (``report(attempt, iteration, elapsed)``, at most every :data:`REPORT_EVERY` seconds),
and once the budget is spent asks Ipopt to stop (the callback returns 1: Ipopt ends with
``User_Requested_Stop`` at its current iterate).  :meth:`ocp.problem.MultiPhaseProblem.solve`
then raises :class:`BudgetExceeded`, carrying every result of the run, the stopped one last,
so that the caller keeps the best point so far; a solve started past the budget raises it at
once.

A solver built outside :func:`monitored` has no callback (no cost per iteration) and is
neither counted nor stopped.
"""
from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field

import casadi as ca

#: [s] least time between two reports of the running attempt
REPORT_EVERY = 0.2
#: Ipopt's status when the callback stopped it
STOPPED = "User_Requested_Stop"

Report = Callable[[str, int, float], None]


@dataclass
class Monitor:
    """The budget of a run of solves and its record.

    Attributes
    ----------
    seconds : the budget [s] of ``clock`` time from ``start`` (``clock()`` when the run
        began), None for none
    clock : the clock, wall time (``time.perf_counter``, the default) or this process's CPU
        time (``time.process_time``: a limit that the machine's load does not shorten)
    report : called with (attempt, iteration, seconds since the run started), or None
    attempt : label of the running attempt; iteration : its Ipopt iteration
    records : (problem, result) of every solve of the run, in order
    expired : whether the budget is spent
    """

    seconds: float | None
    report: Report | None
    clock: Callable[[], float] = time.perf_counter
    start: float = field(default=None)  # type: ignore[assignment]  # clock() at creation
    attempt: str = ""
    iteration: int = -1
    records: list = field(default_factory=list)
    expired: bool = False
    _last_report: float = -float("inf")

    def __post_init__(self) -> None:
        if self.start is None:
            self.start = self.clock()

    def begin(self, attempt: str) -> None:
        """A new attempt starts: raises :class:`BudgetExceeded` if the budget is spent."""
        self.attempt, self.iteration, self._last_report = attempt, -1, -float("inf")
        if self.spent():
            raise BudgetExceeded(self, None)

    def spent(self) -> bool:
        if self.seconds is not None and self.clock() >= self.start + self.seconds:
            self.expired = True
        return self.expired

    def step(self) -> bool:
        """One Ipopt iteration of the running attempt; True to stop Ipopt."""
        self.iteration += 1
        now = self.clock()
        if self.report is not None and now - self._last_report >= REPORT_EVERY:
            self._last_report = now
            self.report(self.attempt, self.iteration, now - self.start)
        return self.spent()

    def record(self, problem, result) -> None:
        """The end of an attempt; raises :class:`BudgetExceeded` if the budget stopped it."""
        self.records.append((problem, result))
        if self.expired:
            raise BudgetExceeded(self, result)


class BudgetExceeded(Exception):
    """The time budget of :func:`monitored` ran out; ``monitor.records`` holds the run's
    results, ``result`` the one stopped (None: no solve was running)."""

    def __init__(self, monitor: Monitor, result) -> None:
        budget = "the time budget" if monitor.seconds is None else f"the time budget of {monitor.seconds:g} s"
        super().__init__(f"{budget} ran out {describe(monitor, result)}")
        self.monitor, self.result = monitor, result


def describe(monitor: Monitor, result) -> str:
    """When the budget ran out: during which attempt and iteration, or before which one."""
    if result is not None:
        return f"during {monitor.attempt} (iteration {monitor.iteration})"
    return f"before {monitor.attempt}" if monitor.attempt else "before the first solve"


_ACTIVE: list[Monitor] = []


@contextmanager
def monitored(seconds: float | None = None, report: Report | None = None,
              clock: Callable[[], float] = time.perf_counter) -> Iterator[Monitor]:
    """Run the solves of the block under a budget of ``seconds`` [s] of ``clock`` time (wall
    time by default; None: no budget), reporting the running attempt's iterations to ``report``."""
    monitor = Monitor(seconds, report, clock)
    _ACTIVE.append(monitor)
    try:
        yield monitor
    finally:
        _ACTIVE.remove(monitor)


def active() -> Monitor | None:
    """The innermost :func:`monitored` run, or None."""
    return _ACTIVE[-1] if _ACTIVE else None


class IterationCallback(ca.Callback):
    """Ipopt's per-iteration callback of an NLP with ``n_x`` variables and ``n_g``
    constraints: :meth:`Monitor.step` of the active run (returns 1: stop)."""

    def __init__(self, n_x: int, n_g: int, n_p: int) -> None:
        ca.Callback.__init__(self)
        self.sizes = {"x": n_x, "lam_x": n_x, "g": n_g, "lam_g": n_g, "f": 1, "lam_p": n_p}
        self.construct("iteration_callback", {})

    def get_n_in(self) -> int:
        return ca.nlpsol_n_out()

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return ca.nlpsol_out(i)

    def get_name_out(self, i: int) -> str:
        return "ret"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self.sizes.get(ca.nlpsol_out(i), 0), 1)

    def eval(self, arg):
        monitor = active()
        return [1 if monitor is not None and monitor.step() else 0]
