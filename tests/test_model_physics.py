"""Physics invariants of the derived model: structure of D and C, energy, symmetry, limits."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from models import BipedModel, RobotParams
from tests.conftest import random_params, random_state

SEEDS = range(5)


def arr(x) -> np.ndarray:
    return np.array(x, dtype=float)


@pytest.mark.parametrize("seed", SEEDS)
def test_inertia_matrix_symmetric_positive_definite(model, seed):
    rng = np.random.default_rng(seed)
    X, _ = random_state(rng)
    D = arr(model.D(X))
    np.testing.assert_allclose(D, D.T, rtol=0, atol=1e-14 * np.abs(D).max())
    assert np.linalg.eigvalsh(D).min() > 0


@pytest.mark.parametrize("seed", SEEDS)
def test_kinetic_energy_is_quadratic_form_of_D(model, seed):
    X, dX = random_state(np.random.default_rng(seed))
    T = float(model.energy(X, dX)[0])
    assert T == pytest.approx(0.5 * dX @ arr(model.D(X)) @ dX, rel=1e-12)


@pytest.mark.parametrize("seed", SEEDS)
def test_Ddot_minus_2C_is_skew_and_C_dX_is_H(model, seed):
    X, dX = random_state(np.random.default_rng(seed))
    eps = 1e-6
    Ddot = (arr(model.D(X + eps * dX)) - arr(model.D(X - eps * dX))) / (2 * eps)
    C = arr(model.C(X, dX))
    N = Ddot - 2 * C
    np.testing.assert_allclose(N, -N.T, atol=1e-7 * np.abs(Ddot).max())
    np.testing.assert_allclose(C @ dX, arr(model.H(X, dX)).ravel(), rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("seed", SEEDS)
def test_gravity_is_gradient_of_potential(model, seed):
    X, _ = random_state(np.random.default_rng(seed))
    V = lambda x: float(model.energy(x, np.zeros(9))[1])  # noqa: E731
    eps = 1e-6
    grad = np.array([(V(X + eps * e) - V(X - eps * e)) / (2 * eps) for e in np.eye(9)])
    np.testing.assert_allclose(arr(model.Q(X)).ravel(), grad, rtol=1e-7, atol=1e-7)


def test_gravity_acts_on_total_mass(model, params):
    Q = arr(model.Q(np.zeros(9))).ravel()
    assert Q[8] == pytest.approx(float(params.total_mass) * params.g, rel=1e-14)
    assert Q[7] == 0.0


def _free_flight_ode(model: BipedModel) -> ca.Function:
    x = ca.MX.sym("x", 18)
    X, dX = x[:9], x[9:]
    ddX = ca.solve(model.D(X), -model.H(X, dX) - model.Q(X))
    return {"x": x, "ode": ca.vertcat(dX, ddX)}


def test_unactuated_free_flight_conserves_energy(model):
    """No torque, no contact: T + V is constant over 1 s to 1e-8 relative."""
    X0, dX0 = random_state(np.random.default_rng(7))
    sim = ca.integrator("free", "cvodes", _free_flight_ode(model), 0.0, np.linspace(0, 1, 11),
                        {"abstol": 1e-13, "reltol": 1e-13, "max_num_steps": 200000})
    traj = arr(sim(x0=np.concatenate([X0, dX0]))["xf"])
    E = np.array([float(model.energy(traj[:9, k], traj[9:, k])[2]) for k in range(traj.shape[1])])
    T = np.array([float(model.energy(traj[:9, k], traj[9:, k])[0]) for k in range(traj.shape[1])])
    assert T.max() > 10 * T.min() or np.ptp(T) > 1.0, "the motion should exchange energy"
    assert np.abs(E - E[0]).max() <= 1e-8 * abs(E[0])


@pytest.mark.parametrize("seed", SEEDS)
def test_left_right_relabeling_is_a_symmetry(model, seed):
    X, dX = random_state(np.random.default_rng(seed))
    P = arr(model.relabel())
    np.testing.assert_allclose(arr(model.D(P @ X)), P @ arr(model.D(X)) @ P, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(arr(model.H(P @ X, P @ dX)).ravel(), P @ arr(model.H(X, dX)).ravel(),
                               rtol=1e-12, atol=1e-11)
    np.testing.assert_allclose(arr(model.Q(P @ X)).ravel(), P @ arr(model.Q(X)).ravel(), rtol=1e-12,
                               atol=1e-11)
    for mode in ("flat", "heel", "toe"):
        AL = arr(model.contact_jacobian("L", mode)(X))
        AR = arr(model.contact_jacobian("R", mode)(P @ X))
        np.testing.assert_allclose(AR @ P, AL, atol=1e-14)
    # Swapping legs mirrors the joint angles: B(PX) = P·B(X)·S with S reversing the joints.
    S = np.eye(6)[::-1]
    np.testing.assert_allclose(arr(model.B(P @ X)), P @ arr(model.B(X)) @ S, atol=1e-15)


@pytest.mark.parametrize("side", ["L", "R"])
@pytest.mark.parametrize("mode", ["flat", "heel", "toe"])
def test_contact_jacobian_is_derivative_of_contact_point(model, side, mode):
    X, _ = random_state(np.random.default_rng(3))
    pt = model.contact_point(side, mode)
    foot = 0 if side == "L" else 5

    def coords(x):
        c = arr(pt(x)).ravel()
        return np.append(c, x[foot]) if mode == "flat" else c

    eps = 1e-6
    fd = np.column_stack([(coords(X + eps * e) - coords(X - eps * e)) / (2 * eps) for e in np.eye(9)])
    Ac = arr(model.contact_jacobian(side, mode)(X))
    assert Ac.shape == ((3, 9) if mode == "flat" else (2, 9))
    np.testing.assert_allclose(Ac, fd, atol=1e-9)


def test_flat_contact_point_is_ankle(model):
    X, _ = random_state(np.random.default_rng(4))
    for side in "LR":
        np.testing.assert_array_equal(arr(model.contact_point(side, "flat")(X)),
                                      arr(model.point(f"ankle_{side}")(X)))


def test_standing_straight_geometry(models, params):
    """All angles 0: legs hang straight down, feet flat, trunk up; COM above the hip."""
    X = np.zeros(9)
    X[8] = 1.0
    for knee, model in models.items():
        ankle = arr(model.point("ankle_L")(X)).ravel()
        np.testing.assert_allclose(ankle, [0.0, 1.0 - params.l1 - params.l2], atol=1e-15)
        heel, toe = arr(model.point("heel_L")(X)).ravel(), arr(model.point("toe_R")(X)).ravel()
        np.testing.assert_allclose(heel, [-params.lp, ankle[1] - params.hp], atol=1e-15)
        np.testing.assert_allclose(toe, [params.Lp - params.lp, ankle[1] - params.hp], atol=1e-15)
        top = arr(model.point("trunk_top")(X)).ravel()
        np.testing.assert_allclose(top, [0.0, 1.0 + float(params.trunk_length)], atol=1e-15)
        com = arr(model.point("com")(X)).ravel()
        assert com[0] == pytest.approx(2 * params.m0 * params.sx / float(params.total_mass))


# ---------------------------------------------------------------- RK -> CK
def _rk_with_radius(r: float, p: RobotParams) -> BipedModel:
    return BipedModel("RK", p.replace(r1=r, r2=0.5 * r))


@pytest.mark.parametrize("name", ["D", "Q", "H", "Ac"])
def test_rolling_knee_tends_to_classical_knee(models, params, name):
    X, dX = random_state(np.random.default_rng(11))
    ck = models["CK"]

    def value(m):
        if name == "H":
            return arr(m.H(X, dX))
        if name == "Ac":
            return np.vstack([arr(m.contact_jacobian(s, md)(X)) for s in "LR" for md in ("flat", "heel", "toe")])
        return arr(getattr(m, name)(X))

    ref = value(ck)
    errs = [np.abs(value(_rk_with_radius(r, params)) - ref).max() for r in (1e-2, 1e-3, 1e-4)]
    scale = np.abs(ref).max()
    assert errs[-1] < 1e-3 * scale
    # first-order convergence: each tenfold smaller radius shrinks the difference ~tenfold
    assert errs[1] < 0.2 * errs[0] and errs[2] < 0.2 * errs[1]


def test_rolling_knee_B_scales_knee_columns(models, params):
    X, _ = random_state(np.random.default_rng(5))
    Bc, Br = arr(models["CK"].B(X)), arr(models["RK"].B(X))
    ratio = params.r1 / (params.r1 + params.r2)
    scale = np.array([1, ratio, 1, 1, ratio, 1])
    np.testing.assert_allclose(Br, Bc * scale, atol=1e-15)
    theta_jac = np.array([[-1, 1, 0, 0, 0, 0, 0, 0, 0], [0, -1, 1, 0, 0, 0, 0, 0, 0],
                          [0, 0, -1, 0, 0, 0, 1, 0, 0], [0, 0, 0, -1, 0, 0, 1, 0, 0],
                          [0, 0, 0, 1, -1, 0, 0, 0, 0], [0, 0, 0, 0, 1, -1, 0, 0, 0]])
    np.testing.assert_array_equal(Bc, theta_jac.T)


# ------------------------------------------------------------- random params
@pytest.mark.parametrize("knee", ["CK", "RK"])
def test_invariants_hold_for_random_parameters(knee):
    rng = np.random.default_rng(21)
    p = random_params(rng)
    m = BipedModel(knee, p)
    X, dX = random_state(rng)
    D = arr(m.D(X))
    assert np.linalg.eigvalsh(D).min() > 0
    P = arr(m.relabel())
    np.testing.assert_allclose(arr(m.D(P @ X)), P @ D @ P, atol=1e-12)
    assert arr(m.Q(X))[8, 0] == pytest.approx(float(p.total_mass) * p.g)


# ------------------------------------------------------------- symbolic params
def test_symbolic_parameters_match_numeric(params):
    sym = RobotParams.symbolic(("r1", "r2", "m3"))
    m_sym = BipedModel("RK", sym)
    assert sym.symbol_names() == ["m3", "r1", "r2"]  # field order
    assert m_sym.parameter_symbols.numel() == 3
    X, dX = random_state(np.random.default_rng(2))
    values = np.array([40.0, 0.05, 0.02])
    m_num = BipedModel("RK", params.replace(r1=0.05, r2=0.02, m3=40.0))
    for name in ("D", "Q", "B"):
        np.testing.assert_allclose(arr(getattr(m_sym, name)(X, values)), arr(getattr(m_num, name)(X)),
                                   rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(arr(m_sym.H(X, dX, values)), arr(m_num.H(X, dX)), rtol=1e-12, atol=1e-12)
    imp_s = m_sym.impact_map("R", "flat")(X, dX, values)
    imp_n = m_num.impact_map("R", "flat")(X, dX)
    np.testing.assert_allclose(arr(imp_s[0]), arr(imp_n[0]), rtol=1e-10, atol=1e-10)
