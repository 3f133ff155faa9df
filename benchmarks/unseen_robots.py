"""Robustness on robots the defaults were never tuned on: a plain `biped solve` each.

Usage: .venv/bin/python benchmarks/unseen_robots.py [--seed 13] [--count 24] [--refine auto]
       .venv/bin/python benchmarks/unseen_robots.py --case 1.57,99.8,CK,ds-ss,0.85,0.58 [...]

Each robot is ``RobotParams.anthropometric(height, mass)`` with height uniform in
1.5–1.95 m and mass in 50–100 kg, a knee (CK or RK) and a gait (ss or ds-ss) drawn
uniformly, a speed uniform in 0.3–1.5 m/s and a step length uniform in 0.3–0.8 m scaled by
height/1.75 m; every draw comes from ``numpy.random.default_rng(seed)``.  Each is solved
by ``biped solve --params FILE.toml --knee K --gait G --speed V --step D`` in its own
process, and the table gives the exit code, the verification, the final mesh, the
refinement rounds and the whole-process time.  A run passes when every solve exits 0 and
verifies, or exits 1 or 3 with its reason printed.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from models import RobotParams


def draw(seed: int, count: int) -> list[tuple]:
    """(height [m], mass [kg], knee, gait, speed [m/s], step [m]) of each robot."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        h, m = rng.uniform(1.5, 1.95), rng.uniform(50.0, 100.0)
        knee, gait = ("CK", "RK")[rng.integers(2)], ("ss", "ds-ss")[rng.integers(2)]
        v, d = rng.uniform(0.3, 1.5), rng.uniform(0.3, 0.8) * h / 1.75
        out.append((round(h, 2), round(m, 1), knee, gait, round(v, 2), round(d, 2)))
    return out


def solve(case: tuple, folder: Path, refine: str) -> dict:
    h, m, knee, gait, v, d = case
    name = f"{knee}_{gait}_{h:g}m_{m:g}kg_v{v:g}_d{d:g}"
    toml = folder / f"{name}.toml"
    RobotParams.anthropometric(h, m).to_toml(toml)
    argv = [sys.executable, "-m", "biped", "solve", "--params", str(toml), "--knee", knee, "--gait", gait,
            "--speed", str(v), "--step", str(d), "--refine", refine, "--out", str(folder), "--name", name]
    t0 = time.perf_counter()
    proc = subprocess.run(argv, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    row = dict(case=case, code=proc.returncode, wall=wall, reason=(proc.stderr.strip().splitlines() or [""])[-1])
    path = folder / f"{name}.json"
    if path.exists():
        data = json.loads(path.read_text())
        hist = data.get("refinement", {}).get("history", [])
        row.update(verified=data.get("verified"), intervals=data.get("nodes"), cost=data.get("cost"),
                   first=hist[0]["intervals"] if hist else None, rounds=max(len(hist) - 1, 0),
                   local_error=data.get("verification", {}).get("local_error"),
                   events=[e["kind"] for e in data.get("multistart_events", [])])
    return row


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=13)
    ap.add_argument("--count", type=int, default=24)
    ap.add_argument("--refine", default="auto", choices=("auto", "uniform", "none"))
    ap.add_argument("--case", action="append", help="height,mass,knee,gait,speed,step (instead of drawing)")
    args = ap.parse_args()
    cases = [tuple(t(x) for t, x in zip((float, float, str, str, float, float), c.split(",")))
             for c in args.case] if args.case else draw(args.seed, args.count)
    print("| # | H [m] | M [kg] | knee | gait | v [m/s] | d [m] | exit | verified | intervals | rounds "
          "| local error | cost | multistart | time [s] |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    rows = []
    with tempfile.TemporaryDirectory() as d:
        for i, case in enumerate(cases, 1):
            r = solve(case, Path(d), args.refine)
            rows.append(r)
            mesh = f"{r.get('first')}→{r.get('intervals')}" if r.get("rounds") else f"{r.get('intervals')}"
            err = "" if r.get("local_error") is None else f"{r['local_error']:.2g}"
            cost = "" if r.get("cost") is None else f"{r['cost']:.1f}"
            events = ",".join(r.get("events", [])) or "-"
            print(f"| {i} | " + " | ".join(map(str, case)) + f" | {r['code']} | {r.get('verified')} | {mesh} "
                  f"| {r.get('rounds')} | {err} | {cost} | {events} | {r['wall']:.1f} |", flush=True)
            if r["code"] != 0:
                print(f"|   | reason: {r['reason']} |", flush=True)
    ok = sum(r["code"] == 0 and r.get("verified") is True for r in rows)
    print(f"\n{ok} of {len(rows)} exit 0 and verify; "
          f"median time {np.median([r['wall'] for r in rows]):.1f} s, total {sum(r['wall'] for r in rows):.0f} s")


if __name__ == "__main__":
    main()
