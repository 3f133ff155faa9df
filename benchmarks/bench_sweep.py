"""Per-point time of a robot-parameter sweep: cold solves of a new model per value (as
`biped sweep` does) against one solver with the field as an NLP parameter, warm-started
along the sweep from the previous value's optimum (the first value cold).

    .venv/bin/python benchmarks/bench_sweep.py [--param r1] [--values 0.03:0.09:0.01]

Prints per value both costs and times, and the medians: solve only, and solve plus the
row's verification (on the numeric robot at that value).
"""
from __future__ import annotations

import argparse
import statistics
import time

from biped.cli import value_list
from gaits.definitions import get_gait
from gaits.design import Design, concretize
from gaits.solve import GaitSolver
from gaits.verify import verify_solution
from models import BipedModel, RobotParams


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--param", default="r1")
    ap.add_argument("--values", type=value_list("--values"), default=value_list("--values")("0.03:0.09:0.01"))
    ap.add_argument("--knee", default="RK")
    ap.add_argument("--speed", type=float, default=0.75)
    ap.add_argument("--intervals", type=int, default=40)
    a = ap.parse_args()
    base, gait = RobotParams.default(), get_gait("ss")
    design = Design.make(base, parameters=(a.param,))
    solver = GaitSolver(BipedModel(a.knee, design.symbolic_params()), gait, intervals=a.intervals,
                        design=design)
    rows, prev = [], None
    for v in a.values:
        model = BipedModel(a.knee, base.replace(**{a.param: v}))
        cold, t_cold = timed(lambda: GaitSolver(model, gait, intervals=a.intervals).solve(a.speed, 0.5))
        _, tv_cold = timed(lambda: verify_solution(cold))
        guess = prev.result.as_guess() if prev is not None and prev.success else None
        warm, t_warm = timed(lambda: solver.solve(a.speed, 0.5, guess, robot=((a.param, v),)))
        if not warm.success:  # fallback: the kinematic starts
            warm, t2 = timed(lambda: solver.solve(a.speed, 0.5, robot=((a.param, v),)))
            t_warm += t2
        num, t_num = timed(lambda: concretize(warm, design, {a.param: v}))
        _, tv_warm = timed(lambda: verify_solution(num))
        prev = warm
        rows.append((v, cold.result.cost, warm.result.cost, t_cold, t_cold + tv_cold, t_warm,
                     t_warm + t_num + tv_warm, guess is not None))
        print(f"{a.param}={v:g}  cold {cold.result.cost:9.3f} {t_cold:6.2f} s   parametric "
              f"{warm.result.cost:9.3f} {t_warm:6.2f} s  ({'warm' if guess is not None else 'cold'})"
              f"  rel diff {(warm.result.cost - cold.result.cost) / cold.result.cost:+.2e}")
    warm_rows = [r for r in rows if r[7]] or rows
    print("the parametric solver's NLPs are built in its first (cold) point, excluded from the medians")
    for k, what in ((3, "cold solve"), (4, "cold solve+verify"), (5, "parametric solve"),
                    (6, "parametric solve+verify")):
        src = rows if k < 5 else warm_rows
        print(f"median per point, {what:>24}: {statistics.median(r[k] for r in src):.3f} s")


if __name__ == "__main__":
    main()
