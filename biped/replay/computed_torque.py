"""The replay's computed-torque law: whole-body inverse dynamics as a small QP (plan frame,
on the plan's ground).

With the model's D, H, Q, B and the contact Jacobians Ac of the feet that the *plan* has on
the ground at the reference phase (``Plan.contacts_at``; flat, heel or toe, each foot), the law
finds the accelerations Ẍ, the motor torques Γ and the contact wrenches λ that solve

    min  |S·Ẍ − a*|² + ε_X·|Ẍ − Ẍ_ref|² + ε_Γ·|Γ − Γ_ref|² + ε_F·|λ − λ_ref|²
    s.t. D·Ẍ + H + Q = B·Γ + Acᵀ·λ           (the equations of motion)
         Ac·Ẍ = −(dAc/dt)·Ẋ                  (the contacts held)
         λ admissible                       (F_n ≥ 0, |F_t| ≤ μ·F_n in the tread's frame, flat: the CoP inside the sole)
         |Γ| ≤ the torque bound

- **tracked coordinates** S·X: the seven absolute segment angles q0 … q6, with
  a* = Ẍ_ref + w·2ζω·(Ẋ_ref − Ẋ) + ω²·(X_ref − X) (w the impact window's weight).  Not the
  joint angles: a stance foot that rocks by a few mrad on MuJoCo's soft contact then asks
  nothing of the body.  On joint angles the stance ankle's error drove the whole body about
  the ankle, an effective damping of 2ζω·(≈ 80 kg·m²) ≈ 3300 N·m·s/rad on a foot of
  0.022 kg·m²: 0.05 rad/s of rocking asked 150 N·m of ankle moment, the centre of
  pressure left the sole and the foot chattered (docs/replay.md).  A flat stance foot's
  angle is held by its contact, so its row of S is inert; a heel or toe stance's foot angle
  is tracked;
- **the plan's contact set**, not MuJoCo's instantaneous contacts: MuJoCo's box sole touches
  at two or four corners within microns, so its contact set flickers; the plan's changes
  only at the plan's own events;
- **admissible wrenches** (:func:`wrench_rows`): the law never asks the floor for a pull, a
  slide or a centre of pressure closer than ``COP_MARGIN`` to the heel or toe; where the
  tracking needs one, the QP gives up tracking instead;
- **the plan's forces** λ_ref and torques Γ_ref pick the split in double support (where
  (Γ, λ) is not unique) and the regularization keeps the QP strictly convex;
- **landing search**: past the plan's landing (s > 1) with the swing foot still in the air,
  the swing ankle is also driven down at ``V_SEARCH`` (weight ``W_SEARCH``).  The reference
  stops at the plan's last row there, so a foot a few mm short of the floor (ds-ss lands at
  zero speed) would hover while the body, held to the landing pose, tips over the stance toe;
- when the QP has no solution (the plan's contacts cannot carry what the state needs) the
  law drops the inequalities and bounds, solves the equalities in the least-squares sense
  and the replay clips the torques; it counts these control steps (``fallbacks``).
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from biped.replay.control import Gains, Reference, Terms
from gaits.contacts import FORCE_SIZE, force_slices
from models import COORDINATES
from models.kinematics import NQ, NU, SIDES
from models.terrain import Terrain

#: absolute segment angles q0 … q6 (the tracked coordinates S·X)
TRACKED = tuple(i for i, name in enumerate(COORDINATES) if name.startswith("q"))
COP_MARGIN = 0.01  # the centre of pressure kept this far inside the heel and the toe [m]
EPS_X = 1e-8  # weight of |Ẍ − Ẍ_ref|² [1/(rad/s²)²], against 1 for the tracking
EPS_G = 1e-8  # weight of |Γ − Γ_ref|² [1/(N·m)²]
EPS_F = 1e-9  # weight of |λ − λ_ref|² [1/N²]
#: the QP's unknowns z = (Ẍ, Γ, λ): slices of Ẍ and Γ, λ from WRENCH on
ACC, TORQUE, WRENCH = slice(0, NQ), slice(NQ, NQ + NU), NQ + NU
V_SEARCH = 0.1  # landing search: the swing ankle's downward speed past the plan's landing [m/s]
W_SEARCH = 10.0  # ... its weight, against 1 for each tracked angle [1]


def wrench_rows(mode: str, mu: float, points: dict[str, np.ndarray], side: str,
                margin: float = COP_MARGIN, terrain: Terrain = Terrain()) -> np.ndarray:
    """Rows W with W·λ ≥ 0 exactly when the wrench λ of foot ``side`` in ``mode`` is
    admissible on ``terrain`` (the plan's ground, in the plan's frame), in the frame of its
    tread under the contact point, n its normal and t = (n_z, −n_x) its tangent:
    F_n = n·F ≥ 0, μ·F_n ∓ t·F ≥ 0 and, flat, the centre of pressure at least ``margin``
    [m] inside the heel and the toe.

    λ = (Fx, Fz, M) at the ankle a for a flat foot, M about it; about the ground point
    g = (a_x, z(a_x)) the moment is M_g = M + u_x·Fz − u_z·Fx, u = a − g, and along the
    ground's line r = g + s·t the moment M_g − s·F_n vanishes at the CoP s_c = M_g/F_n
    (``gaits.margins.wrench_margins``), so the CoP rows are M_g − (s_heel + margin)·F_n ≥ 0
    and (s_toe − margin)·F_n − M_g ≥ 0, s_p = t·(p − g); on level ground
    M − a_z·Fx + (a_x − x_heel − margin)·Fz ≥ 0 and (x_toe − margin − a_x)·Fz − (M − a_z·Fx) ≥ 0.
    (Fx, Fz) at the point for heel or toe.  ``points``: ``ankle_S``, ``heel_S``, ``toe_S``
    (x, z) [m] at the current state.
    """
    where = points[f"ankle_{side}"] if mode == "flat" else points[f"{mode}_{side}"]
    n = np.array(terrain.normal(float(where[0])))
    t = np.array((n[1], -n[0]))
    rows = [n, mu * n - t, mu * n + t]
    if mode != "flat":
        return np.array(rows)
    a = points[f"ankle_{side}"]
    g = np.array([a[0], terrain.height(float(a[0]))])
    u = a - g
    moment = np.array([-u[1], u[0], 1.0])  # M_g = moment·λ
    s_heel, s_toe = (float(t @ (points[f"{p}_{side}"] - g)) for p in ("heel", "toe"))
    normal = np.array((n[0], n[1], 0.0))
    rows = [np.array((r[0], r[1], 0.0)) for r in rows]
    rows.append(moment - (s_heel + margin) * normal)
    rows.append((s_toe - margin) * normal - moment)
    return np.array(rows)


class ComputedTorque:
    """The computed-torque law (the module's docstring); one per replay.

    Attributes
    ----------
    fallbacks : control steps in which the QP had no solution [1]
    last : the last control step's Ẍ, Γ, λ (per side) and the tracking residual |S·Ẍ − a*|
    """

    def __init__(self, torque_bound: float | None, mu: float, terrain: Terrain = Terrain()) -> None:
        self.torque_bound, self.mu, self.terrain = torque_bound, mu, terrain
        self.fallbacks = 0
        self.S = np.eye(NQ)[list(TRACKED)]  # the tracked coordinates S·X
        self.last: dict = {}
        self._solvers: dict[tuple[int, int], tuple[ca.Function, ca.Function]] = {}

    def _solver(self, n: int, m: int) -> tuple[ca.Function, ca.Function]:
        """(the DAQP solver of a QP with n unknowns and m rows, the same solver behind one
        flat input (H, g, A column-major, then lba, uba) → x).  Each numpy argument costs a
        conversion (about 35 µs): the flat call converts once (measured 94 µs against 310 µs
        a step, the same x to the bit), but its solver's stats are not kept."""
        key = (n, m)
        if key not in self._solvers:
            qp = ca.conic("ct", "daqp", {"h": ca.Sparsity.dense(n, n), "a": ca.Sparsity.dense(m, n)},
                          {"error_on_fail": False})
            flat = ca.MX.sym("qp", n * n + n + m * n + 2 * m)
            h, g, a, lba, uba = ca.vertsplit(flat, np.cumsum([0, n * n, n, m * n, m, m]).tolist())
            x = qp(h=ca.reshape(h, n, n), g=g, a=ca.reshape(a, m, n), lba=lba, uba=uba)["x"]
            self._solvers[key] = (qp, ca.Function("ct_flat", [flat], [x]))
        return self._solvers[key]

    def __call__(self, terms: Terms, ref: Reference, X: np.ndarray, dX: np.ndarray,
                 contacts: dict[str, str], gains: Gains, damp: float = 1.0) -> np.ndarray:
        """Motor torques Γ [N·m] for the plan-frame state (X, Ẋ), the plan's contacts
        ``contacts`` (side → 'flat' | 'heel' | 'toe' | 'none') at the reference ``ref``."""
        dyn = terms.dynamics(X, dX)
        feet = [(s, contacts[s]) for s in SIDES if contacts.get(s, "none") != "none"]
        sizes = [FORCE_SIZE[m] for _, m in feet]
        Ac = np.vstack([dyn[f][0] for f in feet]) if feet else np.zeros((0, NQ))
        drift = np.concatenate([dyn[f][1] for f in feet]) if feet else np.zeros(0)
        w, z = gains.omega, gains.zeta
        target = self.S @ (ref.ddX + w * w * (ref.X - X) + damp * 2 * z * w * (ref.dX - dX))
        H, g = self._objective(ref, target, feet)
        if ref.phase > 1.0 and contacts.get("R", "none") == "none":  # landing search
            Jz, az = self._search(dyn, dX, gains)
            H[ACC, ACC] += W_SEARCH * np.outer(Jz, Jz)
            g[ACC] -= W_SEARCH * Jz * az
        n = len(g)
        eq = np.zeros((NQ + len(drift), n))  # D·Ẍ − B·Γ − Acᵀ·λ = −(H + Q);  Ac·Ẍ = −dAc/dt·Ẋ
        eq[:NQ, ACC], eq[:NQ, TORQUE], eq[:NQ, WRENCH:] = dyn["D"], -dyn["B"], -Ac.T
        eq[NQ:, ACC] = Ac
        W = np.zeros((sum(3 + 2 * (m == "flat") for _, m in feet), n))  # W·z ≥ 0
        row, col = 0, WRENCH
        for (side, mode), size in zip(feet, sizes):
            rows = wrench_rows(mode, self.mu, dyn, side, terrain=self.terrain)
            W[row:row + len(rows), col:col + size] = rows
            row, col = row + len(rows), col + size
        sol = self._solve(H, g, eq, np.concatenate([-dyn["HQ"], -drift]), W)
        self.last = {"ddX": sol[ACC], "G": sol[TORQUE],
                     "residual": float(np.linalg.norm(self.S @ sol[ACC] - target)),
                     "F": {s: sol[WRENCH:][force_slices(contacts)[s]] for s, _ in feet}}
        return sol[TORQUE]

    def _objective(self, ref: Reference, target: np.ndarray, feet: list[tuple[str, str]]
                   ) -> tuple[np.ndarray, np.ndarray]:
        """(H, g) of ½·zᵀ·H·z + gᵀ·z: the tracking |S·Ẍ − a*|² and the regularization toward
        (Ẍ_ref, Γ_ref, λ_ref), the plan's wrench of each grounded foot."""
        lam_ref = np.concatenate([ref.F[s][:FORCE_SIZE[m]] for s, m in feet] or [np.zeros(0)])
        n = WRENCH + len(lam_ref)
        H, g = np.zeros((n, n)), np.zeros(n)
        H[ACC, ACC] = self.S.T @ self.S + EPS_X * np.eye(NQ)
        g[ACC] = -self.S.T @ target - EPS_X * ref.ddX
        H[TORQUE, TORQUE] = EPS_G * np.eye(NU)
        g[TORQUE] = -EPS_G * ref.G
        H[WRENCH:, WRENCH:] = EPS_F * np.eye(len(lam_ref))
        g[WRENCH:] = -EPS_F * lam_ref
        return H, g

    @staticmethod
    def _search(dyn: dict, dX: np.ndarray, gains: Gains) -> tuple[np.ndarray, float]:
        """The landing search's task: (J, a*) with J·Ẍ the swing ankle's vertical acceleration
        (less its drift) and a* = 2ζω·(−V_SEARCH − ż_ankle) − drift."""
        Ac, drift = dyn[("R", "flat")]
        z_rate = float(Ac[1] @ dX)
        return Ac[1], 2 * gains.zeta * gains.omega * (-V_SEARCH - z_rate) - float(drift[1])

    def _solve(self, H: np.ndarray, g: np.ndarray, eq: np.ndarray, beq: np.ndarray,
               W: np.ndarray) -> np.ndarray:
        """The QP, its equalities eliminated (z = z_p + N·u, exact to rounding) and its
        inequalities on u; without the inequalities and bounds when it has no solution."""
        Q, R = np.linalg.qr(eq.T, mode="complete")  # eqᵀ = Q·R, eq full row rank
        m = eq.shape[0]
        z_p = Q[:, :m] @ np.linalg.solve(R[:m].T, beq)  # eq·z_p = beq
        N = Q[:, m:]  # null space of the equalities
        Hu, gu = N.T @ H @ N, N.T @ (H @ z_p + g)
        rows, lo, hi = [W @ N], [-W @ z_p], [np.full(len(W), np.inf)]
        if self.torque_bound is not None:
            rows.append(N[TORQUE])
            lo.append(-self.torque_bound - z_p[TORQUE])
            hi.append(self.torque_bound - z_p[TORQUE])
        A, lba, uba = np.vstack(rows), np.concatenate(lo), np.concatenate(hi)
        qp, qp_flat = self._solver(N.shape[1], A.shape[0])
        u = np.array(qp_flat(np.concatenate([Hu.ravel(order="F"), gu, A.ravel(order="F"), lba, uba]))).ravel()
        if not _feasible(A, u, lba, uba):  # the solver's own verdict (and x), from the plain call
            out = qp(h=Hu, g=gu, a=A, lba=lba, uba=uba)
            if not qp.stats()["success"]:
                self.fallbacks += 1
                return z_p - N @ np.linalg.solve(Hu, gu)
            u = np.array(out["x"]).ravel()
        return z_p + N @ u


#: rows whose violation is under this fraction of their norm count as held: 1000 × below
#: DAQP's primal tolerance (1e-6), whether it scales its rows or not (|rows| ≤ 2 here)
FEASIBLE_TOL = 1e-9


def _feasible(A: np.ndarray, u: np.ndarray, lba: np.ndarray, uba: np.ndarray) -> bool:
    """Whether lba ≤ A·u ≤ uba holds to :data:`FEASIBLE_TOL`·|A_i| on every row.

    DAQP is a dual active-set method: its iterates are dual feasible, and it stops as
    optimal at the first one that is primal feasible to its tolerance, so an ``x`` that
    holds every row more tightly than that is the optimum; any other is judged by the
    solver's own status (:meth:`ComputedTorque._solve`)."""
    Au, slack = A @ u, FEASIBLE_TOL * np.linalg.norm(A, axis=1)
    return bool(np.all(Au >= lba - slack) and np.all(Au <= uba + slack))
