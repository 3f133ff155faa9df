"""``biped``: solve minimum-torque gaits of the planar biped, CK vs RK knees.

Every command exits with one of the codes below (biped/exitcodes.py).
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from biped import exitcodes
from biped.cli_args import (add_clearance_option, add_intervals_option, bounded_int, optional_bound,
                            positive_float, step_count, value_list, worker_count)
from gaits.definitions import COSTS, GAITS, GaitError
from gaits.files import resolve_gait
from models import KNEES, BipedModel, ParameterError, RobotParams
from models.kinematics import other_side
from ocp.transcription import TRANSCRIPTIONS


class UsageError(Exception):
    """Bad input from the user: printed as one line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit code 2, no usage dump
        raise UsageError(message)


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


def cmd_gaits(args: argparse.Namespace) -> int:
    """List the built-in gaits: phases, contacts and transitions."""
    for gait in GAITS.values():
        print(f"{gait.name}: {gait.description}")
        for i, ph in enumerate(gait.phases):
            dur = f"free in {ph.duration}" if ph.duration else f"fixed {ph.time_share:g}"
            imp = gait.impact(i)
            after = "continuous" if imp is None else \
                f"impact: {imp.side} lands {imp.mode}" + ("" if imp.other_mode else f", {other_side(imp.side)} leaves")
            print(f"  {ph.name:>6}  L {ph.contact_L:<5} R {ph.contact_R:<5} duration {dur:<22} then {after}")
    return 0


def cmd_summary(args: argparse.Namespace) -> int:
    params = _load_params(args.params)
    for knee in args.knee or KNEES:
        print(BipedModel(knee, params).summary())
    return 0


def cmd_solve(args: argparse.Namespace) -> int:
    from biped.design_cli import design_from_args, design_solver
    from gaits.design import design_report
    from gaits.refine import solve_verified
    from gaits.results import InputFileError, guess_from_csv, write_outputs
    from gaits.solve import default_intervals

    t_start = time.perf_counter()
    params = _load_params(args.params)
    model = BipedModel(args.knee, params)
    design = design_from_args(args, params)  # None without --free or --step free
    step = design.step_guess if design and design.step else args.step
    gait = resolve_gait(args.gait, torque_bound=args.torque_bound, clearance=args.clearance)
    out = _check_out_dir(Path(args.out))
    try:
        warm = guess_from_csv(args.warm_start, gait, model) if args.warm_start else None
    except InputFileError as exc:
        raise UsageError(f"--warm-start: {exc}") from None
    intervals = args.intervals or default_intervals(args.speed, design.mesh_step(step) if design else step)
    solver = design_solver(args.knee, params, design, gait, args.cost, args.method, intervals)
    name = args.name or f"{args.knee}_{gait.name}_v{args.speed:g}"
    # a design's solutions are on the optimal robot and step: verified and refined as any
    done = solve_verified(solver, args.speed, step, warm, mode=args.refine, refine_tol=args.refine_tol)
    sol = done.solution
    if len(done.history) > 1:
        print_history(done)
    extra = done.json()  # a failed solve is not verified
    if design:
        extra["design"] = design_report(design, sol)
    extra["wall_time"] = time.perf_counter() - t_start
    paths = write_outputs(sol, out, name, extra=extra, command=args.command_line)
    r = sol.result
    print(f"{args.knee} {gait.name} v={args.speed:g} m/s d={sol.task.step:g} m  {args.method} N={sol.task.intervals}")
    print(f"  cost {r.cost:.6g} ({args.cost})  status {r.status}  iterations {r.iterations}"
          f"  solve {r.solve_time:.2f} s  max violation {r.max_violation:.2e}")
    if "verification" in extra:
        v = extra["verification"]
        figures = (f"  (local error {v['local_error']:.1e}, closed loop {v['closed_loop_error']:.1e},"
                   f" contact drift {v['contact_drift']:.1e})") if "local_error" in v else ""
        print(f"  verification {'passed' if v['passed'] else 'FAILED: ' + '; '.join(v['failures'])}"
              + figures)
    print(f"  wrote {paths['csv']} and {paths['json']}")
    code = exitcodes.solution_code(r.success, extra["verified"])
    if code == exitcodes.SOLVE_FAILED:
        print(f"biped: solve failed: Ipopt returned {r.status}", file=sys.stderr)
    elif code == exitcodes.UNVERIFIED:
        print(f"biped: the solve reached an optimum but fails its verification: "
              f"{'; '.join(extra['verification']['failures'])}", file=sys.stderr)
    return code


