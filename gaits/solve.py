"""Solve a gait: build the NLP, try several starts on a coarse mesh, refine the best.

The strategy (continuation + multi-start) exists because the periodic gait problem has
several local optima some 10 % apart: every kinematic start is solved on a coarse mesh,
the best optimal one is interpolated onto the requested mesh and solved again.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from gaits.builder import GaitBuilder, StepTask
from gaits.definitions import Gait
from gaits.guess import STARTS, GuessShape, kinematic_guess
from models import BipedModel
from ocp.problem import Guess, MultiPhaseProblem, Result
from ocp.transcription import make_transcription

DEFAULT_METHOD = "hermite-simpson"
DEFAULT_INTERVALS = 40
MIN_INTERVALS = 4
MAX_INTERVALS = 400


@dataclass
class GaitSolution:
    """A solved (or failed) gait with everything needed to write and check it."""

    model: BipedModel
    gait: Gait
    task: StepTask
    method: str
    result: Result
    builder: GaitBuilder
    attempts: list[dict] = field(default_factory=list)

    @property
    def success(self) -> bool:
        return self.result.success


def build_problem(builder: GaitBuilder, intervals: int, method: str) -> MultiPhaseProblem:
    """The multi-phase NLP of the builder's gait on a mesh of ``intervals`` in all."""
    gait = builder.gait
    phases, terms = [], []
    for spec in gait.phases:
        n = max(2, int(round(spec.share * intervals))) if len(gait.phases) > 1 else intervals
        ph, term = builder.phase(spec, n)
        phases.append(ph)
        terms.append(term)
    transitions = [builder.transition(t, f"{gait.phases[i].name}_to_{gait.phases[(i + 1) % len(gait.phases)].name}")
                   for i, t in enumerate(gait.transitions)]
    return MultiPhaseProblem(phases, transitions, make_transcription(method),
                             total_duration=builder.task.period, cyclic=True, cost_terms=terms)


def _attempt(label: str, mesh: int, res: Result) -> dict:
    return dict(start=label, intervals=mesh, status=res.status, success=res.success,
                cost=res.cost, iterations=res.iterations, solve_time=res.solve_time)


def solve_gait(model: BipedModel, gait: Gait, task: StepTask, method: str = DEFAULT_METHOD,
               warm_start: Guess | None = None, starts: tuple[GuessShape, ...] = STARTS,
               coarse: int | None = None, ipopt: dict | None = None) -> GaitSolution:
    """Minimum-cost periodic gait of ``model``.

    Parameters
    ----------
    warm_start : a previous solution's guess; if given, it is the only start and no
        coarse pass is made
    starts : kinematic starts tried on the coarse mesh when there is no warm start
    coarse : intervals of the coarse mesh (default: half the requested mesh, at least 10;
        with no coarser mesh than that, every start is solved on the requested mesh)
    """
    builder = GaitBuilder(model, gait, task)
    fine = build_problem(builder, task.intervals, method)
    attempts: list[dict] = []
    if warm_start is not None:
        res = fine.solve(warm_start, ipopt)
        attempts.append(_attempt(warm_start.label, task.intervals, res))
        return GaitSolution(model, gait, task, method, res, builder, attempts)
    n_coarse = coarse or max(10, task.intervals // 2)
    candidates: list[Result] = []
    if n_coarse < task.intervals:
        problem = build_problem(builder, n_coarse, method)
        solver = problem.solver(ipopt)
        for shape in starts:
            res = problem.solve(kinematic_guess(builder, shape), solver=solver)
            attempts.append(_attempt(shape.label, n_coarse, res))
            if res.success:
                candidates.append(res)
        candidates.sort(key=lambda r: r.cost)
        guesses = [c.as_guess() for c in candidates] or [kinematic_guess(builder, s) for s in starts]
    else:
        guesses = [kinematic_guess(builder, s) for s in starts]
    solver, best = fine.solver(ipopt), None
    for guess in guesses:
        res = fine.solve(guess, solver=solver)
        attempts.append(_attempt(guess.label, task.intervals, res))
        if res.success and (best is None or res.cost < best.cost):
            best = res
        if best is not None and candidates:
            break  # refined the best coarse optimum
    if best is None:
        best = res  # every start failed: report the last one as the failure
    return GaitSolution(model, gait, task, method, best, builder, attempts)


def trajectory(sol: GaitSolution) -> dict[str, np.ndarray]:
    """Rows at every collocation point, in time order, with the full-model quantities.

    Keys: t, phase, contact_L, contact_R, X (n,9), dX, ddX, G (n,6), FL (n,3), FR (n,3).
    """
    b, rows = sol.builder, {k: [] for k in ("t", "phase", "contact_L", "contact_R", "X", "dX",
                                            "ddX", "G", "FL", "FR")}
    for spec, ph in zip(sol.gait.phases, sol.result.phases):
        vals = ph.values
        for k in range(len(ph.t)):
            X, dX, ddX = (np.array(v).ravel() for v in b.state_map(vals["y"][k], vals["v"][k], vals["a"][k]))
            f = vals["f"][k]
            rows["t"].append(ph.t[k])
            rows["phase"].append(spec.name)
            rows["contact_L"].append(spec.contact_L)
            rows["contact_R"].append(spec.contact_R)
            rows["X"].append(X)
            rows["dX"].append(dX)
            rows["ddX"].append(ddX)
            rows["G"].append(vals["u"][k])
            rows["FL"].append(f[:3])
            rows["FR"].append(f[3:6] if len(f) == 6 else np.zeros(3))
    return {k: np.array(v) for k, v in rows.items()}


def impacts(sol: GaitSolution) -> list[dict]:
    """Impulses [N·s, N·m·s] and post-impact velocities (pre-impact labels) of each impact."""
    out, res, b = [], sol.result, sol.builder
    for i, tr in enumerate(sol.gait.transitions):
        if tr.kind != "impact":
            continue
        nxt = res.phases[(i + 1) % len(res.phases)]
        _, dXp_rel, _ = b.state_map(nxt.values["y"][0], nxt.values["v"][0], np.zeros(6))
        lam = res.lambdas[i]
        out.append(dict(after_phase=sol.gait.phases[i].name, landing_foot="R", landing=tr.landing,
                        other=tr.other or "leaves", impulse_R=lam[:3].tolist(),
                        impulse_L=lam[3:].tolist(),
                        dX_plus=(b.P @ np.array(dXp_rel).ravel()).tolist()))
    return out


def estimate_impulses(model: BipedModel, gait: Gait, X_minus: np.ndarray, dX_minus: np.ndarray,
                      dX_plus: np.ndarray, transition_index: int) -> np.ndarray:
    """Least-squares impulses from the momentum jump D·(dX⁺ − dX⁻) = Acᵀ·Λ (for warm starts)."""
    tr = gait.transitions[transition_index]
    rows = [np.array(model.contact_jacobian("R", "flat")(X_minus))]
    if tr.other is not None:
        rows.append(np.array(model.contact_jacobian("L", "flat")(X_minus)))
    A = np.vstack(rows)
    jump = np.array(model.D(X_minus)) @ (dX_plus - dX_minus)
    return np.linalg.lstsq(A.T, jump, rcond=None)[0]


def cost_shares(sol: GaitSolution) -> list[float]:
    """Each joint's share of the cost (sums to 1)."""
    terms = np.asarray(sol.result.cost_terms, float)
    total = terms.sum()
    return (terms / total).tolist() if total > 0 else [0.0] * len(terms)
