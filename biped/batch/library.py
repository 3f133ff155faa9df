"""The job of ``biped library``: a grid of gaits (speeds × step lengths) solved, verified and stored as one file.

The speed v and the step d are the first two NLP parameters of every gait's NLP
(p = (v, d, w1 … w6, …), :class:`gaits.builder.GaitBuilder`), so that one built solver
per process, on one mesh, serves the whole grid; its mesh is the finest that
:func:`gaits.solve.default_intervals` asks at any grid point (the longest step time d/v),
unless ``--intervals`` is given.

Order of the solves, each point warm-started from a neighbour's optimum with Ipopt's
multipliers (:func:`biped.batch.sweep.solve_from`: with the multipliers, without them, then the
kinematic starts), in three stages of independent, deterministic jobs, so that the figures
do not depend on how many workers run them (:func:`biped.batch.executor.executor`):

1. the *spine*, one job: the centre point (the middle speed and step of the grid) from the
   kinematic starts, then the centre speed's column along the steps, outwards both ways;
2. the *rows*, one job per step: from the spine's point, outwards along the speeds;
3. every point verified (and its mesh refined where it fails, ``--refine``), one job each.

Only the points that reach an optimum and pass the verification enter the library; the
others are kept with their reason (:class:`gaits.library.LibraryEntry`).
"""
from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

from biped.batch.executor import Frozen, PMap, executor
from biped.batch.sweep import solve_from
from gaits.files import resolve_gait
from gaits.library import GaitLibrary, LibraryEntry
from gaits.refine import Verified, verify_and_refine
from gaits.solution import GaitSolution
from gaits.solve import DEFAULT_METHOD, GaitSolver, default_intervals
from models import BipedModel, ParameterError, RobotParams

#: the default grid, around the default gait (0.75 m/s, 0.5 m) [m/s], [m]
DEFAULT_SPEEDS = "0.6:0.9:0.05"
DEFAULT_STEPS = "0.4:0.6:0.05"


@dataclass(frozen=True)
class LibraryTask:
    """One library to solve: robot, knee, gait (a name or a gait file), cost, grid, mesh."""

    knee: str
    params: tuple[tuple[str, float], ...]  # RobotParams.as_dict() items
    gait: str
    cost: str
    speeds: tuple[float, ...]
    steps: tuple[float, ...]
    intervals: int | None = None  # None: the finest default mesh over the grid
    constraints: tuple[tuple[str, object], ...] = ()
    refine: str = "auto"

    @property
    def mesh(self) -> int:
        """Intervals per step of every solve: ``intervals``, or the largest
        :func:`default_intervals` of the grid (at the longest step time)."""
        return self.intervals or max(default_intervals(v, d) for v in self.speeds for d in self.steps)

    @property
    def centre(self) -> tuple[int, int]:
        """(speed index, step index) of the grid's centre point, solved first."""
        return len(self.speeds) // 2, len(self.steps) // 2


def check_grid(speeds: list[float], steps: list[float]) -> None:
    """ParameterError naming ``--speeds`` or ``--steps`` unless each is a non-empty list of
    distinct values > 0."""
    for name, values in (("--speeds", speeds), ("--steps", steps)):
        if not values:
            raise ParameterError(f"{name}: the grid is empty")
        if any(not v > 0 for v in values):
            raise ParameterError(f"{name}: every value must be > 0, got {values}")
        if len(set(values)) != len(values):
            raise ParameterError(f"{name}: a value is given twice, got {values}")


@functools.cache
def task_solver(task: LibraryTask) -> GaitSolver:
    """The task's one solver, built once per process (its NLPs are shared by every point)."""
    gait = resolve_gait(task.gait, **dict(task.constraints))
    model = BipedModel(task.knee, RobotParams.from_dict(dict(task.params)))
    return GaitSolver(model, gait, task.cost, DEFAULT_METHOD, task.mesh)


def outwards(centre: int, n: int) -> list[tuple[int, int]]:
    """(index, neighbour it starts from) from ``centre`` outwards over 0 … n−1: up first,
    then down, each from the one before it (the centre's neighbour is the centre)."""
    return [(k, k - 1) for k in range(centre + 1, n)] + [(k, k + 1) for k in range(centre - 1, -1, -1)]


def spine_job(task: LibraryTask) -> list[tuple[str, Frozen]]:
    """Stage 1: per step (in grid order), the solve at the centre speed."""
    solver, (i, j) = task_solver(task), task.centre
    v = task.speeds[i]
    out: dict[int, tuple[str, GaitSolution]] = {j: solve_from(solver, v, task.steps[j], None)}
    for k, near in outwards(j, len(task.steps)):
        out[k] = solve_from(solver, v, task.steps[k], _optimum(out[near][1]), label="neighbour")
    return [(start, Frozen.of(sol)) for start, sol in (out[k] for k in range(len(task.steps)))]


