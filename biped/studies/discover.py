"""The job of ``biped discover``: every contact sequence of 1 to 3 phases
(:mod:`gaits.discovery`) screened on a coarse mesh, the best few per speed and knee solved
and verified on the default mesh, and every sequence's fate recorded.

Stages (each a map of independent, deterministic jobs through
:func:`biped.batch.executor.executor`, so ``--workers`` and ``--dask`` change nothing but
the wall time):

1. **Screen**, one job per knee and sequence (one NLP for all the speeds: v is an NLP
   parameter).  At each speed the starts are, in order: the kinematic start ``straight``,
   then the previous speed's optimum (continuation); the first to reach an Ipopt optimum
   gives the screened cost.  Each of these solves is stopped at ``screen_max_time`` seconds
   of the worker's CPU time (:func:`ocp.budget.monitored` with :data:`CPU`), so a screen
   takes at most twice that.  (A third start, the closest built-in gait's coarse optimum cut
   into the sequence's phases, was dropped: in the 1–2-phase run it gave 4 of 80 coarse
   optima and none of the ranked ones, for a third of the screen's CPU time.)
2. **Refine**, one job per knee, speed and one of the ``refine_best`` cheapest screened
   sequences: the sequence on the default mesh (:func:`gaits.solve.default_intervals`), started
   from its coarse optimum, then from the kinematic starts if that fails, verified and
   refined (:func:`gaits.refine.verify_and_refine`), under a limit of ``refine_max_time``
   CPU seconds.

The limits are in CPU time, not wall time, so that the results do not depend on the
machine's load (only on its speed); the wall time does.

A sequence is *ranked* at a speed and knee only if its refined solve is an Ipopt optimum that
passes the verification; every other row says why not (:func:`status_of`).
"""
from __future__ import annotations

import functools
import os
import resource
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

from biped.batch.executor import PMap, executor
from gaits.builder import StepTask
from gaits.discovery import (Candidate, builtin_match, candidate, enumerate_sequences, parse_sequence,
                             valid_sequences)
from gaits.guess import STARTS, kinematic_guess
from gaits.refine import Verified, verify_and_refine
from gaits.results import write_outputs
from gaits.solve import GaitSolution, GaitSolver, cost_shares, default_intervals
from models import JOINTS, BipedModel, RobotParams
from ocp.budget import BudgetExceeded, monitored
from ocp.problem import Result

#: the kinematic start of the screen (:data:`gaits.guess.STARTS`)
SCREEN_START = STARTS[0]
#: the clock of the time limits: this process's CPU time, so that a loaded machine (other
#: processes on the cores) does not cut the solves short and change the results
CPU = time.process_time


@dataclass(frozen=True)
class DiscoverTask:
    """One discovery run.

    Attributes
    ----------
    speeds : [m/s];  knees : 'CK', 'RK';  max_phases : sequences of 1 … max_phases phases
    step : step length d [m];  params : ``RobotParams.as_dict()`` items [SI]
    out : the results folder (trajectories under ``out/trajectories``)
    screen_intervals : mesh intervals per step of the screen
    screen_max_time : limit of each screening Ipopt solve [s of CPU time]
    refine_best : how many of the cheapest screened sequences are refined per speed and knee
    refine_max_time : limit of each refined solve, its verification included [s of CPU time]
    cost : the criterion (``gaits.definitions.COSTS``)
    command : the command line recorded in each trajectory's provenance
    """

    speeds: tuple[float, ...]
    knees: tuple[str, ...]
    max_phases: int
    step: float
    params: tuple[tuple[str, float], ...]
    out: str
    screen_intervals: int = 12
    screen_max_time: float = 20.0
    refine_best: int = 3
    refine_max_time: float = 300.0
    cost: str = "torque"
    command: tuple[str, ...] = ()


@functools.cache
def _model(knee: str, params: tuple) -> BipedModel:
    return BipedModel(knee, RobotParams.from_dict(dict(params)))


