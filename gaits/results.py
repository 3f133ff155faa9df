"""The result files of a gait: its trajectory CSV and summary JSON, written atomically, and
a warm start read back from a CSV.

The JSON's ``provenance`` records the command line it is given (the CLI passes its own);
:class:`gaits.trajectory.Trajectory` reads both files back.
"""
from __future__ import annotations

import json
import platform
import re
import sys
from collections.abc import Sequence
from functools import lru_cache
from pathlib import Path

import casadi
import numpy as np

from biped_fileio import atomic_write_text
from gaits.definitions import Gait
from gaits.guess import phase_guess
from gaits.solve import GaitSolution, cost_shares, estimate_impulses, impacts
from gaits.trajectory import (COLUMNS, DX, InputFileError, Trajectory,  # noqa: F401 (COLUMNS: for readers)
                              read_columns)
from gaits.version import VERSION
from models import COORDINATES, JOINTS, BipedModel
from ocp.problem import Guess


def csv_text(sol: GaitSolution) -> str:
    """The trajectory as CSV text: one row per collocation point, in time order."""
    return Trajectory.from_solution(sol).csv_text()


def summary(sol: GaitSolution, extra: dict | None = None, command: Sequence[str] | None = None) -> dict:
    """Everything a reader needs to trust and reproduce the gait; ``command``: the command
    line that produced it (default: this process's, :func:`process_command`)."""
    r, t = sol.result, sol.task
    shares = cost_shares(sol) if r.cost_terms is not None else []
    won = min((a for a in sol.attempts if a["success"] and a["intervals"] == t.intervals),
              key=lambda a: a["cost"], default=None)
    out = {
        "knee": sol.model.knee, "gait": sol.gait.name, "speed": t.speed, "step": t.step,
        "cost_criterion": t.cost, "params": sol.model.params.as_dict(),
        "constraints": sol.gait.constraints.as_dict(),
        "gait_definition": sol.gait.as_dict(),
        "phases": [{"name": p.name, "start": p.start, "duration": p.duration,
                    "contact_L": s.contact_L, "contact_R": s.contact_R, "intervals": n}
                   for p, s, n in zip(r.phases, sol.gait.phases, r.intervals)],
        "impacts": impacts(sol),
        "cost": r.cost,
        "cost_shares": dict(zip(JOINTS, shares)),
        "ipopt_status": r.status, "success": r.success, "iterations": r.iterations,
        "solve_time": r.solve_time, "nodes": t.intervals, "method": sol.method,
        "max_constraint_violation": r.max_violation,
        "winning_start": won["start"] if won else None,
        "attempts": sol.attempts,
        "multistart_events": sol.events,
        "provenance": provenance(process_command() if command is None else command),
    }
    out.update(extra or {})
    return out


def process_command() -> list[str]:
    """This process's command line: the program's name (``biped`` for the console script)
    and its arguments."""
    return [Path(sys.argv[0]).name if sys.argv and sys.argv[0] else "python", *sys.argv[1:]]


def provenance(command: Sequence[str]) -> dict:
    """What produced a result: the ``command`` line, and the versions of the package,
    Python, CasADi and the Ipopt CasADi was built with ('unknown' where they cannot be read)."""
    return {"command": list(command), **_versions(), "python": platform.python_version()}


@lru_cache(maxsize=1)
def _versions() -> dict:
    return {"package": VERSION, "casadi": casadi.__version__, "ipopt": ipopt_version()}


def ipopt_version() -> str:
    """The Ipopt version CasADi's build names (CasadiMeta.feature_list), else 'unknown'."""
    try:
        found = re.search(r"BUILD_IPOPT_VERSION=([\w.+-]+)", casadi.CasadiMeta.feature_list())
    except AttributeError:
        found = None
    return found.group(1) if found else "unknown"


def write_outputs(sol: GaitSolution, out_dir: Path, name: str, extra: dict | None = None,
                  command: Sequence[str] | None = None, failed: bool = False) -> dict[str, Path]:
    """Write NAME.json and NAME.csv (NAME.failed.csv for a failed solve, or when ``failed``:
    say, a point kept when the time budget ran out), atomically; ``command`` goes to the
    JSON's provenance (:func:`summary`).

    A failure never overwrites an earlier good NAME.csv.
    """
    out_dir = Path(out_dir)
    csv_path = out_dir / (f"{name}.csv" if sol.success and not failed else f"{name}.failed.csv")
    json_path = out_dir / f"{name}.json"
    atomic_write_text(csv_path, csv_text(sol))
    data = summary(sol, extra, command)
    data["csv"] = csv_path.name
    atomic_write_text(json_path, json.dumps(data, indent=2, allow_nan=False,
                                            default=_jsonable) + "\n")
    return {"csv": csv_path, "json": json_path}


def _jsonable(x):
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    raise TypeError(f"not JSON serializable: {type(x)}")


#: Columns of a trajectory CSV by name (:func:`gaits.trajectory.read_columns`).
read_trajectory = read_columns


def guess_from_csv(path: str | Path, gait: Gait, model: BipedModel) -> Guess:
    """A warm start from a previous solution's CSV of the same gait: each phase its own rows
    (:func:`gaits.guess.phase_guess`), at their times and with their forces.

    The impact impulses, which the CSV does not hold, are estimated from the momentum jump
    between the last row and the relabeled first row.
    """
    data = read_trajectory(path)
    tr = Trajectory.from_columns(data)
    phases = []
    for spec in gait.phases:
        rows, s, duration = _phase_span(path, gait, spec, tr)
        at = {k: getattr(tr, k)[rows] for k in ("X", "dX", "ddX", "G")}
        phases.append(phase_guess(spec, s, at, spec.contacts.stack_forces(tr.FL[rows], tr.FR[rows]), duration))
    state = lambda names, row: np.array([data[n][row] for n in names])  # noqa: E731
    P = np.array(model.relabel())
    lambdas = []
    for i, transition in enumerate(gait.transitions):
        if transition.kind != "impact":
            lambdas.append(np.zeros(0))
            continue
        end = np.flatnonzero(data["phase"] == gait.phases[i].name)[-1]
        nxt = np.flatnonzero(data["phase"] == gait.phases[(i + 1) % len(gait.phases)].name)[0]
        lambdas.append(estimate_impulses(model, gait, state(COORDINATES, end), state(DX, end),
                                         P @ state(DX, nxt), i))
    return Guess(phases, lambdas, label=f"warm-start:{Path(path).name}")


def _phase_span(path: str | Path, gait: Gait, spec, tr: Trajectory) -> tuple[np.ndarray, np.ndarray, float]:
    """(rows, normalized times s ∈ [0, 1], duration [s]) of phase ``spec`` in the CSV;
    InputFileError naming the file when the phase has fewer than 2 rows, rows out of time
    order or no duration."""
    rows = np.flatnonzero(tr.phase == spec.name)
    if len(rows) < 2:
        raise InputFileError(f"{path}: phase {spec.name!r} of gait {gait.name!r} has {len(rows)} rows, needs >= 2")
    t = tr.t[rows]
    if np.any(np.diff(t) < 0):
        raise InputFileError(f"{path}: column t is not in time order in phase {spec.name!r}")
    T = t[-1] - t[0]
    if not T > 0:
        raise InputFileError(f"{path}: phase {spec.name!r} has zero duration")
    return rows, (t - t[0]) / T, float(T)
