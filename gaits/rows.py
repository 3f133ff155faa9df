"""The rows of a solved gait: every collocation point's time, phase, contacts, state,
torques and contact forces, in time order (what a :class:`gaits.trajectory.Trajectory` holds)."""
from __future__ import annotations

import numpy as np

#: The row fields, in :class:`gaits.trajectory.Trajectory` order.
ROW_FIELDS = ("t", "phase", "contact_L", "contact_R", "X", "dX", "ddX", "G", "FL", "FR")
WRENCH = 3  # (Fx, Fz, M) of a foot's full contact force


def full_wrench(F: np.ndarray) -> np.ndarray:
    """A foot's force as (Fx, Fz, M) [N, N, N·m]: a heel or toe force (Fx, Fz) has no moment
    (zero), a foot in the air no force."""
    return np.r_[F, np.zeros(WRENCH - len(F))]


def solution_rows(sol) -> dict[str, np.ndarray]:
    """{t, phase, contact_L, contact_R, X, dX, ddX, G, FL, FR} at every collocation point of a
    :class:`gaits.solution.GaitSolution`, X, Ẋ, Ẍ from each phase's chart (y, ẏ, ÿ) → (X, Ẋ, Ẍ),
    Γ the motor torques, F_L and F_R :func:`full_wrench`."""
    b, nu = sol.builder, sol.model.nu
    rows: dict[str, list] = {k: [] for k in ROW_FIELDS}
    p = b.nlp_parameters(sol.task)
    for spec, ph in zip(sol.gait.phases, sol.result.phases):
        vals, state_map = ph.values, b.chart(spec).state_map
        for k in range(len(ph.t)):
            X, dX, ddX = (np.array(v).ravel() for v in state_map(vals["y"][k], vals["v"][k], vals["a"][k], p))
            FL, FR = spec.contacts.split_forces(np.asarray(vals["f"][k]))
            for key, value in (("t", ph.t[k]), ("phase", spec.name), ("contact_L", spec.contact_L),
                               ("contact_R", spec.contact_R), ("X", X), ("dX", dX), ("ddX", ddX),
                               ("G", vals["u"][k][:nu]), ("FL", full_wrench(FL)), ("FR", full_wrench(FR))):
                rows[key].append(value)
    return {k: np.array(v) for k, v in rows.items()}
