"""The levers within the step: swing-foot placement, and the trunk's lean before mid-stance.

**Swing-foot placement** (:class:`FootPlacement`), a step-to-step lever that acts within the step.

The plan fixes where the swing foot lands.  After a push the hip moves faster (or slower)
than the plan at the same phase, and a foot that lands where the plan says can only be
tracked back by the stance ankle's little torque.  Here the swing foot's reference is moved
along the ground by the capture-point rule of the linear inverted pendulum,

    Δx(s) = w(s) · clip(k · (ẋH − ẋH_plan(s) − b), 0, Δx_max),

with ẋH the measured hip speed [m/s], ẋH_plan(s) the plan's at the same phase s, k the gain
``Controller.placement`` [s] (the pendulum's time constant √(zH/g) ≈ 0.31 s for the default
robot), b ≥ 0 the dead band ``Controller.placement_deadband`` [m/s] (0: none; the shift starts
continuously at a speed error of b, so the walk's own small speed errors leave the plan's
footsteps alone), Δx_max = :data:`MAX_SHIFT`·d, and the ramp w(s) = clip((s − s_on)/(s_full − s_on), 0, 1)
(:data:`RAMP`) so that nothing changes early in the swing and the foot is fully shifted
before it lands.  The shift is applied only while the plan's swing foot (the plan frame's
right foot) is in the air, and only forward: a step is lengthened when the hip runs fast,
never shortened.  Shortened steps (the rule's other half) made backward pushes worse than
plain PD (CK ss, pushed −40 N·s at 25 %: the pushed step stalled where PD walked on): a foot
pulled back fails the touchdown test's "half a step ahead" and the step never ends.

The swing leg's segment angles (q3 thigh, q4 shank) are changed so that its ankle moves by
(Δx, 0), to first order:

    (Δq3, Δq4) = (JᵀJ + λ²·I)⁻¹·Jᵀ · (Δx, 0),   J = ∂(x, z)_ankle_R / ∂(q3, q4)  at X_plan(s),

the damped least-squares inverse (λ = :data:`DAMPING` [m]): the swing knee is straight over
much of the swing and at the landing, where J is singular (both columns perpendicular to
the leg) and the ankle cannot move along the leg; there the shift becomes a rotation of the
whole leg about the hip, and a foot moved forward also rises a little (Δz ≈ Δx·tan of the
leg's angle to the vertical).  J comes from the model's kinematics (CasADi), tabulated once
per plan at its rows and interpolated like the plan.  The swing foot's own angle q5 is left to the plan (it lands at
the plan's attitude); the knee and hip joints take up the change.  The reference velocities
are not changed: the damping resists the shift's own rate, which keeps it smooth.

**Trunk lean** (:class:`TrunkLean`). Pushed backward early in the step, the robot must still vault over a stance ankle that is
ahead of its hip.  Under PD the stance ankle is already at its limit there: its torque puts the
centre of pressure at the heel (|Γ_ankle| ≈ m·g·lp = 70 kg · 9.81 m/s² · 0.0665 m ≈ 46 N·m, and the
toe lifts), the hip slows to a stop about 6 cm behind the ankle, over the heel, and the step
never ends (docs/robustness.md: every weak backward failure is "step 3 not finished").  Foot
placement cannot act before the swing foot lands.  What is left is the body's own mass
distribution: the trunk carries m3/m = 68 % of the mass with its centre s3 above the hip, so
leaning it forward by Δ moves the whole centre of mass forward by

    Δx_com = (m3/m) · s3 · sin Δ      (0.214 m/rad · Δ to first order for the default robot),

which puts it ahead of the heel so that gravity pulls it over the foot.  The trunk's reference
angle is changed by

    Δq6(s) = −w(s) · clip(k · (ẋH_plan(s) − ẋH − b), 0, Δmax)   while τ > τ_late, else 0,
    τ = (t − t_touchdown) − t_plan(s),

ẋH the measured hip speed [m/s], ẋH_plan(s) the plan's at the same phase s, k the gain
``Controller.lean`` [rad·s/m], b ≥ 0 the dead band ``Controller.lean_deadband`` [m/s],
Δmax = :data:`MAX_LEAN` [rad], w(s) = 1 up to s_off, then linearly to 0 at mid-stance s_end
(:data:`WINDOW`): the lean acts only before mid-stance, where the stall happens, and the trunk
is back on the plan through the second half of the step.  τ [s] is how late the robot is on
its plan: the time since the step's touchdown less the plan's time at the phase the hip has
reached.  The gate τ > τ_late = :data:`LATE` keeps the lean out of the walk's own speed errors:
the measured hip speed runs up to 0.155 m/s below the plan's in the impact's first 4 ms of the
undisturbed walk, but τ, continuous through the impacts, stays below 3.6 ms before mid-stance
(CK and RK ss at 0.75 m/s, 12 steps), so the undisturbed walk is PD's to the bit even with b = 0;
after a backward push of 28 N·s at the touchdown τ reaches 20 ms 0.1 s later.  The deficit, not
τ, sets the size: a lean on τ alone (an integral of the deficit, which stays large after the
speed has recovered) lost pushes of 20–24 N·s that PD survives (k = 10 rad/s; not traced further).  Only forward
(q6 < 0 leans forward: the trunk points along (−sin q6, cos q6)), only for a late, slow robot:
one pushed forward is left to the swing-foot placement (above).  The joint
references follow from q6 through θ = T·X: both hip joints take the change, the legs' absolute
angles stay the plan's.  The reference velocities are not changed.
"""
from __future__ import annotations

