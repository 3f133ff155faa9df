"""The report's explicit terms, with their signs restored, as independent oracles.

The technical report behind ``models`` prints D, H, Q, B and the contact Jacobians in
explicit form, but its text lost every minus sign (leading ones included).  Each
function below transcribes the report's expressions term by term, in the report's
own grouping, with the signs restored from the conventions of ``docs/model.md``
(e(q) = (sin q, -cos q) for leg segments, trunk up (-sin q6, cos q6), foot frame
R(q_foot), θ = [q1-q0, q2-q1, q6-q2, q6-q3, q3-q4, q4-q5]).  The signs were decided
by a hand/sympy derivation from those conventions, not from the model; the tests
then check the model against these oracles at random states and parameters.

Notation: ``a1 = m0·l1 + m1·s1``, ``a2 = (m0+m1)·l2 + m2·s2``; for RK
``l1' = l1-r1``, ``l2' = l2-r2``, ``b1 = m0·l1' + m1·(s1-r1)``,
γ1 = (r1 q1 + r2 q2)/(r1+r2), γ2 = (r2 q3 + r1 q4)/(r1+r2), and the report's
α1 = γ1-q0, α2 = γ1-q2, α3 = q1-γ1, α4 = q4-γ2, α5 = γ2-q3, α6 = γ2-q5.
"""
from __future__ import annotations

import numpy as np
import pytest

from models import BipedModel, RobotParams

SEEDS = (0, 1, 2, 3, 4)
RTOL = 1e-9
MODES = ("flat", "heel", "toe")


# ----------------------------------------------------------------- helpers
def _unpack(X, p):
    """Angles q0..q6, joint angles θ1..θ6 (1-based, index 0 unused) and the parameters."""
    q = np.asarray(X, float)[:7]
    th = (None, q[1] - q[0], q[2] - q[1], q[6] - q[2], q[6] - q[3], q[3] - q[4], q[4] - q[5])
    return q, th, p.as_dict()


def _rk_angles(q, v):
    """γ1, γ2 and α1..α6 (1-based, index 0 unused) of the rolling knees."""
    r1, r2 = v["r1"], v["r2"]
    g1 = (r1 * q[1] + r2 * q[2]) / (r1 + r2)
    g2 = (r2 * q[3] + r1 * q[4]) / (r1 + r2)
    return g1, g2, (None, g1 - q[0], g1 - q[2], q[1] - g1, q[4] - g2, g2 - q[3], g2 - q[5])


def _symmetric(entries):
    """9×9 symmetric matrix from {(i, j): value} with the report's 1-based indices."""
    D = np.zeros((9, 9))
    for (i, j), val in entries.items():
        D[i - 1, j - 1] = D[j - 1, i - 1] = val
    return D