def row_job(job: tuple[LibraryTask, int, Frozen]) -> list[tuple[str, Frozen]]:
    """Stage 2: the row of step index j, along the speeds from the spine's solve."""
    task, j, spine = job
    solver, (i, _) = task_solver(task), task.centre
    out: dict[int, tuple[str, GaitSolution]] = {i: ("", spine.thaw(solver))}
    for k, near in outwards(i, len(task.speeds)):
        out[k] = solve_from(solver, task.speeds[k], task.steps[j], _optimum(out[near][1]), label="neighbour")
    return [(start, Frozen.of(sol)) for start, sol in (out[k] for k in range(len(task.speeds)))]


def _optimum(sol: GaitSolution) -> GaitSolution | None:
    """A neighbour's solve as a start: only an optimum (a failed neighbour: cold start)."""
    return sol if sol.success else None


def entry_job(job: tuple[LibraryTask, str, Frozen]) -> LibraryEntry:
    """Stage 3: one point verified (its mesh refined per ``task.refine``), as an entry."""
    task, start, frozen = job
    solver = task_solver(task)
    return entry_of(start, verify_and_refine(solver, frozen.thaw(solver), task.refine))


def entry_of(start: str, checked: Verified) -> LibraryEntry:
    """The library entry of a verified solve; in the library only when optimal and verified."""
    sol, r = checked.solution, checked.solution.result
    if not r.success:
        reason = f"solve failed: Ipopt returned {r.status}"
    elif not checked.verified:
        failures = checked.report.failures if checked.report is not None else [checked.stopped]
        reason = "not verified: " + "; ".join(failures)
    else:
        reason = ""
    figures = None if checked.report is None else {k: float(v) for k, v in checked.report.figures.items()}
    return LibraryEntry(float(sol.task.speed), float(sol.task.step), str(r.status), bool(r.success),
                        bool(checked.verified), reason, float(r.cost) if r.success else None, start,
                        int(r.iterations), float(r.solve_time), figures,
                        sol.trajectory if not reason else None)


def staged_library(task: LibraryTask, pmap: PMap, solved: Callable[[], None] | None = None,
                   checked: Callable[[], None] | None = None) -> list[LibraryEntry]:
    """Every grid point's entry, in grid order (speeds outer, steps inner), by the three
    stages of the module docstring; ``solved()`` once per row of solves (len(speeds) points),
    ``checked()`` once per verified point."""
    spine = pmap(spine_job, [task])[0]
    if solved is not None:
        solved()
    rows = pmap(row_job, [(task, j, frozen) for j, (_, frozen) in enumerate(spine)], solved)
    starts = {j: spine[j][0] for j in range(len(task.steps))}
    jobs = [(task, rows[j][i][0] or starts[j], rows[j][i][1])
            for i in range(len(task.speeds)) for j in range(len(task.steps))]
    return pmap(entry_job, jobs, checked)


def run_library(task: LibraryTask, workers: int | None = None, dask: str | None = None,
                progress: bool = True, command: list[str] | None = None) -> GaitLibrary:
    """Solve and verify the task's grid (:func:`staged_library` through
    :func:`biped.batch.executor.executor`, with progress bars) into a :class:`GaitLibrary`;
    ``command`` (default: this process's) goes to its provenance."""
    from tqdm import tqdm

    from gaits.results import process_command, provenance
    n = len(task.speeds) * len(task.steps)
    with executor(workers, dask) as pmap, \
            tqdm(total=len(task.steps) + 1, desc="solves (rows)", unit="row", disable=not progress,
                 position=0) as rows, \
            tqdm(total=n, desc="verified", unit="gait", disable=not progress, position=1) as bar:
        entries = staged_library(task, pmap, rows.update, bar.update)
    gait = resolve_gait(task.gait, **dict(task.constraints))
    return GaitLibrary(task.knee, RobotParams.from_dict(dict(task.params)), gait, task.cost, DEFAULT_METHOD,
                       task.mesh, task.speeds, task.steps, entries, dict(provenance(command or process_command()), refine=task.refine))


def library_lines(lib: GaitLibrary) -> list[str]:
    """What the command prints: the tally, then one line per point not in the library."""
    kept = lib.gaits()
    lines = [f"{lib.knee} {lib.gait.name} {lib.cost}: {len(kept)} of {len(lib.entries)} grid points "
             f"optimal and verified ({len(lib.speeds)} speeds × {len(lib.steps)} steps, {lib.intervals} intervals)"]
    lines += [f"  not in the library: v={e.speed:g} d={e.step:g}: {e.reason}" for e in lib.entries if not e.usable]
    return lines

