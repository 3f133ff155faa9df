"""The batch commands: ``compare`` (CK vs RK over speeds), ``sweep`` (one robot parameter),
``codesign`` (the best knee design per speed) and ``library`` (a grid of gaits), each with the function that adds its
parser; the jobs themselves are :mod:`biped.batch`'s.

The figures are imported inside the commands that draw them: matplotlib.pyplot and PIL
take 0.6 s to import (``biped --help`` 0.33 s without them, 0.90 s with them, measured),
which every other command would pay.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from pathlib import Path

from biped.batch import codesign, compare, executor, library, summary, sweep
from biped.studies import discover
from biped.cli import exitcodes
from biped.cli.args import (add_plan_options, add_gait_option, add_intervals_option, add_terrain_options,
                            add_executor_options, bounded_int, plan_constraints, positive_float, terrain_constraints,
                            value_list)
from biped.cli.common import UsageError, check_out_dir, file_stem, load_params
from biped.cli.design import DEFAULT_STEP_BOUNDS, codesign_task, step_or_free
from gaits.files import resolve_gait
from gaits.refine import MODES
from gaits.definitions import COSTS
from biped_fileio import atomic_write_text
from models import KNEES, ParameterError

#: ``--speeds``' default, a,b,c or start:stop:step [m/s]
SPEEDS = "0.3:1.2:0.1"


def cmd_compare(args: argparse.Namespace) -> int:
    """CK vs RK over ``--speeds``: the summary CSV, the figures, the worst row's exit code."""
    from biped.figures.comparison import comparison_figures

    if any(v <= 0 for v in args.speeds):
        raise UsageError(f"--speeds: every speed must be > 0, got {args.speeds}")
    params = load_params(args.params)
    plan = plan_constraints(args, params)
    gait = resolve_gait(args.gait, **dict(plan))  # validated first
    free = args.step == "free"
    constraints = plan + terrain_constraints(args, gait, params, None if free else args.step)
    out = check_out_dir(Path(args.out))
    step, bounds = (sum(DEFAULT_STEP_BOUNDS) / 2, DEFAULT_STEP_BOUNDS) if free else (args.step, None)
    series = compare.comparison_series(args.gait, args.speeds, step, params, args.intervals, out,
                                       constraints, args.refine, bounds)
    rows = executor.run_all(with_command(series, args), args.workers, args.dask)
    summary.write_summary(rows, out / "summary.csv")
    figs = comparison_figures(out, params, args.figure_speed, step, gait.constraints)
    print(f"wrote {out / 'summary.csv'} ({tally(rows)}) and {len(figs)} figures")
    return report_rows(rows)


def with_command(series: list, args: argparse.Namespace) -> list:
    """The series with this command line recorded in every row's provenance (a pool or Dask
    worker's own ``sys.argv`` is not the command that asked for the row)."""
    return [dataclasses.replace(s, command=tuple(args.command_line)) for s in series]


def tally(rows: list[dict]) -> str:
    """How many rows are verified, not verified and failed, in words."""
    failed = sum(not r["success"] for r in rows)
    unverified = sum(bool(r["success"]) and r["verified"] is not True for r in rows)
    return f"{len(rows)} solves: {len(rows) - failed - unverified} verified, {unverified} not verified, {failed} failed"


def report_rows(rows: list[dict]) -> int:
    """Name every row that failed, on stderr; the worst exit code of the rows."""
    codes = []
    for r in rows:
        code = exitcodes.solution_code(bool(r["success"]), r["verified"] is True)
        codes.append(code)
        what = f"{r['knee']} {r['criterion']} v={r['speed']:g}"
        what += f" {r['param']}={r['value']:g}" if r["param"] else ""
        if code == exitcodes.SOLVE_FAILED:
            print(f"  FAILED (no optimum) {what}: Ipopt returned {r['status']}", file=sys.stderr)
        elif code == exitcodes.UNVERIFIED:
            print(f"  NOT VERIFIED {what}: local error {r['local_error']:.2g}, closed loop "
                  f"{r['closed_loop_error']:.2g} (failures in {r['csv'].replace('.csv', '.json')})", file=sys.stderr)
    return exitcodes.worst(codes)


