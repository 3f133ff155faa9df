"""The replay's control laws, in the plan frame (the stance leg is the plan's left leg).

Parts, each named where it is implemented:

- **reference** (:func:`reference`): the plan at phase s; its velocities are the plan's at s
  times a rate r and its accelerations times r².  ``velocity = "plan"`` (the default) takes
  r = 1, a *velocity field*: the reference velocity at each place is the plan's at that place,
  so the damping also regulates the forward speed.  ``"measured"`` takes r = ẋH/ẋH_plan(s)
  (clipped to ``RATE_LIMITS``), dθ_ref/dt = θ_ref'(s)·ṡ exactly: pure path following, but then
  nothing feeds the speed back and the replay ran 6–11 % fast (docs/replay.md);
- **impact window** (:func:`damping_weight`): for ``IMPACT_WINDOW`` after a detected touchdown
  the velocity feedback is off, and it is ramped back in linearly over the next
  ``IMPACT_WINDOW``.  The reference velocity has jumped to the plan's post-impact one while
  MuJoCo's contact is still producing that jump: Kd·Δθ̇ asked for 1100–1900 N·m there, and
  switched back on at once it still met joint-rate errors of 1 rad/s (300–580 N·m);
- ``pd``: Γ = Γ_ref + G⁻ᵀ·(Kp·(θ_ref − θ) + Kd·(θ̇_ref − θ̇)), with θ = T·X the joint angles
  and φ = G·θ the motor angles (RK knee motor: r1/(r1+r2)·θ), so the gains are joint stiffness
  and damping;
- ``computed-torque`` (:class:`biped.replay.computed_torque.ComputedTorque`): whole-body inverse
  dynamics with the model's D, H, Q, B, the plan's contact set and forces, as a small QP.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from models import COORDINATES, BipedModel
from models.biped import CONTACT_MODES, POINT_NAMES
from models.kinematics import SIDES, joint_angles, relabel_matrix

CONTROLS = ("pd", "computed-torque")
VELOCITIES = ("plan", "measured")  # the reference's rate r: 1, or the measured phase rate
RATE_LIMITS = (0.0, 2.0)  # clip of the measured phase rate r = ẋH / ẋH_plan(s) [1]
#: velocity feedback off after a touchdown [s]: two contact time constants
#: (models.mjcf.CONTACT_SOLREF); the joint rates settle to their post-impact values in 1.2 ms
IMPACT_WINDOW = 2e-3
NQ = len(COORDINATES)  # coordinates of Xe (9)
XH = COORDINATES.index("xH")


@dataclass(frozen=True)
class Gains:
    """Feedback gains.

    Attributes
    ----------
    kp, kd : PD joint stiffness [N·m/rad] and damping [N·m·s/rad]
    omega, zeta : computed-torque natural frequency [rad/s] and damping ratio [1]
    """

    kp: float = 4000.0
    kd: float = 150.0
    omega: float = 20.0
    zeta: float = 1.0


@dataclass(frozen=True)
class Reference:
    """The plan at one phase, velocities and accelerations at rate r (plan frame, SI)."""

    X: np.ndarray  # (9,) [rad, m]
    dX: np.ndarray  # (9,) Ẋ_plan·r
    ddX: np.ndarray  # (9,) Ẍ_plan·r²
    G: np.ndarray  # (6,) motor torques [N·m]
    F: dict[str, np.ndarray]  # side → (Fx, Fz, M) flat-foot wrench [N, N, N·m]
    rate: float
    phase: float = 0.0  # the phase s the plan was taken at, unclipped (> 1: a late landing) [1]


def reference(at: dict[str, np.ndarray], rate: float, phase: float = 0.0) -> Reference:
    """A :class:`Reference` from the plan's interpolated blocks ``at`` (``Plan.at``) at
    ``phase``."""
    if rate == 1.0:  # x·1 = x: the plan's own arrays (the velocity field, every PD step)
        return Reference(at["X"], at["dX"], at["ddX"], at["G"], {"L": at["FL"], "R": at["FR"]}, rate, phase)
    return Reference(at["X"], at["dX"] * rate, at["ddX"] * rate ** 2, at["G"],
                     {"L": at["FL"], "R": at["FR"]}, rate, phase)


def phase_rate(at: dict[str, np.ndarray], dX: np.ndarray, velocity: str) -> float:
    """r of :func:`reference`: 1 (``velocity="plan"``) or ẋH/ẋH_plan(s), clipped."""
    if velocity == "plan":
        return 1.0
    ix = COORDINATES.index("xH")
    return float(np.clip(dX[ix] / max(at["dX"][ix], 1e-6), *RATE_LIMITS))


class Terms:
    """Constant maps and the model's terms in one numeric call (plan frame)."""

    def __init__(self, model: BipedModel) -> None:
        X, dX = ca.SX.sym("X", NQ), ca.SX.sym("dX", NQ)
        self.T = np.array(ca.Function("T", [X], [ca.jacobian(joint_angles(X), X)])(np.zeros(NQ)))
        self.P = np.array(relabel_matrix())
        self.R = self.T @ self.P @ np.linalg.pinv(self.T)  # θ(P·X) = R·θ(X): joints reversed
        B0 = np.array(model.B(np.zeros(NQ)))
        self.G = B0.T @ np.linalg.pinv(self.T)  # φ = G·θ (constant: φ linear in X)
        self.G_inv_T = np.linalg.inv(self.G.T)  # G⁻ᵀ, once (pd_law's every step)
        self.contacts = [(side, mode) for side in SIDES for mode in CONTACT_MODES]
        self.point_names = [f"{n}_{side}" for side in SIDES for n in ("ankle", "heel", "toe")]
        pts = model.points(X)
        outs = [model.D(X), model.H(X, dX) + model.Q(X), model.B(X)]
        outs += [pts[POINT_NAMES.index(n)] for n in self.point_names]
        for side, mode in self.contacts:
            Ac = model.contact_jacobian(side, mode)(X)
            outs += [Ac, ca.jtimes(Ac @ dX, X, dX)]  # Ac and (dAc/dt)·Ẋ
        shapes = [o.shape for o in outs]
        ends = np.cumsum([r * c for r, c in shapes])
        #: (start, stop, shape) of each term in the flat output, row-major
        self._parts = [(int(e - r * c), int(e), (r, c)) for e, (r, c) in zip(ends, shapes)]
        # one flat input (X, Ẋ) and one flat output, split in numpy: one conversion each way
        # per call instead of one per argument and term (a conversion costs about 35 µs)
        flat = ca.vertcat(*(ca.vec(o.T) for o in outs))  # each term row-major
        self._f = ca.Function("terms", [ca.vertcat(X, dX)], [flat]).expand()
        self.model = model

    def dynamics(self, X: np.ndarray, dX: np.ndarray) -> dict:
        """D, H + Q, B; the points ``ankle_L`` … ``toe_R`` (x, z) [m]; and, per (side, mode)
        of :data:`models.biped.CONTACT_MODES`, (Ac, dAc/dt·Ẋ) at (X, Ẋ)."""
        flat = np.array(self._f(np.concatenate((X, dX)))).ravel()
        vals = [flat[a:b].reshape(shape) for a, b, shape in self._parts]  # views, as np.split's, cheaper
        out = {"D": vals[0], "HQ": vals[1].ravel(), "B": vals[2]}
        k = 3 + len(self.point_names)
        out.update((n, v.ravel()) for n, v in zip(self.point_names, vals[3:k]))
        for i, key in enumerate(self.contacts):
            out[key] = (vals[k + 2 * i], vals[k + 2 * i + 1].ravel())
        return out

    def to_plan(self, X: np.ndarray, dX: np.ndarray, stance: str, footprint: float):
        """World (X, Ẋ) → plan frame: legs relabeled when the right foot is in stance, and
        the hip's x measured from the stance footprint [m]."""
        if stance == "R":
            X, dX = self.P.dot(X), self.P.dot(dX)
        X = X.copy()
        X[XH] -= footprint
        return X, dX

    def torques_to_world(self, G: np.ndarray, stance: str) -> np.ndarray:
        return self.R.dot(G) if stance == "R" else G


def damping_weight(since_touchdown: float | None, window: float) -> float:
    """The velocity feedback's weight w ∈ [0, 1] at ``since_touchdown`` [s] after the last
    touchdown (None: none yet): 0 for t < window, (t − window)/window up to 2·window, then 1."""
    if since_touchdown is None or window <= 0:
        return 1.0
    return min(max(since_touchdown / window - 1.0, 0.0), 1.0)


def pd_law(terms: Terms, ref: Reference, X: np.ndarray, dX: np.ndarray, contacts: dict[str, str],
           gains: Gains, damp: float = 1.0) -> np.ndarray:
    """Γ = Γ_ref + G⁻ᵀ·(Kp·T·(X_ref − X) + w·Kd·T·(Ẋ_ref − Ẋ)) [N·m], w = ``damp``;
    ``contacts`` unused."""
    fb = gains.kp * terms.T.dot(ref.X - X) + damp * gains.kd * terms.T.dot(ref.dX - dX)
    return ref.G + terms.G_inv_T.dot(fb)
