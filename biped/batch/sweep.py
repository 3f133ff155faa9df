"""``biped sweep``: the cost against one robot field, through one parametric solver per knee.

The swept field is an NLP parameter (:class:`gaits.design.Design`), so that one built
solver serves every value of a series (one knee, one process).  The values are solved in
increasing order, each warm-started from the previous value's optimum with Ipopt's
multipliers (the same NLP at another p: measured on the RK r1 sweep, a median of 14 Ipopt
iterations instead of 25 from the primal point alone, 11 with :data:`WARM`).  Fallbacks, as
in ``compare``: the previous optimum without its multipliers, then the kinematic starts (a
cold multi-start), which is also how the first value is solved.  Each row is then verified on the numeric robot at
its value and refined per ``--refine`` (:func:`gaits.refine.verify_and_refine`).
"""
from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterator
from pathlib import Path

from biped.batch.series import Series, verified_row
from gaits.design import Design, DesignSolver, check_field
from gaits.files import resolve_gait
from gaits.solve import GaitSolution, default_intervals, gait_solver
from models import BipedModel, ParameterError, RobotParams

CRITERION = "torque"
#: Ipopt options of a start from the previous value's optimum and multipliers: the start
#: not pushed away from its bounds (as :data:`gaits.solve.NEAR_START`, without its small
#: barrier, which Ipopt's warm start replaces by the start's own).  Measured on the RK r1
#: sweep (0.04…0.09): 70 Ipopt iterations in all instead of 83 with the default pushes
#: (1e-3), 89 with NEAR_START's 1e-8.
WARM = {"ipopt.warm_start_bound_push": 1e-5, "ipopt.warm_start_mult_bound_push": 1e-5,
        "ipopt.warm_start_slack_bound_push": 1e-5}


def check_sweep(param: str, values: list[float], knees: list[str], base: RobotParams) -> None:
    """ParameterError naming ``--param`` or ``--values`` unless every value of ``param``
    gives a valid robot for every knee (checked before anything is solved)."""
    try:
        check_field(param, "parameter")
    except ParameterError as exc:
        raise ParameterError(f"--param: {exc}") from None
    for v in values:
        try:
            for knee in knees:
                BipedModel(knee, base.replace(**{param: v}))
        except ParameterError as exc:
            raise ParameterError(f"--values: {param}={v:g}: {exc}") from None


def sweep_series(knees: list[str], param: str, values: list[float], gait: str, speed: float, step: float,
                 params: RobotParams, intervals: int | None, out: Path,
                 constraints: tuple[tuple[str, object], ...] = (), refine: str = "auto") -> list[Series]:
    """One series per knee: every value of ``param``, at one speed and step, under the
    torque criterion."""
    return [Series(knee=knee, criteria=(CRITERION,), gait=gait, speeds=(speed,), step=step, params=params.as_dict(),
                   intervals=intervals, out=str(out), param=param, value=None, constraints=constraints,
                   refine=refine, values=tuple(sorted(values))) for knee in knees]


def parametric_solver(s: Series, parameters: tuple[str, ...] | None = None,
                      cost: str = CRITERION) -> DesignSolver:
    """The series' one solver: its model with ``parameters`` (default: ``s.param``) as NLP
    parameters, on the mesh of its first speed, for the ``cost`` criterion."""
    design = Design.make(RobotParams.from_dict(s.params), parameters=parameters or (s.param,))
    gait = resolve_gait(s.gait, **dict(s.constraints))
    n = s.intervals or default_intervals(s.speeds[0], s.step)
    model = BipedModel(s.knee, design.symbolic_params())
    return gait_solver(model, gait, cost, intervals=n, design=design)


def solve_from(at, speed: float, step: float, last: GaitSolution | None, cost: str | None = None,
               label: str = "previous value") -> tuple[str, GaitSolution]:
    """(start, solution) of one point of a warm sequence, ``at`` its solver: from ``last``
    (the previous point's optimum on the solver's mesh, None for the first) with its
    multipliers (:data:`WARM`), then from it without them, then from the kinematic starts
    (a cold multi-start); the starts are called ``label``, ``label + ", no multipliers"``
    and 'kinematic'.  A point where nothing converges keeps its failed kinematic solve."""
    tries = [] if last is None else [(label, last.result.as_guess(multipliers=True), WARM),
                                     (f"{label}, no multipliers", last.result.as_guess(), None)]
    for start, guess, options in tries:
        sol = at.solve_on(at.intervals, speed, step, guess, cost, options)
        if sol.success:
            return start, sol
    return "kinematic", at.solve(speed, step, None, cost)


def solve_along(solver: DesignSolver, robots: list[tuple], speed: float, step: float,
                cost: str | None = None) -> Iterator[tuple[str, DesignSolver, GaitSolution]]:
    """(start, the solver at those values, its solution) for each of ``robots`` in order,
    each a tuple ((field, value), …) of the NLP-parameter fields, started as the module
    docstring says (:func:`solve_from`; the next starts from the last optimum)."""
    last = None  # the last optimum, on the solver's mesh
    for robot in robots:
        at = solver.at(tuple(robot))
        start, sol = solve_from(at, speed, step, last, cost)
        if sol.success:
            last = sol
        yield start, at, sol


def run_sweep(s: Series, done: Callable[[], None] | None = None) -> list[dict]:
    """Solve a sweep series (:func:`solve_along`), verify and refine each row, write each
    trajectory; return its summary rows.  ``done()`` is called once per row."""
    solver, rows = parametric_solver(s), []
    robots = [((s.param, v),) for v in s.values]
    for v, (start, at, sol) in zip(s.values, solve_along(solver, robots, s.speeds[0], s.step)):
        rows.append(verified_row(dataclasses.replace(s, value=v, values=()), CRITERION, s.speeds[0], start,
                                 at, sol, extra={"swept": {"param": s.param, "value": v}}))
        if done is not None:
            done()
    return rows
