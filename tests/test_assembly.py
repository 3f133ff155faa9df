"""The per-block derivatives equal CasADi's own derivatives of the whole NLP."""
import casadi as ca
import numpy as np
import pytest

from ocp.assembly import Block, BlockNLP


def _reference(nlp: BlockNLP) -> ca.Function:
    """CasADi's gradient, Jacobian and upper-triangular Hessian of the expanded NLP, built
    from the blocks' own functions (not the cached, CSE'd ones the assembly uses)."""
    f, g = 0, []
    for b in nlp.blocks:
        gb, fb = b.fn.map(b.n)(*nlp.local(b.index, b.data))
        g.append(ca.vec(gb))
        f += ca.sum2(fb)
    g = ca.vertcat(*g)
    lam_f, lam_g = ca.MX.sym("lf"), ca.MX.sym("lg", nlp.n_g)
    F = ca.Function("F", [nlp.x, nlp.p, lam_f, lam_g], [f, g]).expand()
    x, p, lf, lg = F.sx_in()
    fx, gx = F(x, p, lf, lg)
    H = ca.triu(ca.hessian(lf * fx + ca.dot(lg, gx), x)[0])
    return ca.Function("ref", [x, p, lf, lg], [fx, ca.gradient(fx, x), gx, ca.jacobian(gx, x), H])


def _compare(nlp: BlockNLP, rng: np.random.Generator, scale: float = 1.0, p_fixed=None) -> None:
    d, ref = nlp.derivatives(), _reference(nlp)
    for _ in range(3):
        x = scale * rng.standard_normal(nlp.n_x)
        p = rng.uniform(0.5, 1.5, nlp.n_p) if p_fixed is None else np.asarray(p_fixed, float)
        lf, lg = rng.uniform(0.5, 2.0), rng.standard_normal(nlp.n_g)
        f0, grad0, g0, jac0, hess0 = (np.array(ca.densify(v)) for v in ref(x, p, lf, lg))
        f1, grad1 = (np.array(ca.densify(v)) for v in d["grad_f"](x, p))
        g1, jac1 = (np.array(ca.densify(v)) for v in d["jac_g"](x, p))
        hess1 = np.array(ca.densify(d["hess_lag"](x, p, lf, lg)))
        for a, b in ((f0, f1), (grad0, grad1), (g0, g1), (jac0, jac1), (hess0, hess1)):
            assert a.shape == b.shape and np.all(np.isfinite(a))
            np.testing.assert_allclose(b, a, rtol=1e-10, atol=1e-10 * max(1.0, np.abs(a).max()))
        assert np.all(np.triu(hess1) == hess1), "hess_lag must be upper triangular"


def test_toy_blocks_with_shared_and_permuted_variables():
    """Overlapping instances (shared variables summed) and local orders that disagree with
    the global one (entries moved to the upper triangle)."""
    z, w, p = ca.SX.sym("z", 3), ca.SX.sym("w", 1), ca.SX.sym("p", 1)
    chain = Block(ca.Function("chain", [z, w, p], [ca.vertcat(z[0] * ca.sin(z[1]) - w[0] * z[2] ** 2,
                                                            p[0] * z[0] * z[2]),
                                                  ca.exp(z[1] * z[2]) + p[0] * z[0] ** 4]),
                  index=np.array([[0, 2, 4, 6], [1, 3, 5, 7], [2, 4, 6, 8]]),
                  data=np.array([[1.0, 2.0, 3.0, 4.0]]), lbg=np.zeros((2, 4)), ubg=np.zeros((2, 4)))
    u = ca.SX.sym("u", 2)
    backwards = Block(ca.Function("back", [u, ca.SX.sym("w", 0), p], [ca.cos(u[0] * u[1]), u[0] * u[1] ** 3]),
                      index=np.array([[8, 5], [1, 0]]), data=np.zeros((0, 2)),
                      lbg=-np.ones((1, 2)), ubg=np.ones((1, 2)))
    _compare(BlockNLP([chain, backwards], 9, 1), np.random.default_rng(1))


def test_a_variable_twice_in_one_instance_is_refused():
    z = ca.SX.sym("z", 2)
    with pytest.raises(ValueError, match="twice"):
        Block(ca.Function("f", [z, ca.SX.sym("w", 0), ca.SX.sym("p", 0)], [z, 0]),
              np.array([[3], [3]]), np.zeros((0, 1)), np.zeros((2, 1)), np.zeros((2, 1)))


@pytest.mark.parametrize("gait,method", [("ss", "hermite-simpson"), ("ss", "trapezoidal"),
                                         pytest.param("ds-ss", "hermite-simpson", marks=pytest.mark.slow)])  # 7 s
def test_gait_nlp_derivatives_match_casadi(gait, method):
    """Every block kind: intervals, end nodes, node constraints, impacts, free durations."""
    from gaits.builder import GaitBuilder
    from gaits.definitions import get_gait
    from gaits.solve import build_problem
    from models import BipedModel

    problem = build_problem(GaitBuilder(BipedModel("RK"), get_gait(gait)), 6, method)
    p = np.r_[0.8, 0.5, np.linspace(0.5, 1.5, 6)]  # (v, d, joint weights): a reachable step
    _compare(problem._nlp, np.random.default_rng(2), scale=0.3, p_fixed=p)


