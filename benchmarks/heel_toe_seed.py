"""The built-in heel-toe's seeded solve with and without the seed fitted to its contacts.

Usage: nice -n 19 .venv/bin/python benchmarks/heel_toe_seed.py [--knees CK,RK]
       [--costs torque,joint-torque] [--seeds plain,fitted] [--intervals 40] [--speed 0.75] [--step 0.5]
       [--slope DEG | --stair H]

Each case is solved twice in the same process, interleaved: ``plain`` (the ss optimum's rows
cut into heel-toe's phases, ``GaitSolver.fit_seed = False``, the seed before issue 22's fix)
and ``fitted`` (:mod:`gaits.seedfit`: the double support's rows projected so that the rear toe
stays on the ground).  Each NLP is built once untimed before, and the ss seed is solved once
untimed, so both find the derivatives in the disk cache.  Reported per run: Ipopt iterations of
the heel-toe solves (the seed's own are the same in both), the process's CPU time
(``time.process_time``) and the wall time of the whole solve, the cost, Ipopt's status, and the
verification with ``auto`` refinement as ``biped solve`` does (untimed): verified, and the
verified cost and mesh.
"""
from __future__ import annotations

import argparse
import time

from gaits.definitions import GAITS, with_ground
from gaits.ground import Ground
from gaits.refine import verify_and_refine
from gaits.solve import GaitSolver
from models import BipedModel


def run(model: BipedModel, gait, cost: str, intervals: int, speed: float, step: float, fit: bool) -> dict:
    """One solve; its figures (iterations, CPU and wall [s], cost, status, verified)."""
    solver = GaitSolver(model, gait, cost, intervals=intervals)
    solver.fit_seed = fit
    solver._seed_solver.solve(speed, step, cost=cost)  # the seed's NLP built and warm, untimed
    solver.problem(intervals)
    w0, c0 = time.perf_counter(), time.process_time()
    sol = solver.solve(speed, step)
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    own = [a for a in sol.attempts if not a["start"].startswith("seed ")]
    done = verify_and_refine(solver, sol, "auto")
    return dict(iterations=sum(a["iterations"] for a in own), attempts=len(own), cpu=cpu, wall=wall,
                cost=sol.result.cost, status=sol.result.status, verified=done.verified,
                final=f"{done.solution.result.cost:.3f} on {done.solution.task.intervals}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--knees", default="CK,RK")
    ap.add_argument("--costs", default="torque,joint-torque")
    ap.add_argument("--intervals", type=int, default=40)
    ap.add_argument("--speed", type=float, default=0.75)
    ap.add_argument("--step", type=float, default=0.5)
    ap.add_argument("--seeds", default="plain,fitted")
    ap.add_argument("--slope", type=float, default=None)
    ap.add_argument("--stair", type=float, default=None)
    a = ap.parse_args()
    gait = GAITS["heel-toe"]
    if a.slope is not None or a.stair is not None:
        gait = with_ground(gait, Ground(slope=a.slope or 0.0, stair=a.stair or 0.0))
    print("| knee | criterion | seed | status | cost | Ipopt iterations (attempts) | CPU [s] | wall [s] | verified | verified cost on intervals |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for knee in a.knees.split(","):
        model = BipedModel(knee)
        for cost in a.costs.split(","):
            for fit in (name == "fitted" for name in a.seeds.split(",")):
                r = run(model, gait, cost, a.intervals, a.speed, a.step, fit)
                print(f"| {knee} | {cost} | {'fitted' if fit else 'plain'} | {r['status']} | {r['cost']:.3f} | "
                      f"{r['iterations']} ({r['attempts']}) | {r['cpu']:.1f} | {r['wall']:.1f} | {r['verified']} | "
                      f"{r['final']} |",
                      flush=True)


if __name__ == "__main__":
    main()
