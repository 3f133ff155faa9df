"""Argument types and shared options of the ``biped`` command line: each names its option
in the one-line message that a bad value gets (exit code 2)."""
from __future__ import annotations

import argparse
import math
import sys

from biped.cli.common import UsageError
from gaits.definitions import GAITS, Constraints, Gait, GaitError, with_ground
from gaits.ground import Ground, GroundError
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


def nonnegative_float(name: str):
    """Parse a finite number ≥ 0 for option ``name``."""
    def parse(text: str) -> float:
        return 0.0 if text.strip() in ("0", "0.0") else positive_float(name, "0")(text)
    return parse


def add_placement_option(s: argparse.ArgumentParser) -> None:
    """``--foot-placement K``: the swing-foot placement gain of the replay's law."""
    s.add_argument("--foot-placement", type=nonnegative_float("--foot-placement"), default=0.0, metavar="K",
                   help="swing-foot placement gain [s]: the swing foot's reference moved forward by "
                        "K × the hip's speed error (biped/replay/placement.py; default 0: off)")
    s.add_argument("--placement-deadband", type=nonnegative_float("--placement-deadband"), default=0.0,
                   metavar="V", help="the hip's speed error [m/s] below which --foot-placement does nothing "
                                     "(default 0)")
    s.add_argument("--trunk-lean", type=nonnegative_float("--trunk-lean"), default=0.0, metavar="K",
                   help="trunk-lean gain [rad·s/m]: before mid-stance, while the robot is late on its plan, the "
                        "trunk's reference leans forward by K × the hip's speed deficit, at most 0.3 rad "
                        "(biped/replay/placement.py; default 0: off)")
    s.add_argument("--lean-deadband", type=nonnegative_float("--lean-deadband"), default=0.0, metavar="V",
                   help="the hip's speed deficit [m/s] below which --trunk-lean does nothing (default 0)")
    s.add_argument("--lean-rate", type=nonnegative_float("--lean-rate"), default=0.0, metavar="R",
                   help="> 0: the latched --trunk-lean (once per step from s >= 0, released once the speed or "
                        "the lateness is recovered, phases 0.25-0.35 its ramp-out), moved at most R rad/s "
                        "(default 0: the lean follows the deficit at once)")
    s.add_argument("--lean-orbit", action="store_true",
                   help="the latched lean (--lean-rate) engages only on a coming stall: while the hip's "
                        "orbital energy over the stance ankle, 1/2 v^2 - g/(2h) (x_ankle - x_hip)^2, is negative")


def add_reference_options(s: argparse.ArgumentParser) -> None:
    """``--velocity`` and ``--index``: how the law's reference follows the plan."""
    s.add_argument("--velocity", choices=("plan", "measured"), default="plan",
                   help="reference velocity: the plan's at the current phase (default, a velocity "
                        "field), or scaled by the measured phase rate")
    s.add_argument("--index", choices=("phase", "time"), default="phase",
                   help="what indexes the reference: the hip's progress (default) or the time since the "
                        "touchdown (time: the plain PD of a time-indexed replay)")


def lever_settings(args: argparse.Namespace) -> dict:
    """The :class:`biped.replay.walk.Controller` fields that ``biped replay`` and ``biped
    robustness`` share: the reference (``--velocity``, ``--index``) and the levers within the
    step (swing-foot placement, trunk lean); ``--lean-orbit`` without the latched lean exits 2."""
    if args.lean_orbit and not (args.trunk_lean and args.lean_rate):
        raise UsageError("--lean-orbit: gates the latched lean; give --trunk-lean K and --lean-rate R > 0 too")
    return dict(velocity=args.velocity, index=args.index, placement=args.foot_placement,
                placement_deadband=args.placement_deadband, lean=args.trunk_lean,
                lean_deadband=args.lean_deadband, lean_rate=args.lean_rate, lean_orbit=args.lean_orbit)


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


def add_executor_options(s: argparse.ArgumentParser) -> None:
    """``--workers`` and ``--dask``: where a batch's jobs run (:func:`biped.batch.executor.executor`),
    shared by compare, sweep, codesign, library, discover and robustness."""
    s.add_argument("--workers", type=worker_count, default=None, help="processes (default: all cores)")
    s.add_argument("--dask", metavar="ADDRESS", help="run on an existing Dask scheduler")


def add_plan_options(s: argparse.ArgumentParser) -> None:
    """``--clearance``, ``--cop-margin`` and ``--landing-descent``: the plan's margins
    (:class:`Constraints` fields), read back by :func:`plan_constraints`."""
    s.add_argument("--clearance", type=optional_positive("--clearance"), default=Constraints.clearance,
                   metavar="M|none", help="least height of the swing heel and toe over the middle of the "
                   f"swing [m] (default {Constraints.clearance:g}; 'none' to switch off)")
    s.add_argument("--cop-margin", type=nonnegative_float("--cop-margin"), default=Constraints.cop_margin,
                   metavar="M", help="keep every flat foot's centre of pressure M [m] inside its heel and toe, "
                   "a reserve of ankle moment for the controller (default 0: anywhere on the sole)")
    s.add_argument("--landing-descent", type=positive_float("--landing-descent"), default=None, metavar="V",
                   help="every point that touches down comes down at least V [m/s] just before its impact, "
                   "so that a late foot still lands (default: none, a landing may graze)")


