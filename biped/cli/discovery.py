"""``biped discover``: which contact sequence is cheapest (:mod:`biped.batch.discover`).

Writes OUT/summary.csv (one row per valid sequence, knee and speed), OUT/refused.csv (every
sequence the grammar refuses, with its message), OUT/run.json (wall time, counts, load,
options), OUT/trajectories/ (the refined solves) and OUT/figures/ (the chronophotography and
foot heights of the three cheapest verified gaits per speed and knee).
"""
from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

from biped.batch import discover, executor
from biped.batch.summary import write_rows
from biped.cli import exitcodes
from biped.cli.args import bounded_int, positive_float, value_list, worker_count
from biped.cli.common import UsageError, check_out_dir, load_params
from biped_fileio import atomic_write_text
from gaits.discovery import valid_sequences
from models import KNEES

#: the defaults of ``make discover``'s options
SPEEDS, SCREEN_INTERVALS, SCREEN_MAX_TIME, REFINE_BEST, REFINE_MAX_TIME = "0.75,1.5,2.5", 12, 8.0, 3, 300.0


def knee_list(text: str) -> list[str]:
    """Parse ``--knees`` CK,RK: distinct names of :data:`models.KNEES`."""
    knees = [k.strip() for k in text.split(",") if k.strip()]
    bad = [k for k in knees if k not in KNEES]
    if not knees or bad or len(set(knees)) != len(knees):
        raise argparse.ArgumentTypeError(f"--knees: expected distinct names of {', '.join(KNEES)}, got {text!r}")
    return knees


def task_of(args: argparse.Namespace) -> discover.DiscoverTask:
    """The discovery task of the command line (bad values: UsageError naming the option)."""
    if any(v <= 0 for v in args.speeds) or len(set(args.speeds)) != len(args.speeds):
        raise UsageError(f"--speeds: expected distinct speeds > 0, got {args.speeds}")
    params = load_params(args.params)
    out = check_out_dir(Path(args.out))
    return discover.DiscoverTask(tuple(args.speeds), tuple(args.knees), args.phases, args.step,
                                 tuple(params.as_dict().items()), str(out), args.screen_intervals,
                                 args.screen_max_time, args.refine_best, args.refine_max_time,
                                 command=tuple(args.command_line))


def run(task: discover.DiscoverTask, workers: int | None, dask: str | None) -> tuple[list, list]:
    """Both stages through the batch executor, with a progress bar each."""
    from tqdm import tqdm

    n_valid = len(valid_sequences(task.max_phases))
    n_refine = len(task.knees) * len(task.speeds) * task.refine_best
    with executor.executor(workers, dask) as pmap, \
            tqdm(total=n_valid * len(task.knees), desc="screened", unit="sequence", position=0) as first, \
            tqdm(total=n_refine, desc="refined", unit="solve", position=1) as second:
        return discover.run_discovery(task, pmap, first.update, second.update)


def figures(task: discover.DiscoverTask, rows: list[dict]) -> list[Path]:
    """The chronophotography and foot heights of the three cheapest verified gaits per
    speed and knee, under OUT/figures/."""
    from biped.figures.gait import chronophotography_figure, foot_heights_figure, save_figure
    from gaits.trajectory import Trajectory

    out, paths = Path(task.out) / "figures", []
    out.mkdir(parents=True, exist_ok=True)
    for v in task.speeds:
        for knee in task.knees:
            for r in discover.cheapest(rows, knee, v):
                tr = Trajectory.from_csv(Path(task.out) / r["csv"])
                model = tr.model()
                what = f"{knee} {r['sequence']} at {v:g} m/s (rank {r['rank']}, cost {r['cost']:.0f})"
                stem = out / f"v{v:g}_{knee}_{r['rank']}_{r['sequence']}"
                paths.append(save_figure(chronophotography_figure(model, tr, title=f"{what}, later = darker"),
                                         Path(f"{stem}_chronophotography.png")))
                paths.append(save_figure(foot_heights_figure(model, tr, f"Heel and toe heights, {what}"),
                                         Path(f"{stem}_foot_heights.png")))
    return paths