import bisect
from dataclasses import replace

import casadi as ca
import numpy as np

from biped.replay.control import NQ, XH, Reference
from models import COORDINATES, BipedModel
from models.kinematics import TRUNK

SWING = (COORDINATES.index("q3"), COORDINATES.index("q4"))  # plan frame: the right leg swings
MAX_SHIFT = 0.5  # |Δx| ≤ this × the step length [1]
RAMP = (0.2, 0.6)  # (s_on, s_full): the shift's ramp in the phase [1]
DAMPING = 0.05  # λ of the damped least-squares inverse [m]


def ankle_columns(model: BipedModel, X_rows: np.ndarray) -> np.ndarray:
    """(n, 2): at each plan row, (Δq3, Δq4) that moves the right ankle by (1 m, 0) to first
    order, (JᵀJ + λ²I)⁻¹·Jᵀ·e_x with J = ∂ankle_R/∂(q3, q4) [rad/m]."""
    X = ca.SX.sym("X", NQ)
    ankle = model.point("ankle_R")(X)
    jac = ca.Function("J", [X], [ca.jacobian(ankle, X)[:, list(SWING)]])
    out = []
    for row in X_rows:
        J = np.array(jac(row))
        out.append(np.linalg.solve(J.T @ J + DAMPING ** 2 * np.eye(2), J.T @ [1.0, 0.0]))
    return np.array(out)


class FootPlacement:
    """The shift of the swing foot's reference (the module's docstring) for gain ``gain`` [s]."""

    def __init__(self, model: BipedModel, gain: float, deadband: float = 0.0) -> None:
        self.model, self.gain, self.deadband = model, gain, deadband
        self._tables: dict[int, tuple[list[float], np.ndarray]] = {}
        self.shift = 0.0  # the last Δx applied [m]

    def _table(self, plan) -> tuple[list[float], np.ndarray]:
        key = id(plan)  # a library hook may switch plans; each is tabulated once
        if key not in self._tables:
            self._tables[key] = (plan.s.tolist(), ankle_columns(self.model, plan.columns["X"]))
        return self._tables[key]

    def __call__(self, plan, ref: Reference, at: dict[str, np.ndarray], dX: np.ndarray,
                 s: float, contacts: dict[str, str]) -> Reference:
        """``ref`` with the swing leg's angles shifted so that its ankle moves by Δx(s)."""
        s_on, s_full = RAMP
        w = min(max((s - s_on) / (s_full - s_on), 0.0), 1.0)
        if w == 0.0 or contacts.get("R", "none") != "none":
            self.shift = 0.0
            return ref
        limit = MAX_SHIFT * plan.step
        dx = w * min(max(self.gain * (dX[XH] - at["dX"][XH] - self.deadband), 0.0), limit)
        phases, columns = self._table(plan)
        sc = min(max(s, 0.0), 1.0)
        i = min(max(bisect.bisect_left(phases, sc) - 1, 0), len(phases) - 2)
        f = (sc - phases[i]) / (phases[i + 1] - phases[i])
        dq = dx * ((1 - f) * columns[i] + f * columns[i + 1])
        X = ref.X.copy()
        X[SWING[0]] += dq[0]
        X[SWING[1]] += dq[1]
        self.shift = dx
        return replace(ref, X=X)