# ------------------------------------------------------------------ CK oracles
def report_D_CK(X, p):
    """Inertia matrix D of the CK robot, every nonzero Dij of the report (9×9)."""
    q, th, v = _unpack(X, p)
    m0, m1, m2, m3, I0, I1, I2, I3 = (v[k] for k in ("m0", "m1", "m2", "m3", "I0", "I1", "I2", "I3"))
    l1, l2, s1, s2, s3, sx, sz = (v[k] for k in ("l1", "l2", "s1", "s2", "s3", "sx", "sz"))
    s, c = np.sin, np.cos
    a1, a2 = m0 * l1 + m1 * s1, m0 * l2 + m1 * l2 + m2 * s2
    return _symmetric({
        (1, 1): sz**2 * m0 + sx**2 * m0 + I0, (6, 6): sz**2 * m0 + sx**2 * m0 + I0,
        # erratum: the report prints D12 with opposite signs; both are + (mirror of D56)
        (1, 2): m0 * l1 * (sx * s(th[1]) + sz * c(th[1])),
        (1, 3): -m0 * l2 * (sx * s(q[0] - q[2]) - sz * c(q[0] - q[2])),
        (2, 2): I1 + m0 * l1**2 + m1 * s1**2, (5, 5): I1 + m0 * l1**2 + m1 * s1**2,
        (2, 3): l2 * c(-th[2]) * a1,
        (3, 3): m0 * l2**2 + I2 + m1 * l2**2 + m2 * s2**2,
        (4, 4): m0 * l2**2 + I2 + m1 * l2**2 + m2 * s2**2,
        (4, 5): l2 * c(th[5]) * a1,
        # erratum: the report's argument q3-q0 is q3-q5
        (4, 6): m0 * l2 * (c(q[3] - q[5]) * sz + sx * s(q[3] - q[5])),
        (5, 6): m0 * l1 * (sx * s(th[6]) + sz * c(th[6])),
        (1, 8): -m0 * (sx * s(q[0]) - sz * c(q[0])),
        (1, 9): m0 * (sz * s(q[0]) + sx * c(q[0])),
        (2, 8): a1 * c(q[1]), (2, 9): a1 * s(q[1]),
        (3, 8): a2 * c(q[2]), (3, 9): a2 * s(q[2]),
        (4, 8): a2 * c(q[3]), (4, 9): a2 * s(q[3]),
        (5, 8): a1 * c(q[4]), (5, 9): a1 * s(q[4]),
        (6, 8): -m0 * (-c(q[5]) * sz + sx * s(q[5])),
        (6, 9): m0 * (sx * c(q[5]) + sz * s(q[5])),
        (7, 7): I3 + m3 * s3**2,
        (7, 8): -m3 * s3 * c(q[6]),
        (7, 9): -m3 * s3 * s(q[6]),
        (8, 8): 2 * m0 + 2 * m1 + 2 * m2 + m3, (9, 9): 2 * m0 + 2 * m1 + 2 * m2 + m3,
    })


def report_H_CK(X, dX, p):
    """H = C(X, dX)·dX of the CK robot (9,): H1..H9 of the report.

    For absolute-angle chains H holds squared velocities only, so the printed
    H1..H6 are complete; H8, H9 are written with the D entries of :func:`report_D_CK`.
    """
    q, th, v = _unpack(X, p)
    m0, m1, l1, l2, s1, sx, sz = (v[k] for k in ("m0", "m1", "l1", "l2", "s1", "sx", "sz"))
    dq2 = np.asarray(dX, float)[:7] ** 2
    s, c = np.sin, np.cos
    a1 = m0 * l1 + m1 * s1
    D = report_D_CK(X, p)
    H = np.zeros(9)
    H[0] = (m0 * l1 * (sx * c(th[1]) - sz * s(th[1])) * dq2[1]
            + m0 * l2 * (sx * c(q[2] - q[0]) - sz * s(q[2] - q[0])) * dq2[2])
    # The report prints "+ (m1s1+m0l1) l2 sin(θ2) q̇2²"; the derivation (and the mirror
    # term of H5) gives -, i.e. sin(-θ2) = sin(q1-q2).
    H[1] = (-m0 * l1 * (sx * c(th[1]) - sz * s(th[1])) * dq2[0]
            - (m1 * s1 + m0 * l1) * l2 * s(th[2]) * dq2[2])
    H[2] = (-m0 * l2 * (sx * c(q[0] - q[2]) + sz * s(q[0] - q[2])) * dq2[0]
            + a1 * l2 * s(th[2]) * dq2[1])
    H[3] = (-m0 * l2 * (sx * c(q[3] - q[5]) - sz * s(q[3] - q[5])) * dq2[5]
            + a1 * l2 * s(th[5]) * dq2[4])
    H[4] = (-m0 * l1 * (sx * c(th[6]) - sz * s(th[6])) * dq2[5]
            - a1 * l2 * s(th[5]) * dq2[3])
    H[5] = (m0 * l2 * (sx * c(q[5] - q[3]) + sz * s(q[5] - q[3])) * dq2[3]
            + m0 * l1 * (sx * c(th[6]) - sz * s(th[6])) * dq2[4])
    H[6] = 0.0
    H[7] = -sum(D[i, 8] * dq2[i] for i in range(7))  # H8 = -D19 q̇0² - ... - D79 q̇6²
    H[8] = sum(D[i, 7] * dq2[i] for i in range(7))   # H9 = +D18 q̇0² + ... + D78 q̇6²
    return H


