"""The heel-toe gait's physics and its seeded solve: why its heel strike is soft, what each
impact dissipates (checked against the kinetic energy, not the builder), and the polish of a
seeded solve that stops at Ipopt's acceptable tolerances."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from gaits import solve as solve_module
from gaits.builder import StepTask
from gaits.definitions import HEEL_TOE, get_gait
from gaits.guess import STARTS
from gaits.solve import ACCEPTABLE, GaitSolver, solve_gait, trajectory


@pytest.fixture(scope="module")
def ss_touchdowns(models):
    """The (X, Ẋ) just before the landing of the ss optimum (CK and RK, 0.75 m/s, small mesh)."""
    out = {}
    for knee in ("CK", "RK"):
        sol = solve_gait(models[knee], get_gait("ss"), StepTask(0.75, 0.5, intervals=12), starts=STARTS[:2])
        assert sol.success
        tr = trajectory(sol)
        out[knee] = (tr["X"][-1], tr["dX"][-1])
    return out


def kinetic_energy(model, X, dX) -> float:
    """½ẊᵀD(X)Ẋ [J], the definition."""
    return 0.5 * float(dX @ np.array(model.D(X)) @ dX)


@pytest.mark.parametrize("knee", ["CK", "RK"])
@pytest.mark.parametrize("mode,rear", [("flat", None), ("heel", None), ("heel", "toe"), ("flat", "toe")])
def test_an_inelastic_impact_loses_the_energy_of_the_velocity_jump(models, ss_touchdowns, knee, mode, rear):
    """Carnot's theorem for a perfectly inelastic impact: the kinetic energy lost equals
    ½ΔẊᵀDΔẊ, ΔẊ = Ẋ⁻ − Ẋ⁺; with Ẋ⁺ from ``model.impact_map``, the loss the README tabulates
    for each impact of heel-toe and ss (``benchmarks/heel_toe_impacts.py``)."""
    m = models[knee]
    X, dXm = ss_touchdowns[knee]
    dXp = np.array(m.impact_map("R", mode, rear)(X, dXm)[0]).ravel()
    jump = dXm - dXp
    lost = kinetic_energy(m, X, dXm) - kinetic_energy(m, X, dXp)
    assert lost == pytest.approx(0.5 * jump @ np.array(m.D(X)) @ jump, rel=1e-9)
    assert lost > 0.1  # [J]: the ss landing is a real impact


@pytest.mark.parametrize("knee", ["CK", "RK"])
@pytest.mark.parametrize("mode", ["heel", "flat"])
def test_why_heel_toe_strikes_softly(models, ss_touchdowns, knee, mode):
    """An inelastic landing, on the heel or flat, lifts the rear toe: applied to the ss
    optimum's touchdown, the impact map with the rear (left) toe staying needs a negative
    normal impulse under it (it would have to be pulled down), and with the rear foot free
    its toe moves up just after.  heel-toe keeps the rear toe on the ground through its heel
    strike, so the unilateral impulse leaves it only a landing at rest (every heel-toe optimum
    strikes with zero impulse; README, *Is heel-toe's low-speed optimum the physics?*)."""
    m = models[knee]
    X, dX = ss_touchdowns[knee]
    _, landing, rear = (np.array(v).ravel() for v in m.impact_map("R", mode, "toe")(X, dX))
    assert rear[1] < 0  # [N·s]: a pull
    free = np.array(m.impact_map("R", mode, None)(X, dX)[0]).ravel()
    assert (np.array(m.contact_jacobian("L", "toe")(X)) @ free)[1] > 1e-3  # [m/s]: the rear toe rises


def test_a_seeded_solve_polishes_an_acceptable_stop(models, monkeypatch):
    """A seeded solve that Ipopt stops at its acceptable tolerances (not an optimum) is
    solved once more from that point, and the second result is the one returned; an
    optimal seeded solve is not solved again."""
    solver = GaitSolver(models["CK"], HEEL_TOE, intervals=12)
    seed = solve_gait(models["CK"], get_gait("ss"), StepTask(0.75, 0.5, intervals=12), starts=STARTS[:1])
    rows = trajectory(seed)
    solver.__dict__["_seed_solver"] = SimpleNamespace(solve=lambda *a, **k: seed)
    monkeypatch.setattr(solve_module, "trajectory", lambda sol: rows)
    for first, calls_expected in ((ACCEPTABLE, 2), ("Solve_Succeeded", 1)):
        calls = []

        def fake_solve_on(mesh, speed, step, guess, cost=None, ipopt=None, robot=(), first=first, calls=calls):
            status = first if not calls else "Solve_Succeeded"
            marker = f"point {len(calls)}"
            calls.append(guess)
            result = SimpleNamespace(status=status, cost=float(len(calls)), as_guess=lambda: marker,
                                     success=status == "Solve_Succeeded", iterations=1, solve_time=0.0)
            return SimpleNamespace(result=result, attempts=[dict(start=marker, status=status)])

        monkeypatch.setattr(solver, "solve_on", fake_solve_on)
        events = []
        res = solver._seeded(StepTask(0.75, 0.5, intervals=12), [], events)
        assert len(calls) == calls_expected
        assert res.status == "Solve_Succeeded"
        if calls_expected == 2:
            assert calls[1] == "point 0" and res.cost == 2.0  # from the acceptable point, and kept
            assert [e["kind"] for e in events] == ["polished", "seeded"]


def test_a_refined_candidate_stopped_at_acceptable_is_polished(models, monkeypatch):
    """The multi-start's solve on the requested mesh, stopped by Ipopt at its acceptable
    tolerances, is solved again from its point; the optimum that follows is the answer
    (not the acceptable point, which is no optimum), and the JSON's events name it."""
    import dataclasses

    solver = GaitSolver(models["CK"], get_gait("ss"), intervals=12)
    fine, _ = solver.problem(solver.intervals)
    real, seen = fine.solve, []

    def stalls_once(guess, p, solver=None):
        res = real(guess, p, solver=solver)
        seen.append(res.cost)
        return dataclasses.replace(res, status=ACCEPTABLE, success=False) if len(seen) == 1 else res

    monkeypatch.setattr(fine, "solve", stalls_once)
    sol = solver.solve(0.75, 0.5)
    assert sol.success and len(seen) == 2
    assert [a["start"].endswith("polished") for a in sol.attempts if a["intervals"] == 12] == [False, True]
    assert any(e["kind"] == "polished" and e["status"] == "Solve_Succeeded" for e in sol.events)


def test_a_failed_seeded_solve_goes_through_the_sibling_criterion(models, monkeypatch):
    """RK: a seeded solve that fails under its criterion (motor torque) is seeded and solved
    under the other weights of the same NLP (joint torque, its seed solved under them), then
    solved under its own from that optimum, which is the answer; CK, whose two criteria
    weigh the joints alike, has no sibling and returns its failure."""
    from ocp.problem import Guess

    assert GaitSolver(models["CK"], HEEL_TOE)._sibling_criteria("torque") == []
    assert GaitSolver(models["RK"], HEEL_TOE)._sibling_criteria("torque") == ["joint-torque"]
    assert GaitSolver(models["RK"], HEEL_TOE, cost="energy")._sibling_criteria("energy") == []
    # one seed for both knees: the rows (X, Ẋ, Ẍ, Γ) have one layout, and solve_on is faked
    seed = solve_gait(models["CK"], get_gait("ss"), StepTask(0.75, 0.5, intervals=12), starts=STARTS[:1])
    for knee, expected in (("RK", ["torque", "joint-torque", "torque"]), ("CK", ["torque"])):
        solver = GaitSolver(models[knee], HEEL_TOE, intervals=12)
        seeds = []
        solver.__dict__["_seed_solver"] = SimpleNamespace(
            solve=lambda *a, seed=seed, seeds=seeds, cost=None, **k: seeds.append(cost) or seed)
        calls = []

        def fake_solve_on(mesh, speed, step, guess, cost=None, ipopt=None, robot=(), calls=calls):
            calls.append((cost, guess.label, guess.static.get("mark")))
            status = "Restoration_Failed" if len(calls) == 1 else "Solve_Succeeded"
            result = SimpleNamespace(status=status, cost=float(len(calls)), success=status == "Solve_Succeeded",
                                     as_guess=lambda n=len(calls): Guess([], label="p", static={"mark": n}),
                                     iterations=1, solve_time=0.0)
            return SimpleNamespace(result=result)

        monkeypatch.setattr(solver, "solve_on", fake_solve_on)
        events = []
        res = solver._seeded(StepTask(0.75, 0.5, intervals=12), [], events)
        assert [c for c, _, _ in calls] == expected and seeds == expected[:2]
        if knee == "RK":
            assert calls[1][1] == "from ss as joint-torque"
            assert calls[2][1:] == ("from heel-toe as joint-torque", 2) and res.success and res.cost == 3.0
            assert dict(kind="criterion_homotopy", via="joint-torque", via_status="Solve_Succeeded",
                        status="Solve_Succeeded") in events
        else:
            assert res.status == "Restoration_Failed" and [e["kind"] for e in events] == ["seeded"]
