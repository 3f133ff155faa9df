"""Golden summaries of small solves: a guard against an unintended change of optimum.

Each case is a gait solved on a small mesh from the default strategy; the summary holds
the cost, each joint's share, the phase durations and the impact impulses.  These tests
do not say that the physics is right (the model, impact, wrench and re-simulation tests
do); they fail when a change moves an optimum while every invariant still holds (another
local optimum, a changed constraint or start), so that such a move has to be deliberate:
regenerate with tests/golden/regenerate.py and explain the diff in the commit.

Tolerances.  casadi is not pinned (>= 3.6), and a patch release of CasADi or Ipopt
changes the round-off and so the iterates' path; Ipopt stops at a KKT error of 1e-8, not
at the exact optimum.  The summaries are therefore compared loosely enough to survive
that, and tightly enough to catch a real move (the local optima of this problem are some
10 % apart, see gaits/solve.py):

- cost C [N²·m·s]: rel 1e-4 (the cost is stationary at the optimum, so it moves least);
- shares of C per joint [-]: abs 1e-4;
- phase durations [s]: abs 1e-6 (a duration at its bound is held to Ipopt's bound
  relaxation, 1e-8 relative);
- impulses [N·s, N·m·s]: abs 1e-3 (first order in the variables, of order 10 N·s).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

GOLDEN = Path(__file__).with_name("golden")
CASES = {"ss_CK": ("CK", "ss"), "ss_RK": ("RK", "ss"), "ds-ss_CK": ("CK", "ds-ss")}
#: See the module docstring: cost relative; shares [-], durations [s], impulses [N·s] absolute.
TOLERANCES = {"cost": 1e-4, "shares": 1e-4, "durations": 1e-6, "impulses": 1e-3}


def summary(name: str) -> dict:
    from gaits.builder import StepTask
    from gaits.definitions import get_gait
    from gaits.solve import cost_shares, impacts, solve_gait
    from models import BipedModel
    knee, gait = CASES[name]
    sol = solve_gait(BipedModel(knee), get_gait(gait), StepTask(0.75, 0.5, intervals=12))
    assert sol.success, sol.result.status
    return {"cost": sol.result.cost, "shares": cost_shares(sol),
            "durations": [ph.duration for ph in sol.result.phases],
            "impulses": [v for imp in impacts(sol) for v in imp["impulse_R"] + imp["impulse_L"]]}


@pytest.mark.parametrize("name", sorted(CASES))
def test_summary_matches_golden(name):
    golden = json.loads((GOLDEN / f"{name}.json").read_text())
    got = summary(name)
    assert got["cost"] == pytest.approx(golden["cost"], rel=TOLERANCES["cost"])
    for key in ("shares", "durations", "impulses"):
        np.testing.assert_allclose(got[key], golden[key], rtol=0, atol=TOLERANCES[key], err_msg=key)