def report_Q_CK(X, p):
    """Gravity vector Q of the CK robot (9,): Q1..Q9 of the report."""
    q, _, v = _unpack(X, p)
    m0, m1, m2, m3, l1, l2, s1, s2, s3, sx, sz, g = (
        v[k] for k in ("m0", "m1", "m2", "m3", "l1", "l2", "s1", "s2", "s3", "sx", "sz", "g"))
    s, c = np.sin, np.cos
    return np.array([
        m0 * g * (sz * s(q[0]) + sx * c(q[0])),
        (m0 * l1 + m1 * s1) * g * s(q[1]),
        (m0 * l2 + m1 * l2 + m2 * s2) * g * s(q[2]),
        (m0 * l2 + m1 * l2 + m2 * s2) * g * s(q[3]),
        g * s(q[4]) * (m0 * l1 + m1 * s1),
        m0 * g * (sx * c(q[5]) + sz * s(q[5])),
        -m3 * s3 * g * s(q[6]),  # the trunk points up: raising q6 lowers its COM
        0.0,
        (2 * m0 + 2 * m1 + 2 * m2 + m3) * g,
    ])


def report_B(knee, p):
    """The report's control matrix B (9×6), transcribed term by term with signs restored.

    The report prints Bᵀ (rows Γ1…Γ6, columns q0…q6, xH, zH) with every minus sign lost and
    the column positions scrambled by the extraction; per ``docs/model.md`` each row is the
    gradient of its joint angle θ = [q1−q0, q2−q1, q6−q2, q6−q3, q3−q4, q4−q5], and for RK the
    knee rows carry the printed factor k = r1/(r1+r2).  Written out here as literal entries
    (not built from the code's convention), so a wrong column, sign or ratio in the model
    shows up as a mismatch.
    """
    k = 1.0
    if knee == "RK":
        v = p.as_dict()
        k = v["r1"] / (v["r1"] + v["r2"])  # printed in the report's RK knee rows
    #                q0   q1   q2   q3   q4   q5   q6  xH  zH
    Bt = np.array([[-1,   1,   0,   0,   0,   0,   0,  0,  0],   # Γ1 left ankle
                   [0,   -k,   k,   0,   0,   0,   0,  0,  0],   # Γ2 left knee
                   [0,    0,  -1,   0,   0,   0,   1,  0,  0],   # Γ3 left hip
                   [0,    0,   0,  -1,   0,   0,   1,  0,  0],   # Γ4 right hip
                   [0,    0,   0,   k,  -k,   0,   0,  0,  0],   # Γ5 right knee
                   [0,    0,   0,   0,   1,  -1,   0,  0,  0]],  # Γ6 right ankle
                  dtype=float)
    return Bt.T


def report_Ac(knee, side, mode, X, p):
    """Contact Jacobian AcL (side 'L') or AcR ('R') of the report, 3×9 flat or 2×9.

    Leg columns: CK l1·(cos, sin)(q_shin), l2·(cos, sin)(q_thigh); RK
    r1·(cos, sin)γ + l1'·(cos, sin)(q_shin) and r2·(cos, sin)γ + l2'·(cos, sin)(q_thigh).
    Foot column: heel (hp cos + lp sin, hp sin - lp cos), toe (hp cos - lp1 sin,
    hp sin + lp1 cos) of q_foot, zero for the flat foot.  The report prints no flat
    AcR; it is the mirror of the flat AcL.  (The report labels all four AcR blocks
    "CK"; the last two, with γ2, are the RK ones.)
    """
    q, _, v = _unpack(X, p)
    s, c = np.sin, np.cos
    foot, shin, thigh = (0, 1, 2) if side == "L" else (5, 4, 3)
    A = np.zeros((3 if mode == "flat" else 2, 9))
    A[0, 7] = A[1, 8] = 1.0
    if knee == "CK":
        cols = {shin: v["l1"] * np.array([c(q[shin]), s(q[shin])]),
                thigh: v["l2"] * np.array([c(q[thigh]), s(q[thigh])])}
    else:
        g1, g2, _ = _rk_angles(q, v)
        gam = g1 if side == "L" else g2
        lp1_, lp2_ = v["l1"] - v["r1"], v["l2"] - v["r2"]
        cols = {shin: v["r1"] * np.array([c(gam), s(gam)]) + lp1_ * np.array([c(q[shin]), s(q[shin])]),
                thigh: v["r2"] * np.array([c(gam), s(gam)]) + lp2_ * np.array([c(q[thigh]), s(q[thigh])])}
    for j, col in cols.items():
        A[:2, j] = col
    hp, lp, lp1, qf = v["hp"], v["lp"], v["Lp"] - v["lp"], q[foot]
    if mode == "flat":
        A[2, foot] = 1.0
    elif mode == "heel":
        A[:2, foot] = (hp * c(qf) + lp * s(qf), hp * s(qf) - lp * c(qf))
    else:
        A[:2, foot] = (hp * c(qf) - lp1 * s(qf), hp * s(qf) + lp1 * c(qf))
    return A


