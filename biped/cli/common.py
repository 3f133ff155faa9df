"""What every command of the ``biped`` command line shares: the one-line error of bad
input, the parser that raises it, and the checks of ``--params``, ``--out``, ``--name`` and
a result's files.  Imports nothing of ``biped``."""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from models import RobotParams


class UsageError(Exception):
    """Bad input from the user: printed as one line, exit code 2."""


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are :class:`UsageError` (one line, exit code 2, no
    usage dump)."""

    def error(self, message: str) -> None:
        raise UsageError(message)

    def parse_known_args(self, args=None, namespace=None):
        """As argparse's, but ``--option=--`` is refused naming the option: argparse drops a
        value ``--`` before its type sees it and stores an empty list, which would fail far
        from the command line (Python 3.11)."""
        for arg in sys.argv[1:] if args is None else args:
            if arg == "--":
                break  # what follows is positional
            option, eq, value = str(arg).partition("=")
            if eq and option.startswith("--") and value == "--":
                self.error(f"{option}: expected a value, got '--'")
        return super().parse_known_args(args, namespace)


def load_params(path: str | None) -> RobotParams:
    """``--params FILE.toml`` (missing fields: defaults), or the default robot."""
    return RobotParams.from_toml(path) if path else RobotParams.default()


def check_out_dir(path: Path) -> Path:
    """``--out``: the folder, created if need be; :class:`UsageError` when it cannot be
    created or written."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"--out: cannot create {path} ({exc.strerror})") from None
    if not os.access(path, os.W_OK):
        raise UsageError(f"--out: {path} is not writable")
    return path


def file_stem(name: str) -> str:
    """``--name``: a plain file stem (no folder, not '.' or '..'), else :class:`UsageError`."""
    if not name or Path(name).name != name or name in (".", ".."):
        raise UsageError(f"--name: must be a plain file stem, got {name!r}")
    return name


def json_beside(args: argparse.Namespace) -> tuple[Path, Path]:
    """(CSV, summary JSON) of ``args.result`` and ``args.json`` (default: beside the CSV)."""
    csv_path = Path(args.result)
    return csv_path, Path(args.json) if args.json else csv_path.with_suffix(".json")


def result_paths(args: argparse.Namespace) -> tuple[Path, Path]:
    """:func:`json_beside`; raises :class:`UsageError` when the JSON is missing."""
    csv_path, json_path = json_beside(args)
    if not json_path.is_file():
        raise UsageError(f"{json_path}: summary JSON not found (give it with --json)")
    return csv_path, json_path


def add_result_arguments(s: argparse.ArgumentParser) -> None:
    """RESULT.csv and ``--json`` of the commands that read a solved gait."""
    s.add_argument("result", metavar="RESULT.csv")
    s.add_argument("--json", metavar="RESULT.json", help="its summary (default: beside the CSV)")
