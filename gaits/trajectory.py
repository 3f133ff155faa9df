"""The rows of a solved gait, one type for the solver, the verification, the CSV and the figures.

A :class:`Trajectory` holds one row per collocation point of one step, in time order (a
phase boundary appears twice, before and after it), with the full-model quantities, and,
when known, what produced it: the knee, the robot parameters, the speed, the step, the
transcription and the gait.  It owns its CSV round-trip (:meth:`Trajectory.to_csv`,
:meth:`Trajectory.from_csv`, which also reads the solve JSON beside the CSV for the rest).

CSV columns (``COLUMNS``, SI units, angles in rad): ``t, phase, contact_L, contact_R,
q0…q6, xH, zH, dq0…dzH, ddq0…ddzH, G1…G6, FLx, FLz, FLm, FRx, FRz, FRm``.
"""
from __future__ import annotations

import csv
import dataclasses
import io
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from biped_fileio import atomic_write_text
from gaits.rows import ROW_FIELDS
from models import COORDINATES, BipedModel, RobotParams

DX = [f"d{c}" for c in COORDINATES]
DDX = [f"dd{c}" for c in COORDINATES]
TORQUES = [f"G{i}" for i in range(1, 7)]
FORCES = ["FLx", "FLz", "FLm", "FRx", "FRz", "FRm"]
TEXT_COLUMNS = ("phase", "contact_L", "contact_R")
COLUMNS = ["t", *TEXT_COLUMNS, *COORDINATES, *DX, *DDX, *TORQUES, *FORCES]
#: The array fields of a :class:`Trajectory` and their CSV columns.
BLOCKS = {"X": list(COORDINATES), "dX": DX, "ddX": DDX, "G": TORQUES, "FL": FORCES[:3], "FR": FORCES[3:]}
#: Rows less than this apart are one instant [s]: a phase boundary written twice, its two
#: times summed from the durations in different orders (they differ by a few ulp).
TIME_RESOLUTION = 1e-9


def distinct_instants(t: np.ndarray) -> np.ndarray:
    """Mask of the rows that start a new instant: the first row, and every row later than the
    one before it by more than ``TIME_RESOLUTION``, i.e. keep row k when t_k − t_(k−1) > 1e-9 s.

    Parameters
    ----------
    t : (n,) the rows' times, non-decreasing [s]

    Returns
    -------
    (n,) bool; ``t[mask]`` is strictly increasing
    """
    t = np.asarray(t, dtype=float)
    return np.r_[True, np.diff(t) > TIME_RESOLUTION]


class InputFileError(ValueError):
    """A trajectory file (a warm start, the CSV to verify or plot) is unusable; the message
    names the file and the problem."""


