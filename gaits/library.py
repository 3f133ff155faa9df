"""A gait library: optimal gaits of one robot over a grid of speeds and step lengths, as data.

A :class:`GaitLibrary` holds, for one robot (its :class:`~models.params.RobotParams`), one
knee, one gait definition and one cost criterion, every point of a grid speeds × steps and
what became of it (:class:`LibraryEntry`): the Ipopt status, the verification's verdict and,
for the points that are in the library — optimal *and* verified — the trajectory.  A point
that is not in the library keeps the reason (``"solve failed: …"``, ``"not verified: …"``).

File format (one JSON object, :data:`FORMAT`, written atomically)::

    {"format": "biped-gait-library", "version": 1,
     "knee": "CK", "params": {RobotParams fields [SI]}, "gait": "ss",
     "gait_definition": {Gait.as_dict()}, "cost": "torque", "method": "hermite-simpson",
     "intervals": 60, "speeds": [m/s], "steps": [m],
     "entries": [{"speed": v, "step": d, "status": Ipopt's, "success": bool,
                  "verified": bool, "reason": "" | why not in the library,
                  "cost": C | null, "start": how it was started, "iterations": n,
                  "solve_time": s, "verification": {figures} | null,
                  "trajectory": {CSV column: [values]} | null}, …],
     "provenance": {…}}

``trajectory`` has the columns of ``biped solve``'s CSV (:data:`gaits.trajectory.COLUMNS`),
so that an entry is a :class:`~gaits.trajectory.Trajectory` with the library's knee,
robot, gait, method and cost and the entry's speed and step.
"""
from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gaits.definitions import Gait, GaitError
from gaits.trajectory import InputFileError, Trajectory
from models import RobotParams
from biped_fileio import atomic_write_text

FORMAT = "biped-gait-library"
FORMAT_VERSION = 1
#: relative tolerance of two robots' fields to count as the same robot [1]
SAME_ROBOT_RTOL = 1e-9


class LibraryError(ValueError):
    """A library file is unusable or does not fit the robot; the message says why."""


@dataclass(frozen=True)
class LibraryEntry:
    """One grid point (speed [m/s], step [m]) and what became of it.

    ``reason`` is empty exactly when the point is in the library (optimal and verified);
    then ``trajectory`` holds its rows (None otherwise).
    """

    speed: float
    step: float
    status: str
    success: bool
    verified: bool
    reason: str
    cost: float | None = None
    start: str = ""
    iterations: int = 0
    solve_time: float = 0.0
    verification: dict | None = None
    trajectory: Trajectory | None = None

    @property
    def usable(self) -> bool:
        return self.reason == "" and self.trajectory is not None

    def as_dict(self) -> dict:
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "trajectory"}
        tr = self.trajectory
        out["trajectory"] = None if tr is None else {c: _column(v) for c, v in tr.columns().items()}
        return out


def _column(values: np.ndarray) -> list:
    return [str(v) for v in values] if values.dtype.kind in "US" else [float(v) for v in values]


@dataclass
class GaitLibrary:
    """Gaits of one robot, knee, gait and cost over a speeds × steps grid (module docstring)."""

    knee: str
    params: RobotParams
    gait: Gait
    cost: str
    method: str
    intervals: int
    speeds: tuple[float, ...]
    steps: tuple[float, ...]
    entries: list[LibraryEntry] = field(default_factory=list)
    provenance: dict = field(default_factory=dict)

    def gaits(self) -> list[LibraryEntry]:
        """The entries in the library (optimal and verified), in grid order."""
        return [e for e in self.entries if e.usable]

    def trajectory(self, entry: LibraryEntry) -> Trajectory:
        """An entry's rows with everything that produced them (a plan for the replay)."""
        return dataclasses.replace(entry.trajectory, knee=self.knee, params=self.params, speed=entry.speed,
                                   step=entry.step, method=self.method, gait=self.gait, cost=self.cost)

    def check_robot(self, knee: str, params: RobotParams) -> None:
        """LibraryError naming what differs unless the library is of this knee and robot."""
        if knee != self.knee:
            raise LibraryError(f"its gaits are for the {self.knee} knee, not {knee}")
        mine, theirs = self.params.as_dict(), params.as_dict()
        for name, value in mine.items():
            if not np.isclose(value, theirs[name], rtol=SAME_ROBOT_RTOL, atol=0.0):
                raise LibraryError(f"its robot has {name} = {value:g}, not {theirs[name]:g}")

    # ------------------------------------------------------------------ file
    def as_dict(self) -> dict:
        return {"format": FORMAT, "version": FORMAT_VERSION, "knee": self.knee,
                "params": self.params.as_dict(), "gait": self.gait.name,
                "gait_definition": self.gait.as_dict(), "cost": self.cost, "method": self.method,
                "intervals": self.intervals, "speeds": list(self.speeds), "steps": list(self.steps),
                "entries": [e.as_dict() for e in self.entries], "provenance": self.provenance}

    def save(self, path: str | Path) -> Path:
        """Write the library to ``path`` atomically (temporary file, then rename)."""
        path = Path(path)
        atomic_write_text(path, json.dumps(self.as_dict(), allow_nan=False) + "\n")
        return path

    @classmethod
    def from_dict(cls, data: dict, source: str = "library") -> "GaitLibrary":
        """The library of :meth:`as_dict`'s form; raises :class:`LibraryError` naming ``source``."""
        from gaits.files import gait_from_dict
        if not isinstance(data, dict) or data.get("format") != FORMAT:
            raise LibraryError(f"{source}: not a gait library (no \"format\": \"{FORMAT}\")")
        if data.get("version") != FORMAT_VERSION:
            raise LibraryError(f"{source}: library format version {data.get('version')!r}, "
                               f"this reader knows {FORMAT_VERSION}")
        try:
            gait = gait_from_dict(data["gait_definition"], f"{source}: gait_definition")
            entries = [_entry(e) for e in data["entries"]]
            return cls(str(data["knee"]), RobotParams.from_dict(data["params"]), gait, str(data["cost"]),
                       str(data["method"]), int(data["intervals"]), tuple(map(float, data["speeds"])),
                       tuple(map(float, data["steps"])), entries, dict(data.get("provenance", {})))
        except (KeyError, TypeError, ValueError, GaitError, InputFileError) as exc:
            raise LibraryError(f"{source}: not a gait library ({type(exc).__name__}: {exc})") from None

    @classmethod
    def load(cls, path: str | Path) -> "GaitLibrary":
        """Read a library file; raises :class:`LibraryError` naming it."""
        try:
            data = json.loads(Path(path).read_text())
        except FileNotFoundError:
            raise LibraryError(f"{path}: library file not found") from None
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise LibraryError(f"{path}: cannot read the library ({exc})") from None
        return cls.from_dict(data, str(path))


def _entry(d: dict) -> LibraryEntry:
    rows = d.get("trajectory")
    tr = Trajectory.from_columns({k: np.asarray(v) for k, v in rows.items()}) if rows else None
    names = [f.name for f in dataclasses.fields(LibraryEntry) if f.name != "trajectory"]
    return LibraryEntry(**{n: d[n] for n in names if n in d}, trajectory=tr)
