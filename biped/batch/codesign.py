"""``biped codesign``: the best design of a knee per speed, next to CK, under the motor-torque
and the joint-torque criteria, and the cost landscape over (r1, r2) at one speed.

Per criterion, the design (the ``--free`` fields as decision variables, :mod:`gaits.design`)
is solved along the speeds by ``compare``'s continuation (:func:`biped.batch.compare.continuation`:
the kinematic starts and the optima at the neighbouring speeds, the cheapest kept), and so
is CK with the base robot; every row is verified on its numeric robot and refined per
``--refine``.  CK's joint torque is its motor torque (every joint weight is 1), so CK is
solved once, under ``torque``, and is the reference of both criteria.

The landscape: a G×G grid of fixed (r1, r2) over the design's bounds, solved at the
landscape speed by one solver with both radii as NLP parameters, walked in a serpentine so
that every point starts from its neighbour's optimum (:func:`biped.batch.sweep.solve_along`).
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from biped.batch.compare import continuation
from biped.batch.summary import write_rows
from biped.batch.sweep import solve_along
from gaits.results import write_outputs
from gaits.design import Design, design_report
from gaits.files import resolve_gait
from gaits.refine import Verified, verify_and_refine
from gaits.solve import default_intervals, gait_solver
from models import BipedModel, RobotParams

CRITERIA = ("torque", "joint-torque")
REFERENCE = "CK"
LANDSCAPE = ("r1", "r2")


@dataclass(frozen=True, kw_only=True)
class Codesign:
    """What ``biped codesign`` solves (its options, validated); constructed by keyword.
    ``free``: the design fields; ``bounds``: the --bounds given [SI] (others: defaults);
    ``params``: the base robot, ``RobotParams.as_dict()``; ``grid``: landscape points per
    radius."""

    knee: str
    free: tuple[str, ...]
    bounds: tuple[tuple[str, tuple[float, float]], ...]  # the --bounds given (others: defaults)
    speeds: tuple[float, ...]  # [m/s], the landscape speed among them
    step: float  # [m]
    gait: str
    params: dict
    intervals: int | None
    out: str
    constraints: tuple[tuple[str, object], ...] = ()
    refine: str = "auto"
    landscape_speed: float = 0.75  # [m/s]
    grid: int = 5
    #: the command line recorded in each row's provenance (the CLI's own; empty: this process's)
    command: tuple[str, ...] = ()

    @property
    def design(self) -> Design:
        return Design.make(RobotParams.from_dict(self.params), self.free, dict(self.bounds))

    @property
    def has_landscape(self) -> bool:
        return set(self.free) == set(LANDSCAPE)

    def solve_count(self) -> int:
        """Solves with a row each: the design per criterion and CK per speed, the grids."""
        grids = len(CRITERIA) * self.grid ** 2 if self.has_landscape else 0
        return (len(CRITERIA) + 1) * len(self.speeds) + grids


def _solvers(task: Codesign, knee: str, cost: str, design: Design | None) -> Callable[[float], object]:
    """``solver_for(v)``: one solver per mesh (default intervals per speed), of the design
    (its solutions on the numeric optimal robot) or of the base robot."""
    gait = resolve_gait(task.gait, **dict(task.constraints))
    base = RobotParams.from_dict(task.params)
    model = BipedModel(knee, design.symbolic_params() if design is not None else base)
    made: dict[int, object] = {}

    def solver_for(v: float):
        n = task.intervals or default_intervals(v, task.step)
        if n not in made:
            made[n] = gait_solver(model, gait, cost, intervals=n, design=design)
        return made[n]
    return solver_for


def solve_series(task: Codesign, knee: str, cost: str, design: Design | None,
                 done: Callable[[], None]) -> list[dict]:
    """The rows of one knee and criterion along the speeds: solved, verified, written."""
    solver_for = _solvers(task, knee, cost, design)
    out, rows = Path(task.out) / "trajectories", []
    out.mkdir(parents=True, exist_ok=True)
    for v, (start, sol) in zip(task.speeds, continuation(solver_for, task.speeds, task.step, cost, done)):
        checked = verify_and_refine(solver_for(v), sol, task.refine)
        tag = "design" if design is not None else "base"
        extra = {"criterion": cost, "start_kind": start, **checked.json()}
        if design is not None:
            extra["design"] = design_report(design, checked.solution)
        paths = write_outputs(checked.solution, out, f"{knee}_{tag}_{cost}_v{v:g}", extra=extra,
                              command=task.command or None)
        rows.append(_row(checked, v, start, str(paths["csv"].relative_to(task.out))))
    return rows


def _row(checked: Verified, speed: float, start: str, csv_name: str) -> dict:
    sol = checked.solution
    return dict(speed=speed, cost=sol.result.cost, status=sol.result.status, success=sol.success,
                verified=checked.verified, start=start, csv=csv_name, params=sol.model.params)


def landscape(task: Codesign, cost: str, done: Callable[[], None]) -> list[dict]:
    """The grid of fixed (r1, r2) at the landscape speed under ``cost``: one row per point."""
    box = dict(task.design.free)
    axes = [np.linspace(*box[n], task.grid) for n in LANDSCAPE]
    robots = [((LANDSCAPE[0], float(a)), (LANDSCAPE[1], float(b)))
              for i, a in enumerate(axes[0]) for b in (axes[1] if i % 2 == 0 else axes[1][::-1])]
    fixed = Design.make(RobotParams.from_dict(task.params), parameters=LANDSCAPE)
    v = task.landscape_speed
    gait = resolve_gait(task.gait, **dict(task.constraints))
    solver = gait_solver(BipedModel(task.knee, fixed.symbolic_params()), gait, cost,
                         intervals=task.intervals or default_intervals(v, task.step), design=fixed)
    rows = []
    for robot, (start, at, sol) in zip(robots, solve_along(solver, robots, v, task.step, cost)):
        checked = verify_and_refine(at, sol, task.refine)
        r = checked.solution.result
        rows.append(dict(criterion=cost, speed=v, **dict(robot), cost=r.cost, status=r.status,
                         success=r.success, verified=checked.verified, start=start))
        done()
    return rows


def summary_rows(task: Codesign, design_rows: dict, reference: list[dict]) -> list[dict]:
    """Per criterion and speed: the design's cost and optimal fields (and which bounds are
    active), CK's cost, their ratio, and how each was solved."""
    box, out = dict(task.design.free), []
    ground = resolve_gait(task.gait, **dict(task.constraints)).ground
    for cost in CRITERIA:
        for d, ck in zip(design_rows[cost], reference):
            row = dict(criterion=cost, speed=d["speed"], knee=task.knee, slope=ground.slope, stair=ground.stair,
                       cost=d["cost"])
            for n in task.free:
                value = float(getattr(d["params"], n))
                row[n] = value
                lb, ub = box[n]
                row[f"{n}_bound"] = ("lower" if value - lb <= 1e-4 * (ub - lb)
                                     else "upper" if ub - value <= 1e-4 * (ub - lb) else "")
            row.update(ck_cost=ck["cost"], ratio=d["cost"] / ck["cost"] if d["success"] and ck["success"] else "",
                       status=d["status"], success=d["success"], verified=d["verified"], start=d["start"],
                       ck_status=ck["status"], ck_success=ck["success"], ck_verified=ck["verified"],
                       ck_start=ck["start"], csv=d["csv"], ck_csv=ck["csv"])
            out.append(row)
    return out


