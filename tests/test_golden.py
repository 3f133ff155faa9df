"""Golden summaries of small solves, checked with tolerances.

Each case is a gait solved on a small mesh from the default strategy; the summary holds
the cost, each joint's share, the phase durations and the impact impulses.  A change that
moves an optimum fails here even when every invariant still holds, so it has to be
deliberate: regenerate with tests/golden/regenerate.py and explain the diff.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

GOLDEN = Path(__file__).with_name("golden")
CASES = {"ss_CK": ("CK", "ss"), "ss_RK": ("RK", "ss"), "ds-ss_CK": ("CK", "ds-ss")}
TOLERANCES = {"cost": 1e-6, "shares": 1e-6, "durations": 1e-8, "impulses": 1e-5}  # rel, abs, abs [s], abs [N·s]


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
