"""Argument types and shared options of the ``biped`` command line: each names its option
in the one-line message that a bad value gets (exit code 2)."""
from __future__ import annotations

import argparse
import math
import sys

from gaits.definitions import GAITS, Constraints
from gaits.solve import MAX_INTERVALS, MIN_INTERVALS


def positive_float(name: str, also: str = ""):
    """Parse a finite number > 0 for option ``name`` (``also`` names another accepted word,
    for the message only)."""
    def parse(text: str) -> float:
        alt = f" or {also!r}" if also else ""
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}: expected a number{alt}, got {text!r}") from None
        if not (math.isfinite(value) and value > 0):
            raise argparse.ArgumentTypeError(f"{name}: expected a finite number > 0{alt}, got {text!r}")
        return value
    return parse


def optional_positive(name: str):
    """Parse a finite number > 0, or 'none' (the constraint switched off)."""
    def parse(text: str) -> float | None:
        return None if text.strip().lower() == "none" else positive_float(name)(text)
    return parse


optional_bound = optional_positive("--torque-bound")


def interval_count(text: str) -> int:
    """Mesh intervals per step (argparse names the option in its message)."""
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if not MIN_INTERVALS <= n <= MAX_INTERVALS:
        raise argparse.ArgumentTypeError(f"expected {MIN_INTERVALS}..{MAX_INTERVALS} intervals, got {n}")
    return n


class _DeprecatedNodes(argparse.Action):
    """``--nodes``, the old name of ``--intervals`` (it always counted mesh intervals)."""

    def __call__(self, parser, namespace, values, option_string=None):
        print(f"biped: {option_string} is deprecated, use --intervals (it counts mesh intervals)",
              file=sys.stderr)
        setattr(namespace, self.dest, values)


def add_intervals_option(s: argparse.ArgumentParser, help: str) -> None:
    s.add_argument("--intervals", type=interval_count, default=None, help=help)
    s.add_argument("--nodes", dest="intervals", type=interval_count, action=_DeprecatedNodes,
                   help=argparse.SUPPRESS)


def value_list(name: str):
    """Parse 'a,b,c' or 'start:stop:step' (stop included) into finite floats."""
    def parse(text: str) -> list[float]:
        try:
            if ":" in text:
                start, stop, step = (float(x) for x in text.split(":"))
                if not step > 0 or stop < start:
                    raise ValueError
                n = int(round((stop - start) / step)) + 1
                vals = [round(start + i * step, 10) for i in range(n)]
            else:
                vals = [float(x) for x in text.split(",") if x.strip()]
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}: expected a,b,c or start:stop:step, got {text!r}") from None
        if not vals or not all(math.isfinite(v) for v in vals):
            raise argparse.ArgumentTypeError(f"{name}: expected finite values, got {text!r}")
        if len(vals) > 200:
            raise argparse.ArgumentTypeError(f"{name}: at most 200 values, got {len(vals)}")
        return vals
    return parse


def bounded_int(name: str, lo: int, hi: int | None = None):
    """Parse an integer in [lo, hi] (hi None: no upper bound) for option ``name``."""
    def parse(text: str) -> int:
        try:
            n = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}: expected an integer, got {text!r}") from None
        if n < lo or (hi is not None and n > hi):
            raise argparse.ArgumentTypeError(f"{name}: expected {f'{lo}..{hi}' if hi else f'>= {lo}'}, got {n}")
        return n
    return parse


worker_count = bounded_int("--workers", 1)
step_count = bounded_int("--steps", 1, 1000)


def add_clearance_option(s: argparse.ArgumentParser) -> None:
    s.add_argument("--clearance", type=optional_positive("--clearance"), default=Constraints.clearance,
                   metavar="M|none", help="least height of the swing heel and toe over the middle of the "
                   f"swing [m] (default {Constraints.clearance:g}; 'none' to switch off)")


def add_gait_option(s: argparse.ArgumentParser) -> None:
    """``--gait``: a built-in gait's name or a gait file (default ss)."""
    s.add_argument("--gait", default="ss", metavar="NAME|FILE.toml",
                   help=f"a built-in gait ({', '.join(GAITS)}; `biped gaits` lists them) or a gait file")