# ------------------------------------------------------------------ RK oracles
def report_D_RK(X, p):
    """Inertia matrix D of the RK robot: the report's DijRK = Dij + rolling-knee terms."""
    q, th, v = _unpack(X, p)
    m0, m1, l1, l2, s1, sx, sz, r1, r2 = (
        v[k] for k in ("m0", "m1", "l1", "l2", "s1", "sx", "sz", "r1", "r2"))
    g1, g2, al = _rk_angles(q, v)
    s, c = np.sin, np.cos
    l1p, l2p = l1 - r1, l2 - r2
    D = report_D_CK(X, p)  # D11, D66, D18, D19, D68, D69, D7j, D88, D99 are unchanged
    add = {
        (1, 2): m0 * r1 * (sz * (c(al[1]) - c(th[1])) + sx * (s(al[1]) - s(th[1]))),
        (1, 3): m0 * r2 * (sz * (c(al[1]) - c(q[2] - q[0])) + sx * (s(al[1]) - s(q[2] - q[0]))),
        (2, 2): 2 * r1 * ((m1 * (r1 - s1) - m0 * l1p) + (m1 * (s1 - r1) + m0 * l1p) * c(al[3])),
        # erratum: the report's m0(l1+s1)r2 in the cos(q1-q2) term is (m0·l1 + m1·s1)·r2
        (2, 3): ((m1 * l2p + m0 * l2p) * r1 * c(al[2]) + (m0 * l1p + m1 * (s1 - r1)) * r2 * c(al[3])
                 - ((m1 + m0) * r1 * l2p + (m0 * l1 + m1 * s1) * r2) * c(q[1] - q[2])
                 + (m1 + m0) * r1 * r2),
        # erratum (D33RK, D44RK): the last term is (m0+m1)·l2', not l2'
        (3, 3): 2 * r2 * ((m1 + m0) * l2p * c(al[2]) - (m1 + m0) * l2p),
        (4, 4): 2 * r2 * ((m1 + m0) * l2p * c(al[5]) - (m1 + m0) * l2p),
        (4, 5): ((m1 * r2 * (s1 - r1) + m0 * r2 * l1p) * c(al[4]) + (m0 + m1) * l2p * r1 * c(al[5])
                 - (m0 * (l2 * r1 + l1p * r2) + m1 * (r2 * s1 + l2p * r1)) * c(q[4] - q[3])
                 + (m1 + m0) * r1 * r2),
        # D46RK builds on the corrected D64 (argument q3-q5)
        (4, 6): -m0 * r2 * (sz * (c(q[3] - q[5]) - c(al[6])) + sx * (s(q[3] - q[5]) - s(al[6]))),
        (5, 5): 2 * r1 * ((m1 * (r1 - s1) - m0 * l1p) + (m1 * (s1 - r1) + m0 * l1p) * c(al[4])),
        (5, 6): m0 * r1 * (sx * (s(al[6]) - s(th[6])) + sz * (c(al[6]) - c(th[6]))),
        (2, 8): -r1 * (m0 * (c(q[1]) - c(g1)) + m1 * (c(q[1]) - c(g1))),
        (2, 9): r1 * (m1 * (s(g1) - s(q[1])) + m0 * (s(g1) - s(q[1]))),
        (3, 8): r2 * (m1 * (c(g1) - c(q[2])) + m0 * (c(g1) - c(q[2]))),
        (3, 9): -r2 * (m1 * (s(q[2]) - s(g1)) + m0 * (s(q[2]) - s(g1))),
        (4, 8): -r2 * (m0 * (c(q[3]) - c(g2)) + m1 * (c(q[3]) - c(g2))),
        (4, 9): -r2 * (m1 * (s(q[3]) - s(g2)) + m0 * (s(q[3]) - s(g2))),
        (5, 8): r1 * (m0 * (c(g2) - c(q[4])) + m1 * (c(g2) - c(q[4]))),
        (5, 9): r1 * (m0 * (s(g2) - s(q[4])) + m1 * (s(g2) - s(q[4]))),
    }
    return D + _symmetric(add)


