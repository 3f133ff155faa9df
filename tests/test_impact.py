"""The inelastic impact map: contact velocity vanishes, momentum balances, energy does not rise."""
from __future__ import annotations

import itertools

import numpy as np
import pytest

from tests.conftest import random_state

MODES = ("flat", "heel", "toe")
CASES = [(side, mode, other) for side in "LR" for mode, other in itertools.product(MODES, (None,) + MODES)]
#: A fixed integer seed per case (hash() of a tuple with strings is salted per process, so
#: it gave every run other states and a failure could not be reproduced).
SEEDED = [(seed, *case) for seed, case in enumerate(CASES)]


def arr(x) -> np.ndarray:
    return np.array(x, dtype=float)


@pytest.mark.parametrize("seed,side,mode,other", SEEDED)
def test_impact_map(model, seed, side, mode, other):
    X, dXm = random_state(np.random.default_rng(seed))
    dXp, imp, imp_other = (arr(v) for v in model.impact_map(side, mode, other)(X, dXm))
    dXp = dXp.ravel()
    other_side = "R" if side == "L" else "L"
    A = arr(model.contact_jacobian(side, mode)(X))
    np.testing.assert_allclose(A @ dXp, 0, atol=1e-10)
    generalized = A.T @ imp.ravel()
    if other is None:
        assert imp_other.size == 0
    else:
        A2 = arr(model.contact_jacobian(other_side, other)(X))
        np.testing.assert_allclose(A2 @ dXp, 0, atol=1e-10)
        generalized += A2.T @ imp_other.ravel()
    D = arr(model.D(X))
    np.testing.assert_allclose(D @ (dXp - dXm), generalized, rtol=1e-9, atol=1e-9)
    T = lambda v: 0.5 * v @ D @ v  # noqa: E731
    assert T(dXp) <= T(dXm) * (1 + 1e-12)


def test_impact_keeps_velocity_already_compatible(model):
    """A motion that already satisfies the contact is left unchanged, with zero impulse."""
    X, dX = random_state(np.random.default_rng(9))
    A = arr(model.contact_jacobian("R", "flat")(X))
    _, _, Vt = np.linalg.svd(A)
    dX_ok = Vt[3:].T @ np.random.default_rng(1).normal(size=6)
    dXp, imp, _ = model.impact_map("R", "flat")(X, dX_ok)
    np.testing.assert_allclose(arr(dXp).ravel(), dX_ok, atol=1e-10)
    np.testing.assert_allclose(arr(imp), 0, atol=1e-9)
