"""Solve a gait, then walk it in MuJoCo with ``biped replay``'s controller (needs mujoco:
``pip install 'biped-gaits[mujoco]'``).

Run as ``python examples/replay.py``; the tests call :func:`main` on a small mesh.
"""
from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout, not installed

from gaits import GAITS, solve_gait  # noqa: E402
from gaits.results import write_outputs  # noqa: E402
from models import BipedModel  # noqa: E402


def main(knee: str = "CK", steps: int = 2, speed: float = 0.75, intervals: int | None = None) -> dict | None:
    """Walk ``steps`` steps in MuJoCo; returns ``biped replay``'s report (None without mujoco)."""
    try:
        from biped.replay.walk import Controller, Plan, simulate
        from biped.replay.report import report
    except ImportError as exc:
        print(f"this example needs mujoco ({exc})")
        return None
    sol = solve_gait(BipedModel(knee), GAITS["ss"], speed=speed, step=0.5, intervals=intervals)
    with tempfile.TemporaryDirectory() as tmp:  # the replay reads biped solve's CSV and JSON
        paths = write_outputs(sol, Path(tmp), "gait")
        plan = Plan.load(paths["csv"], paths["json"])
    ctrl = Controller()
    walk, sim, probe = simulate(plan, steps, ctrl)
    rep = report(plan, walk, steps, ctrl, sim, probe)
    print(json.dumps({k: rep[k] for k in ("completed", "steps_completed") if k in rep}))
    return rep


if __name__ == "__main__":
    main()
