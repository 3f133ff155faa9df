"""How Ipopt is run: its default options, Ctrl-C while it runs, and the re-solve policy.

An Ipopt stop at its acceptable tolerances is not an optimum: Ipopt ends with
``Solved_To_Acceptable_Level`` when it has met its looser acceptable tolerances for some
iterations without meeting the requested ones.  Such a point is solved
once more from itself (primal and dual), which then usually converges in a few iterations
to the optimum (measured on the biped: acceptable after 798 iterations, optimal 65 later;
acceptable at 6763.9 after 89, optimal at 6751.1 after 19 more).
"""
from __future__ import annotations

import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager

from ocp.solution import Guess, Result

#: Ipopt options of every solve (a caller's options go over them).
DEFAULT_IPOPT = {
    "ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
    "ipopt.tol": 1e-8, "ipopt.constr_viol_tol": 1e-9, "ipopt.max_iter": 3000,
    "ipopt.mu_strategy": "adaptive",
    # keep the primal start as given (the multipliers start at zero): measured on the ss
    # gait, it reaches lower optima from the same starts (CK 0.3 m/s: 447 vs 502) and
    # refines a coarse optimum in about half the iterations
    "ipopt.warm_start_init_point": "yes",
}


@contextmanager
def interruptible() -> Iterator[None]:
    """Let Ctrl-C stop Ipopt and reach the caller as KeyboardInterrupt.

    CasADi turns a KeyboardInterrupt raised while it evaluates the NLP into an Ipopt
    failure (``NonIpopt_Exception_Thrown``), which would pass for an ordinary failed
    solve; the SIGINT is recorded here and raised again once Ipopt has returned.

    A process that inherited SIGINT as ignored (a background job of a non-interactive
    shell) keeps ignoring it: the handler is not installed there.
    """
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGINT) is signal.SIG_IGN):
        yield
        return
    hit = []

    def handler(signum, frame):
        hit.append(signum)
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous if previous is not None else signal.SIG_DFL)
    if hit:
        raise KeyboardInterrupt


#: Ipopt's status when it stops at its acceptable tolerances (not an optimum).
ACCEPTABLE = "Solved_To_Acceptable_Level"


def solve_polished(solve: Callable[[Guess], Result], guess: Guess) -> tuple[Result, Result | None]:
    """``solve(guess)``, and when it stopped at :data:`ACCEPTABLE`, ``solve`` once more from
    its point (``as_guess()``).  Returns (the first result, the second or None when no
    second solve was needed); the second is the answer when there is one."""
    first = solve(guess)
    if first.status != ACCEPTABLE:
        return first, None
    return first, solve(first.as_guess())
