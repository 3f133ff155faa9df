"""The commands of one gait: ``gaits`` and ``summary`` (what can be solved), ``solve``,
``verify`` (re-simulate a solved gait) and ``export`` (the MJCF model), each with the
function that adds its parser."""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from biped.cli import exitcodes
from biped.cli.args import (add_plan_options, add_gait_option, add_intervals_option, add_terrain_options,
                            bounded_int, gait_on_terrain, optional_bound, plan_constraints, positive_float,
                            terrain_suffix)
from biped.cli.common import (UsageError, add_result_arguments, check_out_dir, file_stem, load_params,
                              result_paths)
from biped.cli.design import add_design_options, design_from_args, design_solver, step_or_free
from gaits.budget import best_so_far, budget_report
from gaits.results import guess_from_csv, write_outputs
from gaits.builder import GaitBuilder
from gaits.definitions import COSTS, GAITS
from gaits.design import design_report
from gaits.files import resolve_gait
from gaits.refine import MAX_ROUNDS, MODES, Verified, solve_verified
from gaits.solve import DEFAULT_INTERVALS, DEFAULT_METHOD, MAX_INTERVALS, default_intervals
from gaits.trajectory import InputFileError, Trajectory
from gaits.verify import THRESHOLDS, verify
from models import KNEES, BipedModel, ParameterError
from models.kinematics import other_side
from models.mjcf import mjcf_xml
from biped_fileio import atomic_write_text
from ocp.budget import BudgetExceeded, describe, monitored
from ocp.transcription import TRANSCRIPTIONS


def cmd_gaits(args: argparse.Namespace) -> int:
    """List the built-in gaits: phases, contacts and transitions."""
    for gait in GAITS.values():
        print(f"{gait.name}: {gait.description}")
        for i, ph in enumerate(gait.phases):
            dur = f"free in {ph.duration}" if ph.duration else f"fixed {ph.time_share:g}"
            imp = gait.impact(i)
            after = "continuous" if imp is None else \
                f"impact: {imp.side} lands {imp.mode}" + ("" if imp.other_mode or not imp.leaving else f", {other_side(imp.side)} leaves")
            print(f"  {ph.name:>6}  L {ph.contact_L:<5} R {ph.contact_R:<5} duration {dur:<22} then {after}")
    return 0


def add_gaits(sub) -> None:
    s = sub.add_parser("gaits", help="list the built-in gaits (phases, contacts, transitions)")
    s.set_defaults(func=cmd_gaits)


def cmd_summary(args: argparse.Namespace) -> int:
    """Print the model parameters of each ``--knee`` (default: both)."""
    params = load_params(args.params)
    for knee in args.knee or KNEES:
        print(BipedModel(knee, params).summary())
    return 0


def add_summary(sub) -> None:
    s = sub.add_parser("summary", help="print the model parameters")
    s.add_argument("--knee", choices=KNEES, action="append")
    s.add_argument("--params", metavar="FILE.toml")
    s.set_defaults(func=cmd_summary)


