"""CK-vs-RK speed sweeps and parameter sweeps, in parallel processes or on a Dask cluster.

A *series* is one model and criterion solved at a sequence of speeds; every speed is
solved from the kinematic starts and from the optima at the neighbouring speeds, and the
best optimum is kept (:func:`continuation`).  A speed where nothing converges is reported
as failed, never dropped.  Series are independent, so the results do not depend on how
many workers run them.
"""
from __future__ import annotations

import csv
import io
import os
from concurrent.futures import ProcessPoolExecutor
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from biped.io import write_outputs
from gaits.definitions import get_gait
from gaits.solve import GaitSolution, GaitSolver, cost_shares, default_intervals, trajectory
from gaits.verify import verify_solution
from models import JOINTS, BipedModel, RobotParams
from models._io import atomic_write_text

SUMMARY_COLUMNS = (["knee", "gait", "criterion", "param", "value", "speed", "step", "intervals", "status",
                    "success",
                    "cost"] + [f"share_{j}" for j in JOINTS] + [f"peak_{j}" for j in JOINTS]
                   + ["work", "iterations", "solve_time", "start", "verified", "local_error",
                      "closed_loop_error", "csv"])


@dataclass(frozen=True)
class Series:
    """One model over a list of speeds, under one or more criteria of one NLP family
    (torque and joint-torque share a solver)."""

    knee: str
    criteria: tuple[str, ...]
    gait: str
    speeds: tuple[float, ...]
    step: float
    params: dict
    intervals: int | None  # mesh intervals per step; None: gaits.solve.default_intervals per speed
    out: str
    param: str = ""  # name of the swept robot parameter, if any
    value: float | None = None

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


def _verification(sol: GaitSolution) -> dict:
    """`biped verify`'s verdict and main figures for a row (empty for a failed solve)."""
    if not sol.success:
        return dict(verified="", local_error="", closed_loop_error="")
    rep = verify_solution(sol)
    nan = float("nan")  # when the integrator gave up
    return dict(verified=rep.passed, local_error=rep.figures.get("local_error", nan),
                closed_loop_error=rep.figures.get("closed_loop_error", nan))


def _row(s: Series, criterion: str, sol: GaitSolution, start: str, csv_name: str) -> dict:
    r = sol.result
    shares = cost_shares(sol) if r.cost_terms is not None else [float("nan")] * 6
    peaks = np.abs(trajectory(sol)["G"]).max(axis=0)
    row = dict(knee=s.knee, gait=s.gait, criterion=criterion, param=s.param, value=s.value,
               speed=sol.task.speed, step=sol.task.step, intervals=sol.task.intervals,
               status=r.status, success=r.success,
               cost=r.cost, work=mechanical_work(sol), iterations=r.iterations,
               solve_time=r.solve_time, start=start, csv=csv_name)
    row.update(_verification(sol))
    row.update({f"share_{j}": v for j, v in zip(JOINTS, shares)})
    row.update({f"peak_{j}": float(v) for j, v in zip(JOINTS, peaks)})
    return row


def _better(a: GaitSolution | None, b: GaitSolution) -> bool:
    """Is ``b`` a better solution than ``a``: optimal where ``a`` is not, or cheaper."""
    if a is None or (b.success and not a.success):
        return True
    return b.success and b.result.cost < a.result.cost


