"""A parameter study: the RK cost for a few shin-circle radii r1 (the thigh's r2 fixed).

Run as ``python examples/parameter_study.py``; the tests call :func:`main` on a small mesh.
"""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout, not installed

from gaits import GAITS, GaitSolver  # noqa: E402
from models import BipedModel, RobotParams  # noqa: E402


def main(values=(0.04, 0.06, 0.08), speed: float = 0.75, step: float = 0.5,
         intervals: int = 40) -> list[tuple[float, float, bool]]:
    """(r1 [m], cost [N²·m·s], solved) for each r1 in ``values``; prints a table."""
    rows = []
    print(f"{'r1 [m]':>8} {'cost':>10}  status")
    for r1 in values:
        model = BipedModel("RK", RobotParams.default().replace(r1=r1))
        sol = GaitSolver(model, GAITS["ss"], intervals=intervals).solve(speed, step)
        rows.append((r1, sol.result.cost, sol.success))
        print(f"{r1:>8.3f} {sol.result.cost:>10.5g}  {sol.result.status}")
    return rows


if __name__ == "__main__":
    main()
