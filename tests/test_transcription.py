"""The transcriptions on a problem that is not a biped: convergence order and agreement.

Swing-up of a damped pendulum, ÿ = u − sin y − 0.1·ẏ, from rest at y = 0 to rest at
y = 1 rad in 2 s, minimizing ∫u² dt.  The optimum is smooth, so the cost error of
trapezoidal collocation must fall as h² and that of Hermite–Simpson as h⁴.
"""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from ocp.phase import Constraint, Phase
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
