"""A solve past its time budget: the best point so far, as a gait solution to write.

:func:`ocp.budget.monitored` stops Ipopt once the budget is spent and raises
:class:`ocp.budget.BudgetExceeded` with every result of the run.  :func:`best_so_far` keeps,
among the results of the gait's own NLPs (not those of a seed gait solved first):

1. the cheapest optimum (Ipopt's ``Solve_Succeeded``) on the finest mesh solved, if any;
2. else the last point of the finest mesh solved (the stopped attempt's iterate, say).

It is returned as a :class:`gaits.solution.GaitSolution` of that mesh, never as a success of
the command: a budget that ran out is a failed solve, whatever the point kept.
"""
from __future__ import annotations

import dataclasses

from gaits.builder import StepTask
from gaits.design import concretize
from gaits.solution import GaitSolution
from ocp.budget import BudgetExceeded
from ocp.problem import Result


def _attempt(label: str, res: Result) -> dict:
    return dict(start=label or res.label, intervals=sum(res.intervals), status=res.status, success=res.success,
                cost=res.cost, iterations=res.iterations, solve_time=res.solve_time)


def best_so_far(solver, exc: BudgetExceeded, speed: float, step: float, cost: str) -> GaitSolution | None:
    """The best point of the run ``exc`` stopped, on ``solver``'s gait (a
    :class:`gaits.solve.GaitSolver`, or a :class:`gaits.design.DesignSolver` around one:
    then on the numeric robot); None when none of its NLPs was solved yet."""
    inner = getattr(solver, "inner", solver)
    own = [r for problem, r in exc.monitor.records if inner.owns(problem)]
    if not own:
        return None
    finest = max(sum(r.intervals) for r in own)
    on_finest = [r for r in own if sum(r.intervals) == finest]
    optimal = [r for r in on_finest if r.success]
    best = min(optimal, key=lambda r: r.cost) if optimal else on_finest[-1]
    task = StepTask(speed, step, cost or inner.cost, finest, tuple(getattr(solver, "robot", ())))
    attempts = [_attempt(r.label, r) for _, r in exc.monitor.records]
    sol = GaitSolution(inner.model, inner.gait, task, inner.method, best, inner.builder, attempts,
                       [dict(kind="budget_exceeded", seconds=exc.monitor.seconds, attempt=exc.monitor.attempt,
                             iteration=exc.monitor.iteration, kept=best.label, kept_status=best.status)])
    design = getattr(solver, "design", None)
    return dataclasses.replace(concretize(sol, design), alternatives=[]) if design is not None else sol


def budget_report(exc: BudgetExceeded, sol: GaitSolution | None) -> dict:
    """What the summary JSON says of a run past its budget [s, iterations]."""
    m = exc.monitor
    return {"seconds": m.seconds, "stopped_attempt": m.attempt, "stopped_iteration": m.iteration,
            "solves": len(m.records), "kept": None if sol is None else sol.result.label,
            "kept_status": None if sol is None else sol.result.status}
