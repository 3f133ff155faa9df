"""Mesh study of the default ss gait: cost vs intervals for both transcriptions.

Usage: .venv/bin/python benchmarks/mesh_study.py [--knee CK] [--meshes 10,20,40,80]
Each mesh is warm-started from the previous one's optimum (continuation), and the
reference is the finest trapezoidal and Hermite-Simpson result.  Prints cost, relative
change to the finest mesh of the same method, Ipopt status and time.
"""
from __future__ import annotations

import argparse

from gaits.builder import StepTask
from gaits.definitions import get_gait
from gaits.solve import solve_gait
from models import BipedModel


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--knee", default="CK")
    ap.add_argument("--meshes", default="10,20,40,80")
    args = ap.parse_args()
    meshes = [int(x) for x in args.meshes.split(",")]
    model, gait = BipedModel(args.knee), get_gait("ss")
    rows = []
    for method in ("trapezoidal", "hermite-simpson"):
        prev = None
        for n in meshes:
            sol = solve_gait(model, gait, StepTask(0.75, 0.5, intervals=n), method,
                             warm_start=prev.result.as_guess() if prev else None)
            rows.append((method, n, sol.result.cost, sol.result.status, sol.result.solve_time))
            prev = sol if sol.success else prev
    finest = {m: next(c for mm, n, c, *_ in reversed(rows) if mm == m) for m in ("trapezoidal", "hermite-simpson")}
    ref = finest["hermite-simpson"]
    print(f"{args.knee} ss v=0.75 d=0.5; reference = finest HS cost {ref:.2f}")
    print(f"{'method':>16} {'N':>4} {'cost':>10} {'vs ref':>8} {'status':>18} {'ipopt s':>8}")
    for method, n, cost, status, t in rows:
        print(f"{method:>16} {n:>4} {cost:>10.2f} {100 * (cost - ref) / ref:>7.2f}% {status:>18} {t:>8.2f}")


if __name__ == "__main__":
    main()
