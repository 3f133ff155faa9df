"""Checks of the flight phases of a solved gait, from the physics of a body in free fall.

With both feet in the air the only external force on the robot is gravity, acting at its
centre of mass G; the motor torques are internal.  So on every flight row

    F_L = F_R = 0,   ẍ_G = 0,   z̈_G = −g,   Ḣ_G = 0,

G and the angular momentum H_G about it from the model's masses and points
(:attr:`models.BipedModel.centroidal`), evaluated on the rows' own X, Ẋ, Ẍ, not on the
transcription's equations.  The figures [unit]:

flight_force [N, N·m]                  largest |component| of the contact forces of flight rows
flight_com_acceleration [m/s²]         largest |ẍ_G| and |z̈_G + g| over flight rows
flight_angular_momentum [kg·m²/s]      largest |H_G − H_G at the phase's first row| over each
                                       flight phase's rows
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from models import BipedModel

if TYPE_CHECKING:
    from gaits.trajectory import Trajectory

#: Thresholds of the flight checks in ``biped verify`` (units above), beside
#: :data:`gaits.verify.THRESHOLDS`.  The rows satisfy the dynamics at the collocation points
#: to Ipopt's tolerance, so G̈ is exact there (measured ≤ 7e-13 m/s² on run).  H_G changes
#: between the rows by the scheme's integration error, which the local error bounds; measured
#: on verified runs (|H_G| = 2.02 kg·m²/s on CK at 2.5 m/s): 5e-4 … 1.7e-3 at a 0.5 m step,
#: 6.8e-3 at a free step of 0.9 m, where the local error is near its 1e-4 threshold.
FLIGHT_THRESHOLDS = {"flight_force": 1e-9, "flight_com_acceleration": 1e-6, "flight_angular_momentum": 1e-2}


def flight_rows(tr: Trajectory) -> list[np.ndarray]:
    """Indices of the rows of each flight phase (both feet in the air), in time order."""
    air = (np.asarray(tr.contact_L) == "none") & (np.asarray(tr.contact_R) == "none")
    return [rows for rows in tr.phase_rows() if air[rows].all()]


def flight_figures(model: BipedModel, tr: Trajectory) -> dict[str, float]:
    """The figures of the module on ``tr``'s flight rows (empty without flight)."""
    phases = flight_rows(tr)
    if not phases:
        return {}
    g, fig = float(model.params.g), dict.fromkeys(FLIGHT_THRESHOLDS, 0.0)
    for rows in phases:
        forces = np.abs(np.c_[tr.FL[rows], tr.FR[rows]])
        fig["flight_force"] = max(fig["flight_force"], float(forces.max()))
        H0 = None
        for k in rows:
            _, _, ddG, H = (np.array(v).ravel() for v in model.centroidal(tr.X[k], tr.dX[k], tr.ddX[k]))
            fig["flight_com_acceleration"] = max(fig["flight_com_acceleration"], abs(ddG[0]), abs(ddG[1] + g))
            H0 = H[0] if H0 is None else H0
            fig["flight_angular_momentum"] = max(fig["flight_angular_momentum"], abs(H[0] - H0))
    return fig