def add_batch_options(s: argparse.ArgumentParser, default_out: str, parallel: bool = True,
                      free_step: bool = False) -> None:
    """The options that ``compare``, ``sweep`` and ``codesign`` share (``free_step``: --step
    also takes 'free')."""
    add_gait_option(s)
    add_plan_options(s)
    add_terrain_options(s)
    if free_step:
        s.add_argument("--step", type=step_or_free, default=0.5, metavar="M|free",
                       help="step length [m], or 'free' to optimize it in "
                            f"{DEFAULT_STEP_BOUNDS[0]:g}:{DEFAULT_STEP_BOUNDS[1]:g} m (started at its middle)")
    else:
        s.add_argument("--step", type=positive_float("--step"), default=0.5, help="step length [m]")
    s.add_argument("--params", metavar="FILE.toml")
    add_intervals_option(s, "mesh intervals per step (default: as biped solve, per speed)")
    s.add_argument("--refine", choices=MODES, default="auto",
                   help="mesh refinement of a row whose optimum fails its verification, as in "
                        "biped solve (default auto; uniform or none)")
    if parallel:
        add_executor_options(s)
    s.add_argument("--out", default=default_out)


def add_compare(sub) -> None:
    s = sub.add_parser("compare", help="CK vs RK over a range of speeds: summary CSV and figures")
    s.add_argument("--speeds", type=value_list("--speeds"), default=value_list("--speeds")(SPEEDS),
                   help=f"a,b,c or start:stop:step [m/s] (default {SPEEDS})")
    s.add_argument("--figure-speed", type=positive_float("--figure-speed"), default=0.8,
                   help="speed of the per-step figures [m/s]")
    add_batch_options(s, "results/compare", free_step=True)
    s.set_defaults(func=cmd_compare)


def cmd_sweep(args: argparse.Namespace) -> int:
    """The cost against one robot parameter, per knee: summary CSV, figure, exit code."""
    from biped.figures.comparison import param_sweep

    base = load_params(args.params)
    knees = args.knee or ["CK", "RK"]
    sweep.check_sweep(args.param, args.values, knees, base)  # every value, before solving anything
    constraints = plan_constraints(args, base) + terrain_constraints(args, resolve_gait(args.gait), base,
                                                                         args.step)
    out = check_out_dir(Path(args.out))
    series = sweep.sweep_series(knees, args.param, args.values, args.gait, args.speed, args.step, base,
                                args.intervals, out, constraints, args.refine)
    rows = executor.run_all(with_command(series, args), args.workers, args.dask)
    summary.write_summary(rows, out / "summary.csv")
    param_sweep(summary.read_summary(out / "summary.csv"), out / f"sweep_{args.param}.png", args.param)
    print(f"wrote {out / 'summary.csv'} ({tally(rows)})")
    return report_rows(rows)


def add_sweep(sub) -> None:
    s = sub.add_parser("sweep", help="sensitivity of the cost to one robot parameter (one solver per "
                       "knee, the field an NLP parameter, warm-started along the values)")
    s.add_argument("--param", required=True, help="a RobotParams field but l3, e.g. r1, r2, m3, l1, g")
    s.add_argument("--values", type=value_list("--values"), required=True, help="a,b,c or start:stop:step")
    s.add_argument("--knee", choices=KNEES, action="append")
    s.add_argument("--speed", type=positive_float("--speed"), default=0.75)
    add_batch_options(s, "results/sweep")
    s.set_defaults(func=cmd_sweep)


def cmd_codesign(args: argparse.Namespace) -> int:
    """The best design per speed next to CK, and the landscape: CSVs, figures, exit code."""
    from biped.figures.design import cost_landscape, design_vs_speed

    params = load_params(args.params)
    resolve_gait(args.gait)  # validated first
    out = check_out_dir(Path(args.out))
    task = codesign_task(args, params, str(out))
    rows, grid = codesign.run_codesign(task)
    figs = [design_vs_speed(rows, task.free, dict(task.design.free), out / "design_vs_speed.png")]
    if grid:
        figs.append(cost_landscape(grid, rows, codesign.LANDSCAPE, out / "landscape.png"))
    print(f"wrote {out / 'summary.csv'}{' and landscape.csv' if grid else ''}, {len(figs)} figures")
    print("\n".join(codesign.report_lines(task, rows)))
    return codesign_code(rows, grid)


def codesign_code(rows: list[dict], landscape_rows: list[dict]) -> int:
    """The worst exit code of every solve (the design and CK per row, every grid point)."""
    codes = [exitcodes.solution_code(bool(r[f"{k}success"]), r[f"{k}verified"] is True)
             for r in rows for k in ("", "ck_")]
    codes += [exitcodes.solution_code(bool(r["success"]), r["verified"] is True) for r in landscape_rows]
    return exitcodes.worst(codes)


