"""Time of one verification (`gaits.verify.verify_solution`) of the default gaits, in process; medians.

Usage: .venv/bin/python benchmarks/bench_verify.py [--repeats 7] [--gaits CK:ss,RK:ss,CK:heel-toe,RK:heel-toe]

Each gait is solved once at 0.75 m/s and a 0.5 m step on its default mesh (untimed), on the
derivative cache of $BIPED_CACHE_DIR (default: the user's), then verified ``--repeats``
times, the gaits interleaved.  The first verification of a process builds its integrators
and, where a compiled library of the forward dynamics' KKT system exists, loads it
(``ocp.assembly.compiled_function``: compiled in the background after a first use, so run
the script twice); it is reported apart.  ``BIPED_COMPILE=off`` keeps the virtual machine,
for a comparison in one run of two processes.  Prints the machine, the load average and the
verdicts, so that a faster verification that judges otherwise is seen.
"""
from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

from gaits.files import resolve_gait
from gaits.cache import compile_enabled, configure_cache
from gaits.solve import GaitSolver
from gaits.trajectory import Trajectory
from gaits.verify import verify_solution
from models import BipedModel


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--gaits", default="CK:ss,RK:ss,CK:heel-toe,RK:heel-toe", help="KNEE:GAIT,…")
    args = ap.parse_args()
    configure_cache()
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores; "
          f"load average {os.getloadavg()[0]:.2f}; compiled dynamics: {compile_enabled()}")
    solved = {}
    for item in args.gaits.split(","):
        knee, gait = item.split(":")
        sol = GaitSolver(BipedModel(knee), resolve_gait(gait)).solve(0.75, 0.5)
        solved[item] = (sol, Trajectory.from_solution(sol.trajectory))
    times: dict[str, list[float]] = {item: [] for item in solved}
    first, verdict = {}, {}
    for r in range(args.repeats + 1):
        for item, (sol, tr) in solved.items():
            t0 = time.perf_counter()
            report = verify_solution(sol, tr)
            dt = time.perf_counter() - t0
            (times[item].append(dt) if r else first.__setitem__(item, dt))
            verdict[item] = report.passed
    for item in solved:
        print(f"{item:14s} median {statistics.median(times[item]) * 1e3:7.1f} ms  first {first[item] * 1e3:7.1f} ms  "
              f"passed {verdict[item]}  (n={args.repeats})")


if __name__ == "__main__":
    main()
