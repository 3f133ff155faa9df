"""References for a robot controller: a solved step resampled at a fixed rate over N steps.

Between the collocation points the rows follow the transcription's own interpolant
(:meth:`ocp.transcription.Transcription.interpolate`; Hermite–Simpson: accelerations and
torques quadratic through node, midpoint and node, the chart's coordinates y integrated
twice from the interval's start), mapped to Xe through the phase's chart, as the
verification does.  At the nodes it gives the rows exactly; at a Hermite–Simpson midpoint
the rates and torques exactly and the coordinates y within h²·|a₀ − 2a_m + a₁|/96 of the
row (the midpoint's y is the Hermite cubic's, which the quartic of the integrated
accelerations misses by that much; the interpolant's θ̇ is exactly dθ/dt).

Step k+1 is step k with the legs relabeled, (q0, q1, q2) ↔ (q5, q4, q3) and Γ1…Γ6 ↔ Γ6…Γ1,
the time shifted by the period T = d/v and the hip's x by the step d.

Columns of :func:`resample`'s table (``REFERENCE_COLUMNS``, SI units, angles in rad):
``t`` [s]; ``step`` (0, 1, …); ``phase``; ``stance`` (the side of the step's first stance
foot: L on even steps); ``contact_L``, ``contact_R`` (each foot's mode: none, flat, heel,
toe); ``theta_J`` [rad], ``dtheta_J`` [rad/s] and ``G_J`` [N·m] for each joint J of
``models.JOINTS`` (ankle_L, knee_L, hip_L, hip_R, knee_R, ankle_R; θ as in docs/model.md,
knee flexion ≥ 0; Γ the motor torque, on the RK knee the bar's, which turns r1/(r1+r2)·θ);
``xH``, ``zH`` [m] and ``q6`` [rad], the hip and the trunk.
"""
from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from biped_fileio import atomic_write_text
from gaits.trajectory import Trajectory
from models import COORDINATES, JOINTS
from models.kinematics import NQ, NU, RELABEL, TRUNK, joint_angles
from ocp.transcription import make_transcription

REFERENCE_COLUMNS = (["t", "step", "phase", "stance", "contact_L", "contact_R"]
                     + [f"theta_{j}" for j in JOINTS] + [f"dtheta_{j}" for j in JOINTS]
                     + [f"G_{j}" for j in JOINTS] + ["xH", "zH", "q6"])