def add_codesign(sub) -> None:
    s = sub.add_parser("codesign", help="the best knee design per speed next to CK, under motor and "
                       "joint torque; the cost landscape over (r1, r2)")
    s.add_argument("--knee", choices=KNEES, default="RK")
    s.add_argument("--free", default="r1,r2", metavar="F1,F2", help="design fields optimized with the gait "
                   "(default r1,r2; as biped solve --free)")
    s.add_argument("--bounds", metavar="F=LB:UB,…", help="bounds of the --free fields [SI] (default: from "
                   "the geometry, see biped solve --help)")
    s.add_argument("--speeds", type=value_list("--speeds"), default=value_list("--speeds")(SPEEDS),
                   help=f"a,b,c or start:stop:step [m/s] (default {SPEEDS}; the landscape speed is added)")
    s.add_argument("--landscape-speed", type=positive_float("--landscape-speed"), default=0.75,
                   help="speed of the cost landscape over (r1, r2) [m/s] (default 0.75)")
    s.add_argument("--grid", type=bounded_int("--grid", 2, 15), default=5,
                   help="landscape points per radius (default 5: a 5×5 grid over the bounds)")
    add_batch_options(s, "results/codesign", parallel=False)
    s.set_defaults(func=cmd_codesign)


def cmd_library(args: argparse.Namespace) -> int:
    """The gait library of ``--speeds`` × ``--steps`` (:mod:`biped.batch.library`), one file;
    exit 0 when every point entered it, else the worst code of the points."""
    library.check_grid(args.speeds, args.steps)
    try:
        params = load_params(args.params)
    except ParameterError as exc:
        raise UsageError(f"--params: {exc}") from None
    plan = plan_constraints(args, params)
    resolve_gait(args.gait, **dict(plan))  # validated before solving
    name = file_stem(args.name or f"{args.knee}_{Path(args.gait).stem}_{args.cost}_library")
    path = check_out_dir(Path(args.out)) / f"{name}.json"
    task = library.LibraryTask(args.knee, tuple(params.as_dict().items()), args.gait, args.cost,
                               tuple(args.speeds), tuple(args.steps), args.intervals,
                               plan, args.refine)
    lib = library.run_library(task, args.workers, args.dask, command=args.command_line)
    lib.save(path)
    print("\n".join(library.library_lines(lib)))
    print(f"  wrote {path}")
    return exitcodes.worst(exitcodes.solution_code(e.success, e.verified) for e in lib.entries)


def add_library(sub) -> None:
    about = ("solve and verify a grid of gaits (speeds × steps) for one robot, knee, gait and cost; "
             "write one library file DIR/NAME.json (for biped replay --control library)")
    s = sub.add_parser("library", help=about, description=about)
    s.add_argument("--knee", choices=KNEES, default="CK")
    s.add_argument("--params", metavar="FILE.toml", help="robot parameters (missing fields: defaults)")
    add_gait_option(s)
    s.add_argument("--cost", choices=COSTS, default="torque")
    for option, default, unit in (("--speeds", library.DEFAULT_SPEEDS, "m/s"), ("--steps", library.DEFAULT_STEPS, "m")):
        s.add_argument(option, type=value_list(option), default=value_list(option)(default),
                       help=f"a,b,c or start:stop:step [{unit}] (default {default})")
    add_intervals_option(s, "mesh intervals per step of every point (default: the largest that biped "
                            "solve would use over the grid, at its longest step time)")
    add_plan_options(s)
    s.add_argument("--refine", choices=MODES, default="auto",
                   help="mesh refinement of a point whose optimum fails its verification (default auto)")
    add_executor_options(s)
    s.add_argument("--out", default="results/library", metavar="DIR", help="output folder")
    s.add_argument("--name", help="file stem (default KNEE_GAIT_COST_library)")
    s.set_defaults(func=cmd_library)


# ------------------------------------------------ gait discovery (issue 21; biped/studies/discover.py)
#: ``biped discover``'s defaults
DISCOVER_SPEEDS, SCREEN_INTERVALS, SCREEN_MAX_TIME, REFINE_BEST, REFINE_MAX_TIME = "0.75,1.5,2.5", 12, 3.0, 3, 90.0


def knee_list(text: str) -> list[str]:
    """Parse ``--knees`` CK,RK: distinct names of :data:`models.KNEES`."""
    knees = [k.strip() for k in text.split(",") if k.strip()]
    bad = [k for k in knees if k not in KNEES]
    if not knees or bad or len(set(knees)) != len(knees):
        raise argparse.ArgumentTypeError(f"--knees: expected distinct names of {', '.join(KNEES)}, got {text!r}")
    return knees


