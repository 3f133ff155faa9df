"""Per-point time of a robot-parameter sweep: cold solves of a new model per value (as
`biped sweep` did before it went parametric) against `biped sweep`'s own path
(:func:`biped.batch.sweep.solve_along`: one solver with the field as an NLP parameter,
warm-started along the sweep from the previous value's optimum and its multipliers).

    .venv/bin/python benchmarks/bench_sweep.py [--param r1] [--values 0.03:0.09:0.01] [--repeats 1]
        [--baseline first-use|cached]

The cold solves are by default each a first use of its robot (an empty derivative cache),
as every value of a sweep over new values is without the parametric solver; ``cached``
gives them the cache of earlier runs (a sweep re-run over the same values).

Prints per value both costs, times and Ipopt iterations, and the medians: solve only,
solve plus the row's verification (on the numeric robot at that value), and where the
parametric point's time goes (Ipopt, the rest of the solve, the verification).  With
``--repeats K`` the sweep runs K times, interleaved with the cold solves; the medians
are over all of them.
"""
from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

from biped.cli.args import value_list
from biped.batch.series import Series
from biped.batch.sweep import parametric_solver, solve_along
from gaits.definitions import get_gait
from gaits.solve import CACHE_ENV, GaitSolver
from gaits.verify import verify_solution
from models import BipedModel, RobotParams
from ocp import assembly


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def first_use(tmp: Path) -> None:
    """Make the next cold solve a first use: an empty disk cache, none in memory."""
    os.environ[CACHE_ENV] = str(Path(tempfile.mkdtemp(dir=tmp)))
    assembly._CACHE.clear()
    assembly._UNCOMPILED.clear()


def one_run(a, base: RobotParams, gait, tmp: Path) -> list[dict]:
    """One cold solve per value and one parametric sweep over the values, interleaved."""
    series = Series(knee=a.knee, criteria=("torque",), gait="ss", speeds=(a.speed,), step=0.5,
                    params=base.as_dict(), intervals=a.intervals, out="", param=a.param,
                    values=tuple(a.values))
    solver, t_build = timed(lambda: parametric_solver(series))
    along, rows = solve_along(solver, [((a.param, v),) for v in series.values], a.speed, 0.5), []
    # (the sweep's solver keeps its NLPs in memory: clearing the caches does not touch it)
    for v in series.values:
        model = BipedModel(a.knee, base.replace(**{a.param: v}))
        if a.baseline == "first-use":  # a robot never solved before: its derivatives are built
            first_use(tmp)
        cold, t_cold = timed(lambda: GaitSolver(model, gait, intervals=a.intervals).solve(a.speed, 0.5))
        _, tv_cold = timed(lambda: verify_solution(cold))
        (start, _, warm), t_warm = timed(lambda: next(along))
        _, tv_warm = timed(lambda: verify_solution(warm))
        rows.append(dict(value=v, cold=cold.result.cost, warm=warm.result.cost, t_cold=t_cold,
                         tv_cold=t_cold + tv_cold, t_warm=t_warm + (t_build if not rows else 0.0),
                         tv_warm=t_warm + tv_warm, ipopt=warm.result.solve_time,
                         verify=tv_warm, it_cold=sum(x["iterations"] for x in cold.attempts),
                         it_warm=warm.result.iterations, start=start, first=not rows))
        r = rows[-1]
        print(f"{a.param}={v:g}  cold {r['cold']:9.3f} {t_cold:6.2f} s ({r['it_cold']:4d} it)   sweep "
              f"{r['warm']:9.3f} {t_warm:6.2f} s ({r['it_warm']:3d} it, {start})  rel diff "
              f"{(r['warm'] - r['cold']) / r['cold']:+.2e}")
    return rows


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--param", default="r1")
    ap.add_argument("--values", type=value_list("--values"), default=value_list("--values")("0.03:0.09:0.01"))
    ap.add_argument("--knee", default="RK")
    ap.add_argument("--speed", type=float, default=0.75)
    ap.add_argument("--intervals", type=int, default=40)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--baseline", choices=("first-use", "cached"), default="first-use",
                    help="the cold solves: each a first use of its robot (what a sweep over new "
                         "values costs without the parametric solver; default), or with the "
                         "derivative cache of earlier runs")
    a = ap.parse_args()
    base, gait = RobotParams.default(), get_gait("ss")
    with tempfile.TemporaryDirectory() as tmp:
        rows = [r for _ in range(a.repeats) for r in one_run(a, base, gait, Path(tmp))]
    print(f"baseline: cold solves, {a.baseline}")
    warm = [r for r in rows if not r["first"]]  # the sweep's first value is a cold multi-start
    med = lambda key, src: statistics.median(r[key] for r in src)  # noqa: E731
    print("medians per point (the sweep's first value, a cold multi-start that also builds its "
          "solver, excluded from the sweep's):")
    print(f"  cold solve         {med('t_cold', rows):.3f} s   with verification {med('tv_cold', rows):.3f} s")
    print(f"  sweep solve        {med('t_warm', warm):.3f} s   with verification {med('tv_warm', warm):.3f} s")
    print(f"  speed-up           {med('t_cold', rows) / med('t_warm', warm):.1f}x   with verification "
          f"{med('tv_cold', rows) / med('tv_warm', warm):.1f}x")
    print(f"  sweep point: Ipopt {med('ipopt', warm):.3f} s, the rest of the solve "
          f"{med('t_warm', warm) - med('ipopt', warm):.3f} s, verification {med('verify', warm):.3f} s; "
          f"Ipopt iterations {med('it_warm', warm):g} (cold: {med('it_cold', rows):g} over its starts)")
    worst = max(abs(r["warm"] - r["cold"]) / r["cold"] for r in rows)
    print(f"  largest cost difference sweep vs cold: {worst:.1e} (relative)")


if __name__ == "__main__":
    main()