def cmd_solve(args: argparse.Namespace) -> int:
    """Solve one periodic gait (refined and verified per ``--refine``); write NAME.csv and
    NAME.json; exit with the result's code."""
    t_start = time.perf_counter()
    params = load_params(args.params)
    model = BipedModel(args.knee, params)
    design = design_from_args(args, params)  # None without --free or --step free
    step = design.step_guess if design and design.step else args.step
    gait = resolve_gait(args.gait, torque_bound=args.torque_bound, **dict(plan_constraints(args, params)))
    gait = gait_on_terrain(args, gait, params, None if design and design.step else step)
    out = check_out_dir(Path(args.out))
    try:
        warm = guess_from_csv(args.warm_start, gait, model) if args.warm_start else None
    except InputFileError as exc:
        raise UsageError(f"--warm-start: {exc}") from None
    intervals = args.intervals or default_intervals(args.speed, design.mesh_step(step) if design else step)
    solver = design_solver(args.knee, params, design, gait, args.cost, args.method, intervals)
    name = args.name or f"{args.knee}_{gait.name}_v{args.speed:g}{terrain_suffix(gait)}"
    # a design's solutions are on the optimal robot and step: verified and refined as any
    progress = ProgressLine(args.max_time)
    with monitored(args.max_time, report=progress):
        try:
            done = solve_verified(solver, args.speed, step, warm, mode=args.refine, refine_tol=args.refine_tol)
        except BudgetExceeded as exc:
            progress.close()
            return out_of_time(args, best_so_far(solver, exc, args.speed, step, args.cost), exc, out, name,
                               time.perf_counter() - t_start)
    progress.close()
    if len(done.history) > 1:
        print_history(done)
    extra = done.json()  # a failed solve is not verified
    if design:
        extra["design"] = design_report(design, done.solution)
    extra["wall_time"] = time.perf_counter() - t_start
    paths = write_outputs(done.solution, out, name, extra=extra, command=args.command_line)
    print_solve(args, done, extra)
    print(f"  wrote {paths['csv']} and {paths['json']}")
    return solve_code(done, extra)


class ProgressLine:
    """The running attempt and its Ipopt iteration, rewritten in place on a terminal's
    stderr (nothing when stderr is not a terminal), erased when the solve ends."""

    def __init__(self, max_time: float | None, stream=None) -> None:
        self.stream = sys.stderr if stream is None else stream
        self.on, self.width = self.stream.isatty(), 0
        self.budget = "" if max_time is None else f" of {max_time:g}"

    def line(self, attempt: str, iteration: int, seconds: float) -> str:
        return f"  {seconds:.1f}{self.budget} s  {attempt}: iteration {iteration}"

    def __call__(self, attempt: str, iteration: int, seconds: float) -> None:
        if self.on:
            text = self.line(attempt, iteration, seconds)
            self.stream.write("\r" + text.ljust(self.width))
            self.stream.flush()
            self.width = len(text)

    def close(self) -> None:
        if self.on and self.width:
            self.stream.write("\r" + " " * self.width + "\r")
            self.stream.flush()
            self.width = 0


def out_of_time(args: argparse.Namespace, sol, exc: BudgetExceeded, out: Path, name: str, seconds: float) -> int:
    """``--max-time`` ran out: write the best point so far as NAME.failed.csv (and NAME.json),
    say so in one line, exit 1."""
    where = "no point of this gait yet (nothing written)"
    if sol is not None:
        extra = {"verified": False, "budget_exceeded": budget_report(exc, sol), "wall_time": seconds}
        paths = write_outputs(sol, out, name, extra=extra, command=args.command_line, failed=True)
        r = sol.result
        where = (f"the best point so far ({r.label}, {sum(r.intervals)} intervals, {r.status}, "
                 f"cost {r.cost:.6g}) is in {paths['csv']}")
    print(f"biped: --max-time {args.max_time:g} s ran out {describe(exc.monitor, exc.result)}; {where}",
          file=sys.stderr)
    return exitcodes.SOLVE_FAILED


def print_solve(args: argparse.Namespace, done: Verified, extra: dict) -> None:
    """The solve's lines: what was solved, Ipopt's verdict and the verification's."""
    sol, r = done.solution, done.solution.result
    print(f"{args.knee} {sol.gait.name} v={args.speed:g} m/s d={sol.task.step:g} m  {args.method} "
          f"N={sol.task.intervals}")
    print(f"  cost {r.cost:.6g} ({args.cost})  status {r.status}  iterations {r.iterations}"
          f"  solve {r.solve_time:.2f} s  max violation {r.max_violation:.2e}")
    if "verification" in extra:
        v = extra["verification"]
        figures = (f"  (local error {v['local_error']:.1e}, closed loop {v['closed_loop_error']:.1e},"
                   f" contact drift {v['contact_drift']:.1e})") if "local_error" in v else ""
        print(f"  verification {'passed' if v['passed'] else 'FAILED: ' + '; '.join(v['failures'])}"
              + figures)