def _static_problem(method: str):
    """Two phases of a damped oscillator with static vectors everywhere: θ = (c, m, k) with
    the damping c free (scale 2), the mass m free (scale 0.5) and k = 2 fixed, in the
    dynamics, a path constraint, a start constraint and the cost; a kick κ (scale 10) in the
    transitions; free durations, a timed constraint and a period T = (1 + p²)·T0 with T0
    free (scale 3)."""
    from ocp.phase import Constraint, Phase, Transition
    from ocp.problem import MultiPhaseProblem
    from ocp.static import StaticVariable
    from ocp.transcription import make_transcription

    y, v, a, u, f, p = (ca.SX.sym(n, k) for n, k in zip("yvaufp", (1, 1, 1, 1, 0, 1)))
    th, kick = ca.SX.sym("theta", 3), ca.SX.sym("kick", 1)
    s, tau = ca.SX.sym("s"), ca.SX.sym("tau", 2)
    args = [y, v, a, u, f, p]
    dyn = ca.Function("dyn", args + [th], [th[1] * a + th[0] * v * ca.fabs(v) + th[2] * ca.sin(y) - u])
    cost = ca.Function("L", args + [th], [u**2 * (1 + th[0] * th[1]) + p[0] * th[0]**2 * y**2])
    path = Constraint("path", ca.Function("path", args + [th], [th[1] * y**2 + th[0] * v]), -3.0, 3.0)
    timed = Constraint("timed", ca.Function("timed", args + [s, tau, th],
                                            [y - (tau[0] + s * tau[1]) * th[0]]), -5.0, 5.0, timed=True)
    plain = Constraint("plain", ca.Function("plain", args, [u * v]), -4.0, 4.0, where="nodes")
    first = Constraint("first", ca.Function("first", args + [th], [th[1] * y * v]), -1.0, 1.0,
                       where="start")
    ph = [Phase("A", 1, 1, 0, dyn, cost, 3, (0.2, 0.8), (path, plain, first), static=("theta",)),
          Phase("B", 1, 1, 0, dyn, cost, 4, (0.2, 0.8), (path, timed), static=("theta",))]
    ym, vm, yp, vp, lam = (ca.SX.sym(n, 1) for n in ("ym", "vm", "yp", "vp", "lam"))
    targs = [ym, vm, yp, vp, lam, p, th, kick]
    jump = ca.Function("jump", targs, [ca.vertcat(yp - ym, th[1] * (vp - vm) - kick * lam)])
    limit = Constraint("limit", ca.Function("limit", targs, [lam * kick + th[0] * vm**2]), -1.0, 1.0)
    trs = [Transition(f"t{i}", jump, 1, (limit,), static=("theta", "kick")) for i in range(2)]
    T0 = ca.SX.sym("T0")
    period = ca.Function("T", [p, T0], [(1 + p[0] ** 2) * T0])
    static = (StaticVariable("theta", 3, [0.0, 0.1, 2.0], [5.0, 4.0, 2.0], [2.0, 0.5, 1.0], 1.0),
              StaticVariable("kick", 1, -1.0, 1.0, 10.0), StaticVariable("T0", 1, 0.5, 2.0, 3.0))
    return MultiPhaseProblem(ph, trs, make_transcription(method), period, 1, static=static,
                             period_static=("T0",))


@pytest.mark.parametrize("method", ["hermite-simpson", "trapezoidal"])
def test_static_vectors_in_every_block_match_casadi(method):
    """Static vectors shared by the intervals, end nodes, node constraints, transitions and
    the durations' sum: their derivatives from many blocks are summed like any shared
    variable's, through the scale, with the fixed entry as data."""
    problem = _static_problem(method)
    # x starts with the statics' free entries, scaled: τ_A, τ_B, c/2, m/0.5, κ/10, T0/3
    np.testing.assert_allclose(problem._lbx[:6], [0.2, 0.2, 0.0, 0.2, -0.1, 0.5 / 3])
    np.testing.assert_allclose(problem._ubx[:6], [0.8, 0.8, 2.5, 8.0, 0.1, 2 / 3])
    users = {j: {b.fn.name() for b in problem._nlp.blocks if np.any(b.index == j)} for j in range(6)}
    assert users[3] == {"intervals_A", "intervals_B", "end_A", "first_A", "end_B", "t0", "t1"}
    assert users[2] == users[3] - {"first_A"}  # m·y·v: c is no unknown of that block
    assert users[4] == {"t0", "t1"}
    assert users[0] == {"intervals_A", "intervals_B", "end_B", "durations"}
    assert users[5] == {"intervals_A", "intervals_B"}
    assert users[1] == {"intervals_B", "end_B", "durations"}  # phase A has no timed constraint
    _compare(problem._nlp, np.random.default_rng(3))