def report_Q_RK(X, p):
    """Gravity vector Q of the RK robot (9,): the report's RK Q1..Q9."""
    q, _, v = _unpack(X, p)
    m0, m1, r1, r2, g = (v[k] for k in ("m0", "m1", "r1", "r2", "g"))
    g1, g2, _ = _rk_angles(q, v)
    s = np.sin
    Q = report_Q_CK(X, p)  # Q1, Q6, Q7, Q8, Q9 and the first term of Q2..Q5
    Q[1] -= (m1 + m0) * r1 * g * (s(q[1]) - s(g1))
    Q[2] -= (m1 + m0) * r2 * g * (s(q[2]) - s(g1))
    Q[3] -= (m1 + m0) * r2 * g * (s(q[3]) - s(g2))
    Q[4] -= (m1 + m0) * r1 * g * (s(q[4]) - s(g2))
    return Q


def report_H_RK(X, dX, p):
    """H = C(X, dX)·dX of the RK robot (9,), from the report's H1RK..H9RK.

    The report's RK H block is partly mislabelled and partly wrong, so rows are
    mapped as follows (checked against a hand/sympy derivation from the conventions):

    - row q0: H1RK; rows q2, q3: H4RK, H5RK; rows xH, zH: H8RK, H9RK; row q6: 0.
    - row q5 (right foot): the report's "H2RK" is this row (a mirror of H1RK).
      Its "H6RK = H6 + ..." is the same row again, with α5 misprinted for α6;
      see :func:`report_H6RK_right_foot`.
    - row q1 (left shin): H3RK, without its term m1·l2'·r1·q̇2²·sin θ2, which the
      derivation does not have (the q̇2² sin θ2 part is fully in b1·(-l2' q̇2² sin θ2)).
    - row q4 (right shin): not printed; the mirror (q0,q1,q2)→(q5,q4,q3) of row q1.

    The velocity groups are the report's (the q̇1·q̇2 cross terms hide in γ̇ and α̇):
    r2·(q̇2² - (r2/r1+1)·α̇2²) = (r1+r2)·γ̇1² - r1·q̇1², read from the garbled
    "r2(q̇2² (r2/r1 + 1) α̇2²)", and r1·((r1/r2+1)·α̇3² - q̇1²) = r2·q̇2² - (r1+r2)·γ̇1².
    """
    q, th, v = _unpack(X, p)
    m0, m1, m2, m3, l1, l2, s1, s2, s3, sx, sz, r1, r2 = (
        v[k] for k in ("m0", "m1", "m2", "m3", "l1", "l2", "s1", "s2", "s3", "sx", "sz", "r1", "r2"))
    dq = np.asarray(dX, float)[:7]
    dq2 = dq**2
    g1, g2, al = _rk_angles(q, v)
    dg1, dg2 = (r1 * dq[1] + r2 * dq[2]) / (r1 + r2), (r2 * dq[3] + r1 * dq[4]) / (r1 + r2)
    da = (None, None, r1 * (dq[1] - dq[2]) / (r1 + r2), r2 * (dq[1] - dq[2]) / (r1 + r2),
          r2 * (dq[4] - dq[3]) / (r1 + r2), r1 * (dq[4] - dq[3]) / (r1 + r2))
    s, c = np.sin, np.cos
    l1p, l2p, R = l1 - r1, l2 - r2, r1 + r2
    b1, b2 = m0 * l1p + m1 * (s1 - r1), (m0 + m1) * l2p + m2 * s2
    H = np.zeros(9)
    H[0] = (m0 * sx * (dq2[1] * l1p * c(th[1]) + dq2[2] * l2p * c(q[0] - q[2]) + dg1**2 * R * c(q[0] - g1))
            + m0 * sz * (dq2[2] * l2p * s(q[0] - q[2]) - dq2[1] * l1p * s(th[1])
                         + dg1**2 * R * s(q[0] - g1)))
    H[1] = (b1 * (r2 * (dq2[2] - (r2 / r1 + 1) * da[2]**2) * s(al[3]) - l2p * dq2[2] * s(th[2]))
            + m0 * r1 * dq2[0] * (sz * s(g1 - q[0]) - sx * c(g1 - q[0]))
            - m0 * l1p * dq2[0] * (sx * c(th[1]) - sz * s(th[1]))
            # the report's "+ m1 l2' r1 q̇2² (sin α2 + sin θ2)": its sin θ2 part is spurious
            + m0 * l2p * r1 * dq2[2] * s(al[2]) + m1 * l2p * r1 * dq2[2] * s(al[2]))
    H[2] = (b1 * (l2p * s(th[2]) - r2 * s(al[3])) * dq2[1]
            + (m0 + m1) * l2p * r1 * s(al[2]) * ((r1 / r2 + 1) * da[3]**2 - dq2[1])
            + m0 * dq2[0] * (r2 * (sz * s(g1 - q[0]) - sx * c(g1 - q[0]))
                             - l2p * (sz * s(q[0] - q[2]) + sx * c(q[0] - q[2]))))
    H[3] = (b1 * (l2p * s(th[5]) - r2 * s(al[4])) * dq2[4]
            + (m0 + m1) * r1 * l2p * s(al[5]) * ((r1 / r2 + 1) * da[4]**2 - dq2[4])
            - m0 * dq2[5] * (l2p * (sx * c(q[5] - q[3]) + sz * s(q[5] - q[3]))
                             + r2 * (sx * c(q[5] - g2) + sz * s(q[5] - g2))))
    # mirror of H[1] (not printed in the report)
    H[4] = (b1 * (r2 * (dq2[3] - (r2 / r1 + 1) * da[5]**2) * s(al[4]) - l2p * dq2[3] * s(th[5]))
            + m0 * r1 * dq2[5] * (sz * s(g2 - q[5]) - sx * c(g2 - q[5]))
            - m0 * l1p * dq2[5] * (sx * c(th[6]) - sz * s(th[6]))
            + (m0 + m1) * l2p * r1 * dq2[3] * s(al[5]))
    # the report's "H2RK"
    H[5] = (m0 * sx * (l2p * dq2[3] * c(q[5] - q[3]) + l1p * dq2[4] * c(th[6]) + R * dg2**2 * c(q[5] - g2))
            + m0 * sz * (R * dg2**2 * s(q[5] - g2) + l2p * dq2[3] * s(q[5] - q[3])
                         - l1p * dq2[4] * s(th[6])))
    H[6] = 0.0
    H[7] = (-m0 * (sx * c(q[0]) + sz * s(q[0])) * dq2[0] - m0 * (sx * c(q[5]) + sz * s(q[5])) * dq2[5]
            + m3 * s3 * dq2[6] * s(q[6])
            - b1 * (dq2[1] * s(q[1]) + dq2[4] * s(q[4])) - b2 * (dq2[2] * s(q[2]) + dq2[3] * s(q[3]))
            - (m0 + m1) * R * (dg1**2 * s(g1) + dg2**2 * s(g2)))
    H[8] = (m0 * (sz * c(q[0]) - sx * s(q[0])) * dq2[0] + m0 * (sz * c(q[5]) - sx * s(q[5])) * dq2[5]
            - m3 * s3 * dq2[6] * c(q[6])
            + b1 * (dq2[1] * c(q[1]) + dq2[4] * c(q[4])) + b2 * (dq2[2] * c(q[2]) + dq2[3] * c(q[3]))
            + (m0 + m1) * R * (dg1**2 * c(g1) + dg2**2 * c(g2)))
    return H


