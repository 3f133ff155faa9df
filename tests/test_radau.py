"""Radau collocation (ocp/transcription.py) against what is known independently of it: the
Radau points in closed form, exact quadrature of polynomials, and the convergence order on
an optimal control problem whose solution is known in closed form.

The problem: ÿ = u, min ∫_0^T (u² + y²) dt from rest at y = 0 to rest at y = 1, T = 2 s.
Its Euler–Lagrange equation is y'''' = −y, so y = Σ c_k·e^{r_k t} with r⁴ = −1,
r = (±1 ± i)/√2; the four boundary conditions fix c, and the optimal cost is the integral of
y''² + y² by 60-point Gauss–Legendre quadrature (exact to rounding for this smooth integrand).
"""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from ocp.phase import Constraint, Phase
from ocp.problem import Guess, MultiPhaseProblem, PhaseGuess
from ocp.transcription import TRANSCRIPTIONS, make_transcription

T = 2.0
RADAU = ("radau3", "radau4", "radau5")


def _basis(t: float, d: int = 0) -> np.ndarray:
    """The d-th derivatives of Re and Im of e^{r t}, r = (1 + i)/√2 and (−1 + i)/√2."""
    out = []
    for r in ((1 + 1j) / np.sqrt(2), (-1 + 1j) / np.sqrt(2)):
        z = r**d * np.exp(r * t)
        out += [z.real, z.imag]
    return np.array(out)


def _exact() -> tuple[float, np.ndarray]:
    """The optimal cost and the coefficients c of y = c·basis (module docstring)."""
    c = np.linalg.solve(np.array([_basis(0, 0), _basis(0, 1), _basis(T, 0), _basis(T, 1)]), [0, 0, 1, 0])
    x, w = np.polynomial.legendre.leggauss(60)
    t = (x + 1) * T / 2
    return T / 2 * sum(wk * ((c @ _basis(tk, 2)) ** 2 + (c @ _basis(tk, 0)) ** 2) for tk, wk in zip(t, w)), c


def _lq(method: str, intervals: int) -> MultiPhaseProblem:
    y, v, a, u = (ca.SX.sym(n, 1) for n in "yvau")
    f, p = ca.SX.sym("f", 0), ca.SX.sym("p", 0)
    args = [y, v, a, u, f, p]
    start = Constraint("start", ca.Function("s", args, [ca.vertcat(y, v)]), 0.0, 0.0, where="start")
    end = Constraint("end", ca.Function("e", args, [ca.vertcat(y - 1, v)]), 0.0, 0.0, where="end")
    ph = Phase("lq", 1, 1, 0, ca.Function("dyn", args, [a - u]), ca.Function("L", args, [u**2 + y**2]),
               intervals, 1.0, (start, end))
    return MultiPhaseProblem([ph], [], make_transcription(method), period=T, cyclic=False)


def _solve(method: str, intervals: int):
    s = np.linspace(0, 1, 11)
    guess = Guess([PhaseGuess(s, dict(y=s[:, None], v=np.full((11, 1), 0.5), a=np.zeros((11, 1)),
                                      u=np.zeros((11, 1)), f=np.zeros((11, 0))), T)])
    res = _lq(method, intervals).solve(guess)
    assert res.success, res.status
    return res


def test_the_radau_points_are_the_known_ones():
    tau = make_transcription("radau3").tau
    np.testing.assert_allclose(tau, [(4 - np.sqrt(6)) / 10, (4 + np.sqrt(6)) / 10, 1.0], rtol=1e-14)
    for name in RADAU:
        tr = make_transcription(name)
        assert tr.tau[-1] == pytest.approx(1.0) and tr.inner_tau == tr.tau[:-1]
        assert tr.control_tau == tr.tau and tr.order == 2 * tr.stages - 1


@pytest.mark.parametrize("name", RADAU)
def test_the_quadrature_is_exact_to_degree_2s_minus_2(name):
    tr = make_transcription(name)
    h = 0.7
    for k in range(2 * tr.stages - 1):  # ∫_0^h t^k dt = h^{k+1}/(k+1)
        values = [(h * t) ** k for t in tr.tau]
        got = tr.quadrature(h, 0.0 ** k, values[:-1], values[-1])
        assert got == pytest.approx(h ** (k + 1) / (k + 1), rel=1e-13), k
    k = 2 * tr.stages - 1  # one degree more: not exact
    values = [(h * t) ** k for t in tr.tau]
    assert tr.quadrature(h, 0.0, values[:-1], values[-1]) != pytest.approx(h ** (k + 1) / (k + 1), rel=1e-9)


