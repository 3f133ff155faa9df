"""Kinematic initial guesses: the hip moves at the mean speed, the feet are placed on the
ground, and the legs follow by two-link inverse kinematics."""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from gaits.builder import GaitBuilder, StepTask
from gaits.seedfit import fitted_forces, fitted_rows
from gaits.trajectory import distinct_instants
from models import BipedModel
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


def weight_shares(builder: GaitBuilder, spec, n: int) -> np.ndarray:
    """Contact forces (n rows) that share the weight M·g [N] equally as the normal force of
    each foot on the ground, the rest zero (laid out as the phase's force vector)."""
    cs = spec.contacts
    f = np.zeros((n, sum(cs.force_sizes)))
    for col in (1, cs.force_sizes[0] + 1)[:len(cs.grounded)]:  # Fz of each foot on the ground
        f[:, col] = builder.weight / len(cs.grounded)
    return f


def kinematic_guess(builder: GaitBuilder, task: StepTask, shape: GuessShape, n: int = 41) -> Guess:
    """A guess for every phase of the builder's gait, sampled at ``n`` points per phase."""
    p, gait = builder.design.base, builder.gait
    d, T = task.step, task.period
    leg = p.l1 + p.l2
    z_hip = p.hp + np.sqrt(max((shape.extension * leg) ** 2 - (d / 2) ** 2, (0.5 * leg) ** 2))
    # time shares of the phases in the guess
    shares = np.array([ph.time_share if ph.duration is None else np.mean(ph.duration) for ph in gait.phases])
    shares = shares / shares.sum()
    starts = np.r_[0.0, np.cumsum(shares)[:-1]]
    phases = []
    for k, (spec, share, t0) in enumerate(zip(gait.phases, shares, starts)):
        s = np.linspace(0, 1, n)
        t = (t0 + share * s) * T  # time within the step
        hip = np.column_stack([-d / 2 + task.speed * t, np.full(n, z_hip)])
        ankle_L = np.tile([0.0, p.hp], (n, 1))
        if spec.contact_L == "none":  # after a take-off: rising in place, up to the lift at the step's end
            take_off = starts[gait.swing_phases(k, "L")[0]]
            ankle_L[:, 1] += shape.lift * np.clip((t / T - take_off) / max(1 - take_off, 1e-9), 0, 1)
        if spec.contact_R != "none":  # the rear foot, on the ground behind
            ankle_R = np.tile([-d, p.hp], (n, 1))
        else:  # swing from behind to the landing point, lifted in between
            lift_off = starts[gait.swing_phases(k, "R")[0]]
            swing = np.clip((t / T - lift_off) / max(1 - lift_off, 1e-9), 0, 1)
            ankle_R = np.column_stack([-d + 2 * d * (3 * swing**2 - 2 * swing**3),
                                       p.hp + shape.lift * np.sin(np.pi * swing)])
        q2, q1 = leg_ik(hip, ankle_L, p.l2, p.l1)
        q3, q4 = leg_ik(hip, ankle_R, p.l2, p.l1)
        X = np.column_stack([np.zeros(n), q1, q2, q3, q4, np.zeros(n), np.full(n, shape.lean), hip])
        dt = share * T / (n - 1)
        v = np.gradient(X, dt, axis=0)
        a = np.gradient(v, dt, axis=0)
        f = weight_shares(builder, spec, n)
        u = np.zeros((n, builder.nu))
        sel = list(builder.chart(spec).coords)
        phases.append(PhaseGuess(s, dict(y=X[:, sel], v=v[:, sel], a=a[:, sel], u=u, f=f), share * T))
    lambdas = []
    for i in range(len(gait.phases)):
        imp = gait.impact(i)
        lam = np.zeros(sum(imp.after.force_sizes) if imp else 0)
        if imp and imp.closing:
            lam[lam.size - 2] = 0.1 * builder.weight * T  # the landing (right) foot's normal impulse
        lambdas.append(lam)
    return Guess(phases, lambdas, label=shape.label)


def seed_durations(gait) -> list[float]:
    """Phase durations as fractions of the step for a seed: each at the same relative place
    w within its bounds, lo + w·(hi − lo), with w such that they add up to 1 (fixed phases
    at their share)."""
    lo = np.array([p.duration[0] if p.duration else p.time_share for p in gait.phases])
    hi = np.array([p.duration[1] if p.duration else p.time_share for p in gait.phases])
    w = np.clip((1 - lo.sum()) / max(hi.sum() - lo.sum(), 1e-12), 0, 1)
    d = lo + w * (hi - lo)
    return list(d / d.sum())


