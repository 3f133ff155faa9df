"""Shared fixtures: models are built once per session (CasADi derivation takes ~0.1 s)."""
from __future__ import annotations

import numpy as np
import pytest

from models import BipedModel, RobotParams


@pytest.fixture(scope="session")
def params() -> RobotParams:
    return RobotParams.default()


@pytest.fixture(scope="session", params=["CK", "RK"])
def model(request, params) -> BipedModel:
    return BipedModel(request.param, params)


@pytest.fixture(scope="session")
def models(params) -> dict[str, BipedModel]:
    return {k: BipedModel(k, params) for k in ("CK", "RK")}


def random_state(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A random configuration X and velocity dX (angles in [-1, 1] rad, rates in [-3, 3] rad/s)."""
    X = np.concatenate([rng.uniform(-1, 1, 7), rng.uniform(-0.5, 0.5, 1), rng.uniform(0.7, 1.0, 1)])
    dX = rng.uniform(-3, 3, 9)
    return X, dX


def random_params(rng: np.random.Generator) -> RobotParams:
    """Default parameters with every field scaled by a random factor in [0.7, 1.3], kept valid."""
    base = RobotParams.default().as_dict()
    d = {k: v * rng.uniform(0.7, 1.3) for k, v in base.items() if k != "g"}
    d["s1"] = min(d["s1"], 0.9 * d["l1"])
    d["s2"] = min(d["s2"], 0.9 * d["l2"])
    d["lp"] = min(d["lp"], 0.9 * d["Lp"])
    return RobotParams(**d)