def report_H6RK_right_foot(X, dX, p):
    """The report's "H6RK = H6 + ..." (right-foot row), with α5 read as α6 = γ2 - q5."""
    q, th, v = _unpack(X, p)
    m0, sx, sz, r1, r2 = (v[k] for k in ("m0", "sx", "sz", "r1", "r2"))
    dq = np.asarray(dX, float)[:7]
    _, _, al = _rk_angles(q, v)
    s, c = np.sin, np.cos
    w2 = (r2 * dq[3] + r1 * dq[4]) ** 2 / (r1 + r2)
    return (report_H_CK(X, dX, p)[5]
            + m0 * sx * (w2 * c(al[6]) - dq[3]**2 * r2 * c(q[3] - q[5]) - dq[4]**2 * r1 * c(th[6]))
            + m0 * sz * (dq[3]**2 * r2 * s(q[3] - q[5]) + dq[4]**2 * r1 * s(th[6]) - w2 * s(al[6])))


# ------------------------------------------------------------------- fixtures
def random_params(seed):
    """RobotParams.default() with each field scaled by a factor in [0.7, 1.3].

    Redrawn until s1 < l1, s2 < l2, lp < Lp, r1 < l1 and r2 < l2 (l3 stays drawing-only).
    """
    rng = np.random.default_rng(1000 + seed)
    base = RobotParams.default().as_dict()
    names = [n for n in RobotParams.field_names() if n != "l3"]
    while True:
        v = {n: base[n] * rng.uniform(0.7, 1.3) for n in names}
        if all(v[a] < v[b] for a, b in (("s1", "l1"), ("s2", "l2"), ("lp", "Lp"), ("r1", "l1"), ("r2", "l2"))):
            return RobotParams.default().replace(**v)