@pytest.mark.parametrize("method,order,meshes", [("trapezoidal", 2, (4, 8, 16)), ("hermite-simpson", 4, (4, 8, 16)),
                                                 ("radau3", 5, (4, 8, 16)), ("radau4", 7, (2, 4, 8)),
                                                 ("radau5", 9, (2, 4))])
def test_convergence_order_against_the_exact_optimum(method, order, meshes):
    exact, _ = _exact()
    errors = np.array([abs(_solve(method, n).cost - exact) for n in meshes])
    observed = np.log2(errors[:-1] / errors[1:])
    assert np.all(observed > order - 0.5), (errors, observed)


@pytest.mark.parametrize("name", RADAU)
def test_the_solution_and_its_interpolant_follow_the_exact_optimum(name):
    """States at every collocation point, the control at the phase's first node (the
    extrapolation that Radau needs there) and the interpolant between the points."""
    _, c = _exact()
    res, tr = _solve(name, 16), make_transcription(name)
    ph = res.phases[0]
    y_exact = np.array([c @ _basis(t, 0) for t in ph.t])
    u_exact = np.array([c @ _basis(t, 2) for t in ph.t])
    np.testing.assert_allclose(ph.values["y"][:, 0], y_exact, atol=1e-6)
    # the control converges at a lower order than the states (as the costates, measured 2.4e-5
    # for radau3 on 16 intervals); the first node's, extrapolated, as well as the others
    np.testing.assert_allclose(ph.values["u"][:, 0], u_exact, atol=1e-4)
    ni, val = tr.n_inner, ph.values
    node = np.flatnonzero(ph.is_node)
    a, b = node[3], node[4]  # one interval
    h = ph.t[b] - ph.t[a]
    s = np.linspace(0, 1, 7)
    y, v, u = tr.interpolate(s, h, val["y"][a], val["v"][a], val["a"][a], val["y"][b], val["v"][b], val["a"][b],
                             list(val["a"][a + 1:b]), val["u"][a], list(val["u"][a + 1:b]), val["u"][b])
    t = ph.t[a] + s * h
    np.testing.assert_allclose(y[:, 0], [c @ _basis(x, 0) for x in t], atol=1e-6)
    np.testing.assert_allclose(v[:, 0], [c @ _basis(x, 1) for x in t], atol=1e-5)
    np.testing.assert_allclose(u[1:, 0], [c @ _basis(x, 2) for x in t[1:]], atol=1e-4)
    assert ni == tr.stages - 1 and b - a == ni + 1


def test_every_transcription_is_listed():
    assert set(RADAU) <= set(TRANSCRIPTIONS)


@pytest.mark.slow  # four biped solves: about 10 s
def test_the_biped_verification_converges_at_the_radau_order(models):
    """CK ss on 12 and 24 intervals: the re-simulation (CVODES on the scheme's own torque
    polynomial through its Radau points) shrinks faster than h⁴ and stays well below
    Hermite–Simpson's on the same mesh.  Measured: radau3 1.9e-4 → 8.5e-6 (22×, short of
    the asymptotic h⁶ = 64×: active bounds and impacts), Hermite–Simpson 2.0e-3 → 1.2e-4."""
    from gaits.definitions import get_gait
    from gaits.solve import GaitSolver
    from gaits.verify import verify_solution
    err = {}
    for method in ("radau3", "hermite-simpson"):
        for n in (12, 24):
            sol = GaitSolver(models["CK"], get_gait("ss"), method=method, intervals=n).solve(0.75, 0.5)
            assert sol.success, (method, n, sol.result.status)
            err[method, n] = verify_solution(sol, closed_loop=False).figures["local_error"]
    assert err["radau3", 24] < err["radau3", 12] / 2**4, err
    assert err["radau3", 24] < err["hermite-simpson", 24] / 4, err