def print_history(done) -> None:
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


def cmd_compare(args: argparse.Namespace) -> int:
    from biped.compare import comparison_series, run_all, write_summary
    from biped.plots import comparison_figures

    if any(v <= 0 for v in args.speeds):
        raise UsageError(f"--speeds: every speed must be > 0, got {args.speeds}")
    params = _load_params(args.params)
    gait = resolve_gait(args.gait, clearance=args.clearance)  # validated first
    out = _check_out_dir(Path(args.out))
    series = comparison_series(args.gait, args.speeds, args.step, params, args.intervals, out,
                               (("clearance", args.clearance),), args.refine)
    rows = run_all(series, args.workers, args.dask)
    write_summary(rows, out / "summary.csv")
    figs = comparison_figures(out, params, args.figure_speed, args.step, gait.constraints)
    print(f"wrote {out / 'summary.csv'} ({_tally(rows)}) and {len(figs)} figures")
    return _report_rows(rows)


def _tally(rows: list[dict]) -> str:
    failed = sum(not r["success"] for r in rows)
    unverified = sum(bool(r["success"]) and r["verified"] is not True for r in rows)
    return f"{len(rows)} solves: {len(rows) - failed - unverified} verified, {unverified} not verified, {failed} failed"


def _report_rows(rows: list[dict]) -> int:
    """Name every row that failed, on stderr; the worst exit code of the rows."""
    codes = []
    for r in rows:
        code = exitcodes.solution_code(bool(r["success"]), r["verified"] is True)
        codes.append(code)
        what = f"{r['knee']} {r['criterion']} v={r['speed']:g}"
        what += f" {r['param']}={r['value']:g}" if r["param"] else ""
        if code == exitcodes.SOLVE_FAILED:
            print(f"  FAILED (no optimum) {what}: Ipopt returned {r['status']}", file=sys.stderr)
        elif code == exitcodes.UNVERIFIED:
            print(f"  NOT VERIFIED {what}: local error {r['local_error']:.2g}, closed loop "
                  f"{r['closed_loop_error']:.2g} (failures in {r['csv'].replace('.csv', '.json')})", file=sys.stderr)
    return exitcodes.worst(codes)


def cmd_sweep(args: argparse.Namespace) -> int:
    from biped.compare import run_all, write_summary
    from biped.plots import param_sweep, read_summary
    from biped.sweep import check_sweep, sweep_series

    base = _load_params(args.params)
    knees = args.knee or ["CK", "RK"]
    check_sweep(args.param, args.values, knees, base)  # every value, before solving anything
    resolve_gait(args.gait)
    out = _check_out_dir(Path(args.out))
    series = sweep_series(knees, args.param, args.values, args.gait, args.speed, args.step, base,
                          args.intervals, out, (("clearance", args.clearance),), args.refine)
    rows = run_all(series, args.workers, args.dask)
    write_summary(rows, out / "summary.csv")
    param_sweep(read_summary(out / "summary.csv"), out / f"sweep_{args.param}.png", args.param)
    print(f"wrote {out / 'summary.csv'} ({_tally(rows)})")
    return _report_rows(rows)


def cmd_codesign(args: argparse.Namespace) -> int:
    from biped.codesign import report_lines, run_codesign, worst_code
    from biped.design_cli import codesign_task
    from biped.figures_design import cost_landscape, design_vs_speed

    params = _load_params(args.params)
    resolve_gait(args.gait)  # validated first
    out = _check_out_dir(Path(args.out))
    task = codesign_task(args, params, str(out))
    rows, grid = run_codesign(task)
    figs = [design_vs_speed(rows, task.free, dict(task.design.free), out / "design_vs_speed.png")]
    if grid:
        figs.append(cost_landscape(grid, rows, ("r1", "r2"), out / "landscape.png"))
    print(f"wrote {out / 'summary.csv'}{' and landscape.csv' if grid else ''}, {len(figs)} figures")
    print("\n".join(report_lines(task, rows)))
    return worst_code(rows, grid)


