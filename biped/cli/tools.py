"""The commands that read one solved gait: ``plot`` (its figures), ``resample`` (a
controller's references from it), ``replay`` (walked in MuJoCo) and ``robustness`` (its
closed-loop stability and robustness envelope in MuJoCo), each with the function that adds
its parser; and ``cache`` (what the disk cache of derivatives holds: the folder and cap of
:mod:`gaits.cache`, the entries and eviction of :mod:`ocp.diskcache`).

The figures are imported inside the commands that draw them (0.6 s of matplotlib and PIL,
:mod:`biped.cli.batches`), and the replay and the robustness room inside ``replay`` and ``robustness``: mujoco is optional, and
:mod:`biped.replay` raises an ImportError naming it when it is missing, which
:func:`biped.cli.app.main` turns into one line and exit code 2.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from biped.cli import exitcodes
from biped.cli.args import (add_disturbance_options, add_executor_options, add_placement_option, add_reference_options,
                            lever_settings, positive_float, step_count)
from biped.cli.common import UsageError, add_result_arguments, check_out_dir, file_stem, json_beside, result_paths
from gaits.cache import CACHE_ENV, CAP_ENV, CacheSettingError, cache_cap, cache_directory
from gaits.resample import resample, write_references
from gaits.trajectory import InputFileError, Trajectory
from models import BipedModel
from ocp.diskcache import clear, usage

RESAMPLE_HELP = """\
Writes DIR/NAME.csv, one row per sample at t = j/RATE < STEPS·T, columns:
  t [s], step (0, 1, ...), phase, stance (L on even steps, R on odd: the legs relabeled),
  contact_L, contact_R (none|flat|heel|toe),
  theta_J [rad], dtheta_J [rad/s], G_J [N·m] for J in ankle_L knee_L hip_L hip_R knee_R ankle_R
  (θ relative joint angles, knee flexion >= 0; G the feedforward motor torque, on the RK knee
  the bar's), xH, zH [m] (hip; x grows by the step d per step), q6 [rad] (trunk).
Between the collocation points the values follow the transcription's interpolant (the JSON's
method; Hermite-Simpson: quadratic accelerations and torques), through the phase's chart.
"""


def load_result(args: argparse.Namespace) -> Trajectory:
    """The solved gait of ``args.result`` (and ``args.json``, default beside it)."""
    try:
        return Trajectory.from_csv(*json_beside(args))
    except InputFileError as exc:
        raise UsageError(str(exc)) from None


def output_dir(args: argparse.Namespace) -> Path:
    """``--out``, default the folder of the result's CSV."""
    return check_out_dir(Path(args.out) if args.out else Path(args.result).resolve().parent)


def cmd_plot(args: argparse.Namespace) -> int:
    """Draw every figure of one solved gait (biped/figures/gait.py)."""
    from biped.figures.gait import plot_gait
    tr = load_result(args)
    out = output_dir(args)
    paths = plot_gait(tr, out, file_stem(args.name or Path(args.result).stem), gif=not args.no_gif)
    for p in paths.values():
        print(f"  wrote {p}")
    return 0


def add_plot(sub) -> None:
    s = sub.add_parser("plot", help="draw every figure of one solved gait into DIR (PNG and a GIF)")
    add_result_arguments(s)
    s.add_argument("--out", metavar="DIR", help="output folder (default: the CSV's)")
    s.add_argument("--name", help="file stem (default RESULT): NAME_torques.png, NAME_joint_angles.png, "
                   "NAME_ground_reaction.png, NAME_foot_heights.png, NAME_chronophotography.png, "
                   "NAME_walking.gif")
    s.add_argument("--no-gif", action="store_true", help="leave out the walking GIF")
    s.set_defaults(func=cmd_plot)


def cmd_resample(args: argparse.Namespace) -> int:
    """Write a controller's references at a fixed rate over N steps (gaits/resample.py)."""
    tr = load_result(args)
    out = output_dir(args)
    table = resample(tr, args.rate, args.steps)
    path = write_references(table, out / f"{file_stem(args.name or f'{Path(args.result).stem}_{args.rate:g}Hz')}.csv")
    print(f"  wrote {path}: {len(table['t'])} samples at {args.rate:g} Hz over {args.steps} steps "
          f"({args.steps * tr.period:.4g} s)")
    return 0


