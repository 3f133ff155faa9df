"""``biped`` command line (argparse).  Exit codes: 0 success, 1 solver failure, 2 bad input."""
from __future__ import annotations

import argparse
import sys

from models import KNEES, BipedModel, ParameterError, RobotParams


class UsageError(Exception):
    """Bad input from the user: printed as one line, exit code 2."""


def _load_params(path: str | None) -> RobotParams:
    return RobotParams.from_toml(path) if path else RobotParams.default()


def cmd_summary(args: argparse.Namespace) -> int:
    params = _load_params(args.params)
    for knee in args.knee or KNEES:
        print(BipedModel(knee, params).summary())
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="biped", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    s = sub.add_parser("summary", help="print the model parameters")
    s.add_argument("--knee", choices=KNEES, action="append")
    s.add_argument("--params", metavar="FILE.toml")
    s.set_defaults(func=cmd_summary)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (UsageError, ParameterError) as exc:
        print(f"biped: error: {exc}", file=sys.stderr)
        return 2