def solve_code(done: Verified, extra: dict) -> int:
    """The exit code of a solve, said on stderr when it is not OK."""
    r = done.solution.result
    code = exitcodes.solution_code(r.success, extra["verified"])
    if code == exitcodes.SOLVE_FAILED:
        print(f"biped: solve failed: Ipopt returned {r.status}", file=sys.stderr)
    elif code == exitcodes.UNVERIFIED:
        print(f"biped: the solve reached an optimum but fails its verification: "
              f"{'; '.join(extra['verification']['failures'])}", file=sys.stderr)
    return code


def print_history(done: Verified) -> None:
    """The mesh history of a refined solve, one line per mesh."""
    print(f"{'intervals':>9} {'cost':>12} {'change':>8} {'local err':>9} {'split':>5} {'time s':>7}  status")
    prev = None
    for h in done.history:
        change = "" if prev is None else f"{100 * (h['cost'] - prev) / prev:+.2f}%"
        err = "" if h["local_error"] is None else f"{h['local_error']:.2e}"
        print(f"{h['intervals']:>9} {h['cost']:>12.6g} {change:>8} {err:>9} {h['split']:>5} "
              f"{h['time']:>7.2f}  {h['status']}")
        prev = h["cost"]
    print(f"  refinement: {done.stopped}")


def add_solve(sub) -> None:
    s = sub.add_parser("solve", help="solve one periodic gait; write NAME.csv and NAME.json")
    s.add_argument("--knee", choices=KNEES, default="CK")
    add_gait_option(s)
    s.add_argument("--speed", type=positive_float("--speed"), default=0.75, help="mean speed [m/s]")
    s.add_argument("--step", type=step_or_free, default=0.5, metavar="M|free",
                   help="step length [m], or 'free' to optimize it (see --step-bounds)")
    add_design_options(s)
    s.add_argument("--params", metavar="FILE.toml", help="robot parameters (missing fields: defaults)")
    add_intervals_option(s, f"mesh intervals per step (default {DEFAULT_INTERVALS}, more for step times "
                            "over 0.67 s so that the mean interval stays at most 16.7 ms)")
    s.add_argument("--method", choices=sorted(TRANSCRIPTIONS), default=DEFAULT_METHOD)
    s.add_argument("--cost", choices=COSTS, default="torque")
    s.add_argument("--refine", choices=MODES, nargs="?", const="uniform", default="auto",
                   help="auto (default): when the optimum fails its verification, split the mesh "
                        f"intervals that fail it, warm-started, up to {MAX_ROUNDS} times and "
                        f"{MAX_INTERVALS} intervals; uniform (also a bare --refine): double the mesh "
                        "until the cost changes by < --refine-tol; none: solve once")
    s.add_argument("--refine-tol", type=positive_float("--refine-tol"), default=0.005,
                   help="relative cost change that stops --refine uniform (default 0.005)")
    add_plan_options(s)
    add_terrain_options(s)
    s.add_argument("--torque-bound", type=optional_bound, default=200.0, metavar="NM|none",
                   help="|torque| bound of every motor [N·m] (default 200; 'none' to switch off)")
    s.add_argument("--warm-start", metavar="CSV", help="start from a previous solution of the same gait")
    s.add_argument("--max-time", type=positive_float("--max-time"), metavar="S",
                   help="wall-time budget of the solve, refinement included [s] (default none): past it, "
                        "exit 1 with the best point so far in NAME.failed.csv")
    s.add_argument("--out", default="results", help="output folder")
    s.add_argument("--name", help="output file stem (default KNEE_GAIT_vSPEED)")
    s.set_defaults(func=cmd_solve)