def run_record(task: discover.DiscoverTask, rows: list[dict], refused: list, wall: float,
               load: tuple[tuple[float, ...], tuple[float, ...]], workers: int | None) -> dict:
    """What run.json holds: the wall time [s], the counts, the load averages, the options."""
    count = lambda pred: sum(1 for r in rows if pred(r))  # noqa: E731
    return dict(wall_time=wall, sequences_valid=len({r["sequence"] for r in rows}),
                sequences_refused=len(refused), screened=len(rows),
                screened_converged=count(lambda r: r["screened_cost"] is not None),
                refined=count(lambda r: "refine_status" in r), ranked=count(lambda r: r["rank"]),
                load_average_start=load[0], load_average_end=load[1], workers=workers,
                cpu_count=os.cpu_count(),
                options={k: v for k, v in vars(task).items() if k not in ("params", "command")},
                command=list(task.command))


def cmd_discover(args: argparse.Namespace) -> int:
    """Screen, refine and rank every sequence; write the results; exit 0 when every speed
    and knee has a verified gait, else 1 (the rows say why)."""
    task = task_of(args)
    t0, load0 = time.perf_counter(), os.getloadavg()
    rows, refused = run(task, args.workers, args.dask)
    out = Path(task.out)
    write_rows(discover.summary_rows(rows), out / "summary.csv", discover.SUMMARY_COLUMNS)
    write_rows(discover.refused_rows(refused), out / "refused.csv", discover.REFUSED_COLUMNS)
    figs = figures(task, rows)
    record = run_record(task, rows, refused, time.perf_counter() - t0, (load0, os.getloadavg()), args.workers)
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
    s.add_argument("--speeds", type=value_list("--speeds"), default=value_list("--speeds")(SPEEDS),
                   help=f"a,b,c or start:stop:step [m/s] (default {SPEEDS})")
    s.add_argument("--knees", type=knee_list, default=list(KNEES), metavar="CK,RK",
                   help="the knees, comma-separated (default both)")
    s.add_argument("--phases", type=bounded_int("--phases", 1, 3), default=3,
                   help="sequences of 1 to PHASES phases (1..3, default 3)")
    s.add_argument("--step", type=positive_float("--step"), default=0.5, help="step length [m] (default 0.5)")
    s.add_argument("--params", metavar="FILE.toml", help="robot parameters (missing fields: defaults)")
    s.add_argument("--screen-intervals", type=bounded_int("--screen-intervals", 6, 60), default=SCREEN_INTERVALS,
                   help=f"mesh intervals per step of the screen (6..60, default {SCREEN_INTERVALS})")
    s.add_argument("--screen-max-time", type=positive_float("--screen-max-time"), default=SCREEN_MAX_TIME,
                   metavar="S", help=f"each screening solve stopped after S seconds (default {SCREEN_MAX_TIME:g})")
    s.add_argument("--refine-best", type=bounded_int("--refine-best", 0), default=REFINE_BEST, metavar="K",
                   help=f"refine the K cheapest screened sequences per speed and knee (default {REFINE_BEST})")
    s.add_argument("--refine-max-time", type=positive_float("--refine-max-time"), default=REFINE_MAX_TIME,
                   metavar="S", help=f"each refined solve and its verification stopped after S seconds "
                                     f"(default {REFINE_MAX_TIME:g})")
    s.add_argument("--workers", type=worker_count, default=None, help="processes (default: all cores)")
    s.add_argument("--dask", metavar="ADDRESS", help="run on an existing Dask scheduler")
    s.add_argument("--out", default="results/discovery", metavar="DIR", help="output folder")
    s.set_defaults(func=cmd_discover)
