"""The transcriptions on a problem that is not a biped: convergence order and agreement.

Swing-up of a damped pendulum, ÿ = u − sin y − 0.1·ẏ, from rest at y = 0 to rest at
y = 1 rad in 2 s, minimizing ∫u² dt.  The optimum is smooth, so the cost error of
trapezoidal collocation must fall as h² and that of Hermite–Simpson as h⁴.
"""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from ocp.phase import Constraint, Phase, Transition
from ocp.problem import Guess, MultiPhaseProblem, PhaseGuess
from ocp.transcription import make_transcription


def pendulum_problem(method: str, intervals: int, extra: tuple = ()) -> MultiPhaseProblem:
    y, v, a, u = (ca.SX.sym(n, 1) for n in "yvau")
    f, p = ca.SX.sym("f", 0), ca.SX.sym("p", 0)
    args = [y, v, a, u, f, p]
    dyn = ca.Function("dyn", args, [a - (u - ca.sin(y) - 0.1 * v)])
    cost = ca.Function("L", args, [u**2])
    start = Constraint("start", ca.Function("s", args, [ca.vertcat(y, v)]), 0.0, 0.0, where="start")
    end = Constraint("end", ca.Function("e", args, [ca.vertcat(y - 1, v)]), 0.0, 0.0, where="end")
    ph = Phase("swing", 1, 1, 0, dyn, cost, intervals, 1.0, (start, end, *(c(args) for c in extra)))
    return MultiPhaseProblem([ph], [], make_transcription(method), period=2.0, cyclic=False)


def _guess() -> Guess:
    s = np.linspace(0, 1, 11)
    return Guess([PhaseGuess(s, dict(y=s[:, None], v=np.full((11, 1), 0.5), a=np.zeros((11, 1)),
                                     u=np.zeros((11, 1)), f=np.zeros((11, 0))), 2.0)])


def solve_cost(method: str, intervals: int) -> float:
    res = pendulum_problem(method, intervals).solve(_guess())
    assert res.success, res.status
    return res.cost


@pytest.mark.parametrize("method", ["trapezoidal", "hermite-simpson"])
def test_after_start_constraint_skips_only_the_first_node(method):
    """y ≥ 0.2 at every node after the first, while y(0) = 0: feasible only if the first
    node is exempt, and then active at the second node (the cheapest way up)."""
    def floor(args):
        return Constraint("floor", ca.Function("floor", args, [args[0]]), 0.2, np.inf, where="after_start")
    res = pendulum_problem(method, 8, (floor,)).solve(_guess())
    assert res.success, res.status
    ph = res.phases[0]
    y_nodes = ph.values["y"][ph.is_node, 0]
    assert y_nodes[0] == pytest.approx(0.0, abs=1e-9)
    assert np.all(y_nodes[1:] >= 0.2 - 1e-8)
    assert y_nodes[1] == pytest.approx(0.2, abs=1e-6)


@pytest.fixture(scope="module")
def reference() -> float:
    return solve_cost("hermite-simpson", 320)


@pytest.mark.parametrize("method,order", [("trapezoidal", 2), ("hermite-simpson", 4)])
def test_convergence_order(method, order, reference):
    errors = [abs(solve_cost(method, n) - reference) for n in (10, 20, 40)]
    observed = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(observed > order - 0.5), (errors, observed)


def test_methods_agree_on_fine_mesh(reference):
    assert solve_cost("trapezoidal", 320) == pytest.approx(reference, rel=1e-4)


def test_unknown_method():
    with pytest.raises(ValueError, match="^method: must be one of"):
        make_transcription("euler")


def _timed_problem(method: str, free: bool) -> MultiPhaseProblem:
    """ÿ = u on two phases of 2 s in all, with the timed equality y = t/T at every
    collocation point: in phase k, t/T = Σ_{j<k} τ_j + s·τ_k."""
    y, v, a, u = (ca.SX.sym(n, 1) for n in "yvau")
    f, p, s, tau = ca.SX.sym("f", 0), ca.SX.sym("p", 0), ca.SX.sym("s"), ca.SX.sym("tau", 2)
    args = [y, v, a, u, f, p]
    dyn = ca.Function("dyn", args, [a - u])
    cost = ca.Function("L", args, [u**2 + (v - 0.5) ** 2])
    phases = []
    for k, (name, dur) in enumerate((("first", 0.3), ("second", 0.7))):
        clock = sum((tau[j] for j in range(k)), ca.SX(0)) + s * tau[k]
        timed = Constraint("clock", ca.Function("clock", args + [s, tau], [y - clock]), 0.0, 0.0, timed=True)
        duration = (0.1, 0.9) if free else dur
        phases.append(Phase(name, 1, 1, 0, dyn, cost, 6, duration, (timed,)))
    return MultiPhaseProblem(phases, [Transition.continuous("join", 1)], make_transcription(method),
                             period=2.0, cyclic=False)


@pytest.mark.parametrize("method", ["trapezoidal", "hermite-simpson"])
@pytest.mark.parametrize("free", [False, True])
def test_timed_constraints_see_the_points_time_across_phases(method, free):
    """Every collocation point, nodes and midpoints of both phases, gets its own time: the
    solution satisfies y = t/T with t the point's time reported by the result."""
    pr = _timed_problem(method, free)
    s = np.linspace(0, 1, 5)
    pg = lambda d: PhaseGuess(s, dict(y=s[:, None] * d, v=np.full((5, 1), 0.5), a=np.zeros((5, 1)),  # noqa: E731
                                      u=np.zeros((5, 1)), f=np.zeros((5, 0))), d * 2.0)
    res = pr.solve(Guess([pg(0.3), pg(0.7)]))
    assert res.success, res.status
    for ph in res.phases:
        np.testing.assert_allclose(ph.values["y"][:, 0], ph.t / 2.0, atol=1e-8)
    assert sum(ph.duration for ph in res.phases) == pytest.approx(2.0)
