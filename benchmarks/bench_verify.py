"""Time of one verification (`gaits.verify.verify_solution`) of the default gaits, in process; medians.

Usage: .venv/bin/python benchmarks/bench_verify.py [--repeats 7] [--gaits CK:ss,RK:ss,CK:heel-toe,RK:heel-toe]
       [--tolerances 1e-9:1e-11,1e-7:1e-10]

Each gait is solved once at 0.75 m/s and a 0.5 m step on its default mesh (untimed), on the
derivative cache of $BIPED_CACHE_DIR (default: the user's), then verified ``--repeats``
times, the gaits interleaved.  The first verification of a process builds its integrators
and, where a compiled library of the forward dynamics' KKT system exists, loads it
(``ocp.assembly.compiled_function``: compiled in the background after a first use, so run
the script twice); it is reported apart.  ``BIPED_COMPILE=off`` keeps the virtual machine,
for a comparison in one run of two processes.  Prints the machine, the load average and the
verdicts, so that a faster verification that judges otherwise is seen.

``--tolerances CLOSED:INTERVAL,…`` times the verification at each pair of CVODES tolerances
(``gaits.verify.CLOSED_LOOP_TOL`` and ``INTERVAL_TOL``), the pairs interleaved in this one
process (integrators rebuilt, untimed, at each switch), and prints for each pair after the
first the largest change of any figure against the first pair's (relative) and of any
interval's local error (absolute [rad or m]).
"""
from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
import weakref

from gaits.files import resolve_gait
from gaits.cache import compile_enabled, configure_cache
from gaits.solve import GaitSolver
from gaits.trajectory import Trajectory
import gaits.verify as V
from gaits.verify import verify_solution
from models import BipedModel


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--gaits", default="CK:ss,RK:ss,CK:heel-toe,RK:heel-toe", help="KNEE:GAIT,…")
    ap.add_argument("--tolerances", default="", help="CLOSED:INTERVAL,… CVODES tolerances compared")
    args = ap.parse_args()
    configure_cache()
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores; "
          f"load average {os.getloadavg()[0]:.2f}; compiled dynamics: {compile_enabled()}")
    solved = {}
    for item in args.gaits.split(","):
        knee, gait = item.split(":")
        sol = GaitSolver(BipedModel(knee), resolve_gait(gait)).solve(0.75, 0.5)
        solved[item] = (sol, Trajectory.from_solution(sol.trajectory))
    if args.tolerances:
        compare_tolerances(solved, [tuple(float(v) for v in pair.split(":")) for pair in args.tolerances.split(",")],
                           args.repeats)
        return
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


def at_tolerances(closed: float, interval: float, sol, tr):
    """One verification with CVODES at these tolerances, its integrators built first, untimed:
    (time [s], report)."""
    V.CLOSED_LOOP_TOL, V.INTERVAL_TOL = closed, interval
    V._VERIFIERS = weakref.WeakKeyDictionary()
    verify_solution(sol, tr)
    t0 = time.perf_counter()
    report = verify_solution(sol, tr)
    return time.perf_counter() - t0, report


def compare_tolerances(solved: dict, pairs: list[tuple[float, float]], repeats: int) -> None:
    """The module docstring's ``--tolerances``: medians per gait and pair, interleaved."""
    for item, (sol, tr) in solved.items():
        times, reports = {p: [] for p in pairs}, {}
        for _ in range(repeats):
            for p in pairs:
                dt, reports[p] = at_tolerances(*p, sol, tr)
                times[p].append(dt)
        base = reports[pairs[0]]
        for p in pairs:
            rep = reports[p]
            fig = max((abs(rep.figures[k] - v) / max(abs(v), 1e-300) for k, v in base.figures.items()
                       if isinstance(v, float)), default=0.0)
            local = max(float(abs(a - b).max()) for a, b in zip(rep.local_errors, base.local_errors))
            print(f"{item:14s} closed loop {p[0]:g}, intervals {p[1]:g}: median {statistics.median(times[p]) * 1e3:7.1f} ms"
                  f" ({statistics.median(times[p]) / statistics.median(times[pairs[0]]):.2f}×)  passed {rep.passed}"
                  f"  figures within {fig:.1e} (rel.), local errors within {local:.1e}  (n={repeats})", flush=True)

if __name__ == "__main__":
    main()
