"""The landings of a solved gait: how fast each foot arrives, and what its impact costs.

Every impact is recomputed with the model's impact map from the pre-impact row (not the
transcription's equations).  A perfectly inelastic impact, D(X)·(Ẋ⁺ − Ẋ⁻) = Acᵀ·Λ with
Ac·Ẋ⁺ = 0, loses the kinetic energy

    ΔE = ½·Ẋ⁻ᵀ·D·Ẋ⁻ − ½·Ẋ⁺ᵀ·D·Ẋ⁺ = ½·ΔẊᵀ·D·ΔẊ ≥ 0,   ΔẊ = Ẋ⁺ − Ẋ⁻,

(the cross term Ẋ⁺ᵀ·D·ΔẊ = Ẋ⁺ᵀ·Acᵀ·Λ = (Ac·Ẋ⁺)ᵀ·Λ vanishes).  The figures [unit]:

landing_speed [m/s]          largest |ṗ| of a point touching down, just before its impact
landing_normal_speed [m/s]   largest −n·ṗ of such a point (its speed into the ground)
impact_loss [J]              Σ ΔE over the step's impacts
impact_loss_per_metre [J/m]  the same per metre of step, ΔE/d

and the margin ``landing_speed`` [m/s], s_max − |ṗ| of every landing point, for the
impacts that :meth:`gaits.definitions.Constraints.landing_bound` bounds.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from gaits.definitions import Gait
from models import BipedModel

if TYPE_CHECKING:
    from gaits.trajectory import Trajectory


def point_velocity(model: BipedModel, side: str, point: str, X: np.ndarray, dX: np.ndarray) -> np.ndarray:
    """ṗ = Jc·Ẋ [m/s] of the heel or toe of foot ``side``, (ẋ, ż)."""
    return (np.array(model.contact_jacobian(side, point)(X)) @ dX)[:2]


def impact_loss(model: BipedModel, X: np.ndarray, dX_minus: np.ndarray, dX_plus: np.ndarray) -> float:
    """ΔE = ½·ΔẊᵀ·D(X)·ΔẊ [J], the kinetic energy an inelastic impact takes."""
    jump = np.asarray(dX_plus) - np.asarray(dX_minus)
    return float(0.5 * jump @ np.array(model.D(X)) @ jump)


def landing_checks(model: BipedModel, gait: Gait, tr: Trajectory, step: float,
                   phase_rows: list[np.ndarray]) -> tuple[dict[str, float], dict[str, float]]:
    """(figures, margins) of the module for the rows ``tr`` of ``gait`` on step ``step`` [m]."""
    n = np.array(gait.ground.terrain(model.params, step).normal(0.0))  # the ground's normal
    figures = dict(landing_speed=0.0, landing_normal_speed=0.0, impact_loss=0.0)
    margins: dict[str, float] = {}
    for i, rows in enumerate(phase_rows):
        imp = gait.impact(i)
        if imp is None:
            continue
        X, dXm = tr.X[rows[-1]], tr.dX[rows[-1]]
        dXp = np.array(model.impact_map(imp.side, imp.mode, imp.other_mode)(X, dXm)[0]).ravel()
        figures["impact_loss"] += impact_loss(model, X, dXm, dXp)
        velocities = [point_velocity(model, imp.side, p, X, dXm) for p in imp.landing]
        speeds = [float(np.hypot(*v)) for v in velocities]
        figures["landing_speed"] = max(figures["landing_speed"], *speeds)
        figures["landing_normal_speed"] = max(figures["landing_normal_speed"], *(-float(n @ v) for v in velocities))
        bound = gait.constraints.landing_bound(gait.phases[i].contacts.flight)
        if bound is not None:
            margins["landing_speed"] = min(margins.get("landing_speed", np.inf), bound - max(speeds))
    figures["impact_loss_per_metre"] = figures["impact_loss"] / step
    return figures, margins
