"""``biped solve --free FIELDS [--bounds …] [--step free --step-bounds LB:UB]``: the robot's
design fields and the step length optimized with the gait (:mod:`gaits.design`).

Bad input raises :class:`models.ParameterError`, one line naming the option (exit code 2).
"""
from __future__ import annotations

import argparse
import math

from biped.batch.codesign import Codesign
from biped.cli.args import plan_constraints, positive_float, terrain_constraints
from gaits.design import DEFAULT_BOUNDS_HELP, Design, check_field
from gaits.files import resolve_gait
from gaits.solve import gait_solver
from models import BipedModel, ParameterError, RobotParams

DEFAULT_STEP_BOUNDS = (0.2, 1.0)  # [m]
FREE_HELP = ("robot fields optimized with the gait, comma-separated: r1, r2, the lengths l1 l2, the COM "
             "positions s1 s2 s3 sx sz, the foot hp lp Lp, masses m0…m3 and inertias I0…I3 (the "
             f"total mass held); not g or l3; {DEFAULT_BOUNDS_HELP}; r1 < l1, r2 < l2, s1 < l1, "
             "s2 < l2 and lp < Lp are kept")


def step_or_free(text: str) -> float | str:
    """``--step``: a length [m] > 0, or 'free' (a decision variable)."""
    if text.strip().lower() == "free":
        return "free"
    return positive_float("--step", also="free")(text)


def add_design_options(s: argparse.ArgumentParser) -> None:
    """--free, --bounds and --step-bounds of ``biped solve``."""
    s.add_argument("--free", metavar="F1,F2", help=FREE_HELP)
    s.add_argument("--bounds", metavar="F=LB:UB,…", help="bounds of the --free fields [SI] (default: "
                   "from the geometry, above), e.g. r1=0.01:0.15,r2=0.01:0.10")
    s.add_argument("--step-bounds", metavar="LB:UB", help="bounds of the step length with --step free [m] "
                   f"(default {DEFAULT_STEP_BOUNDS[0]:g}:{DEFAULT_STEP_BOUNDS[1]:g}; the solve starts at "
                   "their middle, and the mesh follows the default rule at the upper bound)")


def _range(option: str, text: str) -> tuple[float, float]:
    try:
        lb, ub = (float(x) for x in text.split(":"))
    except ValueError:
        raise ParameterError(f"{option}: expected LB:UB, got {text!r}") from None
    if not (math.isfinite(lb) and math.isfinite(ub) and 0 < lb < ub):
        raise ParameterError(f"{option}: expected finite 0 < LB < UB, got {text!r}")
    return lb, ub


def parse_free(text: str, knee: str) -> tuple[str, ...]:
    """The --free field names, each allowed by :func:`gaits.design.check_field` (the radii
    only with RK) and named once."""
    names = tuple(n.strip() for n in text.split(","))
    if not all(names):
        raise ParameterError(f"--free: empty field name in {text!r}")
    if len(set(names)) != len(names):
        raise ParameterError(f"--free: a field is named twice in {text!r}")
    try:
        for name in names:
            check_field(name, "free", knee)
    except ParameterError as exc:
        raise ParameterError(f"--free: {exc}") from None
    return names


def parse_bounds(text: str, free: tuple[str, ...]) -> dict[str, tuple[float, float]]:
    """--bounds 'F=LB:UB,…' of free fields."""
    out = {}
    for item in text.split(","):
        name, sep, rng = item.partition("=")
        name = name.strip()
        if not sep:
            raise ParameterError(f"--bounds: expected F=LB:UB, got {item!r}")
        if name not in free:
            raise ParameterError(f"--bounds: {name} is not among the --free fields ({', '.join(free) or 'none'})")
        if name in out:
            raise ParameterError(f"--bounds: {name} is bounded twice")
        out[name] = _range(f"--bounds: {name}", rng.strip())
    return out


def design_from_args(args: argparse.Namespace, params: RobotParams) -> Design | None:
    """The Design of ``biped solve``'s --free/--bounds/--step free/--step-bounds, or None
    without them; ParameterError (exit 2) naming the option on bad input."""
    free_step = args.step == "free"
    if args.step_bounds is not None and not free_step:
        raise ParameterError("--step-bounds: needs --step free")
    if args.bounds is not None and not args.free:
        raise ParameterError("--bounds: needs --free")
    if not args.free and not free_step:
        return None
    free = parse_free(args.free, args.knee) if args.free else ()
    bounds = parse_bounds(args.bounds, free) if args.bounds else {}
    step = _range("--step-bounds", args.step_bounds) if args.step_bounds else DEFAULT_STEP_BOUNDS
    try:
        return Design.make(params, free, bounds, step=step if free_step else None)
    except ParameterError as exc:
        raise ParameterError(f"--bounds: {exc}") from None


def design_solver(knee: str, params: RobotParams, design: Design | None, gait, cost: str, method: str,
                  intervals: int):
    """The solver of ``biped solve``: a GaitSolver of the numeric robot, or with the design's
    fields as symbols, its solutions on the optimal robot (:class:`gaits.design.DesignSolver`)."""
    if design is None:
        return gait_solver(BipedModel(knee, params), gait, cost, method, intervals)
    model = BipedModel(knee, design.symbolic_params() if design.symbolic else params)
    return gait_solver(model, gait, cost, method, intervals, design=design)


def codesign_task(args: argparse.Namespace, params: RobotParams, out: str):
    """The :class:`biped.batch.codesign.Codesign` of ``biped codesign``'s options; ParameterError
    (exit 2) naming the option on bad input."""
    free = parse_free(args.free, args.knee)
    bounds = parse_bounds(args.bounds, free) if args.bounds else {}
    try:
        Design.make(params, free, bounds)
    except ParameterError as exc:
        raise ParameterError(f"--bounds: {exc}") from None
    if any(v <= 0 for v in args.speeds):
        raise ParameterError(f"--speeds: every speed must be > 0, got {args.speeds}")
    speeds = tuple(sorted(set(args.speeds) | {args.landscape_speed}))
    terrain = terrain_constraints(args, resolve_gait(args.gait), params, args.step)
    return Codesign(knee=args.knee, free=free, bounds=tuple(bounds.items()), speeds=speeds, step=args.step,
                    gait=args.gait, params=params.as_dict(), intervals=args.intervals, out=out,
                    constraints=plan_constraints(args, params) + terrain, refine=args.refine,
                    landscape_speed=args.landscape_speed, grid=args.grid,
                    command=tuple(args.command_line))
