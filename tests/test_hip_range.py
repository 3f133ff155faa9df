"""The hip stop `hip_range`: |θ3|, |θ4| ≤ range, the thigh against the trunk.

The hip angles are written here from the generalized coordinates (X = [q0 … q6, xH, zH],
q2 and q3 the thighs, q6 the trunk, each from the vertical), not through joint_angles."""
import dataclasses

import numpy as np
import pytest

from gaits.definitions import GAITS, Constraints, GaitError, with_constraints
from gaits.margins import geometric_margins
from gaits.solve import GaitSolver


def hip_angles(X: np.ndarray) -> np.ndarray:
    """(rows, 2): trunk minus left thigh, trunk minus right thigh [rad]."""
    X = np.atleast_2d(X)
    return np.stack([X[:, 6] - X[:, 2], X[:, 6] - X[:, 3]], axis=1)


def test_hip_range_is_a_checked_setting():
    assert Constraints.from_dict({"hip_range": 1.2}).hip_range == 1.2
    assert Constraints().hip_range is None  # off by default: the built-in gaits are unchanged
    with pytest.raises(GaitError, match="hip_range"):
        Constraints(hip_range=0.0)


def test_hip_range_margin_is_the_worse_hip(models):
    X = np.zeros(9)
    X[[2, 3, 6]] = 0.9, -0.5, 0.1  # hips: 0.1 - 0.9 = -0.8, 0.1 + 0.5 = 0.6
    c = dataclasses.replace(Constraints(), hip_range=1.0)
    out = geometric_margins(models["CK"], c, X, {"L": "flat", "R": "none"}, {"R": 0.5})
    assert out["hip_range"] == pytest.approx(1.0 - np.abs(hip_angles(X)).max())
    assert "hip_range" not in geometric_margins(models["CK"], Constraints(), X, {"L": "flat", "R": "none"},
                                                {"R": 0.5})


@pytest.mark.slow
def test_a_solve_keeps_its_hips_within_the_range(models):
    """ss at 0.75 m/s on 12 intervals swings its hips to ±0.43 rad; bounded at 0.35 rad, the
    optimum keeps both within it at every row (the rows' own coordinates, not the margins)."""
    free = GaitSolver(models["CK"], GAITS["ss"], intervals=12).solve(0.75, 0.5)
    assert free.success and np.abs(hip_angles(free.trajectory.X)).max() > 0.4
    gait = with_constraints(GAITS["ss"], hip_range=0.35)
    sol = GaitSolver(models["CK"], gait, intervals=12).solve(0.75, 0.5, warm_start=free.result.as_guess())
    assert sol.success
    hips = np.abs(hip_angles(sol.trajectory.X))
    assert hips.max() <= 0.35 + 1e-6 and hips.max() > 0.35 - 1e-4  # it binds
    assert sol.result.cost > free.result.cost
