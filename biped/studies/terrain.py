"""``make terrain``'s table (issue 20): the ``biped compare`` runs of each gait on each ground,
one folder each (``DIR/GAIT/GROUND/summary.csv``), gathered into ``DIR/summary.csv``.

One row per solve: the gait, the ground (slope [deg], stair [m]), the knee and criterion, Ipopt's
status, whether it was verified, the cost C = (1/d)∫ΓᵀΓ dt [N²·m] (or the joint-torque
criterion's), the knees' share of it, the peak motor torque max|Γ| [N·m] and whether it lies on
the torque bound, and RK/CK: the row's cost over CK's (torque criterion) on the same gait and
ground.  A row that did not converge stays a row, with its status, and no ratio.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

from biped.batch.summary import read_summary, write_rows
from gaits.definitions import Constraints
from models import JOINTS

#: A peak |Γ| within this fraction of the torque bound is on it (Ipopt ends an active bound
#: within its tolerances, 1e-8 relative; a free peak is seen 3 % below it at the closest).
AT_BOUND = 1e-4
KNEES = tuple(j for j in JOINTS if j.startswith("knee"))
COLUMNS = ("gait", "slope", "stair", "knee", "criterion", "status", "verified", "cost", "ratio_to_ck",
           "knee_share", "peak_torque", "peak_joint", "at_bound", "intervals", "csv")


def _number(text: str) -> float:
    return float(text) if text not in ("", None) else math.nan


def gathered_row(row: dict, gait: str, folder: str, bound: float) -> dict:
    """One :data:`COLUMNS` row from a ``biped compare`` summary row (text fields)."""
    peaks = {j: _number(row[f"peak_{j}"]) for j in JOINTS}
    joint = max(peaks, key=lambda j: peaks[j] if not math.isnan(peaks[j]) else -1.0)
    ok = row["success"] == "True"
    return dict(gait=gait, slope=_number(row["slope"]), stair=_number(row["stair"]), knee=row["knee"],
                criterion=row["criterion"], status=row["status"], verified=row["verified"] == "True",
                cost=_number(row["cost"]) if ok else math.nan, ratio_to_ck=math.nan,
                knee_share=sum(_number(row[f"share_{j}"]) for j in KNEES) if ok else math.nan,
                peak_torque=peaks[joint] if ok else math.nan, peak_joint=joint if ok else "",
                at_bound=bool(ok and peaks[joint] >= (1 - AT_BOUND) * bound),
                intervals=int(row["intervals"]), csv=f"{folder}/{row['csv']}")


def with_ratios(rows: list[dict]) -> list[dict]:
    """Each verified row's cost over the verified CK torque row's of its gait and ground."""
    ck = {(r["gait"], r["slope"], r["stair"]): r["cost"] for r in rows
          if r["knee"] == "CK" and r["criterion"] == "torque" and r["verified"]}
    for r in rows:
        ref = ck.get((r["gait"], r["slope"], r["stair"]))
        if ref is not None and r["verified"]:
            r["ratio_to_ck"] = r["cost"] / ref
    return rows


def gather(root: Path, bound: float | None = None) -> list[dict]:
    """The rows of every ``root/GAIT/GROUND/summary.csv``, sorted by gait, ground, knee and
    criterion, with their ratios; ``bound``: the torque bound [N·m] (default: the gaits')."""
    bound = Constraints().torque_bound if bound is None else bound
    rows = []
    for path in sorted(Path(root).glob("*/*/summary.csv")):
        folder = path.parent.relative_to(root).as_posix()
        rows += [gathered_row(r, path.parent.parent.name, folder, bound) for r in read_summary(path)]
    rows.sort(key=lambda r: (r["gait"], r["stair"] != 0, r["slope"] + r["stair"], r["knee"], r["criterion"]))
    return with_ratios(rows)


FREE_COLUMNS = ("knee", "slope", "stair", "status", "verified", "step", "cost", "csv")


def free_steps(root: Path) -> list[dict]:
    """The free-step solves, ``root/free-step/*.json`` (``biped solve --step free``): the
    optimal step length [m] and cost per knee and ground, with Ipopt's status."""
    rows = []
    for path in sorted(Path(root).glob("free-step/*.json")):
        d = json.loads(path.read_text())
        ground = d["gait_definition"].get("terrain", {"slope": 0.0, "stair": 0.0})
        rows.append(dict(knee=d["knee"], slope=ground["slope"], stair=ground["stair"], status=d["ipopt_status"],
                         verified=d.get("verified") is True, step=d["step"], cost=d["cost"],
                         csv=f"free-step/{d['csv']}" if d.get("csv") else ""))
    return rows


REPLAY_COLUMNS = ("name", "knee", "gait", "slope", "stair", "control", "steps_requested", "steps_completed", "completed",
                  "fell_at", "fall_reason", "mean_speed", "planned_speed", "worst_tracking_error", "within_bound")


def replays(root: Path) -> list[dict]:
    """The MuJoCo walks, ``root/replay/*.json`` (``biped replay --steps 10``): steps
    completed of those asked, on which ground (the replay's own record of its terrain),
    the mean speed [m/s] against the plan's and the worst tracking error [rad]."""
    rows = []
    for path in sorted(Path(root).glob("replay/*.json")):
        d = json.loads(path.read_text())
        ground = d.get("terrain") or {}
        rows.append({k: d.get(k) for k in REPLAY_COLUMNS} | dict(name=path.stem, slope=ground.get("slope", 0.0),
                                                                 stair=ground.get("stair", 0.0)))
    return rows


def write_summary(root: str | Path) -> Path:
    """``root/summary.csv`` (:data:`COLUMNS`), ``root/free_step.csv`` (:data:`FREE_COLUMNS`),
    ``root/replay.csv`` (:data:`REPLAY_COLUMNS`) and the figure ``root/cost_vs_terrain.png``;
    returns the summary's path."""
    from biped.figures.terrain import terrain_figure

    root = Path(root)
    rows = gather(root)
    write_rows(rows, root / "summary.csv", COLUMNS)
    write_rows(free_steps(root), root / "free_step.csv", FREE_COLUMNS)
    write_rows(replays(root), root / "replay.csv", REPLAY_COLUMNS)
    terrain_figure(rows, root / "cost_vs_terrain.png")
    return root / "summary.csv"
