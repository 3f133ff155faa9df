"""Selected entries of the push envelope, with the envelope's own bisection (``biped robustness``'s).

``biped robustness`` bisects all eight push entries; while a lever is developed, or when the CPU
does not allow the whole envelope, this bisects only the entries named, each as
``biped.robustness.envelope.bisect`` does (0.5 N·s, 10 steps after the push, the trial's replay
command recorded for the last survived and the first failed value), one job per entry through
``biped compare``'s executor, and writes them with the controller and the CPU time to one JSON.

    .venv/bin/python benchmarks/push_entries.py RESULT.csv --entries backward@0,backward@0.25
        [--foot-placement K --placement-deadband V --trunk-lean K --lean-deadband V [--lean-rate R]]
        [--workers 1] [--scan 4,8,12 [--scan-only]] --out FILE.json

``--scan`` also tries each entry at the magnitudes given (one trial each, survived or not): the
bisection assumes that survival is monotone in the impulse, and a scan shows where it is not.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from biped.batch.executor import executor
from biped.replay.walk import Controller
from biped.robustness.envelope import Bisection, bisection_job, run_trial
from biped.robustness.perturb import Case
from biped.robustness.report import controller_fields
from biped_fileio import atomic_write_text


def entry(text: str) -> Bisection:
    """``forward@0.25`` or ``backward@0`` → the push bisection."""
    direction, fraction = text.split("@")
    return Bisection("push", float(fraction), {"forward": 1, "backward": -1}[direction])


def scan_job(job: tuple[Case, Bisection, float]) -> dict:
    """One trial of an entry at one magnitude [N·s]."""
    case, spec, a = job
    out = run_trial(case, spec, a)
    return {"entry": spec.label, "magnitude": a, "survived": out.survived, "steps": out.steps, "reason": out.reason}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("result")
    ap.add_argument("--entries", default="backward@0,backward@0.25")
    for option in ("--foot-placement", "--placement-deadband", "--trunk-lean", "--lean-deadband", "--lean-rate"):
        ap.add_argument(option, type=float, default=0.0)
    ap.add_argument("--lean-orbit", action="store_true", help="the latched lean engages only on a stall (orbital energy < 0)")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--scan", default="", help="magnitudes [N·s] to try each entry at, comma-separated")
    ap.add_argument("--scan-only", action="store_true", help="the scan alone, no bisection")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    ctrl = Controller(placement=args.foot_placement, placement_deadband=args.placement_deadband,
                      lean=args.trunk_lean, lean_deadband=args.lean_deadband, lean_rate=args.lean_rate,
                      lean_orbit=args.lean_orbit)
    case = Case(args.result, str(Path(args.result).with_suffix(".json")), ctrl)
    specs = [entry(e) for e in args.entries.split(",")]
    t0, c0 = time.perf_counter(), time.process_time()
    with executor(args.workers) as pmap:
        results = [] if args.scan_only else pmap(bisection_job, [(case, s) for s in specs])
        magnitudes = [float(a) for a in args.scan.split(",") if a]
        scans = pmap(scan_job, [(case, s, a) for s in specs for a in magnitudes])
    rep = {"result": args.result, "controller": controller_fields(case),
           "entries": {s.label: r for s, r in zip(specs, results)}, "scan": scans,
           "wall_s": time.perf_counter() - t0, "cpu_s_main": time.process_time() - c0}
    atomic_write_text(Path(args.out), json.dumps(rep, indent=1))
    for s, r in zip(specs, results or [None] * len(specs)):
        if r is not None:
            print(f"{s.label}: {r['limit']} N·s  (last survived: {r['last_survived']['command'] if r['last_survived'] else None})")
        lost = [f"{x['magnitude']:g}" for x in scans if x["entry"] == s.label and not x["survived"]]
        if magnitudes:
            print(f"{s.label}, scan {args.scan}: lost at {', '.join(lost) or 'none'}")


if __name__ == "__main__":
    main()