def cmd_verify(args: argparse.Namespace) -> int:
    """Re-simulate a solved gait and check its constraints; exit 0 or 3."""
    try:  # the rows, and the gait as it was solved: its definition and settings, not a name
        tr = Trajectory.from_csv(*result_paths(args))
    except InputFileError as exc:
        raise UsageError(str(exc)) from None
    model = tr.model()
    builder = GaitBuilder(model, tr.gait)
    thresholds = {"local_error": args.max_local_error, "closed_loop_error": args.max_closed_loop_error,
                  "contact_drift": args.max_contact_drift, "margin": -args.margin_tolerance,
                  "between_margin": -args.between_tolerance}
    try:
        rep = verify(model, tr, tr.method, tr.step, builder.coordinate_maps(tr.step),
                     thresholds, gait=builder.gait)
    except RuntimeError as exc:  # the integrator gave up: the gait does not re-simulate
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        print(f"biped: verification failed: the integrator gave up ({first})", file=sys.stderr)
        return exitcodes.UNVERIFIED
    for k, v in rep.figures.items():
        print(f"  {k:>20} {v: .3e}")
    if not rep.passed:
        print("biped: verification failed: " + "; ".join(rep.failures), file=sys.stderr)
        return exitcodes.UNVERIFIED
    print("verification passed")
    return exitcodes.OK


def add_verify(sub) -> None:
    s = sub.add_parser("verify", help="re-simulate a solved gait and check its constraints")
    add_result_arguments(s)
    s.add_argument("--max-local-error", type=positive_float("--max-local-error"),
                   default=THRESHOLDS["local_error"], help="per-interval re-simulation error [rad or m]")
    s.add_argument("--max-closed-loop-error", type=positive_float("--max-closed-loop-error"),
                   default=THRESHOLDS["closed_loop_error"], help="PD-tracked deviation [rad or m]")
    s.add_argument("--max-contact-drift", type=positive_float("--max-contact-drift"),
                   default=THRESHOLDS["contact_drift"], help="contact position [m] and velocity [m/s]")
    s.add_argument("--margin-tolerance", type=positive_float("--margin-tolerance"),
                   default=-THRESHOLDS["margin"], help="allowed violation of the inequality margins "
                   "at the collocation points")
    s.add_argument("--between-tolerance", type=positive_float("--between-tolerance"),
                   default=-THRESHOLDS["between_margin"],
                   help="allowed violation of the geometric margins between the collocation points, "
                        "on the transcription's interpolant [m or rad]")
    s.set_defaults(func=cmd_verify)


def cmd_export(args: argparse.Namespace) -> int:
    """Write the MJCF model of the robot, DIR/NAME.xml (models/mjcf.py; needs no mujoco)."""
    name = file_stem(args.name or f"biped_{args.knee}")
    try:
        params = load_params(args.params)
    except ParameterError as exc:
        raise UsageError(f"--params: {exc}") from None
    ground = gait_on_terrain(args, GAITS["ss"], params, args.step).ground
    text = mjcf_xml(params, args.knee, terrain=ground.terrain(params, args.step, count=args.treads + 1))
    path = check_out_dir(Path(args.out)) / f"{name}.xml"
    atomic_write_text(path, text)
    print(f"wrote {path}")
    return 0


def add_export(sub) -> None:
    s = sub.add_parser("export", help="write the MJCF (MuJoCo) model of the robot, DIR/NAME.xml")
    s.add_argument("--knee", choices=KNEES, default="CK")
    s.add_argument("--params", metavar="FILE.toml", help="robot parameters (missing fields: defaults)")
    s.add_argument("--out", default="results", metavar="DIR", help="output folder")
    s.add_argument("--name", help="output file stem (default biped_KNEE)")
    add_terrain_options(s)
    s.add_argument("--step", type=positive_float("--step"), default=0.5,
                   help="step length [m]: the run of a --stair's treads (default 0.5)")
    s.add_argument("--treads", type=bounded_int("--treads", 1, 1000), default=12,
                   help="--stair: treads ahead of the first footprint (default 12)")
    s.set_defaults(func=cmd_export)
