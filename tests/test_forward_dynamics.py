"""The constrained forward dynamics (models.BipedModel.forward_dynamics), checked against
the equations of motion and, independently of its Jacobians, a finite difference of the
contact points along the motion it predicts."""
from __future__ import annotations

import numpy as np
import pytest

from models import BipedModel, RobotParams
from tests.conftest import random_state

CONTACTS = [(("L", "flat"),), (("R", "heel"),), (("L", "toe"), ("R", "flat")), (("L", "heel"), ("R", "toe"))]
FOOT = {"L": 0, "R": 5}  # index of a foot's angle in X


def arr(x) -> np.ndarray:
    return np.array(x, dtype=float)


def _solve(model: BipedModel, contacts, seed: int):
    rng = np.random.default_rng(seed)
    X, dX = random_state(rng)
    G = rng.uniform(-50, 50, model.nu)
    ddX, F = (arr(v).ravel() for v in model.forward_dynamics(contacts)(X, dX, G))
    return X, dX, G, ddX, F


@pytest.mark.parametrize("contacts", CONTACTS, ids=lambda c: "+".join(f"{s}{m}" for s, m in c))
@pytest.mark.parametrize("seed", range(3))
def test_forward_dynamics_satisfy_the_equations_of_motion(model, contacts, seed):
    """D·Ẍ + H + Q − B·Γ − Acᵀ·F = 0, the model's terms evaluated one by one."""
    X, dX, G, ddX, F = _solve(model, contacts, seed)
    Ac = np.vstack([arr(model.contact_jacobian(side, mode)(X)) for side, mode in contacts])
    lhs = arr(model.D(X)) @ ddX + arr(model.H(X, dX)).ravel() + arr(model.Q(X)).ravel()
    rhs = arr(model.B(X)) @ G + Ac.T @ F
    np.testing.assert_allclose(lhs, rhs, rtol=0, atol=1e-8 * max(1.0, np.abs(rhs).max()))
    assert F.size == Ac.shape[0]


@pytest.mark.parametrize("contacts", CONTACTS, ids=lambda c: "+".join(f"{s}{m}" for s, m in c))
@pytest.mark.parametrize("seed", range(3))
def test_held_contacts_do_not_accelerate(model, contacts, seed):
    """Along X(t) = X + t·Ẋ + t²/2·Ẍ the contact points (from ``contact_point``, not the
    Jacobians) have zero second derivative at t = 0 (central difference), and a flat foot's
    angle zero angular acceleration."""
    X, dX, _, ddX, _ = _solve(model, contacts, seed)
    h = 1e-4
    path = lambda t: X + t * dX + 0.5 * t * t * ddX  # noqa: E731
    for side, mode in contacts:
        point = model.contact_point(side, mode)
        c = [arr(point(path(t))).ravel() for t in (-h, 0.0, h)]
        accel = (c[0] - 2 * c[1] + c[2]) / h**2
        np.testing.assert_allclose(accel, 0.0, atol=1e-5 * max(1.0, np.abs(ddX).max()))
        if mode == "flat":
            assert abs(ddX[FOOT[side]]) < 1e-9 * max(1.0, np.abs(ddX).max())


def test_symbolic_parameters_give_the_numeric_forward_dynamics():
    """The same forward dynamics with the radii as parameters, evaluated at their values."""
    params = RobotParams.default()
    sym = BipedModel("RK", RobotParams.symbolic(("r1", "r2"), params))
    num = BipedModel("RK", params)
    X, dX = random_state(np.random.default_rng(7))
    G = np.linspace(-20, 20, 6)
    contacts = (("L", "flat"),)
    a = [arr(v) for v in num.forward_dynamics(contacts)(X, dX, G)]
    b = [arr(v) for v in sym.forward_dynamics(contacts)(X, dX, G, [params.r1, params.r2])]
    for u, v in zip(a, b):
        np.testing.assert_allclose(u, v, rtol=1e-10, atol=1e-10)
