"""A custom gait built in Python: a flat stance, then a heel-off on the toe, then the landing.

Run as ``python examples/custom_gait.py``; the tests call :func:`main` on a small mesh.
"""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout, not installed

from gaits import Gait, PhaseSpec, TransitionSpec, solve_gait  # noqa: E402
from models import BipedModel  # noqa: E402

HEEL_OFF = Gait(
    name="heel-off",
    description="flat stance, then the stance heel lifts (toe stance), then the swing foot lands flat",
    phases=(PhaseSpec("flat", "flat", "none", duration=(0.3, 0.95), share=0.7),
            PhaseSpec("toe", "toe", "none", duration=(0.05, 0.7), share=0.3, end_grading=0.5)),
    transitions=(TransitionSpec("continuous"), TransitionSpec("impact")),
)


def main(knee: str = "CK", speed: float = 0.75, step: float = 0.5, intervals: int | None = None):
    """Solve and verify :data:`HEEL_OFF`; prints the cost and the verdict, returns the solution."""
    sol = solve_gait(BipedModel(knee), HEEL_OFF, speed=speed, step=step, intervals=intervals)
    report = sol.verify() if sol.success else None
    print(f"{knee} {HEEL_OFF.name}: {sol.result.status}, cost {sol.result.cost:.4g}, "
          f"phases {[round(p.duration, 3) for p in sol.result.phases]} s, "
          f"verified {report.passed if report else False}")
    return sol


if __name__ == "__main__":
    main()
