"""A *series* of a batch: one model and criterion solved at a sequence of speeds (or, for a
sweep, at the values of one robot parameter), and what becomes of each of its solutions: a
verified, written row of the summary (:data:`biped.batch.summary.SUMMARY_COLUMNS`).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gaits.results import write_outputs
from gaits.refine import Verified, verify_and_refine
from gaits.solve import GaitSolution, GaitSolver, cost_shares, trajectory
from models import JOINTS


@dataclass(frozen=True, kw_only=True)
class Series:
    """One model over a list of speeds, under one or more criteria of one NLP family
    (torque and joint-torque share a solver); constructed by keyword.

    Attributes
    ----------
    knee : 'CK' or 'RK'
    criteria : the costs solved (``gaits.definitions.COSTS``)
    gait : a built-in gait's name or a gait file
    speeds : [m/s]
    step : step length d [m], or with ``step_bounds`` the start of a free step
    params : the robot, ``RobotParams.as_dict()`` [SI]
    intervals : mesh intervals per step; None: ``gaits.solve.default_intervals`` per speed
    out : the batch's folder (trajectories under ``out/trajectories``)
    """

    knee: str
    criteria: tuple[str, ...]
    gait: str
    speeds: tuple[float, ...]
    step: float
    params: dict
    intervals: int | None
    out: str
    param: str = ""  # name of the swept robot parameter, if any
    value: float | None = None
    #: Constraints fields changed from the gait's, and ("terrain", its items) for another ground
    constraints: tuple[tuple[str, object], ...] = ()
    refine: str = "auto"  # mesh refinement of a row that fails its verification (gaits.refine)
    values: tuple[float, ...] = ()  # a sweep's values of param, one parametric solver (biped.batch.sweep)
    #: (lb, ub) [m] of a free step length (``--step free``: a decision variable, the rows at
    #: their optimal step), or None for the fixed ``step``
    step_bounds: tuple[float, float] | None = None
    #: the command line recorded in each row's provenance (the CLI's own; empty: this process's)
    command: tuple[str, ...] = ()

    def label(self, criterion: str) -> str:
        tag = f"_{self.param}{self.value:g}" if self.param else ""
        return f"{self.knee}_{criterion}{tag}"


def mechanical_work(sol: GaitSolution) -> float:
    """Absolute mechanical work of the motors over the step, ∫ Σ|Γi·φ̇i| dt [J]."""
    tr, m = trajectory(sol), sol.model  # cached on the solution
    power = np.array([np.abs(tr["G"][k] * (np.array(m.B(tr["X"][k])).T @ tr["dX"][k]))
                      for k in range(len(tr["t"]))]).sum(axis=1)
    t = tr["t"]
    return float(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(t)))


def verification_fields(done: Verified) -> tuple[dict, dict]:
    """`biped verify`'s verdict and main figures for a row (empty for a failed solve), and
    for the trajectory's JSON (as `biped solve` writes it, with the mesh history)."""
    if not done.solution.success:
        return dict(verified="", local_error="", closed_loop_error=""), done.json()
    figures, nan = done.report.figures, float("nan")  # nan: the integrator gave up
    row = dict(verified=done.verified, local_error=figures.get("local_error", nan),
               closed_loop_error=figures.get("closed_loop_error", nan))
    return row, done.json()


def summary_row(s: Series, criterion: str, sol: GaitSolution, start: str, csv_name: str,
                verification: dict) -> dict:
    """One row of ``summary.csv`` (:data:`SUMMARY_COLUMNS`): the series' labels, the solve's
    status and cost, each joint's cost share and peak torque [N·m], the work [J], how it
    was started, the verification's verdict (:func:`verification_fields`) and the CSV."""
    r = sol.result
    shares = cost_shares(sol) if r.cost_terms is not None else [float("nan")] * len(JOINTS)
    peaks = np.abs(trajectory(sol)["G"]).max(axis=0)
    row = dict(knee=s.knee, gait=sol.gait.name, criterion=criterion, param=s.param, value=s.value,
               speed=sol.task.speed, step=sol.task.step, slope=sol.gait.ground.slope, stair=sol.gait.ground.stair,
               intervals=sol.task.intervals,
               status=r.status, success=r.success,
               cost=r.cost, work=mechanical_work(sol), iterations=r.iterations,
               solve_time=r.solve_time, start=start, csv=csv_name)
    row.update(verification)
    row.update({f"share_{j}": v for j, v in zip(JOINTS, shares)})
    row.update({f"peak_{j}": float(v) for j, v in zip(JOINTS, peaks)})
    return row



def verified_row(s: Series, criterion: str, v: float, start: str, solver: GaitSolver, sol: GaitSolution,
                 extra: dict | None = None) -> dict:
    """The row of ``sol`` (series ``s`` at speed ``v`` [m/s]): verified and refined per
    ``s.refine`` (:func:`verify_and_refine` with ``solver``), its trajectory written under
    ``s.out/trajectories`` with ``extra`` in its JSON, and its :func:`summary_row`."""
    checked = verify_and_refine(solver, sol, s.refine)
    sol = checked.solution
    out = Path(s.out) / "trajectories"
    out.mkdir(parents=True, exist_ok=True)
    row_verification, json_verification = verification_fields(checked)
    paths = write_outputs(sol, out, f"{s.label(criterion)}_{sol.gait.name}_v{v:g}",
                          extra={"criterion": criterion, "start_kind": start, **(extra or {}),
                                 **json_verification}, command=s.command or None)
    return summary_row(s, criterion, sol, start, str(paths["csv"].relative_to(s.out)), row_verification)