def discover_task(args: argparse.Namespace) -> discover.DiscoverTask:
    """The discovery task of the command line (bad values: UsageError naming the option)."""
    if any(v <= 0 for v in args.speeds) or len(set(args.speeds)) != len(args.speeds):
        raise UsageError(f"--speeds: expected distinct speeds > 0, got {args.speeds}")
    params = load_params(args.params)
    out = check_out_dir(Path(args.out))
    return discover.DiscoverTask(tuple(args.speeds), tuple(args.knees), args.phases, args.step,
                                 tuple(params.as_dict().items()), str(out), args.screen_intervals,
                                 args.screen_max_time, args.refine_best, args.refine_max_time,
                                 command=tuple(args.command_line))


def cmd_discover(args: argparse.Namespace) -> int:
    """Screen, refine and rank every sequence (:mod:`biped.studies.discover`); write
    OUT/summary.csv, refused.csv, run.json, trajectories/ and figures/; exit 0 when every
    speed and knee has a verified gait, else 1 (the rows say why)."""
    from biped.figures.discovery import discovery_figures

    task = discover_task(args)
    t0, load0 = time.perf_counter(), os.getloadavg()
    rows, refused = discover.run_discover(task, args.workers, args.dask)
    out = Path(task.out)
    summary.write_rows(discover.summary_rows(rows), out / "summary.csv", discover.SUMMARY_COLUMNS)
    summary.write_rows(discover.refused_rows(refused), out / "refused.csv", discover.REFUSED_COLUMNS)
    figs = discovery_figures(task, rows)
    record = discover.run_record(task, rows, refused, time.perf_counter() - t0, (load0, os.getloadavg()), args.workers)
    atomic_write_text(out / "run.json", json.dumps(record, indent=2) + "\n")
    print(f"wrote {out / 'summary.csv'}: {record['screened']} screened, {record['refined']} refined, "
          f"{record['ranked']} ranked; {len(refused)} sequences refused (refused.csv); {len(figs)} figures; "
          f"{record['wall_time']:.0f} s")
    missing = []
    for v in task.speeds:
        for knee in task.knees:
            best = discover.cheapest(rows, knee, v)
            print(f"  {knee} {v:g} m/s: " + (", ".join(f"{r['sequence']} {r['cost']:.1f}" for r in best) or "none verified"))
            missing += [] if best else [f"{knee} {v:g}"]
    return exitcodes.SOLVE_FAILED if missing else exitcodes.OK


def add_discover(sub) -> None:
    about = ("gait discovery: every contact sequence of 1 to --phases phases (flight included) screened "
             "on a coarse mesh, the cheapest few per speed and knee solved and verified on the default mesh")
    s = sub.add_parser("discover", help=about, description=about)
    s.add_argument("--speeds", type=value_list("--speeds"), default=value_list("--speeds")(DISCOVER_SPEEDS),
                   help=f"a,b,c or start:stop:step [m/s] (default {DISCOVER_SPEEDS})")
    s.add_argument("--knees", type=knee_list, default=list(KNEES), metavar="CK,RK",
                   help="the knees, comma-separated (default both)")
    s.add_argument("--phases", type=bounded_int("--phases", 1, 3), default=3,
                   help="sequences of 1 to PHASES phases (1..3, default 3)")
    s.add_argument("--step", type=positive_float("--step"), default=0.5, help="step length [m] (default 0.5)")
    s.add_argument("--params", metavar="FILE.toml", help="robot parameters (missing fields: defaults)")
    s.add_argument("--screen-intervals", type=bounded_int("--screen-intervals", 6, 60), default=SCREEN_INTERVALS,
                   help=f"mesh intervals per step of the screen (6..60, default {SCREEN_INTERVALS})")
    s.add_argument("--screen-max-time", type=positive_float("--screen-max-time"), default=SCREEN_MAX_TIME,
                   metavar="S", help=f"each screening solve stopped after S seconds of CPU time (default {SCREEN_MAX_TIME:g})")
    s.add_argument("--refine-best", type=bounded_int("--refine-best", 0), default=REFINE_BEST, metavar="K",
                   help=f"refine the K cheapest screened sequences per speed and knee (default {REFINE_BEST})")
    s.add_argument("--refine-max-time", type=positive_float("--refine-max-time"), default=REFINE_MAX_TIME,
                   metavar="S", help=f"each refined solve and its verification stopped after S seconds of CPU time "
                                     f"(default {REFINE_MAX_TIME:g})")
    add_executor_options(s)
    s.add_argument("--out", default="results/discovery", metavar="DIR", help="output folder")
    s.set_defaults(func=cmd_discover)
