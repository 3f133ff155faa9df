"""Planar kinematics of the seven-body biped (CK and RK knees).

Conventions (see ``docs/model.md``): x forward, z up; all angles absolute and
counter-clockwise positive; ``Xe = [q0 … q6, xH, zH]``.  A leg segment at angle 0
points down along ``e(q) = (sin q, -cos q)``; the trunk at angle 0 points up.

The two legs are one function, :func:`leg_chain`, applied to
``(q2, q1, q0)`` for the left leg and to ``(q3, q4, q5)`` for the right one.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from models.params import RobotParams

KNEES = ("CK", "RK")
SIDES = ("L", "R")
#: Indices in Xe of (thigh, shin, foot) for each leg.
LEG_INDICES = {"L": (2, 1, 0), "R": (3, 4, 5)}
#: Left/right relabeling of Xe: (q0, q1, q2) <-> (q5, q4, q3); q6, xH, zH unchanged.
RELABEL = (5, 4, 3, 2, 1, 0, 6, 7, 8)
#: Names of the coordinates of Xe.
COORDINATES = ("q0", "q1", "q2", "q3", "q4", "q5", "q6", "xH", "zH")
#: Names of the joint angles θ and of the motor torques Γ acting on them.
JOINTS = ("ankle_L", "knee_L", "hip_L", "hip_R", "knee_R", "ankle_R")
#: Per joint kind, the indices in :data:`JOINTS` (and in θ) of its left and right joints.
PAIRED_JOINTS = {kind: tuple(JOINTS.index(f"{kind}_{side}") for side in SIDES) for kind in ("ankle", "knee", "hip")}
#: Sizes: coordinates of Xe (nq = 9) and motors (nu = 6).
NQ, NU = len(COORDINATES), len(JOINTS)
#: Index in Xe of the trunk angle q6, and the slice of the hip position (xH, zH) [m].
TRUNK = COORDINATES.index("q6")
HIP = slice(COORDINATES.index("xH"), COORDINATES.index("zH") + 1)


def e_down(q: ca.SX) -> ca.SX:
    """Unit vector of a leg segment at absolute angle ``q`` [rad]: (sin q, -cos q)."""
    return ca.vertcat(ca.sin(q), -ca.cos(q))


def e_up(q: ca.SX) -> ca.SX:
    """Unit vector of the trunk at absolute angle ``q`` [rad]: (-sin q, cos q)."""
    return ca.vertcat(-ca.sin(q), ca.cos(q))


def rotate(q: ca.SX, v: tuple) -> ca.SX:
    """R(q)·v for a vector ``v`` given in a frame rotated by ``q`` [rad]."""
    c, s = ca.cos(q), ca.sin(q)
    return ca.vertcat(c * v[0] - s * v[1], s * v[0] + c * v[1])


def bar_angle(p: RobotParams, q_thigh: ca.SX, q_shin: ca.SX) -> ca.SX:
    """Angle γ of the rolling-knee bar C2–C1: (r1·q_shin + r2·q_thigh)/(r1 + r2) [rad]."""
    return (p.r1 * q_shin + p.r2 * q_thigh) / (p.r1 + p.r2)


@dataclass(frozen=True)
class Leg:
    """Points [m] and COMs of one leg, with its segment angles [rad]."""

    q_thigh: ca.SX
    q_shin: ca.SX
    q_foot: ca.SX
    knee: ca.SX  # the revolute axis (CK) or the rolling contact point (RK)
    ankle: ca.SX
    heel: ca.SX
    toe: ca.SX
    com_thigh: ca.SX
    com_shin: ca.SX
    com_foot: ca.SX

    def sole_point(self, mode: str) -> ca.SX:
        """Ground contact point of a foot in ``mode`` (ankle for 'flat')."""
        return {"flat": self.ankle, "heel": self.heel, "toe": self.toe}[mode]


def leg_chain(p: RobotParams, knee: str, hip: ca.SX, q_thigh: ca.SX, q_shin: ca.SX,
              q_foot: ca.SX) -> Leg:
    """Forward kinematics of one leg from the hip down.

    CK: knee = hip + l2·e(q_thigh), ankle = knee + l1·e(q_shin), shin COM at s1 from the knee.

    RK: C2 = hip + (l2-r2)·e(q_thigh), C1 = C2 + (r1+r2)·e(γ), ankle = C1 + (l1-r1)·e(q_shin),
    knee contact = C2 + r2·e(γ), shin COM = C1 + (s1-r1)·e(q_shin).
    """
    if knee == "CK":
        knee_pt = hip + p.l2 * e_down(q_thigh)
        ankle = knee_pt + p.l1 * e_down(q_shin)
        com_shin = knee_pt + p.s1 * e_down(q_shin)
    elif knee == "RK":
        gamma = bar_angle(p, q_thigh, q_shin)
        c2 = hip + (p.l2 - p.r2) * e_down(q_thigh)
        c1 = c2 + (p.r1 + p.r2) * e_down(gamma)
        knee_pt = c2 + p.r2 * e_down(gamma)
        ankle = c1 + (p.l1 - p.r1) * e_down(q_shin)
        com_shin = c1 + (p.s1 - p.r1) * e_down(q_shin)
    else:
        raise ValueError(f"knee: must be one of {KNEES}, got {knee!r}")
    return Leg(
        q_thigh=q_thigh, q_shin=q_shin, q_foot=q_foot, knee=knee_pt, ankle=ankle,
        heel=ankle + rotate(q_foot, (-p.lp, -p.hp)),
        toe=ankle + rotate(q_foot, (p.Lp - p.lp, -p.hp)),
        com_thigh=hip + p.s2 * e_down(q_thigh),
        com_shin=com_shin,
        com_foot=ankle + rotate(q_foot, (p.sx, -p.sz)),
    )


def leg_offset(p: RobotParams, knee: str, q_thigh: ca.SX, q_shin: ca.SX) -> ca.SX:
    """ankle − hip [m] of a leg with segment angles (q_thigh, q_shin) [rad]."""
    return leg_chain(p, knee, ca.SX.zeros(2), q_thigh, q_shin, ca.SX(0)).ankle


#: Largest knee-to-knee distance of a closed double support, as a fraction of 2·l2.
REACH = 0.99


def knee_gap(p: RobotParams, ankle_front: ca.SX, ankle_rear: ca.SX, q_shin_front: ca.SX,
             q_shin_rear: ca.SX) -> ca.SX:
    """w = knee_f − knee_r [m] of CK legs (shin length l1) from their ankles and shin angles;
    the thighs can close the chain only while |w| < 2·l2."""
    return (ankle_front - p.l1 * e_down(q_shin_front)) - (ankle_rear - p.l1 * e_down(q_shin_rear))


def chain_closure(p: RobotParams, knee: str, ankle_front: ca.SX, ankle_rear: ca.SX,
                  q_shin_front: ca.SX, q_shin_rear: ca.SX, q_thigh_front: ca.SX,
                  q_thigh_rear: ca.SX) -> ca.SX:
    """Closure residual [m] of a double support: the gap between the hips that the two legs
    reach from their ankles,

        c = (ankle_f − o(q_tf, q_sf)) − (ankle_r − o(q_tr, q_sr)),   o = :func:`leg_offset`,

    zero when both legs meet at one hip."""
    return ankle_front - leg_offset(p, knee, q_thigh_front, q_shin_front) \
        - ankle_rear + leg_offset(p, knee, q_thigh_rear, q_shin_rear)


def closed_chain_thighs(p: RobotParams, knee: str, ankle_front: ca.SX, ankle_rear: ca.SX,
                        q_shin_front: ca.SX, q_shin_rear: ca.SX,
                        newton_steps: int = 4) -> tuple[ca.SX, ca.SX]:
    """Thigh angles [rad] that close a double support: both legs, from their ankles [m]
    and shin angles, meet at one hip, above the knees.

    The closure  ankle_f − o(q_tf, q_sf) = ankle_r − o(q_tr, q_sr),  o = :func:`leg_offset`,
    is two equations in the two thigh angles.  For CK, o = l2·e(q_t) + l1·e(q_s), so with
    w = (ankle_f − l1·e(q_sf)) − (ankle_r − l1·e(q_sr)) the knee-to-knee vector,
    l2·(e(q_tf) − e(q_tr)) = w and, since e(a) − e(b) = 2·sin((a−b)/2)·(cos, sin)((a+b)/2),

        (q_tf + q_tr)/2 = atan2(w_z, w_x),   q_tf − q_tr = 2·asin(|w| / (2·l2))

    exactly (the hip-above-the-knees branch).  For RK that is the start of ``newton_steps``
    Newton steps on the closure (the rolling knee moves the ankle by O(r·θ) from CK's;
    measured closure error after 1…4 steps over wide shin ranges: 3e-3, 3e-5, 5e-9, 2e-16 m),
    unrolled symbolically so that the result stays a smooth expression.  Its derivatives are
    best not taken through the steps: :mod:`gaits.charts` differentiates the thighs by the
    implicit-function theorem on :func:`chain_closure` instead.
    """
    w = knee_gap(p, ankle_front, ankle_rear, q_shin_front, q_shin_rear)
    mean = ca.atan2(w[1], w[0])
    # beyond reach (|w| > 2·l2, thighs in line) there is no hip: clamped so that an iterate
    # out there stays finite; callers keep |w| below REACH·2·l2 by a constraint
    half = ca.asin(ca.fmin(ca.norm_2(w) / (2 * p.l2), 1 - 1e-9))
    qf, qr = mean + half, mean - half
    if knee == "CK":
        return qf, qr
    q = ca.SX.sym("q", 2)
    closure = chain_closure(p, knee, ankle_front, ankle_rear, q_shin_front, q_shin_rear, q[0], q[1])
    newton = q - ca.solve(ca.jacobian(closure, q), closure)
    qq = ca.vertcat(qf, qr)
    for _ in range(newton_steps):
        qq = ca.substitute(newton, q, qq)
    return qq[0], qq[1]


def other_side(side: str) -> str:
    """The other foot: 'R' for 'L', 'L' for 'R'."""
    return "R" if side == "L" else "L"


def legs(p: RobotParams, knee: str, X: ca.SX) -> dict[str, Leg]:
    """Both legs of configuration ``X`` (9×1), keyed by side 'L' and 'R'."""
    hip = X[HIP]
    return {side: leg_chain(p, knee, hip, *(X[i] for i in LEG_INDICES[side])) for side in SIDES}


#: (a, b) of each joint angle θ_j = q_a − q_b, in :data:`JOINTS` order.
JOINT_PAIRS = ((1, 0), (2, 1), (6, 2), (6, 3), (3, 4), (4, 5))


def joint_angles(X):
    """θ = [q1-q0, q2-q1, q6-q2, q6-q3, q3-q4, q4-q5] [rad] (knee flexion θ2, θ5 ≥ 0), or the
    joint rates from Ẋ.

    ``X``: a CasADi column (9×1; an expression 6×1 is returned), or an array whose last axis
    is X ((9,) → (6,), rows (n, 9) → (n, 6)).
    """
    if isinstance(X, (ca.SX, ca.MX, ca.DM)):
        return ca.vertcat(*[X[a] - X[b] for a, b in JOINT_PAIRS])
    X = np.asarray(X, float)
    return np.stack([X[..., a] - X[..., b] for a, b in JOINT_PAIRS], axis=-1)


def knee_ratio(p: RobotParams):
    """r1/(r1 + r2) [-] of a rolling knee: the share of θ_knee = q_shin − q_thigh that its bar
    turns relative to the thigh (q_thigh − γ = r1/(r1+r2)·θ_knee), and so the ratio of the
    knee's joint torque to its motor's, τ = r1/(r1+r2)·Γ (a number, or an expression of
    symbolic radii)."""
    return p.r1 / (p.r1 + p.r2)


def actuated_angles(p: RobotParams, knee: str, X: ca.SX) -> ca.SX:
    """Angles the six motors turn [rad]; B = (∂/∂Xe)ᵀ of these.

    CK: the joint angles θ.  RK: the knee motors drive the bar relative to the thigh,
    q_thigh - γ = r1/(r1+r2)·θ_knee; the other joints are θ.
    """
    theta = joint_angles(X)
    if knee == "RK":
        ratio = knee_ratio(p)
        theta = ca.vertcat(theta[0], ratio * theta[1], theta[2], theta[3], ratio * theta[4], theta[5])
    return theta


def relabel_matrix() -> ca.DM:
    """Permutation P with P·Xe swapping the legs (P is its own inverse)."""
    P = ca.DM.zeros(NQ, NQ)
    for i, j in enumerate(RELABEL):
        P[i, j] = 1
    return P
