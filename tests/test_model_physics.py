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


def test_classical_knee_B_is_the_joint_angle_jacobian(models):
    """CK: B = (∂θ/∂X)ᵀ with θ = [q1−q0, q2−q1, q6−q2, q6−q3, q3−q4, q4−q5], written out."""
    X, _ = random_state(np.random.default_rng(5))
    theta_jac = np.array([[-1, 1, 0, 0, 0, 0, 0, 0, 0], [0, -1, 1, 0, 0, 0, 0, 0, 0],
                          [0, 0, -1, 0, 0, 0, 1, 0, 0], [0, 0, 0, -1, 0, 0, 1, 0, 0],
                          [0, 0, 0, 1, -1, 0, 0, 0, 0], [0, 0, 0, 0, 1, -1, 0, 0, 0]])
    np.testing.assert_array_equal(arr(models["CK"].B(X)), theta_jac.T)


# ------------------------------------------- RK transmission, from the geometry
# These tests rebuild the rolling knee from the model's points and the definitions of
# docs/model.md only: they never use the ratio r1/(r1+r2) of models.kinematics.
#: (thigh, shin) indices in X of each leg, from the coordinate convention.
THIGH_SHIN = {"L": (2, 1), "R": (3, 4)}


def _e(q: float) -> np.ndarray:
    """Leg unit vector e(q) = (sin q, −cos q)."""
    return np.array([np.sin(q), -np.cos(q)])


def _cross(omega: float, r: np.ndarray) -> np.ndarray:
    """ω × r in the plane [m/s]: ω·(−r_z, r_x) for a rate ω [rad/s] about the plane normal."""
    return omega * np.array([-r[1], r[0]])


def _point(model: BipedModel, name: str, X: np.ndarray) -> np.ndarray:
    return arr(model.point(name)(X)).ravel()


def _circle_centres(model: BipedModel, X: np.ndarray, side: str) -> tuple[np.ndarray, np.ndarray]:
    """(C2, C1) [m]: C2 = hip + (l2 − r2)·e(q_thigh), C1 = ankle − (l1 − r1)·e(q_shin)."""
    p, (thigh, shin) = model.params, THIGH_SHIN[side]
    c2 = _point(model, "hip", X) + (p.l2 - p.r2) * _e(X[thigh])
    c1 = _point(model, f"ankle_{side}", X) - (p.l1 - p.r1) * _e(X[shin])
    return c2, c1


def _rate(f, X: np.ndarray, dX: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    """d/dt f(X) along Ẋ = dX by a central difference: (f(X + ε·dX) − f(X − ε·dX))/(2ε)."""
    return (np.asarray(f(X + eps * dX)) - np.asarray(f(X - eps * dX))) / (2 * eps)


@pytest.mark.parametrize("side", ["L", "R"])
@pytest.mark.parametrize("seed", SEEDS)
def test_rolling_knee_circles_touch_at_the_knee_point(models, seed, side):
    """|C1 − C2| = r1 + r2, and the contact point K = knee is on C2C1 at r2 from C2."""
    m, p = models["RK"], models["RK"].params
    X, _ = random_state(np.random.default_rng(seed))
    c2, c1 = _circle_centres(m, X, side)
    u = c1 - c2
    assert np.linalg.norm(u) == pytest.approx(p.r1 + p.r2, rel=1e-12)
    K = _point(m, f"knee_{side}", X)
    np.testing.assert_allclose(K, c2 + p.r2 * u / np.linalg.norm(u), atol=1e-14)


@pytest.mark.parametrize("side", ["L", "R"])
@pytest.mark.parametrize("seed", SEEDS)
def test_rolling_knee_rolls_without_slipping(models, seed, side):
    """The thigh's and the shin's material points at K move alike:

        v_C2 + q̇_thigh × (K − C2) = v_C1 + q̇_shin × (K − C1)   [m/s],

    with v_C2, v_C1 central differences of the centres along Ẋ (error O(ε²) ≈ 1e-11)."""
    m, (thigh, shin) = models["RK"], THIGH_SHIN[side]
    X, dX = random_state(np.random.default_rng(seed))
    c2, c1 = _circle_centres(m, X, side)
    K = _point(m, f"knee_{side}", X)
    v2 = _rate(lambda x: _circle_centres(m, x, side)[0], X, dX)
    v1 = _rate(lambda x: _circle_centres(m, x, side)[1], X, dX)
    on_thigh = v2 + _cross(dX[thigh], K - c2)
    on_shin = v1 + _cross(dX[shin], K - c1)
    np.testing.assert_allclose(on_thigh, on_shin, rtol=0, atol=1e-8)
    assert np.linalg.norm(on_thigh - _rate(lambda x: _point(m, f"knee_{side}", x), X, dX)) > 1e-3, \
        "the contact point itself moves along the circles, unlike the material points"


def _motor_angles(model: BipedModel, X: np.ndarray) -> np.ndarray:
    """The six motor angles φ [rad] from the definitions, not from models.kinematics.

    Ankles and hips: the relative angles q1−q0, q6−q2, q6−q3, q4−q5.  Knees: the motor turns
    the thigh relative to what the shin side of the joint is, signed like θ_knee (flexion
    positive): CK q_thigh − q_shin; RK q_thigh − γ, with γ the angle of the bar C2 → C1 read
    from the geometry, C1 − C2 = |C1 − C2|·e(γ), i.e. γ = atan2(u_x, −u_z).
    """
    q = X
    phi = np.array([q[1] - q[0], q[2] - q[1], q[6] - q[2], q[6] - q[3], q[3] - q[4], q[4] - q[5]])
    if model.knee == "RK":
        for col, side in ((1, "L"), (4, "R")):
            c2, c1 = _circle_centres(model, X, side)
            u = c1 - c2
            phi[col] = X[THIGH_SHIN[side][0]] - np.arctan2(u[0], -u[1])
    return phi


@pytest.mark.parametrize("seed", SEEDS)
def test_motor_power_is_virtual_work_of_B(model, seed):
    """For each motor i alone (Γ = Γi·e_i): the motor's power Γi·φ̇i equals the power of its
    generalized force, (B·Γ)ᵀ·Ẋ [W]; φ̇ by central differences of :func:`_motor_angles` along
    Ẋ.  For RK this is the transmission φ_knee = q_thigh − γ of the bar, from the geometry."""
    X, dX = random_state(np.random.default_rng(seed))
    B = arr(model.B(X))
    phi_dot = _rate(lambda x: _motor_angles(model, x), X, dX)
    np.testing.assert_allclose(B.T @ dX, phi_dot, rtol=0, atol=1e-8)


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