# ------------------------------------------------------------------ the trunk's lean
MAX_LEAN = 0.3  # Δmax [rad]: (m3/m)·s3·sin(0.3) = 6.3 cm of the centre of mass, about lp
WINDOW = (0.4, 0.5)  # (s_off, s_end): full lean up to s_off, none from mid-stance on [1]
LATE = 0.02  # no lean unless the robot is this late on its plan [s] (the undisturbed walk: < 3.6 ms)
LATCH_WINDOW = (0.25, 0.35)  # the latched law's (s_off, s_end) [1] (LeanLatch)
#: the orbit-gated latch engages only up to this phase [1] (LeanLatch).  Measured (CK ss 0.75 m/s,
#: backward at 0 %): the orbital energy turns negative at s = 0.166 at −30 N·s, whose lean is
#: survived, and at s = 0.22 at −26 N·s, with the hip down to 0.5 m/s, whose lean's kick stalls
#: it (PD alone carries it over); engaging up to 0.25 lost −26 and −27 N·s (CK) and −24 (RK), up
#: to 0.2 lost −27 (CK), up to 0.18 none of 10–60 N·s for either knee.
ENGAGE_BY = 0.18


def lean_angle(gain: float, deadband: float, deficit: float, late: float, s: float,
               window: tuple[float, float] = WINDOW) -> float:
    """The forward lean −Δq6 ≥ 0 [rad] at phase s of a robot whose hip runs ``deficit`` [m/s]
    slower than the plan's and that is ``late`` [s] on its plan; ``window`` = (s_off, s_end)."""
    if late <= LATE:
        return 0.0
    s_off, s_end = window
    w = 1.0 if s <= s_off else min(max((s_end - s) / (s_end - s_off), 0.0), 1.0)
    return w * min(max(gain * (deficit - deadband), 0.0), MAX_LEAN)


class TrunkLean:
    """The trunk's lean forward (the module's docstring) for gain ``gain`` [rad·s/m] and dead
    band ``deadband`` [m/s]; with ``rate`` > 0 [rad/s] the latched law (:class:`LeanLatch`)."""

    def __init__(self, gain: float, deadband: float = 0.0, rate: float = 0.0, orbit: bool = False) -> None:
        self.gain, self.deadband, self.rate, self.orbit = gain, deadband, rate, orbit
        self.lean = 0.0  # the last lean applied [rad]
        self.latch = LeanLatch() if rate else None

    def __call__(self, ref: Reference, at: dict[str, np.ndarray], dX: np.ndarray, elapsed: float,
                 s: float, step: int = 0, dt: float = 0.0, energy: float = -np.inf) -> Reference:
        """``ref`` with the trunk's angle leaned forward by :func:`lean_angle`; ``at`` the plan at
        s (its ``t``: the plan's time there), Ẋ the measured rates, ``elapsed`` [s] the time
        since the step began; ``step`` the touchdowns so far, ``dt`` [s] the control period and
        ``energy`` the hip's :func:`orbital_energy` over the stance ankle [J/kg] (the latched
        law's; with ``orbit`` it engages only while that energy is negative)."""
        deficit, late = float(at["dX"][XH] - dX[XH]), elapsed - float(at["t"][0])
        if self.rate:
            stalling = energy < 0.0 if self.orbit else True
            self.lean = self.latch.update(self, deficit, late, s, step, dt, stalling)
        else:
            self.lean = lean_angle(self.gain, self.deadband, deficit, late, s)
        if self.lean == 0.0:
            return ref
        X = ref.X.copy()
        X[TRUNK] -= self.lean
        return replace(ref, X=X)


