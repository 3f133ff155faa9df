"""Trunk lean: a lever within the step that acts before mid-stance, for pushes that stall the robot.

Pushed backward early in the step, the robot must still vault over a stance ankle that is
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
one pushed forward is left to the swing-foot placement (``biped.replay.placement``).  The joint
references follow from q6 through θ = T·X: both hip joints take the change, the legs' absolute
angles stay the plan's.  The reference velocities are not changed.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from biped.replay.control import XH, Reference
from models import COORDINATES

TRUNK = COORDINATES.index("q6")
MAX_LEAN = 0.3  # Δmax [rad]: (m3/m)·s3·sin(0.3) = 6.3 cm of the centre of mass, about lp
WINDOW = (0.4, 0.5)  # (s_off, s_end): full lean up to s_off, none from mid-stance on [1]
LATE = 0.02  # no lean unless the robot is this late on its plan [s] (the undisturbed walk: < 3.6 ms)


def lean_angle(gain: float, deadband: float, deficit: float, late: float, s: float) -> float:
    """The forward lean −Δq6 ≥ 0 [rad] at phase s of a robot whose hip runs ``deficit`` [m/s]
    slower than the plan's and that is ``late`` [s] on its plan."""
    if late <= LATE:
        return 0.0
    s_off, s_end = WINDOW
    w = 1.0 if s <= s_off else min(max((s_end - s) / (s_end - s_off), 0.0), 1.0)
    return w * min(max(gain * (deficit - deadband), 0.0), MAX_LEAN)


class TrunkLean:
    """The trunk's lean forward (the module's docstring) for gain ``gain`` [rad·s/m] and dead
    band ``deadband`` [m/s]."""

    def __init__(self, gain: float, deadband: float = 0.0) -> None:
        self.gain, self.deadband = gain, deadband
        self.lean = 0.0  # the last lean applied [rad]

    def __call__(self, ref: Reference, at: dict[str, np.ndarray], dX: np.ndarray, elapsed: float,
                 s: float) -> Reference:
        """``ref`` with the trunk's angle leaned forward by :func:`lean_angle`; ``at`` the plan at
        s (its ``t``: the plan's time there), Ẋ the measured rates, ``elapsed`` [s] the time
        since the step began."""
        self.lean = lean_angle(self.gain, self.deadband, float(at["dX"][XH] - dX[XH]),
                               elapsed - float(at["t"][0]), s)
        if self.lean == 0.0:
            return ref
        X = ref.X.copy()
        X[TRUNK] -= self.lean
        return replace(ref, X=X)
