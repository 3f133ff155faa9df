"""The running table of ``make running`` (docs/running.md): every ``biped solve`` of a folder
(NAME.json and its rows), with its landing and where the torque bound binds.

Columns of ``running.csv``:

knee, speed [m/s], step [m], torque_bound [N·m], cost, status, verified
stance, flight [s]          the durations of the phases on the ground and in the air
landing_speed [m/s]         largest |ṗ| of a landing point just before the impact
landing_normal_speed [m/s]  its component into the ground
impact_loss [J]             ½·ΔẊᵀ·D·ΔẊ of the step's impacts (:mod:`gaits.landing`)
binding                     each motor at the bound, |Γ| ≥ bound − 1e-3 N·m, with the phase
                            and the share of that phase's rows where it is, "knee_L stance 38%"

Run it as ``python -m biped.batch.running FOLDER``.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from biped.batch.summary import write_rows
from biped.batch.walkrun import BINDING_TOLERANCE
from gaits.trajectory import Trajectory
from models import JOINTS

COLUMNS = ("knee", "speed", "step", "torque_bound", "cost", "status", "verified", "stance", "flight",
           "landing_speed", "landing_normal_speed", "impact_loss", "binding", "csv")


def binding(tr: Trajectory, bound: float | None) -> str:
    """The motors at the bound, per phase, with the share of the phase's rows [%]."""
    if bound is None:
        return ""
    at = np.abs(tr.G) >= bound - BINDING_TOLERANCE
    out = []
    for j, joint in enumerate(JOINTS):
        for rows in tr.phase_rows():
            share = at[rows, j].mean()
            if share > 0:
                out.append(f"{joint} {tr.phase[rows[0]]} {100 * share:.0f}%")
    return ", ".join(out)


def durations(tr: Trajectory) -> dict[str, float]:
    """Time [s] on the ground (a foot down) and in flight (both feet up) over the step."""
    air = (np.asarray(tr.contact_L) == "none") & (np.asarray(tr.contact_R) == "none")
    out = {"stance": 0.0, "flight": 0.0}
    for rows in tr.phase_rows():
        out["flight" if air[rows].all() else "stance"] += float(tr.t[rows[-1]] - tr.t[rows[0]])
    return out


def running_row(folder: Path, json_path: Path) -> dict:
    """One row of ``running.csv`` from a ``biped solve`` JSON."""
    data = json.loads(json_path.read_text())
    bound = data["constraints"].get("torque_bound")
    row = dict(knee=data["knee"], speed=data["speed"], step=data["step"], torque_bound=bound,
               cost=data["cost"], status=data["ipopt_status"], verified=data.get("verified") is True,
               csv=data["csv"])
    figures = data.get("verification", {})
    row.update({k: figures.get(k, float("nan")) for k in ("landing_speed", "landing_normal_speed", "impact_loss")})
    if data["success"]:
        tr = Trajectory.from_csv(folder / data["csv"])
        row.update(durations(tr), binding=binding(tr, bound))
    return row


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1 or not Path(args[0]).is_dir():
        print("usage: python -m biped.batch.running FOLDER (a folder of biped solve outputs)", file=sys.stderr)
        return 2
    folder = Path(args[0])
    rows = [running_row(folder, p) for p in sorted(folder.glob("*.json")) if "replay" not in p.stem]
    write_rows(rows, folder / "running.csv", COLUMNS)
    print(f"wrote {folder / 'running.csv'} ({len(rows)} solves)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