def continuation(solver_for: Callable[[float], GaitSolver], speeds: tuple[float, ...], step: float,
                 criterion: str) -> list[tuple[str, GaitSolution]]:
    """The best gait found at each speed, and how it was started.

    ``solver_for(v)`` is the solver used at speed v (its mesh may depend on v); a warm
    start from another mesh is interpolated onto it.

    The periodic problem has several local optima, and which one a solve reaches depends
    on its start, so every speed is solved (1) from the kinematic starts, (2) from the
    optimum at the nearest speed below that has one, and, in a second pass downwards, (3)
    from the optimum at the nearest speed above that has one; the cheapest optimal
    solution wins ('kinematic', 'neighbour below', 'neighbour above').  A speed where
    nothing converges keeps its failed kinematic solve.
    """
    best: list[tuple[str, GaitSolution]] = []
    for k, v in enumerate(speeds):
        solver = solver_for(v)
        start, sol = "kinematic", solver.solve(v, step, None, criterion)
        below = next((s for _, s in reversed(best) if s.success), None)  # the last optimum below
        if below is not None:
            warm = solver.solve(v, step, below.result.as_guess(), criterion)
            if _better(sol, warm):
                start, sol = "neighbour below", warm
        best.append((start, sol))
    above = None  # the last optimum above, in the pass downwards
    for k in range(len(speeds) - 1, -1, -1):
        if above is not None:
            warm = solver_for(speeds[k]).solve(speeds[k], step, above.result.as_guess(), criterion)
            if _better(best[k][1], warm):
                best[k] = ("neighbour above", warm)
        if best[k][1].success:
            above = best[k][1]
    return best


def run_series(s: Series) -> list[dict]:
    """Solve a series by :func:`continuation`; write each trajectory; return its summary rows."""
    model, gait = BipedModel(s.knee, RobotParams.from_dict(s.params)), get_gait(s.gait)
    solvers: dict[int, GaitSolver] = {}

    def solver_for(v: float) -> GaitSolver:
        n = s.intervals or default_intervals(v, s.step)
        if n not in solvers:
            solvers[n] = GaitSolver(model, gait, s.criteria[0], intervals=n)
        return solvers[n]

    out = Path(s.out) / "trajectories"
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for criterion in s.criteria:
        for v, (start, sol) in zip(s.speeds, continuation(solver_for, s.speeds, s.step, criterion)):
            name = f"{s.label(criterion)}_{s.gait}_v{v:g}"
            paths = write_outputs(sol, out, name, extra={"criterion": criterion, "start_kind": start})
            rows.append(_row(s, criterion, sol, start, str(paths["csv"].relative_to(s.out))))
    return rows


def run_all(series: list[Series], workers: int | None = None, dask: str | None = None,
            progress: bool = True) -> list[dict]:
    """Run every series (in processes, or on the Dask scheduler at ``dask``); rows sorted."""
    rows: list[dict] = []
    if dask:
        from distributed import Client
        try:
            client = Client(dask, timeout="10s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise ConnectionError(f"--dask: cannot reach a Dask scheduler at {dask!r} ({exc})") from None
        with client:
            for part in client.gather(client.map(run_series, series, pure=False)):
                rows.extend(part)
    else:
        workers = workers or os.cpu_count() or 1
        from tqdm import tqdm
        bar = tqdm(total=len(series), desc="series", unit="series", disable=not progress)
        if workers == 1:
            for s in series:
                rows.extend(run_series(s))
                bar.update()
        else:
            with ProcessPoolExecutor(max_workers=min(workers, len(series))) as pool:
                for part in pool.map(run_series, series):
                    rows.extend(part)
                    bar.update()
        bar.close()
    key = lambda r: (r["param"], r["value"] or 0.0, r["knee"], r["criterion"], r["speed"])  # noqa: E731
    return sorted(rows, key=key)


def summary_csv(rows: list[dict]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, SUMMARY_COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if v is None else repr(v) if isinstance(v, float) else v) for k, v in r.items()})
    return buf.getvalue()


def write_summary(rows: list[dict], path: Path) -> None:
    atomic_write_text(path, summary_csv(rows))


def comparison_series(gait: str, speeds: list[float], step: float, params: RobotParams,
                      intervals: int | None, out: Path) -> list[Series]:
    """CK under the torque criterion; RK under the motor- and the joint-torque criteria."""
    common = dict(gait=gait, speeds=tuple(speeds), step=step, params=params.as_dict(),
                  intervals=intervals, out=str(out))
    return [Series("CK", ("torque",), **common), Series("RK", ("torque", "joint-torque"), **common)]