def add_resample(sub) -> None:
    s = sub.add_parser("resample", help="a controller's references (θ, θ̇, Γ) at a fixed rate over N steps",
                       description=RESAMPLE_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_result_arguments(s)
    s.add_argument("--rate", type=positive_float("--rate"), default=1000.0, help="samples per second [Hz] "
                   "(default 1000)")
    s.add_argument("--steps", type=step_count, default=1, help="steps (default 1)")
    s.add_argument("--out", metavar="DIR", help="output folder (default: the CSV's)")
    s.add_argument("--name", help="file stem (default RESULT_RATEHz)")
    s.set_defaults(func=cmd_resample)


def cmd_replay(args: argparse.Namespace) -> int:
    """Simulate a solved gait in MuJoCo (biped/replay/walk.py); exit 0 only if every step completed."""
    from biped.replay.report import report, summary_lines, write_report
    from biped.replay.library import controller_parts
    from biped.replay.walk import Controller, Plan, simulate
    from biped.robustness.perturb import PushHook, disturbance, disturbance_fields, make_sim

    name = file_stem(args.name or f"{Path(args.result).stem}_replay")
    csv_path, json_path = result_paths(args)
    try:
        plan = Plan.load(csv_path, json_path)
    except InputFileError as exc:
        raise UsageError(str(exc)) from None
    out = check_out_dir(Path(args.out))
    law, chooser = controller_parts(args.control, args.library, plan, rule=args.library_rule)
    ctrl = Controller(control=law, torque_bound=args.torque_bound, **lever_settings(args))
    dist = disturbance(args)
    frames = [] if args.gif else None
    walk, sim, probe = simulate(plan, args.steps, ctrl,
                                record=None if frames is None else lambda s: frames.append(s.state()[0]),
                                sim=make_sim(plan, ctrl, dist, args.steps),
                                hooks=(PushHook(dist, plan.duration),) + ((chooser,) if chooser else ()))
    rep = report(plan, walk, args.steps, ctrl, sim, probe)
    rep["result"], rep["disturbance"] = str(csv_path), disturbance_fields(dist, plan)
    if chooser is not None:
        rep.update(control="library", library=dict(chooser.report(), file=str(args.library)))
    path = out / f"{name}.json"
    write_report(rep, path)
    print("\n".join(summary_lines(rep)))
    print(f"  wrote {path}")
    if frames:
        from biped.figures.gait import states_gif
        gif = states_gif(BipedModel(plan.knee, plan.params), frames, out / f"{name}.gif",
                         f"{plan.knee} {plan.gait} in MuJoCo ({args.control})")
        print(f"  wrote {gif}")
    return exitcodes.OK if rep["completed"] else exitcodes.NOT_COMPLETED


def add_control_options(s: argparse.ArgumentParser) -> None:
    """``--control``, ``--library`` and ``--library-rule`` of ``biped replay`` and ``biped robustness``."""
    s.add_argument("--control", choices=("pd", "computed-torque", "library"), default="pd",
                   help="feedback law (default pd; see biped/replay/control.py, biped/replay/computed_torque.py); "
                        "library: each step's plan picked at touchdown from --library (biped/replay/library.py)")
    s.add_argument("--library", metavar="LIBRARY.json", help="a gait library (biped library) for --control library")
    s.add_argument("--library-rule", choices=("speed", "state"), default="speed",
                   help="how --control library picks each step's gait: speed (default: the plan's speed and step "
                        "scaled by the measured hip rate) or state (the nearest start state)")


def add_replay(sub) -> None:
    s = sub.add_parser("replay", help="simulate a solved gait in MuJoCo; write DIR/NAME.json")
    add_result_arguments(s)
    s.add_argument("--steps", type=step_count, default=10, help="steps to walk (default 10)")
    add_control_options(s)
    add_reference_options(s)
    s.add_argument("--torque-bound", type=positive_float("--torque-bound"), default=200.0,
                   help="|torque| clip of every motor [N·m] (default 200)")
    add_placement_option(s)
    add_disturbance_options(s)
    s.add_argument("--out", default="results", metavar="DIR", help="output folder")
    s.add_argument("--name", help="report file stem (default RESULT_replay)")
    s.add_argument("--gif", action="store_true", help="also draw the MuJoCo states as DIR/NAME.gif")
    s.set_defaults(func=cmd_replay)


def megabytes(size: int | None) -> str:
    """A size [bytes] in MB (10⁶ bytes), 'none' for no cap."""
    return "none" if size is None else f"{size / 1e6:.1f} MB"


def cmd_cache(args: argparse.Namespace) -> int:
    """``info``: the folder, its size, entries and cap; ``clear``: remove every entry."""
    try:
        cap = cache_cap()
    except CacheSettingError as exc:
        raise UsageError(str(exc)) from None
    folder = cache_directory()
    if folder is None:
        print(f"no disk cache ({CACHE_ENV} is off)")
        return 0
    if args.action == "clear":
        removed = clear(folder)
        print(f"  removed {len(removed)} entries from {folder}")
    u = usage(folder)
    print(f"folder:    {u.folder}{'' if u.folder.is_dir() else ' (not created yet)'}")
    print(f"size:      {megabytes(u.size)}")
    print(f"entries:   {u.entries} ({u.libraries} compiled)")
    print(f"cap:       {megabytes(cap)} (set by {CAP_ENV}; least recently used entries are evicted past it)")
    return 0


def add_cache(sub) -> None:
    s = sub.add_parser("cache", help="the disk cache of derivatives: its folder, size, entries and cap, "
                       "or empty it")
    s.add_argument("action", choices=("info", "clear"),
                   help="info: show the folder, size, entries and cap; clear: remove every entry")
    s.set_defaults(func=cmd_cache)


ROBUSTNESS_HELP = """\
Writes DIR/NAME.json and DIR/NAME.png: the Floquet multipliers of the closed loop's return
map, the largest forward and backward push on the trunk survived at 0, 25, 50 and 75 % of the
third step (bisection to 0.5 N·s), the largest unexpected step down and up [m], the trunk-mass
scale range and the lowest friction coefficient; each bisection with the `biped replay`
command line of its last survived and first failed trial (docs/robustness.md).
--quick (for tests): pushes at 50 % only, survival over 2 steps from the push step on,
bisections to 8 N·s, 2 cm, 0.25/0.5 (mass) and 0.2 (friction), 6 steps to the orbit.
"""


def cmd_robustness(args: argparse.Namespace) -> int:
    """Measure the envelope of one solved gait under one law; exit 0 when written."""
    from tqdm import tqdm

    from biped.batch.executor import executor
    from biped.replay.library import controller_parts
    from biped.replay.walk import Controller, Plan
    from biped.robustness.envelope import specs
    from biped.robustness.perturb import Case
    from biped.robustness.report import figure, robustness, summary_lines, write_json

    csv_path, json_path = result_paths(args)
    name = file_stem(args.name or f"{csv_path.stem}_{args.control}_robustness")
    out = check_out_dir(Path(args.out))
    try:
        plan = Plan.load(csv_path, json_path)
    except InputFileError as exc:
        raise UsageError(str(exc)) from None
    law, _ = controller_parts(args.control, args.library, plan, rule=args.library_rule)  # exits 2 if unusable
    ctrl = Controller(control=law, **lever_settings(args))
    case = Case(str(csv_path), str(json_path), ctrl, args.library if args.control == "library" else None,
                args.library_rule)
    with executor(args.workers, args.dask) as pmap, \
            tqdm(total=len(specs(args.quick, args.pushes_only)), desc="bisections", unit="bisection") as bar:
        rep = robustness(case, pmap, args.quick, bar.update, args.pushes_only)
    rep["command"] = " ".join(getattr(args, "command_line", []) or [])
    write_json(rep, out / f"{name}.json")
    png = figure(rep, out / f"{name}.png")
    print("\n".join(summary_lines(rep)))
    print(f"  wrote {out / f'{name}.json'} and {png}")
    return 0


def add_robustness(sub) -> None:
    """Register ``biped robustness`` on the subparsers ``sub``."""
    s = sub.add_parser("robustness", help="Floquet multipliers and the push, terrain and model-error "
                       "envelope of a solved gait in MuJoCo; write DIR/NAME.json and NAME.png",
                       description=ROBUSTNESS_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_result_arguments(s)
    add_control_options(s)
    add_reference_options(s)
    add_placement_option(s)
    s.add_argument("--quick", action="store_true", help="fewer instants, coarser bisections (tests)")
    s.add_argument("--pushes-only", action="store_true",
                   help="the push envelope and its noise only (no multipliers, terrain or model-error figures)")
    add_executor_options(s)
    s.add_argument("--out", default="results/robustness", metavar="DIR", help="output folder")
    s.add_argument("--name", help="file stem (default RESULT_CONTROL_robustness)")
    s.set_defaults(func=cmd_robustness)