def screen_speed(task: DiscoverTask, knee: str, solver: GaitSolver, speed: float,
                 previous: Result | None) -> dict:
    """One sequence screened at one speed: the first coarse optimum of its starts (the
    kinematic start :data:`SCREEN_START`, then the previous speed's optimum), each solve
    stopped at ``screen_max_time``, as a record (``result``: that optimum, or None)."""
    c0, t0, best, tried, limited = CPU(), time.perf_counter(), None, [], 0
    start = kinematic_guess(solver.builder, StepTask(speed, task.step, task.cost, task.screen_intervals),
                            SCREEN_START)
    for guess in [start] + ([] if previous is None else [None]):
        if best is not None:  # the first optimum is the screened one
            break
        if guess is None:
            guess = previous.as_guess()
            guess.label = "previous speed"
        with monitored(task.screen_max_time, clock=CPU):
            try:
                res = solver.solve_on(task.screen_intervals, speed, task.step, guess, task.cost).result
            except BudgetExceeded as exc:
                tried.append(f"{guess.label}: stopped at iteration {exc.monitor.iteration} by the "
                             f"{task.screen_max_time:g} s limit")
                limited += 1
                continue
        tried.append(f"{guess.label}: {res.status} ({res.iterations} it)")
        best = res if res.success else None
    return dict(screen_status="Solve_Succeeded" if best is not None else "; ".join(tried),
                screened_cost=None if best is None else float(best.cost),
                screen_start="" if best is None else best.label, screen_time=time.perf_counter() - t0,
                screen_cpu=CPU() - c0, screen_attempts="; ".join(tried), screen_limited=limited, result=best)


def screen_job(job: tuple[DiscoverTask, str, str]) -> list[dict]:
    """Stage 1: one knee and sequence (a canonical name) screened at every speed, in
    increasing order, each speed also started from the previous one's optimum."""
    task, knee, name = job
    gait = candidate(parse_sequence(name)).gait
    solver = GaitSolver(_model(knee, task.params), gait, task.cost, intervals=task.screen_intervals)
    with monitored(None):  # build the NLP here, outside the time limit, with its iteration callback
        solver.problem(task.screen_intervals)
    out, previous = [], None
    for v in sorted(task.speeds):
        rec = screen_speed(task, knee, solver, v, previous)
        previous = rec["result"] or previous
        out.append(dict(sequence=name, knee=knee, speed=v, phases=len(gait.phases), **rec))
    return out


def _knee_share(sol: GaitSolution) -> float:
    """The knees' share of the cost, (C_knee_L + C_knee_R) / C [-]."""
    shares = dict(zip(JOINTS, cost_shares(sol)))
    return shares["knee_L"] + shares["knee_R"]


def _refined(task: DiscoverTask, solver: GaitSolver, speed: float, coarse: Result) -> Verified:
    """The sequence on the default mesh from its coarse optimum (then from the kinematic
    starts if that fails), verified and refined."""
    sol = solver.solve(speed, task.step, warm_start=coarse.as_guess(), cost=task.cost)
    if not sol.success:
        sol = solver.solve(speed, task.step, cost=task.cost)
    return verify_and_refine(solver, sol, "auto")


def refine_job(job: tuple[DiscoverTask, str, str, float, Result]) -> dict:
    """Stage 2: one screened sequence solved and verified on the default mesh; its
    trajectory written under ``out/trajectories``; the record of the row."""
    task, knee, name, speed, coarse = job
    gait = candidate(parse_sequence(name)).gait
    solver = GaitSolver(_model(knee, task.params), gait, task.cost,
                        intervals=default_intervals(speed, task.step))
    t0, c0 = time.perf_counter(), CPU()
    with monitored(task.refine_max_time, clock=CPU):
        try:
            done = _refined(task, solver, speed, coarse)
        except BudgetExceeded as exc:
            return dict(refine_status=f"time limit of {task.refine_max_time:g} s ran out {exc}",
                        success=False, verified=False, refine_time=time.perf_counter() - t0,
                        refine_cpu=CPU() - c0)
    sol = done.solution
    out = Path(task.out) / "trajectories"
    out.mkdir(parents=True, exist_ok=True)
    paths = write_outputs(sol, out, f"{knee}_{name}_v{speed:g}", extra={"criterion": task.cost, **done.json()},
                          command=task.command or None)
    failures = [] if done.report is None else list(done.report.failures)
    return dict(refine_status=sol.result.status, success=bool(sol.result.success), verified=done.verified,
                cost=float(sol.result.cost) if sol.result.success else None,
                intervals=sol.task.intervals, failures="; ".join(failures) or done.stopped,
                knee_share=_knee_share(sol) if sol.result.cost_terms is not None else None,
                iterations=int(sol.result.iterations), refine_time=time.perf_counter() - t0,
                refine_cpu=CPU() - c0, csv=str(paths["csv"].relative_to(task.out)))


