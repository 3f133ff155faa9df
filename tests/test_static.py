"""Static decision variables on problems that are not bipeds, against optima known by hand.

Constant force.  A unit mass pushed by a control u and a constant force F (static),
ÿ = u + F, from rest at y = 0 to y(1) = 1/3, ẏ(1) = 1 in T = 1 s, minimizing
∫(u² + F²) dt.  With a = ÿ,

    J = ∫(a − F)² dt + F² = ∫a² dt − 2·F·∫a dt + 2·F² = ∫a² dt − 2·F + 2·F²,

since ∫a dt = ẏ(1) − ẏ(0) = 1.  So F* = 1/2 for any motion, and the motion minimizes
∫a² subject to ∫a = 1 and ∫(1 − t)·a = y(1) = 1/3: a = 2t, ∫a² = 4/3, and
J* = 4/3 − 1/2 = 5/6.  Hermite–Simpson is exact on this cubic y; trapezoidal gets F*
exactly (its ∫a is exact) but not J*.  With F ≤ F_max < 1/2, F = F_max and
J = 4/3 − 2·F_max + 2·F_max².

Spring stiffness.  ÿ = u − k·y with the stiffness k free, from rest at y = 1 to rest at
y = −1 in 1 s, minimizing ∫u² dt: the free oscillation y = cos(√k·t) does it with u ≡ 0
when √k = π, so k* = π² (the next root, 9π², lies above the bound 30) and J* = 0.  The
collocated k* converges to π² at the order of the transcription.
"""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from ocp.phase import Constraint, Phase, Transition
from ocp.problem import Guess, MultiPhaseProblem, PhaseGuess
from ocp.static import DURATIONS, StaticVariable
from ocp.transcription import make_transcription

METHODS = ("trapezoidal", "hermite-simpson")


def _symbols(static: str) -> tuple[list[ca.SX], ca.SX]:
    """The point (y, v, a, u, f, p) of a unit mass, and a scalar static symbol."""
    sizes = dict(y=1, v=1, a=1, u=1, f=0, p=0)
    return [ca.SX.sym(k, n) for k, n in sizes.items()], ca.SX.sym(static)


def _ends(args, start, end) -> tuple[Constraint, Constraint]:
    y, v = args[0], args[1]
    return (Constraint("start", ca.Function("start", args, [ca.vertcat(y - start[0], v - start[1])]),
                       0.0, 0.0, where="start"),
            Constraint("end", ca.Function("end", args, [ca.vertcat(y - end[0], v - end[1])]),
                       0.0, 0.0, where="end"))


def force_phases(intervals: int, durations=(1.0,)) -> tuple[list[Phase], list[Transition]]:
    """The constant-force problem, split into phases of the given durations."""
    args, F = _symbols("F")
    a, u = args[2], args[3]
    dyn = ca.Function("dyn", args + [F], [a - u - F])
    cost = ca.Function("L", args + [F], [u**2 + F**2])
    start, end = _ends(args, (0.0, 0.0), (1 / 3, 1.0))
    n = len(durations)
    phases = [Phase(f"push{i}", 1, 1, 0, dyn, cost, intervals, d,
                    ((start,) if i == 0 else ()) + ((end,) if i == n - 1 else ()), static=("F",))
              for i, d in enumerate(durations)]
    return phases, [Transition.continuous(f"t{i}", 1) for i in range(n - 1)]


def force_problem(method: str, intervals: int = 10, lb=-10.0, ub=10.0, scale=1.0,
                  durations=(1.0,)) -> MultiPhaseProblem:
    phases, transitions = force_phases(intervals, durations)
    return MultiPhaseProblem(phases, transitions, make_transcription(method), 1.0, cyclic=False,
                             static=(StaticVariable("F", 1, lb, ub, scale, 0.0),))


def spring_problem(method: str, intervals: int = 10, scale=1.0) -> MultiPhaseProblem:
    args, k = _symbols("k")
    y, a, u = args[0], args[2], args[3]
    dyn = ca.Function("dyn", args + [k], [a - u + k * y])
    cost = ca.Function("L", args, [u**2])  # takes no static: keeps the plain signature
    ph = Phase("swing", 1, 1, 0, dyn, cost, intervals, 1.0, _ends(args, (1.0, 0.0), (-1.0, 0.0)),
               static=("k",))
    return MultiPhaseProblem([ph], [], make_transcription(method), 1.0, cyclic=False,
                             static=(StaticVariable("k", 1, 1.0, 30.0, scale, 5.0),))


