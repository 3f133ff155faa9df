"""What is read off a solved gait beyond its rows: the impacts, the cost's joint shares, and
impulses estimated from a momentum jump (for warm starts)."""
from __future__ import annotations

import numpy as np

from gaits.definitions import Gait
from gaits.solution import GaitSolution
from models import BipedModel


def impacts(sol: GaitSolution) -> list[dict]:
    """Each impact: which foot touches down and how, the impulses [N·s, N·m·s] of the
    contacts after it by foot, and the post-impact velocity (pre-impact labels)."""
    out, res, b = [], sol.result, sol.builder
    for i in range(len(sol.gait.phases)):
        imp = sol.gait.impact(i)
        if imp is None:
            continue
        j = (i + 1) % len(res.phases)
        nxt, chart = res.phases[j], b.chart(sol.gait.phases[j])
        _, dXp, _ = chart.state_map(nxt.values["y"][0], nxt.values["v"][0], np.zeros(chart.ny),
                                    b.nlp_parameters(sol.task))
        dXp = np.array(dXp).ravel()
        by_foot = imp.after.split_forces(np.asarray(res.lambdas[i]))
        impulse = {f"impulse_{side}": lam.tolist() for side, lam in zip(("L", "R"), by_foot)}
        out.append(dict(after_phase=sol.gait.phases[i].name, landing_foot=imp.side, landing=imp.mode,
                        other=imp.other_mode or "leaves", **impulse,
                        dX_plus=(b.P @ dXp if imp.closing else dXp).tolist()))
    return out


def estimate_impulses(model: BipedModel, gait: Gait, X_minus: np.ndarray, dX_minus: np.ndarray,
                      dX_plus: np.ndarray, transition_index: int) -> np.ndarray:
    """Least-squares impulses Λ from the momentum jump D·(dX⁺ − dX⁻) = Acᵀ·Λ [N·s, N·m·s]
    (for warm starts)."""
    after = gait.impact(transition_index).after
    rows = [np.array(model.contact_jacobian(side, after.mode(side))(X_minus)) for side in after.grounded]
    A = np.vstack(rows)
    jump = np.array(model.D(X_minus)) @ (dX_plus - dX_minus)
    return np.linalg.lstsq(A.T, jump, rcond=None)[0]


def cost_shares(sol: GaitSolution) -> list[float]:
    """Each joint's share of the cost, C_j / Σ C (sums to 1; zeros for a zero cost)."""
    terms = np.asarray(sol.result.cost_terms, float)
    total = terms.sum()
    return (terms / total).tolist() if total > 0 else [0.0] * len(terms)
