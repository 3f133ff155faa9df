"""Mesh study of the default ss gait: cost vs intervals for both transcriptions.

Usage: .venv/bin/python benchmarks/mesh_study.py [--knee CK] [--meshes 10,20,30,40,80]

Every mesh is solved with the default strategy (kinematic starts, coarse-to-fine), so that a
poor optimum of one mesh does not propagate.  The reference is the finest Hermite–Simpson
cost; the table shows where each method settles.
"""
from __future__ import annotations

import argparse

from gaits.definitions import get_gait
from gaits.solve import GaitSolver
from models import BipedModel


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--knee", default="CK")
    ap.add_argument("--meshes", default="10,20,30,40,80")
    args = ap.parse_args()
    meshes = [int(x) for x in args.meshes.split(",")]
    model, gait = BipedModel(args.knee), get_gait("ss")
    rows = []
    for method in ("trapezoidal", "hermite-simpson"):
        for n in meshes:
            sol = GaitSolver(model, gait, "torque", method, n).solve(0.75, 0.5)
            rows.append((method, n, sol.result.cost, sol.result.status,
                         sum(a["solve_time"] for a in sol.attempts)))
    ref = [c for m, n, c, *_ in rows if m == "hermite-simpson"][-1]
    print(f"{args.knee} ss v=0.75 m/s d=0.5 m; reference: HS at {meshes[-1]} intervals, cost {ref:.2f}")
    print(f"{'method':>16} {'N':>4} {'cost':>10} {'vs ref':>8} {'status':>18} {'ipopt s':>8}")
    for method, n, cost, status, t in rows:
        print(f"{method:>16} {n:>4} {cost:>10.2f} {100 * (cost - ref) / ref:>7.2f}% {status:>18} {t:>8.2f}")


if __name__ == "__main__":
    main()