def line_guess(y0: float, y1: float, durations=(1.0,), static=None) -> Guess:
    """y linear in time from y0 to y1 over all phases."""
    phases, start = [], 0.0
    for d in durations:
        s = np.linspace(0, 1, 11)
        y = y0 + (y1 - y0) * (start + s * d)
        phases.append(PhaseGuess(s, dict(y=y[:, None], v=np.full((11, 1), y1 - y0),
                                          a=np.zeros((11, 1)), u=np.zeros((11, 1)),
                                          f=np.zeros((11, 0))), d))
        start += d
    return Guess(phases, static=static or {})


@pytest.mark.parametrize("method", METHODS)
def test_constant_force_is_optimized_to_its_analytic_value(method):
    res = force_problem(method).solve(line_guess(0, 1 / 3))
    assert res.success, res.status
    assert res.static["F"] == pytest.approx([0.5], abs=1e-9)
    if method == "hermite-simpson":
        assert res.cost == pytest.approx(5 / 6, abs=1e-9)
    else:  # second order: J* + O(h²), from above
        assert 5 / 6 < res.cost < 5 / 6 + 0.02
    np.testing.assert_allclose(res.phases[0].values["u"][:, 0] + 0.5,
                               res.phases[0].values["a"][:, 0], atol=1e-9)


@pytest.mark.parametrize("method,order", [("trapezoidal", 2), ("hermite-simpson", 4)])
def test_spring_stiffness_converges_to_pi_squared(method, order):
    errors = []
    for n in (10, 20, 40):
        res = spring_problem(method, n).solve(line_guess(1, -1))
        assert res.success, res.status
        assert res.cost == pytest.approx(0.0, abs=1e-12)  # free oscillation, u = 0
        errors.append(abs(res.static["k"][0] - np.pi**2))
    observed = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(observed > order - 0.2), (errors, observed)
    assert errors[-1] < (2e-6 if order == 4 else 2e-2)


def test_bounds_are_respected_and_a_fixed_entry_is_no_variable():
    """F ≤ 0.2 < F* = 1/2: the bound is active and J = 4/3 − 2·0.2 + 2·0.2²; the same as
    F fixed at 0.2 (lb = ub), which is then data, not an NLP variable."""
    bounded = force_problem("hermite-simpson", ub=0.2)
    res = bounded.solve(line_guess(0, 1 / 3, static={"F": 3.0}))  # a start outside is clipped
    assert res.success, res.status
    assert res.static["F"][0] <= 0.2 + 1e-9
    assert res.static["F"] == pytest.approx([0.2], abs=1e-7)
    J = 4 / 3 - 2 * 0.2 + 2 * 0.2**2
    assert res.cost == pytest.approx(J, abs=1e-7)
    fixed = force_problem("hermite-simpson", lb=0.2, ub=0.2)
    assert fixed.n_variables == bounded.n_variables - 1
    res_fixed = fixed.solve(line_guess(0, 1 / 3))
    assert res_fixed.success and res_fixed.static["F"][0] == 0.2
    assert res_fixed.cost == pytest.approx(J, abs=1e-9)


@pytest.mark.parametrize("scale", [1e-2, 1e2])
def test_the_scale_does_not_change_the_optimum(scale):
    """The NLP variable is θ/σ (its bounds are too); the blocks see θ: same optimum."""
    for build, guess, name in ((force_problem, line_guess(0, 1 / 3), "F"),
                               (spring_problem, line_guess(1, -1), "k")):
        ref = build("hermite-simpson").solve(guess)
        problem = build("hermite-simpson", scale=scale)
        j = int(problem._static.index[name][0])
        assert problem._ubx[j] == pytest.approx((10.0 if name == "F" else 30.0) / scale)
        res = problem.solve(guess)
        assert res.success, res.status
        assert res.static[name] == pytest.approx(ref.static[name], rel=1e-8, abs=1e-10)
        assert res.cost == pytest.approx(ref.cost, rel=1e-8, abs=1e-12)


