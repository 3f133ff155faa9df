"""``biped plot`` and ``biped resample``: the figures of one solved gait, and a controller's
references from it (registered by :func:`add_parsers` in ``biped.cli``)."""
from __future__ import annotations

import argparse
from pathlib import Path

from gaits.trajectory import InputFileError, Trajectory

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


def _load(args) -> Trajectory:
    from biped.cli.app import UsageError
    csv_path = Path(args.result)
    json_path = Path(args.json) if args.json else csv_path.with_suffix(".json")
    try:
        return Trajectory.from_csv(csv_path, json_path)
    except InputFileError as exc:
        raise UsageError(str(exc)) from None


def _stem(args, suffix: str) -> str:
    from biped.cli.app import UsageError
    name = args.name or f"{Path(args.result).stem}{suffix}"
    if not name or Path(name).name != name or name in (".", ".."):
        raise UsageError(f"--name: must be a plain file stem, got {name!r}")
    return name


def cmd_plot(args: argparse.Namespace) -> int:
    """Draw every figure of one solved gait (biped/figures/gait.py)."""
    from biped.cli.app import _check_out_dir
    from biped.figures.gait import plot_gait
    tr = _load(args)
    out = _check_out_dir(Path(args.out) if args.out else Path(args.result).resolve().parent)
    paths = plot_gait(tr, out, _stem(args, ""), gif=not args.no_gif)
    for p in paths.values():
        print(f"  wrote {p}")
    return 0


def cmd_resample(args: argparse.Namespace) -> int:
    """Write a controller's references at a fixed rate over N steps (gaits/resample.py)."""
    from biped.cli.app import _check_out_dir
    from gaits.resample import resample, write_references
    tr = _load(args)
    out = _check_out_dir(Path(args.out) if args.out else Path(args.result).resolve().parent)
    table = resample(tr, args.rate, args.steps)
    path = write_references(table, out / f"{_stem(args, f'_{args.rate:g}Hz')}.csv")
    print(f"  wrote {path}: {len(table['t'])} samples at {args.rate:g} Hz over {args.steps} steps "
          f"({args.steps * tr.period:.4g} s)")
    return 0


def add_parsers(sub, positive_float, step_count) -> None:
    """Register ``plot`` and ``resample`` on the subparsers ``sub`` of ``biped``."""
    s = sub.add_parser("plot", help="draw every figure of one solved gait into DIR (PNG and a GIF)")
    s.add_argument("result", metavar="RESULT.csv")
    s.add_argument("--json", metavar="RESULT.json", help="its summary (default: beside the CSV)")
    s.add_argument("--out", metavar="DIR", help="output folder (default: the CSV's)")
    s.add_argument("--name", help="file stem (default RESULT): NAME_torques.png, NAME_joint_angles.png, "
                   "NAME_ground_reaction.png, NAME_foot_heights.png, NAME_chronophotography.png, "
                   "NAME_walking.gif")
    s.add_argument("--no-gif", action="store_true", help="leave out the walking GIF")
    s.set_defaults(func=cmd_plot)

    s = sub.add_parser("resample", help="a controller's references (θ, θ̇, Γ) at a fixed rate over N steps",
                       description=RESAMPLE_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    s.add_argument("result", metavar="RESULT.csv")
    s.add_argument("--json", metavar="RESULT.json", help="its summary (default: beside the CSV)")
    s.add_argument("--rate", type=positive_float("--rate"), default=1000.0, help="samples per second [Hz] "
                   "(default 1000)")
    s.add_argument("--steps", type=step_count, default=1, help="steps (default 1)")
    s.add_argument("--out", metavar="DIR", help="output folder (default: the CSV's)")
    s.add_argument("--name", help="file stem (default RESULT_RATEHz)")
    s.set_defaults(func=cmd_resample)