def plan_constraints(args: argparse.Namespace, params) -> tuple[tuple[str, float | None], ...]:
    """The :class:`Constraints` fields of ``--clearance``, ``--cop-margin`` and
    ``--landing-descent`` as a batch's or ``resolve_gait``'s (field, value) pairs; the margin
    and the descent only when set (the default gait stays the default), the margin checked
    against the robot's foot, 2M < Lp (exit 2 naming ``--cop-margin``)."""
    margin = getattr(args, "cop_margin", 0.0)
    try:
        Constraints(cop_margin=margin).check_cop_margin(float(params.Lp), "--cop-margin")
    except GaitError as exc:
        raise UsageError(str(exc)) from None
    descent = getattr(args, "landing_descent", None)
    return (("clearance", args.clearance),) + ((("cop_margin", margin),) if margin else ()) \
        + ((("landing_descent", descent),) if descent is not None else ())


def add_gait_option(s: argparse.ArgumentParser) -> None:
    """``--gait``: a built-in gait's name or a gait file (default ss)."""
    s.add_argument("--gait", default="ss", metavar="NAME|FILE.toml",
                   help=f"a built-in gait ({', '.join(GAITS)}; `biped gaits` lists them) or a gait file")


def push_spec(text: str) -> tuple[float, float]:
    """Parse ``--push IMPULSE@FRACTION``: a finite impulse [N·s] (positive forward, negative
    backward) and its start, a fraction of the push step in [0, 1)."""
    impulse, at, fraction = text.partition("@")
    try:
        j, f = float(impulse), float(fraction)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--push: expected IMPULSE@FRACTION, e.g. 20@0.5, got {text!r}") from None
    if not at or not (math.isfinite(j) and math.isfinite(f)):
        raise argparse.ArgumentTypeError(f"--push: expected IMPULSE@FRACTION, e.g. 20@0.5, got {text!r}")
    if not 0.0 <= f < 1.0:
        raise argparse.ArgumentTypeError(f"--push: the fraction must be in [0, 1), got {fraction!r}")
    return j, f


# ------------------------------------------------ the ground (issue 20; gaits.ground)
def finite_float(name: str):
    """Parse a finite number for option ``name``."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}: expected a number, got {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{name}: expected a finite number, got {text!r}")
        return value
    return parse


def add_terrain_options(s: argparse.ArgumentParser) -> None:
    """``--slope DEG`` and ``--stair H`` (default: the gait's ground, level)."""
    s.add_argument("--slope", type=finite_float("--slope"), default=None, metavar="DEG",
                   help="walk on a slope inclined by DEG degrees, uphill positive, |DEG| < 45 "
                        "(default: level, or the gait file's [terrain])")
    s.add_argument("--stair", type=finite_float("--stair"), default=None, metavar="H",
                   help="walk on stairs, each footprint H [m] above the previous one (negative: down); "
                        "the treads are as long as the step, each riser midway between the rear toe "
                        "and the front heel")


def gait_on_terrain(args: argparse.Namespace, gait: Gait, params, step: float | None) -> Gait:
    """``gait`` on the ground of ``--slope``/``--stair`` (if given), checked against the
    robot (a stair within the leg's reach) and the step length ``step`` [m] (a foot fits on
    its tread; None: a free step, checked when its terrain is built)."""
    slope, stair = getattr(args, "slope", None), getattr(args, "stair", None)
    try:
        ground = gait.ground if slope is None and stair is None else Ground(slope or 0.0, stair or 0.0)
        if slope is not None and stair is not None:
            raise GroundError("--slope and --stair: a slope with stairs is not supported, give one")
        ground.check_reach(params)
        if step is not None:
            ground.terrain(params, step)
    except GroundError as exc:
        raise UsageError(str(exc)) from None
    return gait if ground == gait.ground else with_ground(gait, ground)


def terrain_constraints(args: argparse.Namespace, gait: Gait, params, step: float) -> tuple:
    """A batch's ``constraints`` entry for ``--slope``/``--stair``: (("terrain", the [terrain]
    table's items),) when either is given (checked as :func:`gait_on_terrain`, exit 2), else ()
    (the gait's own ground: level, or its file's [terrain])."""
    if getattr(args, "slope", None) is None and getattr(args, "stair", None) is None:
        return ()
    return (("terrain", tuple(gait_on_terrain(args, gait, params, step).ground.as_dict().items())),)


def terrain_suffix(gait: Gait) -> str:
    """A file-stem suffix naming the gait's ground: '' level, '_slope10', '_stair0.1'."""
    g = gait.ground
    return "" if g.is_level else f"_slope{g.slope:g}" if g.slope else f"_stair{g.stair:g}"


def add_disturbance_options(s: argparse.ArgumentParser) -> None:
    """``biped replay``'s disturbances (biped/robustness/perturb.py)."""
    s.add_argument("--push", type=push_spec, action="append", default=[], metavar="J@F",
                   help="push the trunk horizontally with impulse J [N·s] (positive forward) starting at "
                        "fraction F in [0, 1) of step --push-step's planned time (repeatable)")
    s.add_argument("--push-duration", type=positive_float("--push-duration"), default=0.1, metavar="S",
                   help="how long each push lasts [s] (default 0.1; the force is J/S)")
    s.add_argument("--push-step", type=bounded_int("--push-step", 1, 1000), default=3, metavar="K",
                   help="the step pushed in (default 3: it starts at the 2nd touchdown)")
    s.add_argument("--step-height", type=finite_float("--step-height"), default=0.0, metavar="H",
                   help="an unexpected step of the ground [m] (positive up) under the foot landing at the "
                        "end of step 3, midway between its stance toe and landing heel (nominal footprints)")
    s.add_argument("--mass-scale", type=positive_float("--mass-scale"), default=1.0, metavar="S",
                   help="the trunk's mass and inertia × S in MuJoCo (the plan and the law unchanged)")
    s.add_argument("--mu", type=positive_float("--mu"), default=None, metavar="MU",
                   help="friction coefficient of every MuJoCo contact (default 0.7)")
