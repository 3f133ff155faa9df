"""``biped``: solve minimum-torque gaits of the planar biped, CK vs RK knees.

Exit codes: 0 success, 1 solver failure (Ipopt did not report an optimum), 2 bad input.
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import os
import sys
import time
from pathlib import Path

from gaits.definitions import COSTS, GAITS, GaitError, get_gait
from models import KNEES, BipedModel, ParameterError, RobotParams
from ocp.transcription import TRANSCRIPTIONS


class UsageError(Exception):
    """Bad input from the user: printed as one line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit code 2, no usage dump
        raise UsageError(message)


def positive_float(name: str):
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}: expected a number, got {text!r}") from None
        if not (math.isfinite(value) and value > 0):
            raise argparse.ArgumentTypeError(f"{name}: expected a finite number > 0, got {text!r}")
        return value
    return parse


def optional_bound(text: str) -> float | None:
    if text.lower() == "none":
        return None
    return positive_float("--torque-bound")(text)


def node_count(text: str) -> int:
    from gaits.solve import MAX_INTERVALS, MIN_INTERVALS
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--nodes: expected an integer, got {text!r}") from None
    if not MIN_INTERVALS <= n <= MAX_INTERVALS:
        raise argparse.ArgumentTypeError(f"--nodes: expected {MIN_INTERVALS}..{MAX_INTERVALS}, got {n}")
    return n


def _load_params(path: str | None) -> RobotParams:
    return RobotParams.from_toml(path) if path else RobotParams.default()


def _check_out_dir(path: Path) -> Path:
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"--out: cannot create {path} ({exc.strerror})") from None
    if not os.access(path, os.W_OK):
        raise UsageError(f"--out: {path} is not writable")
    return path


def cmd_summary(args: argparse.Namespace) -> int:
    params = _load_params(args.params)
    for knee in args.knee or KNEES:
        print(BipedModel(knee, params).summary())
    return 0


def cmd_solve(args: argparse.Namespace) -> int:
    from biped.io import InputFileError, guess_from_csv, write_outputs
    from gaits.builder import StepTask
    from gaits.solve import solve_gait

    t_start = time.perf_counter()
    params = _load_params(args.params)
    model = BipedModel(args.knee, params)
    gait = get_gait(args.gait)
    gait = dataclasses.replace(gait, constraints=dataclasses.replace(gait.constraints,
                                                                     torque_bound=args.torque_bound))
    out = _check_out_dir(Path(args.out))
    try:
        warm = guess_from_csv(args.warm_start, gait, model) if args.warm_start else None
    except InputFileError as exc:
        raise UsageError(f"--warm-start: {exc}") from None
    task = StepTask(args.speed, args.step, args.cost, args.nodes)
    sol = solve_gait(model, gait, task, args.method, warm_start=warm)
    name = args.name or f"{args.knee}_{args.gait}_v{args.speed:g}"
    paths = write_outputs(sol, out, name, extra={"wall_time": time.perf_counter() - t_start})
    r = sol.result
    print(f"{args.knee} {args.gait} v={args.speed:g} m/s d={args.step:g} m  {args.method} N={args.nodes}")
    print(f"  cost {r.cost:.6g} ({args.cost})  status {r.status}  iterations {r.iterations}"
          f"  solve {r.solve_time:.2f} s  max violation {r.max_violation:.2e}")
    print(f"  wrote {paths['csv']} and {paths['json']}")
    if not r.success:
        print(f"biped: solve failed: Ipopt returned {r.status}", file=sys.stderr)
        return 1
    return 0


def build_parser() -> argparse.ArgumentParser:
    from gaits.solve import DEFAULT_INTERVALS, DEFAULT_METHOD

    parser = _Parser(prog="biped", description=__doc__,
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    s = sub.add_parser("summary", help="print the model parameters")
    s.add_argument("--knee", choices=KNEES, action="append")
    s.add_argument("--params", metavar="FILE.toml")
    s.set_defaults(func=cmd_summary)

    s = sub.add_parser("solve", help="solve one periodic gait; write NAME.csv and NAME.json")
    s.add_argument("--knee", choices=KNEES, default="CK")
    s.add_argument("--gait", choices=sorted(GAITS), default="ss")
    s.add_argument("--speed", type=positive_float("--speed"), default=0.75, help="mean speed [m/s]")
    s.add_argument("--step", type=positive_float("--step"), default=0.5, help="step length [m]")
    s.add_argument("--params", metavar="FILE.toml", help="robot parameters (missing fields: defaults)")
    s.add_argument("--nodes", type=node_count, default=DEFAULT_INTERVALS, help="mesh intervals per step")
    s.add_argument("--method", choices=sorted(TRANSCRIPTIONS), default=DEFAULT_METHOD)
    s.add_argument("--cost", choices=COSTS, default="torque")
    s.add_argument("--torque-bound", type=optional_bound, default=200.0, metavar="NM|none",
                   help="|torque| bound of every motor [N·m] (default 200; 'none' to switch off)")
    s.add_argument("--warm-start", metavar="CSV", help="start from a previous solution of the same gait")
    s.add_argument("--out", default="results", help="output folder")
    s.add_argument("--name", help="output file stem (default KNEE_GAIT_vSPEED)")
    s.set_defaults(func=cmd_solve)
    return parser


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        return args.func(args)
    except (UsageError, ParameterError, GaitError) as exc:
        print(f"biped: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("biped: interrupted; no partial output was written", file=sys.stderr)
        return 130