def test_results_report_and_guesses_carry_the_static_values():
    problem = force_problem("hermite-simpson", scale=4.0)
    res = problem.solve(line_guess(0, 1 / 3))
    assert set(res.static) == {DURATIONS, "F"} and res.static[DURATIONS] == pytest.approx([1.0])
    guess = res.as_guess()
    assert set(guess.static) == {"F"}  # the durations travel in the phases, in seconds
    j = int(problem._static.index["F"][0])
    assert problem._initial_point(guess, np.zeros(0))[j] == pytest.approx(0.5 / 4.0)
    assert problem._initial_point(line_guess(0, 1 / 3), np.zeros(0))[j] == 0.0  # declared guess
    warm = problem.solve(guess)
    assert warm.success, warm.status
    assert warm.static["F"] == pytest.approx(res.static["F"], abs=1e-10)


def test_fixed_and_free_durations_together_fill_the_period():
    """Phase 0 fixed at 0.4 of the period, phase 1 free in (0.1, 0.9): Σ τ = 1 gives it 0.6;
    F is shared by both phases, and the optimum is the single-phase one."""
    res = force_problem("hermite-simpson", 6, durations=(0.4, (0.1, 0.9))).solve(
        line_guess(0, 1 / 3, durations=(0.4, 0.5)))
    assert res.success, res.status
    assert res.static[DURATIONS] == pytest.approx([0.4, 0.6], abs=1e-9)
    assert [ph.duration for ph in res.phases] == pytest.approx([0.4, 0.6], abs=1e-9)
    assert res.static["F"] == pytest.approx([0.5], abs=1e-9)
    assert res.cost == pytest.approx(5 / 6, abs=1e-9)


def test_declarations_are_checked():
    phases, _ = force_phases(4)
    tr = make_transcription("trapezoidal")
    with pytest.raises(ValueError, match="not declared"):
        MultiPhaseProblem(phases, [], tr, cyclic=False)
    with pytest.raises(ValueError, match="sizes"):
        MultiPhaseProblem(phases, [], tr, cyclic=False, static=(StaticVariable("F", 2),))
    with pytest.raises(ValueError, match="duration fractions"):
        MultiPhaseProblem(phases, [], tr, cyclic=False,
                          static=(StaticVariable("F"), StaticVariable(DURATIONS)))
    with pytest.raises(ValueError, match="inputs"):  # its Functions take one static, not two
        Phase("p", 1, 1, 0, phases[0].dynamics, phases[0].running_cost, 4, 1.0, static=("F", "G"))
    with pytest.raises(ValueError, match="lb <= ub"):
        StaticVariable("F", 2, lb=1.0, ub=[2.0, 0.0])
    with pytest.raises(ValueError, match="scale"):
        StaticVariable("F", scale=0.0)
    with pytest.raises(ValueError, match="broadcast"):
        StaticVariable("F", 2, guess=[1.0, 2.0, 3.0])


def test_a_free_period_is_a_static_variable():
    """Rest to rest over y = 1 with ÿ = u, minimizing ∫(u² + 1) dt over the duration T too:
    for a given T the optimum costs 12/T³ + T (u linear), least where 36/T⁴ = 1, T* = √6, with
    J* = 8/√6.  T is a static vector that the period takes; Hermite–Simpson is exact."""
    args, T = _symbols("T")
    a, u = args[2], args[3]
    dyn = ca.Function("dyn", args, [a - u])
    cost = ca.Function("L", args, [u**2 + 1])
    ph = Phase("move", 1, 1, 0, dyn, cost, 6, 1.0, _ends(args, (0.0, 0.0), (1.0, 0.0)))
    period = ca.Function("period", [args[5], T], [T])
    for scale in (1.0, 10.0):
        problem = MultiPhaseProblem([ph], [], make_transcription("hermite-simpson"), period,
                                    cyclic=False, period_static=("T",),
                                    static=(StaticVariable("T", 1, 0.5, 10.0, scale, 1.0),))
        res = problem.solve(line_guess(0, 1))
        assert res.success, res.status
        assert res.static["T"] == pytest.approx([6 ** 0.5], abs=1e-8)
        assert res.phases[0].duration == pytest.approx(6 ** 0.5, abs=1e-8)
        assert res.cost == pytest.approx(8 / 6 ** 0.5, abs=1e-9)
