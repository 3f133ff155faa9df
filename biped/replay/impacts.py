"""What happens at each touchdown of a replay, against the plan's impact.

The plan's impact is instantaneous and perfectly inelastic: D·(Ẋ⁺ − Ẋ⁻) = Acᵀ·Λ, Ac·Ẋ⁺ = 0
(``BipedModel.impact_map``), the rear foot leaving (ss) or staying flat (ds-ss).  MuJoCo's
contact is soft and takes time.  :class:`ImpactProbe` measures, per touchdown:

- ``phase``: the phase s at the touchdown (the plan lands at s = 1) [1];
- ``landing_vz``: the landing heel's and toe's vertical velocity just before [m/s], and the
  plan's (its last row);
- ``hip_velocity``: (ẋH, żH) before the impact, after it (``IMPACT_WINDOW`` later), the rigid
  impact map's prediction from MuJoCo's state before, and the plan's before and after [m/s];
- ``joint_rate_error``: max |θ̇_MuJoCo − θ̇_rigid| after the impact [rad/s];
- ``rear_lift_delay``: from the touchdown until the rear sole carries no force [s] (the plan's:
  0 for ss, the double support's duration for ds-ss);
- ``peak_force``: the largest normal force on the landing sole during the impact [m·g].
"""
from __future__ import annotations

import numpy as np

from biped.replay.mj import SOLES, MjBiped
from biped.replay.control import IMPACT_WINDOW, Terms
from gaits.margins import vertical_rate
from models import COORDINATES
from models.kinematics import other_side

HIP = [COORDINATES.index("xH"), COORDINATES.index("zH")]


class ImpactProbe:
    """Measures the touchdowns of one replay (see the module's docstring)."""

    def __init__(self, terms: Terms, plan_columns: dict[str, np.ndarray],
                 closing_impact: tuple[str, str | None], weight: float) -> None:
        self.terms, self.weight = terms, weight
        model = terms.model
        self.rigid = model.impact_map("R", *closing_impact)  # the plan's own landing
        dX0 = plan_columns["dX"][0]
        X1, dX1 = plan_columns["X"][-1], plan_columns["dX"][-1]
        self.plan = {"landing_vz": {p: vertical_rate(model, "R", p, X1, dX1) for p in ("heel", "toe")},
                     "hip_before": dX1[HIP].tolist(), "hip_after": dX0[HIP].tolist()}
        self.log: list[dict] = []
        self._open: dict | None = None

    def touchdown(self, sim: MjBiped, X: np.ndarray, dX: np.ndarray, stance: str, s: float) -> None:
        """At a detected touchdown, before the legs switch: (X, Ẋ) in the old plan frame."""
        self.close()
        landing = other_side(stance)
        vz = {p: float(sim.site_velocity(f"{p}_{landing}")[1]) for p in ("heel", "toe")}
        dX_rigid = self.terms.P @ np.array(self.rigid(X, dX)[0]).ravel()  # new plan frame
        self._open = {"t": float(sim.data.time), "phase": float(s), "rear": stance,
                      "landing": landing, "landing_vz": vz, "plan_landing_vz": self.plan["landing_vz"],
                      "hip_velocity_before": dX[HIP].tolist(), "dX_rigid": dX_rigid,
                      "rear_lift_delay": None, "peak_force": 0.0}

    def update(self, sim: MjBiped, dX_plan_frame: np.ndarray, contacts: dict[str, float]) -> None:
        """Every time step: the rear foot's lift-off, the landing force, the post-impact rates."""
        e = self._open
        if e is None:
            return
        dt = float(sim.data.time) - e["t"]
        if e["rear_lift_delay"] is None and contacts.get(SOLES[e["rear"]], 0.0) <= 0.0:
            e["rear_lift_delay"] = dt
        if dt <= IMPACT_WINDOW:
            e["peak_force"] = max(e["peak_force"], contacts.get(SOLES[e["landing"]], 0.0) / self.weight)
        elif "hip_velocity_after" not in e:
            rigid = e["dX_rigid"]
            e["hip_velocity_after"] = dX_plan_frame[HIP].tolist()
            e["hip_velocity_rigid"] = rigid[HIP].tolist()
            e["joint_rate_error"] = float(np.abs(self.terms.T @ (dX_plan_frame - rigid)).max())

    def close(self) -> None:
        """Files the open touchdown (at the next one, or at the end of the replay)."""
        if self._open is not None:
            e = {k: v for k, v in self._open.items() if k != "dX_rigid"}
            e["plan_hip_velocity_before"] = self.plan["hip_before"]
            e["plan_hip_velocity_after"] = self.plan["hip_after"]
            self.log.append(e)
        self._open = None
