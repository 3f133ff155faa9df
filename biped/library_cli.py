"""``biped library``: the command line of the gait library (registered by :func:`add_parser`
in ``biped.cli``; the job is :mod:`biped.library_job`, the file :mod:`gaits.library`)."""
from __future__ import annotations

import argparse
import os
from pathlib import Path

from biped import exitcodes
from biped.cli_args import add_clearance_option, add_intervals_option, value_list, worker_count
from biped.library_job import DEFAULT_SPEEDS, DEFAULT_STEPS, LibraryTask, check_grid, library_lines, run_library
from gaits.definitions import COSTS, GAITS, with_constraints
from gaits.files import resolve_gait
from gaits.refine import MODES
from models import KNEES, ParameterError, RobotParams

HELP = ("solve and verify a grid of gaits (speeds × steps) for one robot, knee, gait and cost; "
        "write one library file DIR/NAME.json (for biped replay --control library)")


def library_path(out: str, name: str) -> Path:
    """DIR/NAME.json, the folder created; ParameterError naming ``--out`` or ``--name``."""
    if not name or Path(name).name != name or name in (".", ".."):
        raise ParameterError(f"--name: must be a plain file stem, got {name!r}")
    folder = Path(out)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ParameterError(f"--out: cannot create {folder} ({exc.strerror})") from None
    if not os.access(folder, os.W_OK):
        raise ParameterError(f"--out: {folder} is not writable")
    return folder / f"{name}.json"


def cmd_library(args: argparse.Namespace) -> int:
    """Solve the grid, write the library; exit 0 when every point entered it, else the worst
    code of the points (1: a solve failed, 3: an optimum failed its verification)."""
    check_grid(args.speeds, args.steps)
    try:
        params = RobotParams.from_toml(args.params) if args.params else RobotParams.default()
    except ParameterError as exc:
        raise ParameterError(f"--params: {exc}") from None
    with_constraints(resolve_gait(args.gait), clearance=args.clearance)  # validated before solving
    path = library_path(args.out, args.name or f"{args.knee}_{Path(args.gait).stem}_{args.cost}_library")
    task = LibraryTask(args.knee, tuple(params.as_dict().items()), args.gait, args.cost, tuple(args.speeds),
                       tuple(args.steps), args.intervals, (("clearance", args.clearance),), args.refine)
    lib = run_library(task, args.workers, args.dask, command=getattr(args, "command_line", None))
    lib.save(path)
    print("\n".join(library_lines(lib)))
    print(f"  wrote {path}")
    return exitcodes.worst(exitcodes.solution_code(e.success, e.verified) for e in lib.entries)


def add_parser(sub) -> None:
    """Register ``biped library`` on the subcommands ``sub``."""
    s = sub.add_parser("library", help=HELP, description=HELP)
    s.add_argument("--knee", choices=KNEES, default="CK")
    s.add_argument("--params", metavar="FILE.toml", help="robot parameters (missing fields: defaults)")
    s.add_argument("--gait", default="ss", metavar="NAME|FILE.toml",
                   help=f"a built-in gait ({', '.join(GAITS)}) or a gait file")
    s.add_argument("--cost", choices=COSTS, default="torque")
    s.add_argument("--speeds", type=value_list("--speeds"), default=value_list("--speeds")(DEFAULT_SPEEDS),
                   help=f"a,b,c or start:stop:step [m/s] (default {DEFAULT_SPEEDS})")
    s.add_argument("--steps", type=value_list("--steps"), default=value_list("--steps")(DEFAULT_STEPS),
                   help=f"a,b,c or start:stop:step [m] (default {DEFAULT_STEPS})")
    add_intervals_option(s, "mesh intervals per step of every point (default: the largest that biped "
                            "solve would use over the grid, at its longest step time)")
    add_clearance_option(s)
    s.add_argument("--refine", choices=MODES, default="auto",
                   help="mesh refinement of a point whose optimum fails its verification (default auto)")
    s.add_argument("--workers", type=worker_count, default=None, help="processes (default: all cores)")
    s.add_argument("--dask", metavar="ADDRESS", help="run on an existing Dask scheduler")
    s.add_argument("--out", default="results/library", metavar="DIR", help="output folder")
    s.add_argument("--name", help="file stem (default KNEE_GAIT_COST_library)")
    s.set_defaults(func=cmd_library)