class Interpolant:
    """One step's rows as the transcription interpolates them.

    Parameters
    ----------
    tr : the rows; ``tr.method`` is the transcription unless ``method`` is given
    coordinate_maps : per phase name, (indices in X of the chart's coordinates y,
        (y, ẏ, ÿ) → (X, Ẋ, Ẍ)) (:meth:`gaits.builder.GaitBuilder.coordinate_maps`); by
        default built from ``tr``'s knee, parameters, gait and step.  Without a gait Xe is
        interpolated itself (the same in single support, where every joint angle is a
        coordinate of the chart).
    """

    def __init__(self, tr: Trajectory, method: str | None = None, coordinate_maps: dict | None = None):
        if (method or tr.method) is None:
            raise ValueError("method: the transcription is unknown (give it, or read the CSV with its JSON)")
        self.tr, self.scheme = tr, make_transcription(method or tr.method)
        if coordinate_maps is None and tr.gait is not None and tr.knee is not None:
            from gaits.builder import GaitBuilder
            coordinate_maps = GaitBuilder(tr.model(), tr.gait).coordinate_maps(tr.step)
        self.maps = coordinate_maps
        self.phases = tr.phase_rows()
        self.starts = np.array([tr.t[r[0]] for r in self.phases])

    def phase_at(self, t: float) -> int:
        """Index of the phase at step time ``t`` [s]: a boundary belongs to the later phase."""
        return int(np.clip(np.searchsorted(self.starts, t, side="right") - 1, 0, len(self.phases) - 1))

    def at(self, t: np.ndarray, phase: int | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(X, Ẋ, Γ) at step times ``t`` [s] ((k, 9), (k, 9), (k, 6)), in phase ``phase``
        (default: :meth:`phase_at` of each time)."""
        t = np.atleast_1d(np.asarray(t, float))
        idx = np.array([self.phase_at(x) if phase is None else phase for x in t])
        X, dX, G = np.zeros((len(t), NQ)), np.zeros((len(t), NQ)), np.zeros((len(t), NU))
        for i in np.unique(idx):
            sel = idx == i
            X[sel], dX[sel], G[sel] = self._phase(int(i), t[sel])
        return X, dX, G

    def _phase(self, i: int, t: np.ndarray):
        tr, rows, ni = self.tr, self.phases[i], self.scheme.n_inner
        name = str(tr.phase[rows[0]])
        coords, fn = self.maps[name] if self.maps else (tuple(range(NQ)), None)
        coords = list(coords)
        nodes = rows[::ni + 1]
        k = np.clip(np.searchsorted(tr.t[nodes], t, side="right") - 1, 0, len(nodes) - 2)
        Y, V, A, U = (np.zeros((len(t), n)) for n in (len(coords), len(coords), len(coords), NU))
        for j in np.unique(k):
            a, b, sel = nodes[j], nodes[j + 1], k == j
            h = tr.t[b] - tr.t[a]
            s = (t[sel] - tr.t[a]) / h
            ua = lambda r: np.r_[tr.ddX[r, coords], tr.G[r]]  # noqa: E731  accelerations ride with Γ
            y, v, u = self.scheme.interpolate(s, h, tr.X[a, coords], tr.dX[a, coords], tr.ddX[a, coords],
                                              tr.X[b, coords], tr.dX[b, coords], tr.ddX[b, coords],
                                              [tr.ddX[r, coords] for r in range(a + 1, b)],
                                              ua(a), [ua(r) for r in range(a + 1, b)], ua(b))
            Y[sel], V[sel], A[sel], U[sel] = y, v, u[:, :len(coords)], u[:, len(coords):]
        if fn is None:
            return Y, V, U
        X, dX, _ = fn(Y.T, V.T, A.T)  # mapped over the columns
        return np.array(X).T, np.array(dX).T, U


def resample(tr: Trajectory, rate: float, steps: int = 1, method: str | None = None,
             coordinate_maps: dict | None = None) -> dict[str, np.ndarray]:
    """The references at ``rate`` [Hz] over ``steps`` steps, times j/rate < steps·T.

    Returns the columns ``REFERENCE_COLUMNS`` by name (see the module's docstring).
    """
    if not rate > 0 or steps < 1:
        raise ValueError(f"rate and steps must be > 0, got {rate}, {steps}")
    interp, T = Interpolant(tr, method, coordinate_maps), tr.period
    d = tr.step if tr.step is not None else float(tr.X[-1, 7] - tr.X[0, 7])
    t = np.arange(int(np.ceil(steps * T * rate - 1e-9))) / rate
    k = np.minimum(np.floor(t / T + 1e-12).astype(int), steps - 1)
    tau = np.clip(t - k * T + tr.t[0], tr.t[0], tr.t[-1])
    X, dX, G = interp.at(tau)
    odd = k % 2 == 1
    X[odd], dX[odd], G[odd] = X[odd][:, RELABEL], dX[odd][:, RELABEL], G[odd][:, ::-1]
    X[:, 7] += k * d
    ph = np.array([interp.phase_at(x) for x in tau])
    name = np.array([str(tr.phase[interp.phases[i][0]]) for i in ph])
    cL = np.array([str(tr.contact_L[interp.phases[i][0]]) for i in ph])
    cR = np.array([str(tr.contact_R[interp.phases[i][0]]) for i in ph])
    out = {"t": t, "step": k, "phase": name, "stance": np.where(odd, "R", "L"),
           "contact_L": np.where(odd, cR, cL), "contact_R": np.where(odd, cL, cR)}
    th, dth = joint_angles(X), joint_angles(dX)
    for j, joint in enumerate(JOINTS):
        out[f"theta_{joint}"], out[f"dtheta_{joint}"], out[f"G_{joint}"] = th[:, j], dth[:, j], G[:, j]
    out.update(xH=X[:, COORDINATES.index("xH")], zH=X[:, COORDINATES.index("zH")], q6=X[:, TRUNK])
    return {c: out[c] for c in REFERENCE_COLUMNS}


def references_csv(table: dict[str, np.ndarray]) -> str:
    """:func:`resample`'s table as CSV text (a header of ``REFERENCE_COLUMNS``, a row per sample)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(REFERENCE_COLUMNS)
    cols = [table[c] for c in REFERENCE_COLUMNS]
    for k in range(len(table["t"])):
        w.writerow([c[k] if c.dtype.kind in "iUO" else repr(float(c[k])) for c in cols])
    return buf.getvalue()


def write_references(table: dict[str, np.ndarray], path: str | Path) -> Path:
    """Write :func:`references_csv` to ``path`` atomically; returns it."""
    atomic_write_text(Path(path), references_csv(table))
    return Path(path)
