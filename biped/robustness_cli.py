"""``biped robustness``: a solved gait's closed-loop stability and robustness envelope in MuJoCo
(biped/robustness/; registered by :func:`add_parser` in ``biped.cli``)."""
from __future__ import annotations

import argparse
from pathlib import Path

HELP = """\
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
    from biped.cli import UsageError, _check_out_dir, _result_paths
    try:
        from biped.robustness.perturb import Case
        from biped.robustness.report import figure, robustness, summary_lines, write_json
        from biped.replay import Controller, Plan
    except ImportError as exc:
        raise UsageError(f"robustness: needs mujoco (pip install 'biped-gaits[mujoco]'): {exc}") from None
    from biped.compare import executor
    from gaits.trajectory import InputFileError
    from tqdm import tqdm

    csv_path, json_path = _result_paths(args)
    try:
        Plan.load(csv_path, json_path)
    except InputFileError as exc:
        raise UsageError(str(exc)) from None
    name = args.name or f"{csv_path.stem}_{args.control}_robustness"
    if not name or Path(name).name != name or name in (".", ".."):
        raise UsageError(f"--name: must be a plain file stem, got {name!r}")
    out = _check_out_dir(Path(args.out))
    case = Case(str(csv_path), str(json_path), Controller(control=args.control))
    from biped.robustness.envelope import specs
    with executor(args.workers, args.dask) as pmap, \
            tqdm(total=len(specs(args.quick)), desc="bisections", unit="bisection") as bar:
        rep = robustness(case, pmap, args.quick, bar.update)
    import biped
    rep["command"] = " ".join(biped.COMMAND or [])
    write_json(rep, out / f"{name}.json")
    png = figure(rep, out / f"{name}.png")
    print("\n".join(summary_lines(rep)))
    print(f"  wrote {out / f'{name}.json'} and {png}")
    return 0


def add_parser(sub, worker_count) -> None:
    """Register ``biped robustness`` on the subparsers ``sub``."""
    s = sub.add_parser("robustness", help="Floquet multipliers and the push, terrain and model-error "
                       "envelope of a solved gait in MuJoCo; write DIR/NAME.json and NAME.png",
                       description=HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    s.add_argument("result", metavar="RESULT.csv")
    s.add_argument("--json", metavar="RESULT.json", help="its summary (default: beside the CSV)")
    s.add_argument("--control", choices=("pd", "computed-torque"), default="pd",
                   help="feedback law of the replays (default pd)")
    s.add_argument("--quick", action="store_true", help="fewer instants, coarser bisections (tests)")
    s.add_argument("--workers", type=worker_count, default=None, help="processes (default: all cores)")
    s.add_argument("--dask", metavar="ADDRESS", help="run on an existing Dask scheduler")
    s.add_argument("--out", default="results/robustness", metavar="DIR", help="output folder")
    s.add_argument("--name", help="file stem (default RESULT_CONTROL_robustness)")
    s.set_defaults(func=cmd_robustness)
