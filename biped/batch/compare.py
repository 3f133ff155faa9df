"""CK-vs-RK speed sweeps: the series of a comparison, and the continuation along the speeds.

A *series* is one model and criterion solved at a sequence of speeds; every speed is
solved from the kinematic starts and from the optima at the neighbouring speeds, and the
best optimum is kept (:func:`continuation`).  A speed where nothing converges is reported
as failed, never dropped.  The jobs run in stages (:mod:`biped.batch.executor`).
"""
from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from biped.batch.series import Series
from gaits.solve import GaitSolution, GaitSolver
from models import RobotParams


def _better(a: GaitSolution | None, b: GaitSolution) -> bool:
    """Is ``b`` a better solution than ``a``: optimal where ``a`` is not, or cheaper."""
    if a is None or (b.success and not a.success):
        return True
    return b.success and b.result.cost < a.result.cost


def continuation(solver_for: Callable[[float], GaitSolver], speeds: tuple[float, ...], step: float,
                 criterion: str, done: Callable[[], None] | None = None,
                 kinematic: list[GaitSolution] | None = None) -> list[tuple[str, GaitSolution]]:
    """The best gait found at each speed, and how it was started.

    ``solver_for(v)`` is the solver used at speed v (its mesh may depend on v); a warm
    start from another mesh is interpolated onto it.  ``kinematic``: the solves from the
    kinematic starts at every speed, when they are already done (they depend on no other
    speed, so :func:`run_all` runs them all in parallel first).

    The periodic problem has several local optima, and which one a solve reaches depends
    on its start, so every speed is solved (1) from the kinematic starts, (2) from the
    optimum at the nearest speed below that has one, and, in a second pass downwards, (3)
    from the optimum at the nearest speed above that has one; the cheapest optimal
    solution wins ('kinematic', 'neighbour below', 'neighbour above').  A neighbour's start
    is tested on the coarse mesh first and refined only when it reaches a coarse optimum
    not refined yet at that speed (:meth:`GaitSolver.solve_near`).  A speed where
    nothing converges keeps its failed kinematic solve.  ``done()`` is called as each
    speed's gait becomes final (in the pass downwards), for a progress bar.
    """
    best: list[tuple[str, GaitSolution]] = []
    known: list[list[float]] = []  # per speed, the coarse optima whose refinements are solved
    for k, v in enumerate(speeds):
        solver = solver_for(v)
        sol = kinematic[k] if kinematic is not None else solver.solve(v, step, None, criterion)
        start = "kinematic"
        known.append(list(sol.coarse_optima))
        below = next((s for _, s in reversed(best) if s.success), None)  # the last optimum below
        if below is not None:
            warm = solver.solve_near(v, step, below.result.as_guess(), criterion, tuple(known[k]))
            if warm is not None:
                known[k] += warm.coarse_optima
                if _better(sol, warm):
                    start, sol = "neighbour below", warm
        best.append((start, sol))
    above = None  # the last optimum above, in the pass downwards
    for k in range(len(speeds) - 1, -1, -1):
        if above is not None:
            warm = solver_for(speeds[k]).solve_near(speeds[k], step, above.result.as_guess(), criterion,
                                                    tuple(known[k]))
            if warm is not None and _better(best[k][1], warm):
                best[k] = ("neighbour above", warm)
        if best[k][1].success:
            above = best[k][1]
        if done is not None:
            done()
    return best



def comparison_series(gait: str, speeds: list[float], step: float, params: RobotParams,
                      intervals: int | None, out: Path,
                      constraints: tuple[tuple[str, object], ...] = (), refine: str = "auto",
                      step_bounds: tuple[float, float] | None = None) -> list[Series]:
    """CK under the torque criterion; RK under the motor- and the joint-torque criteria, one
    series each (three series of equal size balance better over the workers than two of
    10 and 20 rows; the two RK criteria share their solver's derivatives through the cache).
    With ``step_bounds`` (lb, ub) [m] the step is free, started at ``step``."""
    common = dict(gait=gait, speeds=tuple(speeds), step=step, params=params.as_dict(),
                  intervals=intervals, out=str(out), constraints=constraints, refine=refine,
                  step_bounds=step_bounds)
    return [Series(knee="CK", criteria=("torque",), **common), Series(knee="RK", criteria=("torque",), **common),
            Series(knee="RK", criteria=("joint-torque",), **common)]
