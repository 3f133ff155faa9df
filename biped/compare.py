"""CK-vs-RK speed sweeps and parameter sweeps, in parallel processes or on a Dask cluster.

A *series* is one model and criterion solved at a sequence of speeds; every speed is
solved from the kinematic starts and from the optima at the neighbouring speeds, and the
best optimum is kept (:func:`continuation`).  A speed where nothing converges is reported
as failed, never dropped.  The work runs in three stages of independent jobs
(:func:`staged`: the kinematic solves, the continuations, the verified rows), each job
deterministic, so the results do not depend on how many workers run them.
"""
from __future__ import annotations

import csv
import functools
import io
import multiprocessing
import os
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gaits.results import write_outputs
from gaits.builder import StepTask
from gaits.files import resolve_gait
from gaits.solve import GaitSolution, GaitSolver, cost_shares, default_intervals, trajectory
from gaits.refine import Verified, verify_and_refine
from models import JOINTS, BipedModel, RobotParams
from fileio import atomic_write_text
from ocp.problem import Result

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
    constraints: tuple[tuple[str, object], ...] = ()  # Constraints fields changed from the gait's
    refine: str = "auto"  # mesh refinement of a row that fails its verification (gaits.refine)
    values: tuple[float, ...] = ()  # a sweep's values of param, one parametric solver (biped.sweep)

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
    shares = cost_shares(sol) if r.cost_terms is not None else [float("nan")] * 6
    peaks = np.abs(trajectory(sol)["G"]).max(axis=0)
    row = dict(knee=s.knee, gait=sol.gait.name, criterion=criterion, param=s.param, value=s.value,
               speed=sol.task.speed, step=sol.task.step, intervals=sol.task.intervals,
               status=r.status, success=r.success,
               cost=r.cost, work=mechanical_work(sol), iterations=r.iterations,
               solve_time=r.solve_time, start=start, csv=csv_name)
    row.update(verification)
    row.update({f"share_{j}": v for j, v in zip(JOINTS, shares)})
    row.update({f"peak_{j}": float(v) for j, v in zip(JOINTS, peaks)})
    return row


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


@dataclass(frozen=True)
class Frozen:
    """A :class:`GaitSolution` without its model and builder, to pass between processes
    (the receiving process thaws it with its own solver of the same series and mesh)."""

    task: StepTask
    method: str
    result: Result
    attempts: list[dict]
    events: list[dict]
    alternatives: list[Result]
    coarse_optima: list[float]

    @classmethod
    def of(cls, sol: GaitSolution) -> "Frozen":
        return cls(sol.task, sol.method, sol.result, sol.attempts, sol.events, sol.alternatives,
                   sol.coarse_optima)

    def thaw(self, solver: GaitSolver) -> GaitSolution:
        return GaitSolution(solver.model, solver.gait, self.task, self.method, self.result, solver.builder,
                            list(self.attempts), list(self.events), list(self.alternatives),
                            list(self.coarse_optima))


_SOLVERS: dict[tuple, GaitSolver] = {}  # per process: every job of a series and mesh reuses its NLPs


def series_solver(s: Series, v: float) -> GaitSolver:
    """The solver of series ``s`` at speed ``v`` (mesh: ``s.intervals`` or
    :func:`default_intervals`), built once per process."""
    n = s.intervals or default_intervals(v, s.step)
    key = (s.knee, tuple(sorted(s.params.items())), s.gait, s.constraints, s.criteria[0], n)
    if key not in _SOLVERS:
        model = _model(s.knee, key[1])
        gait = resolve_gait(s.gait, **dict(s.constraints))
        _SOLVERS[key] = GaitSolver(model, gait, s.criteria[0], intervals=n)
    return _SOLVERS[key]


@functools.cache
def _model(knee: str, params: tuple) -> BipedModel:
    return BipedModel(knee, RobotParams.from_dict(dict(params)))


def kinematic_job(job: tuple[Series, str, float]) -> Frozen:
    """Stage 1: one speed of a series solved from the kinematic starts."""
    s, criterion, v = job
    return Frozen.of(series_solver(s, v).solve(v, s.step, None, criterion))


def chain_job(job: tuple[Series, str, list[Frozen]]) -> list[tuple[str, Frozen]]:
    """Stage 2: the continuation of a series and criterion, from its stage-1 solves."""
    s, criterion, kin = job
    first = [f.thaw(series_solver(s, v)) for v, f in zip(s.speeds, kin)]
    best = continuation(lambda v: series_solver(s, v), s.speeds, s.step, criterion, kinematic=first)
    return [(start, Frozen.of(sol)) for start, sol in best]


def row_job(job: tuple[Series, str, float, str, Frozen]) -> dict:
    """Stage 3: one row verified (its mesh refined if need be), written, summarised."""
    s, criterion, v, start, frozen = job
    solver = series_solver(s, v)
    return verified_row(s, criterion, v, start, solver, frozen.thaw(solver))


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
                                 **json_verification})
    return summary_row(s, criterion, sol, start, str(paths["csv"].relative_to(s.out)), row_verification)


#: ``pmap(fn, items, tick)``: ``[fn(x) for x in items]`` in order, however it is run;
#: ``tick()`` (if given) once per finished item
PMap = Callable[..., list]