def phase_guess(spec, s: np.ndarray, rows: Mapping[str, np.ndarray], forces: np.ndarray,
                duration: float, nu: int | None = None) -> PhaseGuess:
    """The start of phase ``spec`` from rows at its normalized times ``s`` ∈ [0, 1]: its chart's
    coordinates y = X[:, coords], ẏ = Ẋ[:, coords], ÿ = Ẍ[:, coords] from ``rows`` X, dX, ddX
    (n, 9) [rad, m and rates], the controls u = G [N·m] (widened with zeros to ``nu``
    columns when given), the stacked ``forces`` (n, nf) [N, N·m] and the ``duration`` [s]."""
    sel = list(spec.contacts.coordinates)
    u = np.asarray(rows["G"])
    if nu is not None and u.shape[1] < nu:
        u = np.hstack([u, np.zeros((u.shape[0], nu - u.shape[1]))])
    return PhaseGuess(np.asarray(s), dict(y=rows["X"][:, sel], v=rows["dX"][:, sel], a=rows["ddX"][:, sel],
                                          u=u, f=np.asarray(forces)), float(duration))


def guess_from_rows(builder: GaitBuilder, rows: dict, durations: list[float], label: str,
                    n: int = 41, task: StepTask | None = None, model: BipedModel | None = None) -> Guess:
    """A start for the builder's gait from another gait's rows of the same step (a homotopy
    seed: say the ss optimum, for a gait that splits its stance into heel, flat and toe).

    ``rows`` holds t, X, dX, ddX, G (as :func:`gaits.solve.trajectory`); ``durations`` [s]
    are the phases' durations, which cut the rows' time span in order.  Each phase takes
    its own coordinates of the interpolated X, Ẋ, Ẍ, its torques, and each foot on the
    ground carries its share of the weight; impulses start at zero.  With the ``task`` (and
    ``model``, the numeric robot of the rows; by default the builder's), each phase is fitted
    to its contacts and dynamics (:func:`fitted_phase`); without, a contact the rows do not
    hold holds only approximately, which the solve then corrects.
    """
    t = rows["t"] - rows["t"][0]
    keep = distinct_instants(t)
    t = t[keep]
    starts = np.r_[0.0, np.cumsum(durations)[:-1]] * t[-1] / sum(durations)
    scale = t[-1] / sum(durations)
    phases = []
    for spec, t0, dur in zip(builder.gait.phases, starts, durations):
        s = np.linspace(0, 1, n)
        tt = t0 + s * dur * scale
        at = {k: np.column_stack([np.interp(tt, t, rows[k][keep][:, j]) for j in range(rows[k].shape[1])])
              for k in ("X", "dX", "ddX", "G")}
        pg = phase_guess(spec, s, at, weight_shares(builder, spec, n), dur * scale, builder.nu)
        if task is not None:
            pg = fitted_phase(builder, spec, task, pg, tt, at["X"], model or builder.model)
        phases.append(pg)
    lambdas = [np.zeros(sum(imp.after.force_sizes) if imp else 0)
               for imp in (builder.gait.impact(i) for i in range(len(builder.gait.phases)))]
    return Guess(phases, lambdas, label=label)


def fitted_phase(builder: GaitBuilder, spec, task: StepTask, pg: PhaseGuess, t: np.ndarray,
                 X_seed: np.ndarray, model: BipedModel) -> PhaseGuess:
    """Phase guess ``pg`` cut from seed rows ``X_seed`` (n, 9) at times ``t`` [s], fitted:
    its coordinates and rates projected onto its contacts where it holds one the rows do
    not (:func:`gaits.seedfit.fitted_rows`), then its contact forces fitted to its dynamics
    with the rows' torques (:func:`gaits.seedfit.fitted_forces`, in every phase: the weight
    shares balance no row).

    Measured (benchmarks/heel_toe_seed.py, heel-toe from ss, 0.75 m/s, 40 intervals, motor
    torque; docs/performance.md): Ipopt iterations from the plain cut CK 567, RK 371; this
    fit CK 239, RK 385 (joint torque: RK 381 → 308), every one at the same optimum.  Tried on
    the way: the projection alone, CK 190 but RK 736; the forces fitted in the projected
    phase only, RK 794; the projection's offset of the rear leg carried into the next phase
    (fading out linearly), RK 617."""
    inputs = builder.numeric_inputs(task)
    fit = fitted_rows(model, builder.chart(spec), inputs, t, X_seed) or {}
    values = dict(pg.values, **fit)
    values["f"] = fitted_forces(builder.phase(spec, 1)[0].dynamics, values, inputs)
    return PhaseGuess(pg.s, values, pg.duration)