def report_lines(task: Codesign, rows: list[dict]) -> list[str]:
    """One line per criterion and speed: the design's cost and fields (active bounds named),
    CK's cost and the ratio."""
    out = []
    for r in rows:
        fields = ", ".join(f"{n} = {r[n]:.4g}" + (f" ({r[n + '_bound']} bound)" if r[n + "_bound"] else "")
                           for n in task.free)
        ratio = f"{r['ratio']:.3f}" if r["ratio"] != "" else "n/a"
        mark = "" if r["verified"] is True and r["ck_verified"] is True else "  (not all verified)"
        out.append(f"  {r['criterion']:>12} v={r['speed']:<4g} {task.knee} {r['cost']:9.4g} ({fields})  "
                   f"CK {r['ck_cost']:9.4g}  ratio {ratio}{mark}")
    return out


def run_codesign(task: Codesign, progress: bool = True) -> tuple[list[dict], list[dict]]:
    """Solve everything (one process; the progress bar counts solves); write the summary
    and landscape CSVs; return their rows."""
    design = task.design
    with tqdm(total=task.solve_count(), desc="solves", unit="solve", disable=not progress) as bar:
        designs = {cost: solve_series(task, task.knee, cost, design, bar.update) for cost in CRITERIA}
        reference = solve_series(task, REFERENCE, "torque", None, bar.update)
        grid = [r for cost in CRITERIA for r in landscape(task, cost, bar.update)] if task.has_landscape else []
    rows = summary_rows(task, designs, reference)
    write_rows(rows, Path(task.out) / "summary.csv")
    if grid:
        write_rows(grid, Path(task.out) / "landscape.csv")
    return rows, grid