@dataclass
class Trajectory:
    """Rows of a gait at its collocation points (as in the CSV).

    Attributes
    ----------
    t : (n,) time from the step's start [s]
    phase, contact_L, contact_R : (n,) phase name and each foot's contact mode
    X, dX, ddX : (n, 9) Xe = [q0…q6, xH, zH] [rad, m] and its rates
    G : (n, 6) motor torques [N·m];  FL, FR : (n, 3) each foot's wrench (Fx, Fz, M) [N, N·m]
    knee, params, speed [m/s], step [m], method, gait, cost : what produced the rows, when
        known (None otherwise: rows read from a CSV alone)
    """

    t: np.ndarray
    phase: np.ndarray
    contact_L: np.ndarray
    contact_R: np.ndarray
    X: np.ndarray
    dX: np.ndarray
    ddX: np.ndarray
    G: np.ndarray
    FL: np.ndarray
    FR: np.ndarray
    knee: str | None = None
    params: RobotParams | None = None
    speed: float | None = None
    step: float | None = None
    method: str | None = None
    gait: object | None = None  # gaits.definitions.Gait
    cost: str | None = None

    # ------------------------------------------------------------ constructors
    @classmethod
    def from_solution(cls, sol) -> "Trajectory":
        """From a :class:`gaits.solve.GaitSolution` (rows and what produced them), or from
        :func:`gaits.solve.trajectory`'s dict of rows alone."""
        if isinstance(sol, cls):
            return sol
        if isinstance(sol, dict):
            return cls(*(sol[name] for name in ROW_FIELDS))
        return sol.trajectory

    @classmethod
    def from_columns(cls, d: dict, **meta) -> "Trajectory":
        """From CSV columns by name (:func:`read_columns`); ``meta``: the optional fields."""
        blocks = {k: np.column_stack([np.asarray(d[n], float) for n in names]) for k, names in BLOCKS.items()}
        return cls(np.asarray(d["t"], float), *(np.asarray(d[c]) for c in TEXT_COLUMNS), **blocks, **meta)

    @classmethod
    def from_csv(cls, path: str | Path, json_path: str | Path | None = None) -> "Trajectory":
        """Read ``biped solve``'s CSV and, if it exists, its summary JSON (default: beside the
        CSV, same stem) for the knee, parameters, speed, step, method and gait.

        Raises :class:`InputFileError` naming the file."""
        path = Path(path)
        given = json_path is not None
        json_path = Path(json_path) if given else path.with_suffix(".json")
        columns = read_columns(path)
        meta = read_meta(json_path) if given or json_path.exists() else {}
        return cls.from_columns(columns, **meta)

    # ----------------------------------------------------------------- access
    def __len__(self) -> int:
        return len(self.t)

    def __getitem__(self, name: str):
        """A CSV column by name (``tr["G1"]``, ``tr["contact_R"]``), or a field (``tr["speed"]``)."""
        for block, names in BLOCKS.items():
            if name in names:
                return getattr(self, block)[:, names.index(name)]
        if name in {f.name for f in dataclasses.fields(self)}:
            return getattr(self, name)
        raise KeyError(name)

    def columns(self) -> dict[str, np.ndarray]:
        """Every CSV column by name."""
        return {c: self[c] for c in COLUMNS}

    def phase_rows(self) -> list[np.ndarray]:
        """Row indices of each phase, in time order."""
        cuts = [0] + [k for k in range(1, len(self.t)) if self.phase[k] != self.phase[k - 1]] + [len(self.t)]
        return [np.arange(a, b) for a, b in zip(cuts[:-1], cuts[1:])]

    def model(self) -> BipedModel:
        """The model of the rows (needs ``knee``; default parameters when ``params`` is None)."""
        if self.knee is None:
            raise ValueError("trajectory: the knee is unknown (read the CSV with its JSON)")
        return BipedModel(self.knee, self.params)

    @property
    def period(self) -> float:
        """Duration of the step [s]."""
        return float(self.t[-1] - self.t[0])

    # -------------------------------------------------------------------- CSV
    def csv_text(self) -> str:
        """The rows as CSV text (``COLUMNS``), every number as Python's shortest repr."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(COLUMNS)
        nums = np.column_stack([self.X, self.dX, self.ddX, self.G, self.FL, self.FR])
        for k in range(len(self.t)):
            w.writerow([repr(float(self.t[k])), self.phase[k], self.contact_L[k], self.contact_R[k],
                        *(repr(float(x)) for x in nums[k])])
        return buf.getvalue()

    def to_csv(self, path: str | Path) -> Path:
        """Write the rows to ``path`` atomically (temporary file, then rename); returns it."""
        path = Path(path)
        atomic_write_text(path, self.csv_text())
        return path


def read_meta(path: Path) -> dict:
    """The optional :class:`Trajectory` fields from a solve summary JSON; raises
    :class:`InputFileError`."""
    from gaits.definitions import Constraints, GaitError, get_gait
    from gaits.files import gait_from_dict
    try:
        meta = json.loads(Path(path).read_text())
        out = dict(knee=meta["knee"], params=RobotParams.from_dict(meta["params"]),
                   speed=float(meta["speed"]), step=float(meta["step"]), method=meta["method"],
                   cost=meta.get("cost_criterion"))
        gait = gait_from_dict(meta["gait_definition"], f"{path}: gait_definition") \
            if "gait_definition" in meta else get_gait(meta["gait"])
        if "constraints" in meta:
            gait = dataclasses.replace(gait, constraints=Constraints.from_dict(meta["constraints"]))
    except FileNotFoundError:
        raise InputFileError(f"{path}: summary JSON not found") from None
    except (json.JSONDecodeError, KeyError, TypeError, ValueError, GaitError) as exc:
        raise InputFileError(f"{path}: not a biped solve summary ({exc})") from None
    return dict(out, gait=gait)


def read_columns(path: str | Path) -> dict[str, np.ndarray]:
    """Columns of a trajectory CSV, validated; raises :class:`InputFileError`."""
    path = Path(path)
    try:
        with path.open(newline="") as fh:
            rows = list(csv.reader(fh))
    except FileNotFoundError:
        raise InputFileError(f"{path}: trajectory file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputFileError(f"{path}: cannot read trajectory file ({exc})") from None
    if not rows:
        raise InputFileError(f"{path}: trajectory file is empty")
    header, body = rows[0], rows[1:]
    missing = [c for c in COLUMNS if c not in header]
    if missing:
        raise InputFileError(f"{path}: missing columns {', '.join(missing[:5])}"
                             + (" …" if len(missing) > 5 else ""))
    if len(body) < 4:
        raise InputFileError(f"{path}: needs at least 4 rows to interpolate, got {len(body)}")
    idx = {c: header.index(c) for c in COLUMNS}
    data: dict[str, np.ndarray] = {}
    for c in COLUMNS:
        col = [r[idx[c]] if idx[c] < len(r) else "" for r in body]
        if c in TEXT_COLUMNS:
            data[c] = np.array(col)
            continue
        try:
            vals = np.array([float(v) for v in col])
        except ValueError:
            raise InputFileError(f"{path}: column {c} has a non-numeric value") from None
        if not np.all(np.isfinite(vals)):
            raise InputFileError(f"{path}: column {c} has NaN or infinite values")
        data[c] = vals
    return data