def random_state(seed):
    """Random X (angles in [-π, π], hip anywhere) and dX."""
    rng = np.random.default_rng(2000 + seed)
    X = np.concatenate([rng.uniform(-np.pi, np.pi, 7), rng.uniform(-2.0, 2.0, 2)])
    return X, rng.normal(0.0, 3.0, 9)


_MODELS: dict = {}


def built_model(knee, seed):
    """BipedModel for ``knee`` with :func:`random_params` (cached per seed)."""
    if (knee, seed) not in _MODELS:
        _MODELS[knee, seed] = BipedModel(knee, random_params(seed))
    return _MODELS[knee, seed]


def assert_close(actual, expected, what):
    """rtol 1e-9 with an atol of 1e-9 times the largest |entry| of the oracle."""
    actual, expected = np.asarray(actual, float), np.asarray(expected, float)
    assert actual.shape == expected.shape, f"{what}: shape {actual.shape} != {expected.shape}"
    atol = RTOL * max(np.abs(expected).max(), 1e-300)
    np.testing.assert_allclose(actual, expected, rtol=RTOL, atol=atol, err_msg=what)


# ---------------------------------------------------------------------- tests
@pytest.mark.parametrize("knee", ["CK", "RK"])
@pytest.mark.parametrize("seed", SEEDS)
def test_inertia_matrix(knee, seed):
    m, (X, _) = built_model(knee, seed), random_state(seed)
    oracle = {"CK": report_D_CK, "RK": report_D_RK}[knee](X, m.params)
    assert_close(np.array(m.D(X)), oracle, f"D {knee}")


