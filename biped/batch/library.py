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

1. the *centre*, one job: the middle speed and step of the grid, from the kinematic starts;
2. the *spine*, two jobs: the centre speed's column along the steps, one chain up and one
   down from the centre (:func:`chains`);
3. the *rows*, two jobs per step: from the spine's point, one chain up and one down along the
   speeds, each point verified (and its mesh refined where it fails, ``--refine``) in the job
   that solved it, so that no stage waits for the slowest row before verifying.

Every point starts from the same neighbour whatever the jobs' order: the chains only cut
:func:`outwards`'s order where it turns back to the centre.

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


def chains(centre: int, n: int) -> list[list[tuple[int, int]]]:
    """:func:`outwards` cut into its two independent chains, up and down (either may be
    empty): each starts from ``centre`` and needs nothing from the other."""
    way = outwards(centre, n)
    return [[(k, near) for k, near in way if k > centre], [(k, near) for k, near in way if k < centre]]


def centre_job(task: LibraryTask) -> tuple[str, Frozen]:
    """Stage 1: the grid's centre point, from the kinematic starts."""
    solver, (i, j) = task_solver(task), task.centre
    start, sol = solve_from(solver, task.speeds[i], task.steps[j], None)
    return start, Frozen.of(sol)


def spine_job(job: tuple[LibraryTask, list[tuple[int, int]], Frozen]) -> dict[int, tuple[str, Frozen]]:
    """Stage 2: one chain of the centre speed's column, {step index: (start, solve)}, each
    point from the one before it (the first from the centre)."""
    task, chain, centre = job
    solver, (i, j) = task_solver(task), task.centre
    out: dict[int, tuple[str, GaitSolution]] = {j: ("", centre.thaw(solver))}
    for k, near in chain:
        out[k] = solve_from(solver, task.speeds[i], task.steps[k], _optimum(out[near][1]), label="neighbour")
    return {k: (start, Frozen.of(sol)) for k, (start, sol) in out.items() if k != j}


def row_job(job: tuple[LibraryTask, int, list[tuple[int, int]], tuple[str, Frozen], bool]) \
        -> dict[int, LibraryEntry]:
    """Stage 3: one chain of the row of step index j along the speeds, from the spine's solve,
    each point verified as soon as it is solved, {speed index: entry}; the spine's point
    itself too when ``own`` (it belongs to exactly one of its row's chains)."""
    task, j, chain, (spine_start, spine), own = job
    solver, (i, _) = task_solver(task), task.centre
    solved: dict[int, tuple[str, GaitSolution]] = {i: (spine_start, spine.thaw(solver))}
    for k, near in chain:
        solved[k] = solve_from(solver, task.speeds[k], task.steps[j], _optimum(solved[near][1]), label="neighbour")
    return {k: entry_of(start, verify_and_refine(solver, sol, task.refine))
            for k, (start, sol) in solved.items() if k != i or own}


def _optimum(sol: GaitSolution) -> GaitSolution | None:
    """A neighbour's solve as a start: only an optimum (a failed neighbour: cold start)."""
    return sol if sol.success else None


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
    stages of the module docstring; ``solved()`` once per solved part of the spine (the
    centre, then each chain of its column), ``checked()`` once per verified chain of a row."""
    tick = solved or (lambda: None)
    centre = pmap(centre_job, [task])[0]
    tick()
    spine = {task.centre[1]: centre}
    for part in pmap(spine_job, [(task, chain, centre[1]) for chain in spine_chains(task)], solved):
        spine.update(part)
    jobs = [(task, j, chain, spine[j], own) for j in range(len(task.steps)) for chain, own in row_chains(task)]
    entries: dict[tuple[int, int], LibraryEntry] = {}
    for (_, j, *_), part in zip(jobs, pmap(row_job, jobs, checked)):
        entries.update({(i, j): e for i, e in part.items()})
    return [entries[i, j] for i in range(len(task.speeds)) for j in range(len(task.steps))]


def spine_chains(task: LibraryTask) -> list[list[tuple[int, int]]]:
    """The non-empty chains of the centre speed's column (stage 2's jobs)."""
    return [c for c in chains(task.centre[1], len(task.steps)) if c]


def row_chains(task: LibraryTask) -> list[tuple[list[tuple[int, int]], bool]]:
    """Each row's chains as (chain, owns the spine's point), stage 3's jobs per step: the
    chain up always (it verifies the spine's point, even when empty), the chain down if any."""
    return [(c, own) for c, own in zip(chains(task.centre[0], len(task.speeds)), (True, False)) if c or own]


def chain_count(task: LibraryTask) -> tuple[int, int]:
    """(solved parts of the spine, verified chains of the rows) that :func:`staged_library` ticks."""
    return 1 + len(spine_chains(task)), len(task.steps) * len(row_chains(task))


def run_library(task: LibraryTask, workers: int | None = None, dask: str | None = None,
                progress: bool = True, command: list[str] | None = None) -> GaitLibrary:
    """Solve and verify the task's grid (:func:`staged_library` through
    :func:`biped.batch.executor.executor`, with progress bars) into a :class:`GaitLibrary`;
    ``command`` (default: this process's) goes to its provenance."""
    from tqdm import tqdm

    from gaits.results import process_command, provenance
    spine, rows = chain_count(task)
    with executor(workers, dask) as pmap, \
            tqdm(total=spine, desc="solves (centre column)", unit="chain", disable=not progress,
                 position=0) as first, \
            tqdm(total=rows, desc="solved and verified (rows)", unit="chain", disable=not progress,
                 position=1) as bar:
        entries = staged_library(task, pmap, first.update, bar.update)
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

