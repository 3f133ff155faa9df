"""Mesh study: cost against intervals per transcription, and accuracy per effort.

Usage:
    .venv/bin/python benchmarks/mesh_study.py [--knee CK] [--meshes 10,20,30,40,80]
    .venv/bin/python benchmarks/mesh_study.py --effort [--knee CK] [--gaits ss,heel-toe]
        [--methods trapezoidal,hermite-simpson,radau3,radau4,radau5] [--figure FILE.png]

Every mesh is solved with the default strategy (kinematic starts, coarse-to-fine; heel-toe
seeded from the ss optimum), so that a poor optimum of one mesh does not propagate.

The default table: the reference is the finest Hermite–Simpson cost; it shows where each
method settles on the ss gait.

``--effort``: for each gait and method, on meshes of comparable sizes, the cost error
|C − C_ref|/C_ref against an 80-interval Hermite–Simpson reference, the verification's local
error (the largest per-interval re-simulation error, gaits/verify.py) [rad or m], the solve
time (the sum of Ipopt's times over the attempts) [s] and the wall time of the solve with
its verification [s], against the number of NLP variables.  Timings are only comparable
between rows of one run on an idle machine.
"""
from __future__ import annotations

import argparse
import time

from gaits.definitions import get_gait
from gaits.solve import GaitSolver
from gaits.verify import verify_solution
from models import BipedModel

#: intervals per method for --effort: about the same numbers of NLP variables across methods
#: (a Radau interval with s points carries s − 1 inner points, Hermite–Simpson's one)
EFFORT_MESHES = {"trapezoidal": (20, 40, 80), "hermite-simpson": (10, 20, 40),
                 "radau3": (10, 14, 20, 27), "radau4": (10, 14, 20), "radau5": (8, 11, 16)}
REFERENCE = ("hermite-simpson", 80)


def default_table(knee: str, meshes: list[int]) -> None:
    """Cost against intervals, trapezoidal and Hermite–Simpson, ss gait."""
    model, gait = BipedModel(knee), get_gait("ss")
    rows = []
    for method in ("trapezoidal", "hermite-simpson"):
        for n in meshes:
            sol = GaitSolver(model, gait, "torque", method, n).solve(0.75, 0.5)
            rows.append((method, n, sol.result.cost, sol.result.status,
                         sum(a["solve_time"] for a in sol.attempts)))
    ref = [c for m, n, c, *_ in rows if m == "hermite-simpson"][-1]
    print(f"{knee} ss v=0.75 m/s d=0.5 m; reference: HS at {meshes[-1]} intervals, cost {ref:.2f}")
    print(f"{'method':>16} {'N':>4} {'cost':>10} {'vs ref':>8} {'status':>18} {'ipopt s':>8}")
    for method, n, cost, status, t in rows:
        print(f"{method:>16} {n:>4} {cost:>10.2f} {100 * (cost - ref) / ref:>7.2f}% {status:>18} {t:>8.2f}")


def effort_row(model: BipedModel, gait_name: str, method: str, intervals: int) -> dict:
    """One solve and its verification: sizes, cost, status, local error and times."""
    solver = GaitSolver(model, get_gait(gait_name), "torque", method, intervals)
    t0 = time.perf_counter()
    sol = solver.solve(0.75, 0.5)
    rep = verify_solution(sol) if sol.success else None
    wall = time.perf_counter() - t0
    problem, _ = solver.problem(intervals)
    return dict(gait=gait_name, method=method, intervals=intervals, variables=problem.n_variables,
                cost=sol.result.cost, status=sol.result.status, success=sol.success,
                verified=bool(rep and rep.passed), local_error=rep.figures.get("local_error") if rep else None,
                ipopt=sum(a["solve_time"] for a in sol.attempts), wall=wall)


def effort_study(knee: str, gaits: list[str], methods: list[str]) -> list[dict]:
    """Every (gait, method, mesh) of :data:`EFFORT_MESHES`, and the reference per gait."""
    model, rows = BipedModel(knee), []
    for gait_name in gaits:
        ref = effort_row(model, gait_name, *REFERENCE)
        ref["reference"] = True
        rows.append(ref)
        for method in methods:
            for n in EFFORT_MESHES[method]:
                row = effort_row(model, gait_name, method, n)
                row["cost_error"] = abs(row["cost"] - ref["cost"]) / ref["cost"] if row["success"] else None
                rows.append(row)
                print_row(row, flush=True)
    return rows


def print_row(r: dict, flush: bool = False) -> None:
    err = "" if r.get("cost_error") is None else f"{r['cost_error']:.1e}"
    loc = "" if r["local_error"] is None else f"{r['local_error']:.1e}"
    print(f"| {r['gait']} | {r['method']} | {r['intervals']} | {r['variables']} | {r['cost']:.3f} | {err} | {loc} | "
          f"{'yes' if r['verified'] else 'NO'} | {r['ipopt']:.2f} | {r['wall']:.2f} |", flush=flush)


def print_table(rows: list[dict]) -> None:
    print("| gait | method | N | NLP variables | cost | cost error vs HS 80 | local error | verified "
          "| Ipopt s | solve + verify s |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print_row(r)


def draw(rows: list[dict], path: str) -> None:
    """Cost error and local error against NLP variables, one line per method, per gait."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    gaits = sorted({r["gait"] for r in rows}, key=[r["gait"] for r in rows].index)
    fig, axes = plt.subplots(2, len(gaits), figsize=(5 * len(gaits), 7), squeeze=False)
    for col, gait in enumerate(gaits):
        for method in EFFORT_MESHES:
            rs = [r for r in rows if r["gait"] == gait and r["method"] == method and not r.get("reference")
                  and r["success"]]
            if not rs:
                continue
            n = [r["variables"] for r in rs]
            axes[0, col].loglog(n, [max(r["cost_error"], 1e-12) for r in rs], "o-", label=method)
            axes[1, col].loglog(n, [r["local_error"] or float("nan") for r in rs], "o-", label=method)
        axes[0, col].set_title(f"{gait}: cost error vs HS 80")
        axes[1, col].set_title(f"{gait}: verification local error [rad or m]")
        for ax in axes[:, col]:
            ax.set_xlabel("NLP variables")
            ax.grid(True, which="both", alpha=0.3)
        axes[0, col].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--knee", default="CK")
    ap.add_argument("--meshes", default="10,20,30,40,80")
    ap.add_argument("--effort", action="store_true", help="the accuracy-per-effort study")
    ap.add_argument("--gaits", default="ss,heel-toe")
    ap.add_argument("--methods", default=",".join(EFFORT_MESHES))
    ap.add_argument("--figure", default=None, help="draw the study into FILE.png")
    args = ap.parse_args()
    if not args.effort:
        default_table(args.knee, [int(x) for x in args.meshes.split(",")])
        return
    rows = effort_study(args.knee, args.gaits.split(","), args.methods.split(","))
    print(f"\n{args.knee}, v = 0.75 m/s, d = 0.5 m, torque cost; reference rows: {REFERENCE[0]} on "
          f"{REFERENCE[1]} intervals")
    print_table(rows)
    if args.figure:
        draw(rows, args.figure)
        print(f"wrote {args.figure}")


if __name__ == "__main__":
    main()
