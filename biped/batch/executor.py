"""The executor of the batches: every series' rows in stages of independent jobs, in this
process, in a process pool (``--workers``) or on a Dask cluster (``--dask``).

The stages (:func:`staged`): the kinematic solves, the continuations
(:func:`biped.batch.compare.continuation`), the verified rows; a sweep's series is one job
(:func:`biped.batch.sweep.run_sweep`).  Each job is deterministic, so the results do not
depend on how many workers run them.
"""
from __future__ import annotations

import functools
import multiprocessing
import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, fields

from tqdm import tqdm

from biped.batch.compare import continuation
from biped.batch.series import Series, verified_row
from biped.batch.sweep import run_sweep
from gaits.builder import StepTask
from gaits.files import resolve_gait
from gaits.design import Design, DesignSolver
from gaits.solve import GaitSolution, GaitSolver, default_intervals, gait_solver
from models import BipedModel, RobotParams
from ocp.problem import Result


@dataclass(frozen=True, kw_only=True)
class Frozen:
    """A :class:`GaitSolution` without its model, gait and builder, to pass between processes
    (the receiving process thaws it with its own solver of the same series and mesh); the
    fields are the solution's own, by name."""

    task: StepTask
    method: str
    result: Result
    attempts: list[dict]
    events: list[dict]
    alternatives: list[Result]
    coarse_optima: list[float]

    @classmethod
    def of(cls, sol: GaitSolution) -> "Frozen":
        return cls(**{f.name: getattr(sol, f.name) for f in fields(cls)})

    def thaw(self, solver: GaitSolver | DesignSolver) -> GaitSolution:
        """The solution again, of ``solver``; a design's (a free step) on its numeric optimal
        robot and step, as :class:`DesignSolver` returns it (:func:`gaits.design.concretize`)."""
        kept = {f.name: getattr(self, f.name) for f in fields(self)}
        sol = GaitSolution(model=solver.model, gait=solver.gait, builder=solver.builder,
                           **{k: list(v) if isinstance(v, list) else v for k, v in kept.items()})
        return solver.concrete(sol)


_SOLVERS: dict[tuple, GaitSolver] = {}  # per process: every job of a series and mesh reuses its NLPs


def series_solver(s: Series, v: float) -> GaitSolver:
    """The solver of series ``s`` at speed ``v`` (mesh: ``s.intervals`` or
    :func:`default_intervals`, at the upper bound of a free step), built once per process."""
    n = s.intervals or default_intervals(v, s.step_bounds[1] if s.step_bounds else s.step)
    key = (s.knee, tuple(sorted(s.params.items())), s.gait, s.constraints, s.criteria[0], n, s.step_bounds)
    if key not in _SOLVERS:
        model = _model(s.knee, key[1])
        gait = resolve_gait(s.gait, **dict(s.constraints))
        if s.step_bounds is None:
            _SOLVERS[key] = GaitSolver(model, gait, s.criteria[0], intervals=n)
        else:  # a free step: a DesignSolver, its rows on their optimal step (gaits.design)
            design = Design.make(model.params, step=s.step_bounds, step_guess=s.step)
            _SOLVERS[key] = gait_solver(model, gait, s.criteria[0], intervals=n, design=design)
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
    sweep's series (``values``) is one job, before the stages (:func:`run_sweep`).
    ``done()`` is called once per finished row, ``started()`` once per finished stage-1
    solve.  Each run starts with no solvers built (a pool's processes then inherit none)."""
    _SOLVERS.clear()
    sweeps, series = [s for s in series if s.values], [s for s in series if not s.values]
    swept = [row for rows in pmap(run_sweep, sweeps) for row in rows]  # one parametric solver each
    for _ in swept if done is not None else ():
        done()
    jobs = [(s, c, v) for s in series for c in s.criteria for v in s.speeds]
    kin = iter(pmap(kinematic_job, jobs, started))
    chains = [(s, c, [next(kin) for _ in s.speeds]) for s in series for c in s.criteria]
    best = iter(pmap(chain_job, chains))
    rows = [(s, c, v, start, frozen) for s, c, _ in chains for v, (start, frozen) in zip(s.speeds, next(best))]
    return swept + pmap(row_job, rows, done)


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
    """Run every series (:func:`staged`, in processes or on the Dask scheduler at ``dask``);
    rows sorted.  Two progress bars count solves: the kinematic starts of every row (stage
    1), then the rows, as each is verified and written."""
    workers = workers or os.cpu_count() or 1
    client = _dask_client(dask) if dask else None  # before the bars: an error is one line
    n = solve_count(series)
    with tqdm(total=n, desc="kinematic starts", unit="solve", disable=not progress, position=0) as first, \
            tqdm(total=n, desc="solves", unit="solve", disable=not progress, position=1) as bar:
        ticks = dict(done=bar.update, started=first.update)
        if client is not None:
            with client:
                rows = staged(series, _dask_map(client), **ticks)
        elif workers == 1:
            rows = staged(series, _serial_map, **ticks)
        else:
            with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context()) as pool:
                rows = staged(series, _process_map(pool), **ticks)
    key = lambda r: (r["param"], r["value"] or 0.0, r["knee"], r["criterion"], r["speed"])  # noqa: E731
    return sorted(rows, key=key)


#: how long ``--dask ADDRESS`` waits for its scheduler before the command exits 2 [s]
DASK_CONNECT_TIMEOUT = 10.0


def _dask_client(address: str):
    from distributed import Client
    try:
        return Client(address, timeout=f"{DASK_CONNECT_TIMEOUT}s")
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