def orbital_energy(hip: np.ndarray, ankle: np.ndarray, hip_speed: float, g: float) -> float:
    """The linear inverted pendulum's orbital energy of the hip over the stance ankle [J/kg],

        E = ½·ẋ² − g/(2h)·(x_A − x)²   for a hip behind the ankle (x < x_A), +∞ past it,

    x, h = z − z_A the hip's position and height above the ankle [m], ẋ its horizontal speed
    [m/s].  E is conserved by the pendulum of constant height: E < 0 behind the ankle means the
    hip stops short of it and falls back (a stall); E ≥ 0, it vaults over."""
    behind = float(ankle[0] - hip[0])
    if behind <= 0.0:
        return np.inf
    h = max(float(hip[1] - ankle[1]), 1e-3)
    return 0.5 * hip_speed ** 2 - 0.5 * g / h * behind ** 2


class LeanLatch:
    """The latched lean: once per step, and no longer than the speed needs it.

    Measured on the law above (robust6, docs/robustness.md): its losses after a backward push at
    25 % and a forward push at 50 % are not the pushed step's.  They come in later steps, in the
    first 30 ms after a touchdown, where the landing's transient drops the measured hip speed
    (to 0.1–0.3 m/s, from about 1 m/s 60 ms later) and the gate opens: (a) after a lengthened step
    (swing-foot placement) the hip starts the step behind the plan's start, s < 0, where the
    plan has no time and τ is the time since the touchdown; (b) the lean's step change of the
    trunk's reference saturates the hip motors (200 N·m), whose reaction on the stance leg stops
    the hip (ẋH 0.78 → −0.07 m/s in 20 ms), which deepens the deficit that leans the trunk
    further; the trunk then ends 0.3–0.4 rad forward and the walk falls forward steps later.
    So this law

    - engages only at s ≥ 0, where τ is a lateness on the plan, with the gate of :func:`lean_angle`,
      and only early in the stance: full up to s = 0.25, none from s = 0.35 on (:data:`LATCH_WINDOW`).
      A lean near mid-stance throws the hip back over the stance ankle: the trunk turns about its
      own centre of mass, 0.316 m above the hip, so the hip point moves back by 0.316 m × the
      trunk's rate (pushed −40.5 N·s at 25 %, CK: the lean began at s = 0.43 and the hip went
      from 0.27 to −0.52 m/s in 20 ms; PD alone walks on).  A push at 25 % ends near s = 0.4;
      the early backward push (0 %) is leaned on at s = 0.17–0.23, before its stall at 0.27–0.38;
    - moves the lean at most at ``rate`` [rad/s] towards its target, up and down;
    - releases once the speed is recovered (deficit ≤ the dead band) or the lateness is
      (τ ≤ τ_late): the target is then 0 until the next touchdown, however slow the robot gets;
    - with ``orbit`` (``--lean-orbit``) engages only while the hip's :func:`orbital_energy` over
      the stance ankle is negative (the pendulum would stop short of the ankle: a stall), and
      only up to s = :data:`ENGAGE_BY`; once engaged it holds until released.  Measured (robust7,
      docs/robustness.md): the plain latch leaned on CK pushes of −20 and −24 N·s at 0 % that PD
      carries over, and lost them; under the gate they are not leaned on.
    """

    def __init__(self) -> None:
        self.step, self.engaged, self.released, self.value = -1, False, False, 0.0

    def update(self, lean: TrunkLean, deficit: float, late: float, s: float, step: int, dt: float,
               stalling: bool = True) -> float:
        """The lean [rad] after one control period ``dt`` [s] in step ``step`` (0-based); not
        engaged unless ``stalling`` (once engaged it holds until released)."""
        if step != self.step:  # a touchdown: armed again
            self.step, self.engaged, self.released = step, False, False
        target = 0.0
        may_engage = stalling and s <= ENGAGE_BY  # a late lean throws a slow hip back
        if not self.released and s >= 0.0 and (self.engaged or may_engage):
            target = lean_angle(lean.gain, lean.deadband, deficit, late, s, LATCH_WINDOW)
            if target > 0.0:
                self.engaged = True
            elif self.engaged:
                self.released = True
        limit = lean.rate * dt
        self.value += min(max(target - self.value, -limit), limit)
        return self.value