def _result_paths(args: argparse.Namespace) -> tuple[Path, Path]:
    """(CSV, summary JSON) of ``args.result`` and ``args.json`` (default: beside the CSV);
    raises :class:`UsageError` when the JSON is missing."""
    csv_path = Path(args.result)
    json_path = Path(args.json) if args.json else csv_path.with_suffix(".json")
    if not json_path.is_file():
        raise UsageError(f"{json_path}: summary JSON not found (give it with --json)")
    return csv_path, json_path


def cmd_verify(args: argparse.Namespace) -> int:
    from gaits.builder import GaitBuilder
    from gaits.trajectory import InputFileError, Trajectory
    from gaits.verify import verify

    try:  # the rows, and the gait as it was solved: its definition and settings, not a name
        tr = Trajectory.from_csv(*_result_paths(args))
    except InputFileError as exc:
        raise UsageError(str(exc)) from None
    model, method, step = tr.model(), tr.method, tr.step
    gait = tr.gait
    builder = GaitBuilder(model, gait)
    thresholds = {"local_error": args.max_local_error, "closed_loop_error": args.max_closed_loop_error,
                  "contact_drift": args.max_contact_drift, "margin": -args.margin_tolerance,
                  "between_margin": -args.between_tolerance}
    try:
        rep = verify(model, tr, method, step, builder.coordinate_maps(step),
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


def cmd_export(args: argparse.Namespace) -> int:
    """Write the MJCF model of the robot, DIR/NAME.xml (models/mjcf.py; needs no mujoco)."""
    from fileio import atomic_write_text
    from models.mjcf import mjcf_xml

    name = args.name or f"biped_{args.knee}"
    if not name or Path(name).name != name or name in (".", ".."):
        raise UsageError(f"--name: must be a plain file stem, got {name!r}")
    try:
        params = _load_params(args.params)
    except ParameterError as exc:
        raise UsageError(f"--params: {exc}") from None
    text = mjcf_xml(params, args.knee)
    path = _check_out_dir(Path(args.out)) / f"{name}.xml"
    atomic_write_text(path, text)
    print(f"wrote {path}")
    return 0


def cmd_replay(args: argparse.Namespace) -> int:
    """Simulate a solved gait in MuJoCo (biped/replay.py); exit 0 only if every step completed."""
    try:
        from biped.replay import Controller, Plan, simulate
        from biped.replay_report import report, summary_lines, write_report
    except ImportError as exc:
        raise UsageError(f"replay: needs mujoco (pip install 'biped-gaits[mujoco]'): {exc}") from None
    from gaits.results import InputFileError

    name = args.name or f"{Path(args.result).stem}_replay"
    if Path(name).name != name or name in (".", ".."):
        raise UsageError(f"--name: must be a plain file stem, got {name!r}")
    csv_path, json_path = _result_paths(args)
    try:
        plan = Plan.load(csv_path, json_path)
    except InputFileError as exc:
        raise UsageError(str(exc)) from None
    out = _check_out_dir(Path(args.out))
    from biped.replay_library import controller_parts
    law, chooser = controller_parts(args.control, args.library, plan)
    ctrl = Controller(control=law, velocity=args.velocity, index=args.index, torque_bound=args.torque_bound)
    frames = [] if args.gif else None
    walk, sim, probe = simulate(plan, args.steps, ctrl, choose=chooser,
                                record=None if frames is None else lambda s: frames.append(s.state()[0]))
    rep = report(plan, walk, args.steps, ctrl, sim, probe)
    if chooser is not None:
        rep.update(control="library", library=dict(chooser.report(), file=str(args.library)))
    rep["result"] = str(csv_path)
    path = out / f"{name}.json"
    write_report(rep, path)
    print("\n".join(summary_lines(rep)))
    print(f"  wrote {path}")
    if frames:
        from biped.plots import states_gif
        from models import BipedModel
        gif = states_gif(BipedModel(plan.knee, plan.params), frames, out / f"{name}.gif",
                         f"{plan.knee} {plan.gait} in MuJoCo ({args.control})")
        print(f"  wrote {gif}")
    return exitcodes.OK if rep["completed"] else exitcodes.NOT_COMPLETED


def build_parser() -> argparse.ArgumentParser:
    from biped.design_cli import add_design_options, step_or_free
    from gaits.refine import MAX_ROUNDS, MODES
    from gaits.solve import DEFAULT_INTERVALS, DEFAULT_METHOD, MAX_INTERVALS

    parser = _Parser(prog="biped", description=__doc__, epilog=exitcodes.TABLE,
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    s = sub.add_parser("gaits", help="list the built-in gaits (phases, contacts, transitions)")
    s.set_defaults(func=cmd_gaits)

    s = sub.add_parser("summary", help="print the model parameters")
    s.add_argument("--knee", choices=KNEES, action="append")
    s.add_argument("--params", metavar="FILE.toml")
    s.set_defaults(func=cmd_summary)

    s = sub.add_parser("solve", help="solve one periodic gait; write NAME.csv and NAME.json")
    s.add_argument("--knee", choices=KNEES, default="CK")
    s.add_argument("--gait", default="ss", metavar="NAME|FILE.toml",
                   help=f"a built-in gait ({', '.join(GAITS)}; `biped gaits` lists them) or a gait file")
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
    add_clearance_option(s)
    s.add_argument("--torque-bound", type=optional_bound, default=200.0, metavar="NM|none",
                   help="|torque| bound of every motor [N·m] (default 200; 'none' to switch off)")
    s.add_argument("--warm-start", metavar="CSV", help="start from a previous solution of the same gait")
    s.add_argument("--out", default="results", help="output folder")
    s.add_argument("--name", help="output file stem (default KNEE_GAIT_vSPEED)")
    s.set_defaults(func=cmd_solve)

    def sweep_options(s, default_out, parallel=True):
        s.add_argument("--gait", default="ss", metavar="NAME|FILE.toml",
                   help=f"a built-in gait ({', '.join(GAITS)}; `biped gaits` lists them) or a gait file")
        add_clearance_option(s)
        s.add_argument("--step", type=positive_float("--step"), default=0.5, help="step length [m]")
        s.add_argument("--params", metavar="FILE.toml")
        add_intervals_option(s, "mesh intervals per step (default: as biped solve, per speed)")
        s.add_argument("--refine", choices=MODES, default="auto",
                       help="mesh refinement of a row whose optimum fails its verification, as in "
                            "biped solve (default auto; uniform or none)")
        if parallel:
            s.add_argument("--workers", type=worker_count, default=None, help="processes (default: all cores)")
            s.add_argument("--dask", metavar="ADDRESS", help="run on an existing Dask scheduler")
        s.add_argument("--out", default=default_out)

    from gaits.verify import THRESHOLDS
    s = sub.add_parser("verify", help="re-simulate a solved gait and check its constraints")
    s.add_argument("result", metavar="RESULT.csv")
    s.add_argument("--json", metavar="RESULT.json", help="its summary (default: beside the CSV)")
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

    s = sub.add_parser("export", help="write the MJCF (MuJoCo) model of the robot, DIR/NAME.xml")
    s.add_argument("--knee", choices=KNEES, default="CK")
    s.add_argument("--params", metavar="FILE.toml", help="robot parameters (missing fields: defaults)")
    s.add_argument("--out", default="results", metavar="DIR", help="output folder")
    s.add_argument("--name", help="output file stem (default biped_KNEE)")
    s.set_defaults(func=cmd_export)

    s = sub.add_parser("replay", help="simulate a solved gait in MuJoCo; write DIR/NAME.json")
    s.add_argument("result", metavar="RESULT.csv")
    s.add_argument("--json", metavar="RESULT.json", help="its summary (default: beside the CSV)")
    s.add_argument("--steps", type=step_count, default=10, help="steps to walk (default 10)")
    s.add_argument("--control", choices=("pd", "computed-torque", "library"), default="pd",
                   help="feedback law (default pd; see biped/replay_control.py, biped/replay_ct.py); "
                        "library: each step's plan picked at touchdown from --library (biped/replay_library.py)")
    s.add_argument("--library", metavar="LIBRARY.json", help="a gait library (biped library) for --control library")
    s.add_argument("--velocity", choices=("plan", "measured"), default="plan",
                   help="reference velocity: the plan's at the current phase (default, a velocity "
                        "field), or scaled by the measured phase rate")
    s.add_argument("--index", choices=("phase", "time"), default="phase",
                   help="what indexes the reference: the hip's progress (default) or the time")
    s.add_argument("--torque-bound", type=positive_float("--torque-bound"), default=200.0,
                   help="|torque| clip of every motor [N·m] (default 200)")
    s.add_argument("--out", default="results", metavar="DIR", help="output folder")
    s.add_argument("--name", help="report file stem (default RESULT_replay)")
    s.add_argument("--gif", action="store_true", help="also draw the MuJoCo states as DIR/NAME.gif")
    s.set_defaults(func=cmd_replay)

    s = sub.add_parser("compare", help="CK vs RK over a range of speeds: summary CSV and figures")
    s.add_argument("--speeds", type=value_list("--speeds"), default=value_list("--speeds")("0.3:1.2:0.1"),
                   help="a,b,c or start:stop:step [m/s] (default 0.3:1.2:0.1)")
    s.add_argument("--figure-speed", type=positive_float("--figure-speed"), default=0.8,
                   help="speed of the per-step figures [m/s]")
    sweep_options(s, "results/compare")
    s.set_defaults(func=cmd_compare)

    s = sub.add_parser("sweep", help="sensitivity of the cost to one robot parameter (one solver per "
                       "knee, the field an NLP parameter, warm-started along the values)")
    s.add_argument("--param", required=True, help="a RobotParams field but l3, e.g. r1, r2, m3, l1, g")
    s.add_argument("--values", type=value_list("--values"), required=True, help="a,b,c or start:stop:step")
    s.add_argument("--knee", choices=KNEES, action="append")
    s.add_argument("--speed", type=positive_float("--speed"), default=0.75)
    sweep_options(s, "results/sweep")
    s.set_defaults(func=cmd_sweep)
    s = sub.add_parser("codesign", help="the best knee design per speed next to CK, under motor and "
                       "joint torque; the cost landscape over (r1, r2)")
    s.add_argument("--knee", choices=KNEES, default="RK")
    s.add_argument("--free", default="r1,r2", metavar="F1,F2", help="design fields optimized with the gait "
                   "(default r1,r2; as biped solve --free)")
    s.add_argument("--bounds", metavar="F=LB:UB,…", help="bounds of the --free fields [SI] (default: from "
                   "the geometry, see biped solve --help)")
    s.add_argument("--speeds", type=value_list("--speeds"), default=value_list("--speeds")("0.3:1.2:0.1"),
                   help="a,b,c or start:stop:step [m/s] (default 0.3:1.2:0.1; the landscape speed is added)")
    s.add_argument("--landscape-speed", type=positive_float("--landscape-speed"), default=0.75,
                   help="speed of the cost landscape over (r1, r2) [m/s] (default 0.75)")
    s.add_argument("--grid", type=bounded_int("--grid", 2, 15), default=5,
                   help="landscape points per radius (default 5: a 5×5 grid over the bounds)")
    sweep_options(s, "results/codesign", parallel=False)
    s.set_defaults(func=cmd_codesign)
    from biped.cli_tools import add_parsers
    from biped.library_cli import add_parser as add_library
    add_parsers(sub, positive_float, step_count)  # plot, resample
    add_library(sub)
    for command in sub.choices.values():  # the exit codes in every command's --help
        command.epilog, command.formatter_class = exitcodes.TABLE, argparse.RawDescriptionHelpFormatter
    return parser


#: Commands that draw figures; the command line draws them with Agg (files, no display).
DRAWING = {"compare", "sweep", "codesign", "replay", "plot"}


def select_backend() -> None:
    """Agg for the command line's figures: the one place a backend is picked (the library
    never calls ``matplotlib.use``)."""
    import matplotlib
    matplotlib.use("Agg")


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        args.command_line = ["biped", *(sys.argv[1:] if argv is None else argv)]  # the results' provenance
        if args.command in DRAWING:
            select_backend()
        return args.func(args)
    except (UsageError, ParameterError, GaitError, ConnectionError) as exc:
        print(f"biped: error: {exc}", file=sys.stderr)
        return exitcodes.BAD_INPUT
    except KeyboardInterrupt:
        print("biped: interrupted; no partial output was written", file=sys.stderr)
        return exitcodes.INTERRUPTED
