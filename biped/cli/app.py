"""``biped``: solve minimum-torque gaits of the planar biped, CK vs RK knees.

Every command exits with one of the codes below (biped/cli/exitcodes.py).
"""
from __future__ import annotations

import argparse
import sys

from biped.cli import batches, exitcodes, solving, tools
from biped.cli.common import Parser, UsageError
from gaits.cache import CacheSettingError
from gaits.definitions import GaitError
from models import ParameterError

#: Each command's parser, added by a function next to the command, in the order of ``--help``.
COMMANDS = (solving.add_gaits, solving.add_summary, solving.add_solve, solving.add_verify, solving.add_export,
            tools.add_replay, tools.add_robustness, batches.add_compare, batches.add_sweep,
            batches.add_codesign, batches.add_library, batches.add_discover, tools.add_plot, tools.add_resample, tools.add_cache)
#: Optional dependencies: a command that needs a missing one exits 2 with one line.
OPTIONAL = ("mujoco",)


def build_parser() -> argparse.ArgumentParser:
    """The ``biped`` parser: every command of :data:`COMMANDS`, the exit codes in each help."""
    parser = Parser(prog="biped", description=__doc__, epilog=exitcodes.TABLE,
                    formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for add in COMMANDS:
        add(sub)
    for command in sub.choices.values():  # the exit codes in every command's --help
        command.epilog, command.formatter_class = exitcodes.TABLE, argparse.RawDescriptionHelpFormatter
    return parser


#: Commands that draw figures; the command line draws them with Agg (files, no display).
DRAWING = {"compare", "sweep", "codesign", "replay", "plot", "robustness", "discover"}


def select_backend() -> None:
    """Agg for the command line's figures: the one place a backend is picked (the library
    never calls ``matplotlib.use``)."""
    import matplotlib  # only for the commands that draw (as the figures: biped.cli.batches)
    matplotlib.use("Agg")


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        args.command_line = ["biped", *(sys.argv[1:] if argv is None else argv)]  # the results' provenance
        if args.command in DRAWING:
            select_backend()
        return args.func(args)
    except (UsageError, ParameterError, GaitError, ConnectionError, CacheSettingError) as exc:
        print(f"biped: error: {exc}", file=sys.stderr)
        return exitcodes.BAD_INPUT
    except ImportError as exc:  # a missing optional dependency (biped.replay says which)
        if exc.name not in OPTIONAL:
            raise
        print(f"biped: error: {exc}", file=sys.stderr)
        return exitcodes.BAD_INPUT
    except KeyboardInterrupt:
        print("biped: interrupted; no partial output was written", file=sys.stderr)
        return exitcodes.INTERRUPTED