def test_inertia_sparsity_matches_report():
    """The report's zero pattern of D: no left-right, leg-trunk or xH-zH coupling."""
    m, (X, _) = built_model("RK", 0), random_state(0)
    D = np.array(m.D(X))
    zero = np.ones((9, 9), bool)
    for blk in ([0, 1, 2, 7, 8], [3, 4, 5, 7, 8], [6, 7, 8]):
        zero[np.ix_(blk, blk)] = False
    zero[7, 8] = zero[8, 7] = True
    assert np.abs(D[zero]).max() <= 1e-12 * np.abs(D).max()
    assert np.all(report_D_RK(X, m.params)[zero] == 0)


@pytest.mark.parametrize("knee", ["CK", "RK"])
@pytest.mark.parametrize("seed", SEEDS)
def test_gravity_vector(knee, seed):
    m, (X, _) = built_model(knee, seed), random_state(seed)
    oracle = {"CK": report_Q_CK, "RK": report_Q_RK}[knee](X, m.params)
    assert_close(np.array(m.Q(X)).ravel(), oracle, f"Q {knee}")


@pytest.mark.parametrize("seed", SEEDS)
def test_coriolis_ck(seed):
    m, (X, dX) = built_model("CK", seed), random_state(seed)
    assert_close(np.array(m.H(X, dX)).ravel(), report_H_CK(X, dX, m.params), "H CK")


@pytest.mark.parametrize("seed", SEEDS)
def test_coriolis_rk(seed):
    """All nine rows; see :func:`report_H_RK` for how the report's rows were restored."""
    m, (X, dX) = built_model("RK", seed), random_state(seed)
    H = np.array(m.H(X, dX)).ravel()
    assert_close(H, report_H_RK(X, dX, m.params), "H RK")
    assert_close(H[5], report_H6RK_right_foot(X, dX, m.params), "H6RK (right foot)")


@pytest.mark.parametrize("seed", SEEDS)
def test_coriolis_rk_printed_rows_verbatim(seed):
    """Rows the report prints correctly (H1RK, H4RK, H5RK, H2RK→q5, H8RK, H9RK), checked alone."""
    m, (X, dX) = built_model("RK", seed), random_state(seed)
    rows = [0, 2, 3, 5, 6, 7, 8]
    assert_close(np.array(m.H(X, dX)).ravel()[rows], report_H_RK(X, dX, m.params)[rows], "H RK rows")


@pytest.mark.parametrize("knee", ["CK", "RK"])
@pytest.mark.parametrize("seed", SEEDS[:2])
def test_control_matrix(knee, seed):
    m, (X, _) = built_model(knee, seed), random_state(seed)
    assert_close(np.array(m.B(X)), report_B(knee, m.params), f"B {knee}")


def test_control_matrix_is_constant_for_ck():
    m = built_model("CK", 0)
    B0 = np.array(m.B(random_state(0)[0]))
    assert np.array_equal(B0, np.array(m.B(random_state(1)[0])))
    assert np.array_equal(B0, report_B("CK", m.params))


@pytest.mark.parametrize("knee", ["CK", "RK"])
@pytest.mark.parametrize("side", ["L", "R"])
@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("seed", SEEDS[:3])
def test_contact_jacobian(knee, side, mode, seed):
    m, (X, _) = built_model(knee, seed), random_state(seed)
    assert_close(np.array(m.contact_jacobian(side, mode)(X)),
                 report_Ac(knee, side, mode, X, m.params), f"Ac{side} {knee} {mode}")


@pytest.mark.parametrize("seed", SEEDS[:2])
def test_rk_reduces_to_ck_without_rolling(seed):
    """With r1 = r2 -> 0 the RK oracles tend to the CK ones (checks the oracles themselves)."""
    p = random_params(seed).replace(r1=1e-9, r2=0.5e-9)
    X, dX = random_state(seed)
    for rk, ck in ((report_D_RK(X, p), report_D_CK(X, p)), (report_Q_RK(X, p), report_Q_CK(X, p)),
                   (report_H_RK(X, dX, p), report_H_CK(X, dX, p))):
        np.testing.assert_allclose(rk, ck, rtol=1e-6, atol=1e-6 * np.abs(ck).max())