def to_refine(task: DiscoverTask, screened: list[dict]) -> list[dict]:
    """The records to refine: per knee and speed, the ``refine_best`` cheapest screened."""
    chosen = []
    for knee in task.knees:
        for v in task.speeds:
            ok = sorted((r for r in screened if r["knee"] == knee and r["speed"] == v and r["result"] is not None),
                        key=lambda r: r["screened_cost"])
            chosen += ok[:task.refine_best]
    return chosen


def status_of(row: dict) -> str:
    """Why a row is ranked or not, in words: 'verified', 'solver failed: …', 'unverified:
    …', 'screen failed: …' or 'screened only (not among the K cheapest)'."""
    if "refine_status" not in row:
        if row["result"] is None:
            return f"screen failed: {row['screen_status']}"
        return "screened only (not among the cheapest screened)"
    if not row["success"]:
        return f"solver failed: Ipopt returned {row['refine_status']}"
    if not row["verified"]:
        return f"unverified: {row['failures']}"
    return "verified"


def rank_rows(rows: list[dict]) -> None:
    """Set each row's ``status``, its ``rank`` (1 = cheapest, among the verified rows of its
    knee and speed) and ``rk_ck``, RK's cost over CK's for the same sequence and speed when
    both are verified (``rk_ck_screened`` from the screened costs)."""
    for r in rows:
        r["status"] = status_of(r)
        r.setdefault("verified", False)
        r.setdefault("cost", None)
        r.setdefault("rank", None)
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault((r["knee"], r["speed"]), []).append(r)
    for group in groups.values():
        ranked = sorted((r for r in group if r["status"] == "verified"), key=lambda r: r["cost"])
        for k, r in enumerate(ranked):
            r["rank"] = k + 1
    by = {(r["knee"], r["sequence"], r["speed"]): r for r in rows}
    for r in rows:
        ck = by.get(("CK", r["sequence"], r["speed"]))
        rk = by.get(("RK", r["sequence"], r["speed"]))
        both = ck is not None and rk is not None
        r["rk_ck"] = rk["cost"] / ck["cost"] if both and rk.get("rank") and ck.get("rank") else None
        r["rk_ck_screened"] = rk["screened_cost"] / ck["screened_cost"] \
            if both and rk["screened_cost"] and ck["screened_cost"] else None


def run_discovery(task: DiscoverTask, pmap: PMap, screened_tick: Callable[[], None] | None = None,
                  refined_tick: Callable[[], None] | None = None) -> tuple[list[dict], list[Candidate]]:
    """Every row (one per valid sequence, knee and speed, :func:`rank_rows` done) and every
    refused candidate, by the two stages of the module docstring."""
    candidates = enumerate_sequences(task.max_phases)
    valid = sorted((c for c in candidates if c.gait is not None), key=lambda c: -c.phases)  # longest first
    jobs = [(task, knee, c.name) for knee in task.knees for c in valid]
    screened = [rec for recs in pmap(screen_job, jobs, screened_tick) for rec in recs]
    chosen = to_refine(task, screened)
    refined = pmap(refine_job, [(task, r["knee"], r["sequence"], r["speed"], r["result"]) for r in chosen],
                   refined_tick)
    for r, done in zip(chosen, refined):
        r.update(done)
    rank_rows(screened)
    return screened, [c for c in candidates if c.gait is None]


