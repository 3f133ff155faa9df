"""Kinematic initial guesses: the hip moves at the mean speed, the feet are placed on the
ground, and the legs follow by two-link inverse kinematics."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaits.builder import GaitBuilder, StepTask, force_sizes
from ocp.problem import Guess, PhaseGuess


@dataclass(frozen=True)
class GuessShape:
    """Knobs of a kinematic guess (the varied starts differ by these)."""

    label: str
    extension: float = 0.95  # stance-leg length at the step ends / full leg length
    lean: float = 0.0  # trunk angle q6 [rad]
    lift: float = 0.05  # swing ankle lift at mid-step [m]


STARTS = (GuessShape("straight", 0.97, 0.0, 0.05), GuessShape("crouched", 0.92, 0.05, 0.06),
          GuessShape("leaning", 0.95, 0.15, 0.04))


def leg_ik(hip: np.ndarray, ankle: np.ndarray, l_thigh: float, l_shin: float) -> tuple[np.ndarray, np.ndarray]:
    """Absolute (thigh, shin) angles [rad] putting the ankle at ``ankle``, knee forward.

    hip, ankle : arrays (n, 2) [m]; the reach is clipped to 0.999 of the leg length.
    """
    a = ankle - hip
    r = np.clip(np.hypot(a[:, 0], a[:, 1]), 1e-6, 0.999 * (l_thigh + l_shin))
    psi = np.arctan2(a[:, 0], -a[:, 1])
    alpha = np.arccos(np.clip((l_thigh**2 + r**2 - l_shin**2) / (2 * l_thigh * r), -1, 1))
    beta = np.arccos(np.clip((l_shin**2 + r**2 - l_thigh**2) / (2 * l_shin * r), -1, 1))
    return psi + alpha, psi - beta


def kinematic_guess(builder: GaitBuilder, task: StepTask, shape: GuessShape, n: int = 41) -> Guess:
    """A guess for every phase of the builder's gait, sampled at ``n`` points per phase."""
    p, gait = builder.model.params, builder.gait
    d, T = task.step, task.period
    leg = p.l1 + p.l2
    z_hip = p.hp + np.sqrt(max((shape.extension * leg) ** 2 - (d / 2) ** 2, (0.5 * leg) ** 2))
    # time shares of the phases in the guess
    shares = np.array([ph.time_share if ph.duration is None else np.mean(ph.duration) for ph in gait.phases])
    shares = shares / shares.sum()
    phases, t0 = [], 0.0
    for spec, share in zip(gait.phases, shares):
        s = np.linspace(0, 1, n)
        t = (t0 + share * s) * T  # time within the step
        frac = t / T
        hip = np.column_stack([-d / 2 + task.speed * t, np.full(n, z_hip)])
        ankle_L = np.tile([0.0, p.hp], (n, 1))
        if spec.contact_R == "flat":
            ankle_R = np.tile([-d, p.hp], (n, 1))
        else:  # swing from behind to the landing point, lifted in between
            swing = np.clip((frac - t0) / max(1 - t0, 1e-9), 0, 1)
            ankle_R = np.column_stack([-d + 2 * d * (3 * swing**2 - 2 * swing**3),
                                       p.hp + shape.lift * np.sin(np.pi * swing)])
        q2, q1 = leg_ik(hip, ankle_L, p.l2, p.l1)
        q3, q4 = leg_ik(hip, ankle_R, p.l2, p.l1)
        q = np.column_stack([np.zeros(n), q1, q2, q3, q4, np.zeros(n), np.full(n, shape.lean)])
        dt = share * T / (n - 1)
        v = np.gradient(q, dt, axis=0)
        a = np.gradient(v, dt, axis=0)
        nL, nR = force_sizes(spec)
        f = np.zeros((n, nL + nR))
        f[:, 1] = builder.weight / (2 if nR else 1)  # Fz under each foot on the ground
        if nR:
            f[:, nL + 1] = builder.weight / 2
        u = np.zeros((n, builder.nu))
        sel = list(builder.chart(spec).coords)  # q holds X[0:7]
        phases.append(PhaseGuess(s, dict(y=q[:, sel], v=v[:, sel], a=a[:, sel], u=u, f=f), share * T))
        t0 += share
    lambdas = []
    for tr in gait.transitions:
        if tr.kind == "impact":
            lam = np.zeros(6 if tr.other else 3)
            lam[1] = 0.1 * builder.weight * T
            lambdas.append(lam)
        else:
            lambdas.append(np.zeros(0))
    return Guess(phases, lambdas, label=shape.label)
