"""Can Fatrop (CasADi's bundled structure-exploiting interior-point solver) take our NLP?

Issue 22 asks for ``--solver fatrop`` only if Fatrop gives Ipopt's optima and verdicts on every
built-in gait. This script is what was tried (docs/performance.md, "Fatrop"):

1. **Our NLP as it is.** The default CK ss gait (0.75 m/s, 0.5 m, 40 intervals) is solved with
   Ipopt, then handed to ``nlpsol(..., "fatrop", {"structure_detection": "auto"})``. Fatrop's
   automatic detection needs the variables in stage order (x₀, u₀, x₁, u₁, …) and every
   constraint to involve one stage and the next. Our layout (``ocp.problem``) puts the static
   variables (phase durations, a free step, design fields) first, then every node state of a
   phase, then its inner collocation points, then the impacts' λ; the periodicity and the
   duration sum tie the last stage to the first. The script prints what the detection found and
   its error.
2. **A stage-ordered OCP of the same size**, to measure what Fatrop would buy if the transcription
   were re-laid out: a chain of three pendulums driven at the joints (9 states — 3 angles, 3
   rates and 3 integrated torques — and 6 inputs, like the biped's 9 coordinates and 6 motors),
   40 explicit RK4 stages with an initial and a final state, minimum ∫uᵀu. Both solvers start
   from the same point; the optima are compared and the wall times of ``repeats`` solves
   (median) are printed.

Usage: ``.venv/bin/python benchmarks/fatrop_probe.py [--repeats 5]``.  Quote the machine and the
load with the figures.
"""
from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time

import casadi as ca
import numpy as np

from gaits.definitions import get_gait
from gaits.solve import GaitSolver
from models import BipedModel, RobotParams


def probe_biped() -> None:
    """Hand the default CK ss NLP to Fatrop with automatic structure detection."""
    solver = GaitSolver(BipedModel("CK", RobotParams.default()), get_gait("ss"))
    sol = solver.solve(0.75, 0.5)
    problem, _ = solver.problem(solver.intervals)
    bounds = problem.bounds()
    print(f"biped CK ss: Ipopt {sol.result.status}, cost {sol.result.cost:.4f}, "
          f"{problem.n_variables} variables, {problem.n_constraints} constraints")
    equality = [bool(lo == hi) for lo, hi in zip(bounds["lbg"], bounds["ubg"])]
    # A refused structure makes Fatrop dump debug_fatrop_*.mtx into the working directory:
    # build it in a scratch directory so the dumps never land in the checkout.
    here = os.getcwd()
    with tempfile.TemporaryDirectory() as scratch:
        os.chdir(scratch)
        try:
            ca.nlpsol("fatrop", "fatrop", problem.casadi_nlp(),
                      {"structure_detection": "auto", "equality": equality, "expand": False})
        except RuntimeError as exc:
            lines = [ln for ln in str(exc).splitlines() if "Assertion" in ln or "Structure is" in ln]
            print("Fatrop refused the biped NLP:", " | ".join(ln[:300] for ln in lines))
        else:
            print("Fatrop accepted the biped NLP's structure")
        finally:
            os.chdir(here)


def chain_ocp(stages: int = 40, horizon: float = 1.0) -> tuple[dict, dict, np.ndarray, list[bool]]:
    """A stage-ordered OCP: three pendulums on a chain, q̈ = u₁..₃ − sin q − 0.1 q̇ + coupling,
    with three more inputs driving integrator states; explicit RK4 gaps
    x_{k+1} − F(x_k, u_k) = 0, each after its stage's constraints (the form Fatrop's automatic
    structure detection reads: variables x₀, u₀, x₁, u₁, …, x_N).

    Returns the nlpsol dict, its bounds, a start and the equality flags (for Fatrop)."""
    nx, nu, h = 9, 6, horizon / stages
    x, u = ca.MX.sym("x", nx), ca.MX.sym("u", nu)
    q, dq, z = x[0:3], x[3:6], x[6:9]
    coupling = ca.vertcat(q[1] - q[0], q[0] - 2 * q[1] + q[2], q[1] - q[2])
    f = ca.Function("f", [x, u], [ca.vertcat(dq, u[0:3] - ca.sin(q) - 0.1 * dq + coupling, u[3:6] - z)])
    k1 = f(x, u)
    k2 = f(x + h / 2 * k1, u)
    k3 = f(x + h / 2 * k2, u)
    k4 = f(x + h * k3, u)
    step = ca.Function("F", [x, u], [x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])
    xs = [ca.MX.sym(f"x{k}", nx) for k in range(stages + 1)]
    us = [ca.MX.sym(f"u{k}", nu) for k in range(stages)]
    x_start, x_end = np.zeros(nx), np.r_[np.pi / 2, -np.pi / 4, np.pi / 3, np.zeros(6)]
    w, g, cost = [], [xs[0] - x_start], 0
    for k in range(stages):
        w += [xs[k], us[k]]
        g.append(xs[k + 1] - step(xs[k], us[k]))
        cost += h * ca.sumsqr(us[k])
    w.append(xs[stages])
    g.append(xs[stages] - x_end)
    g = ca.vertcat(*g)
    z = ca.vertcat(*w)
    bounds = {"lbx": -10 * np.ones(z.shape[0]), "ubx": 10 * np.ones(z.shape[0]),
              "lbg": np.zeros(g.shape[0]), "ubg": np.zeros(g.shape[0])}
    return {"x": z, "f": cost, "g": g}, bounds, np.zeros(z.shape[0]), [True] * g.shape[0]


def time_chain(repeats: int) -> None:
    """Median wall time of Ipopt and Fatrop on :func:`chain_ocp`, and their optima."""
    nlp, bounds, start, equality = chain_ocp()
    solvers = {
        "ipopt": ca.nlpsol("i", "ipopt", nlp, {"expand": True, "print_time": False, "ipopt.print_level": 0,
                                               "ipopt.sb": "yes"}),
        "fatrop": ca.nlpsol("f", "fatrop", nlp, {"expand": True, "structure_detection": "auto", "equality": equality,
                                                 "print_time": False, "fatrop.print_level": 0}),
    }
    optima, times = {}, {}
    for name, s in solvers.items():
        runs = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            out = s(x0=start, **bounds)
            runs.append(time.perf_counter() - t0)
        optima[name], times[name] = float(out["f"]), statistics.median(runs)
        print(f"chain OCP {name}: {s.stats()['return_status']}, cost {optima[name]:.8f}, "
              f"median {1e3 * times[name]:.1f} ms over {repeats}")
    print(f"relative cost gap {abs(optima['fatrop'] - optima['ipopt']) / optima['ipopt']:.1e}, "
          f"Fatrop/Ipopt time {times['fatrop'] / times['ipopt']:.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5, help="solves per solver on the chain OCP")
    args = ap.parse_args()
    probe_biped()
    time_chain(args.repeats)


if __name__ == "__main__":
    main()