#: the columns of ``summary.csv``, one row per valid sequence, knee and speed
SUMMARY_COLUMNS = ("sequence", "knee", "speed", "cost", "verified", "status", "rank", "phases", "builtin",
                   "screened_cost", "rk_ck", "rk_ck_screened", "knee_share", "screen_start", "screen_time",
                   "screen_cpu", "screen_attempts", "intervals", "iterations", "refine_time",
                   "refine_cpu", "csv")
#: the columns of ``refused.csv``, one row per sequence refused before any solve
REFUSED_COLUMNS = ("sequence", "phases", "refusal", "reason")


def summary_rows(rows: list[dict]) -> list[dict]:
    """The rows as ``summary.csv`` writes them (:data:`SUMMARY_COLUMNS`), cheapest verified
    first within each speed and knee, then by screened cost."""
    out = [{**{k: r.get(k) for k in SUMMARY_COLUMNS}, "builtin": builtin_match(parse_sequence(r["sequence"]))}
           for r in rows]
    inf = float("inf")
    return sorted(out, key=lambda r: (r["speed"], r["knee"], r["rank"] or inf, r["screened_cost"] or inf,
                                      r["sequence"]))


def refused_rows(refused: list[Candidate]) -> list[dict]:
    """One row per refused candidate (:data:`REFUSED_COLUMNS`)."""
    return [dict(sequence=c.name, phases=c.phases, refusal=c.refusal, reason=c.reason) for c in refused]


def cheapest(rows: list[dict], knee: str, speed: float, count: int = 3) -> list[dict]:
    """The ``count`` cheapest ranked (verified) rows of a knee and speed, cheapest first."""
    ranked = [r for r in rows if r["knee"] == knee and r["speed"] == speed and r.get("rank")]
    return sorted(ranked, key=lambda r: r["rank"])[:count]


def run_discover(task: DiscoverTask, workers: int | None, dask: str | None) -> tuple[list, list]:
    """Both stages through the batch executor, with a progress bar each."""
    n_valid = len(valid_sequences(task.max_phases))
    n_refine = len(task.knees) * len(task.speeds) * task.refine_best
    with executor(workers, dask) as pmap, \
            tqdm(total=n_valid * len(task.knees), desc="screened", unit="sequence", position=0) as first, \
            tqdm(total=n_refine, desc="refined", unit="solve", position=1) as second:
        return run_discovery(task, pmap, first.update, second.update)


def cpu_time() -> float:
    """CPU time [s] (user + system) of this process and of its finished children (the
    process pool's workers, joined when the executor closes; not a Dask cluster's)."""
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def run_record(task: DiscoverTask, rows: list[dict], refused: list, wall: float,
               load: tuple[tuple[float, ...], tuple[float, ...]], workers: int | None) -> dict:
    """What run.json holds: the wall time [s], the CPU time [s] (:func:`cpu_time`, and the
    screens' and refinements' own, summed over the rows), the counts, the load averages,
    the options."""
    count = lambda pred: sum(1 for r in rows if pred(r))  # noqa: E731
    total = lambda key: sum(r.get(key) or 0.0 for r in rows)  # noqa: E731
    return dict(wall_time=wall, cpu_time=cpu_time(), cpu_time_screens=total("screen_cpu"),
                cpu_time_refinements=total("refine_cpu"), sequences_valid=len({r["sequence"] for r in rows}),
                sequences_refused=len(refused), screened=len(rows),
                screened_converged=count(lambda r: r["screened_cost"] is not None),
                refined=count(lambda r: "refine_status" in r), ranked=count(lambda r: r["rank"]),
                load_average_start=load[0], load_average_end=load[1], workers=workers,
                cpu_count=os.cpu_count(),
                options={k: v for k, v in vars(task).items() if k not in ("params", "command")},
                command=list(task.command))