def _serial_map(fn, items, tick=None) -> list:
    out = []
    for x in items:
        out.append(fn(x))
        if tick is not None:
            tick()
    return out


def staged(series: list[Series], pmap: PMap, done: Callable[[], None] | None = None,
           started: Callable[[], None] | None = None) -> list[dict]:
    """Every row of the series in three stages, each a ``pmap`` of independent jobs: (1)
    every speed from the kinematic starts, (2) per series and criterion the continuation
    from the neighbours' optima (:func:`continuation`), (3) every row verified and written.
    Stages 1 and 3 hold one job per row, so they balance over any number of workers.  A
    sweep's series (``values``) is one job, before the stages (:func:`sweep_job`).
    ``done()`` is called once per finished row, ``started()`` once per finished stage-1
    solve.  Each run starts with no solvers built (a pool's processes then inherit none)."""
    _SOLVERS.clear()
    sweeps, series = [s for s in series if s.values], [s for s in series if not s.values]
    swept = [row for rows in pmap(sweep_job, sweeps) for row in rows]  # one parametric solver each
    for _ in swept if done is not None else ():
        done()
    jobs = [(s, c, v) for s in series for c in s.criteria for v in s.speeds]
    kin = iter(pmap(kinematic_job, jobs, started))
    chains = [(s, c, [next(kin) for _ in s.speeds]) for s in series for c in s.criteria]
    best = iter(pmap(chain_job, chains))
    rows = [(s, c, v, start, frozen) for s, c, _ in chains for v, (start, frozen) in zip(s.speeds, next(best))]
    return swept + pmap(row_job, rows, done)


def sweep_job(s: Series) -> list[dict]:
    """A parameter sweep's series (``s.values``), whole: :func:`biped.sweep.run_sweep`."""
    from biped.sweep import run_sweep
    return run_sweep(s)


def run_series(s: Series, done: Callable[[], None] | None = None) -> list[dict]:
    """Solve a series in this process (:func:`staged`); write each trajectory; return its
    summary rows.  ``done()`` is called once per row, when it is written."""
    return staged([s], _serial_map, done)


def solve_count(series: list[Series]) -> int:
    """How many gaits (summary rows) the series solve: one per criterion and speed."""
    return sum(len(s.criteria) * len(s.speeds) * (len(s.values) or 1) for s in series)


def _process_map(pool: ProcessPoolExecutor) -> PMap:
    def pmap(fn, items, tick=None) -> list:
        futures = [pool.submit(fn, x) for x in items]
        if tick is not None:
            for _ in as_completed(futures):
                tick()
        return [f.result() for f in futures]
    return pmap


@contextmanager
def executor(workers: int | None = None, dask: str | None = None) -> Iterator[PMap]:
    """The :data:`PMap` that runs a batch's jobs: in this process (one worker), in a pool of
    ``workers`` processes (default: all cores), or on the Dask scheduler at ``dask``."""
    workers = workers or os.cpu_count() or 1
    if dask:
        with _dask_client(dask) as client:
            yield _dask_map(client)
    elif workers == 1:
        yield _serial_map
    else:
        with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context()) as pool:
            yield _process_map(pool)


def run_all(series: list[Series], workers: int | None = None, dask: str | None = None,
            progress: bool = True) -> list[dict]:
    """Run every series (:func:`staged`, through :func:`executor`, entered before the bars
    are drawn: an unreachable Dask scheduler is a one-line error); rows sorted.  Two
    progress bars count solves: the kinematic starts of every row (stage 1), then the
    rows, as each is verified and written."""
    from tqdm import tqdm
    n = solve_count(series)
    with executor(workers, dask) as pmap, \
            tqdm(total=n, desc="kinematic starts", unit="solve", disable=not progress, position=0) as first, \
            tqdm(total=n, desc="solves", unit="solve", disable=not progress, position=1) as bar:
        rows = staged(series, pmap, done=bar.update, started=first.update)
    key = lambda r: (r["param"], r["value"] or 0.0, r["knee"], r["criterion"], r["speed"])  # noqa: E731
    return sorted(rows, key=key)


def _dask_client(address: str):
    from distributed import Client
    try:
        return Client(address, timeout="10s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise ConnectionError(f"--dask: cannot reach a Dask scheduler at {address!r} ({exc})") from None


def _dask_map(client) -> PMap:
    def pmap(fn, items, tick=None) -> list:
        from distributed import as_completed as completed
        futures = client.map(fn, items, pure=False)
        if tick is not None:
            for _ in completed(futures):
                tick()
        return client.gather(futures)
    return pmap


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
                      intervals: int | None, out: Path,
                      constraints: tuple[tuple[str, object], ...] = (), refine: str = "auto") -> list[Series]:
    """CK under the torque criterion; RK under the motor- and the joint-torque criteria, one
    series each (three series of equal size balance better over the workers than two of
    10 and 20 rows; the two RK criteria share their solver's derivatives through the cache)."""
    common = dict(gait=gait, speeds=tuple(speeds), step=step, params=params.as_dict(),
                  intervals=intervals, out=str(out), constraints=constraints, refine=refine)
    return [Series("CK", ("torque",), **common), Series("RK", ("torque",), **common),
            Series("RK", ("joint-torque",), **common)]
