"""Error-driven mesh refinement and the multi-start's rules (gaits/refine.py, gaits/solve.py)."""
from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from biped.cli import exitcodes
from biped.cli import main
from gaits.definitions import get_gait
from gaits.solution import GaitSolution
from gaits.refine import MAX_PIECES, pieces, refine_auto, split_mesh, verify_and_refine
from gaits.solve import GaitSolver, result_mesh
from gaits.verify import THRESHOLDS, Report, verify_solution
from ocp.problem import Result


def test_pieces_marks_only_the_intervals_that_fail():
    tol, between = THRESHOLDS["local_error"], THRESHOLDS["between_margin"]
    rep = Report(local_errors=[np.array([0.5, 1.05, 0.99, 1e3]) * tol, np.array([0.1]) * tol],
                 between_margins=[np.array([0.0, 0.0, 2 * between, 0.0]), np.array([1.0])])
    got = pieces(rep, "hermite-simpson")
    # 1.05x: 2 pieces; 1e3x: (1e3)^(1/5) = 3.98 -> 4; a between-point margin below its threshold: 2
    assert [c.tolist() for c in got] == [[1, 2, 2, 4], [1]]
    assert pieces(Report(local_errors=[np.array([1e9 * tol])], between_margins=[np.array([0.0])]),
                  "trapezoidal")[0].tolist() == [MAX_PIECES]


def test_split_mesh_keeps_the_other_intervals():
    mesh = ((0.5, 1.0, 1.0, 0.5), (1.0, 2.0))
    new = split_mesh(mesh, [np.array([1, 2, 1, 3]), np.array([1, 1])])
    assert new == ((0.5, 0.5, 0.5, 1.0, 0.5 / 3, 0.5 / 3, 0.5 / 3), (1.0, 2.0))
    with pytest.raises(ValueError):
        split_mesh(mesh, [np.array([1, 2])])


@pytest.fixture(scope="module")
def coarse(models):
    """CK, ss, 0.75 m/s on 16 intervals: an optimum that fails its verification
    (measured: local error 6.3e-4 > 1e-4 in 4 of the 16 intervals)."""
    solver = GaitSolver(models["CK"], get_gait("ss"), intervals=16)
    sol = solver.solve(0.75, 0.5)
    assert sol.success
    rep = verify_solution(sol)
    assert not rep.passed and any(f.startswith("local_error") for f in rep.failures)
    return solver, sol, rep


def test_refinement_splits_only_the_failing_intervals(coarse):
    solver, sol, rep = coarse
    counts = pieces(rep, solver.method)
    failing = rep.local_errors[0] > THRESHOLDS["local_error"]
    assert 0 < failing.sum() < len(failing) and np.array_equal(counts[0] > 1, failing)
    one = refine_auto(solver, sol, rep, max_rounds=1)
    assert len(one.history) == 2 and one.history[0]["split"] == failing.sum()
    old, new = result_mesh(sol.result)[0], result_mesh(one.solution.result)[0]
    assert len(new) == sum(counts[0])
    assert new == pytest.approx(split_mesh(result_mesh(sol.result), counts)[0], abs=1e-12)
    k = 0
    for w, c in zip(old, counts[0]):  # every kept interval keeps its width; the split ones are halved
        assert new[k:k + c] == pytest.approx([w / c] * c, abs=1e-12)
        k += c


def test_refinement_turns_a_failing_mesh_into_a_passing_one(coarse):
    solver, sol, _ = coarse
    done = verify_and_refine(solver, sol)
    assert done.verified and done.report.passed and done.stopped == "verified"
    first, last = done.history[0], done.history[-1]
    assert first["verified"] is False and first["intervals"] == 16 and first["local_error"] > 1e-4
    assert last["verified"] is True and 16 < last["intervals"] < 32  # far fewer than a doubling
    assert last["cost"] == pytest.approx(first["cost"], rel=0.02)
    assert done.solution.task.intervals == last["intervals"]
    record = done.json()["refinement"]
    assert [h["intervals"] for h in record["history"]] == [h["intervals"] for h in done.history]
    assert all({"cost", "local_error", "time", "split", "status"} <= set(h) for h in record["history"])


def test_refinement_stops_at_its_limit(coarse):
    solver, sol, rep = coarse
    done = refine_auto(solver, sol, rep, max_intervals=17)
    assert not done.verified and done.solution is sol and done.stopped.startswith("interval limit")


def test_solve_refines_by_default_and_records_the_mesh_history(tmp_path, capsys):
    code = main(["solve", "--intervals", "16", "--out", str(tmp_path), "--name", "g"])
    out = capsys.readouterr().out
    data = json.loads((tmp_path / "g.json").read_text())
    assert code == exitcodes.OK and data["verified"] is True
    hist = data["refinement"]["history"]
    assert hist[0]["intervals"] == 16 and hist[0]["verified"] is False and hist[-1]["verified"] is True
    assert data["nodes"] == hist[-1]["intervals"] == sum(p["intervals"] for p in data["phases"])
    assert "refinement: verified" in out
    import casadi
    prov = data["provenance"]  # what produced it
    assert prov["command"] == ["biped", "solve", "--intervals", "16", "--out", str(tmp_path), "--name", "g"]
    assert prov["casadi"] == casadi.__version__ and prov["package"] and prov["ipopt"]
    assert [p["name"] for p in data["gait_definition"]["phases"]] == ["ss"]
    assert data["gait_definition"]["transitions"][-1]["kind"] == "impact" and "constraints" in data
    assert main(["solve", "--refine", "sometimes"]) == exitcodes.BAD_INPUT
    assert "--refine" in capsys.readouterr().err


# ------------------------------------------------------------- the multi-start's rules
def _fake(cost: float, label: str) -> Result:
    return Result(phases=[], lambdas=[], cost=cost, cost_terms=None, status="Solve_Succeeded", success=True,
                  iterations=1, solve_time=0.0, max_violation=0.0, transcription="hermite-simpson",
                  intervals=[10], label=label)


class _Scripted:
    """A stand-in NLP whose solve returns the next scripted cost, with the guess's label."""

    def __init__(self, costs: list[float], log: list) -> None:
        self.costs, self.log = costs, log

    def solve(self, guess, p, solver=None) -> Result:
        self.log.append(guess.label)
        return _fake(self.costs.pop(0), guess.label)


def _scripted_solver(models, monkeypatch, coarse_costs, fine_costs):
    import gaits.solve as S
    solver = S.GaitSolver(models["CK"], get_gait("ss"), intervals=40)
    log = []
    nlps = {solver.coarse: _Scripted(list(coarse_costs), log), 40: _Scripted(list(fine_costs), log)}
    monkeypatch.setattr(solver, "problem", lambda mesh: (nlps[mesh], None))
    monkeypatch.setattr(S, "kinematic_guess", lambda b, task, shape: S.Guess([], [], shape.label))
    monkeypatch.setattr(Result, "as_guess", lambda self: S.Guess([], [], f"coarse {self.label}"))
    return solver, log


def test_two_starts_at_the_same_optimum_stop_the_multistart(models, monkeypatch):
    from gaits.guess import STARTS
    solver, log = _scripted_solver(models, monkeypatch, [595.46, 595.46 * (1 + 5e-7), 500.0], [596.0])
    sol = solver.solve(0.75, 0.5)
    assert log == [STARTS[0].label, STARTS[1].label, f"coarse {STARTS[0].label}"]  # the third start skipped
    assert [e["kind"] for e in sol.events] == ["same_optimum"]
    assert sol.events[0]["skipped"] == [s.label for s in STARTS[2:]]
    solver, log = _scripted_solver(models, monkeypatch, [595.46, 595.46 * (1 + 2e-6), 500.0], [501.0])
    solver.solve(0.75, 0.5)
    assert len(log) == 4 and log[2] == STARTS[2].label  # 2e-6 apart: not the same optimum


def test_a_coarse_artefact_makes_the_next_candidate_refined(models, monkeypatch):
    """The cheapest coarse optimum, 727.6, refines to 1654 (+127 %): an artefact; the next,
    1564, refines to 1570 (+0.4 %), which is kept.  (The case seen on a 1.54 m, 51 kg robot.)"""
    from gaits.guess import STARTS
    solver, log = _scripted_solver(models, monkeypatch, [1564.0, 1600.0, 727.6], [1654.0, 1570.0])
    sol = solver.solve(0.75, 0.5)
    assert log[3:] == [f"coarse {STARTS[2].label}", f"coarse {STARTS[0].label}"]
    assert sol.result.cost == 1570.0
    (event,) = sol.events
    assert event["kind"] == "artefact" and event["coarse_cost"] == 727.6 and event["fine_cost"] == 1654.0
    assert event["next"] == f"coarse {STARTS[0].label}"
    # a refinement within 5 % confirms its start: nothing else is refined
    solver, log = _scripted_solver(models, monkeypatch, [1564.0, 1600.0, 727.6], [740.0, 1570.0])
    sol = solver.solve(0.75, 0.5)
    assert len(log) == 4 and sol.result.cost == 740.0 and sol.events == []


def test_a_candidate_costlier_than_a_refined_optimum_is_not_refined(models, monkeypatch):
    """After an artefact, a coarse candidate whose cost is above the cheapest refined optimum
    is not refined (its coarse cost gives no sign it could beat it): the RK run at 0.75 m/s,
    where crouched's 2715.1 refined down to 2477.6 and straight's 2773.9 took 834 iterations
    to reach it again.  Below the refined optimum, the next candidate is still refined."""
    from gaits.guess import STARTS
    solver, log = _scripted_solver(models, monkeypatch, [2773.9, 2715.1, 3100.0], [2477.6])
    sol = solver.solve(0.75, 0.5)
    assert log[3:] == [f"coarse {STARTS[1].label}"] and sol.result.cost == 2477.6
    (event,) = sol.events
    assert event["kind"] == "artefact" and event["next"] is None
    assert [c["coarse_cost"] for c in event["not_refined"]] == [2773.9, 3100.0]
    # an artefact upwards (1000 -> 1200): 1100 is below the refined optimum, refined; 1300 not
    solver, log = _scripted_solver(models, monkeypatch, [1100.0, 1000.0, 1300.0], [1200.0, 1130.0])
    sol = solver.solve(0.75, 0.5)
    assert log[3:] == [f"coarse {STARTS[1].label}", f"coarse {STARTS[0].label}"] and sol.result.cost == 1130.0
    assert [c["coarse_cost"] for c in sol.events[0]["not_refined"]] == [1300.0]


def test_a_neighbours_start_is_tested_on_the_coarse_mesh(models, monkeypatch):
    """solve_near: a start whose coarse optimum is already refined is skipped; a new coarse
    optimum below the known ones gets the start itself solved on the fine mesh, one above
    them its coarse optimum refined; a failed coarse solve, the start on the fine mesh."""
    import gaits.solve as S
    solver, log = _scripted_solver(models, monkeypatch, [], [])
    nlps = {}
    monkeypatch.setattr(solver, "problem", lambda mesh, ipopt=None: (nlps[mesh], None))
    start = S.Guess([], [], "neighbour")
    cases = [([595.46 * (1 + 5e-7)], [], None),  # the known optimum again: skipped
             ([580.0], [585.0], ["neighbour", "neighbour"]),  # below the known: the start itself
             ([600.0], [602.0], ["neighbour", "coarse neighbour"])]  # above: its coarse optimum
    for coarse, fine, expected in cases:
        log.clear()
        nlps.update({solver.coarse: _Scripted(list(coarse), log), 40: _Scripted(list(fine), log)})
        sol = solver.solve_near(0.75, 0.5, start, known=(595.46,))
        if expected is None:
            assert sol is None and log == ["neighbour"]
        else:
            assert log == expected and sol.result.cost == fine[0] and sol.coarse_optima == coarse
    log.clear()
    failed = _fake(1.0, "neighbour")
    failed.success = False
    nlps[solver.coarse] = type("Failing", (), {"solve": lambda self, g, p, solver=None: log.append(g.label) or failed})()
    nlps[40] = _Scripted([590.0], log)
    sol = solver.solve_near(0.75, 0.5, start, known=(595.46,))
    assert log == ["neighbour", "neighbour"] and sol.result.cost == 590.0 and sol.coarse_optima == []


def test_compare_rows_are_refined_by_the_same_function(tmp_path):
    from biped.batch.executor import run_series
    from biped.batch.series import Series
    from models import RobotParams
    s = Series(knee="CK", criteria=("torque",), gait="ss", speeds=(0.75,), step=0.5,
               params=RobotParams.default().as_dict(), intervals=16, out=str(tmp_path))
    (row,) = run_series(s)
    assert row["success"] and row["verified"] is True and row["intervals"] > 16
    data = json.loads((tmp_path / row["csv"].replace(".csv", ".json")).read_text())
    assert data["refinement"]["history"][0]["intervals"] == 16 and data["nodes"] == row["intervals"]


def test_a_costlier_verified_optimum_beats_a_cheaper_unverified_one(coarse, monkeypatch):
    """When the artefact rule left two refined optima and the cheaper one cannot be verified
    (even refined), the costlier one that passes is kept, and the JSON's events say so."""
    import dataclasses

    import gaits.refine as R
    solver, sol, rep = coarse
    cheap = dataclasses.replace(sol.result, cost=sol.result.cost - 100.0)
    two = dataclasses.replace(sol, result=cheap, alternatives=[sol.result], events=[])
    monkeypatch.setattr(R, "verify_solution", lambda s: Report(passed=s.result is not cheap,
                                                               local_errors=[], between_margins=[]))
    done = R.verify_and_refine(solver, two)
    assert done.verified and done.solution.result is sol.result
    (event,) = done.solution.events
    assert event["kind"] == "verified_alternative" and event["rejected_cost"] == cheap.cost
    assert [h["verified"] for h in done.history] == [False, True]
    alone = dataclasses.replace(two, alternatives=[])
    assert not R.verify_and_refine(solver, alone).verified  # nothing else to fall back on


# ------------------------------------------------------------- the fallbacks of a terrain's failed solve
def _failing_below(monkeypatch, works_from: int | None, works_on: tuple = ()) -> list:
    """GaitSolver._seeded scripted: it fails on fewer than ``works_from`` intervals (always
    with None) unless its ground is one of ``works_on``; the meshes it was asked for, in order
    (``asked.grounds``: the grounds, as :attr:`gaits.ground.Ground.label`)."""
    import gaits.solve as S

    class Asked(list):
        grounds: list

    asked = Asked()
    asked.grounds = []

    def seeded(self, task, attempts, events):
        asked.append(task.intervals)
        asked.grounds.append(self.gait.ground.label)
        ok = (works_from is not None and task.intervals >= works_from) or self.gait.ground.label in works_on
        res = _fake(3951.8 if ok else 3335.3, f"from ss on {task.intervals}")
        res.status, res.success = ("Solve_Succeeded", True) if ok else ("Maximum_Iterations_Exceeded", False)
        attempts.append(dict(start=res.label, intervals=task.intervals, success=ok))
        return res

    monkeypatch.setattr(S.GaitSolver, "_seeded", seeded)
    return asked


def test_a_seeded_gait_that_fails_on_a_slope_is_solved_again_on_twice_the_mesh(models, monkeypatch):
    """Heel-toe on +10°: no optimum on 40 intervals, one on 80 (measured, FINER_MESH); the
    solution is the 80-interval one, its task says so, the attempts of both are kept and the
    ``finer_mesh`` event says what happened.  It falls back once (not to 160), then (on a slope,
    the finer mesh first) to the nearer ground; not on level ground nor for a gait without a
    seed (ss), whose failures stand as they are."""
    from gaits.definitions import with_ground
    from gaits.fallback import FINER_MESH, ORDER
    from gaits.ground import Ground
    assert FINER_MESH == 2 and ORDER["slope"] == ("finer_mesh", "nearer_ground")
    slope = Ground(slope=10.0)
    asked = _failing_below(monkeypatch, 80)
    sol = GaitSolver(models["CK"], with_ground(get_gait("heel-toe"), slope), intervals=40).solve(0.75, 0.5)
    assert asked == [40, 80] and sol.success and sol.task.intervals == 80 and sol.result.cost == 3951.8
    assert [a["intervals"] for a in sol.attempts] == [40, 80]
    (event,) = [e for e in sol.events if e["kind"] == "finer_mesh"]
    assert event["intervals"] == 80 and event["failed"] == "Maximum_Iterations_Exceeded" and event["cost"] == 3951.8
    asked = _failing_below(monkeypatch, None)  # fails on every mesh and ground: the first failure, with the events
    sol = GaitSolver(models["CK"], with_ground(get_gait("heel-toe"), slope), intervals=40).solve(0.75, 0.5)
    assert asked == [40, 80, 40] and asked.grounds == ["slope 10°", "slope 10°", "slope 6.66667°"]
    assert not sol.success and sol.task.intervals == 40
    assert [e["kind"] for e in sol.events] == ["finer_mesh", "nearer_ground"]
    assert sol.events[0]["status"] == "Maximum_Iterations_Exceeded" and sol.events[1]["cost"] is None
    assert [a["intervals"] for a in sol.attempts] == [40, 80, 40]  # every attempt recorded
    asked = _failing_below(monkeypatch, None)
    assert not GaitSolver(models["CK"], get_gait("heel-toe"), intervals=40).solve(0.75, 0.5).success
    assert asked == [40]  # level: no second try
    solver = GaitSolver(models["CK"], with_ground(get_gait("ss"), slope), intervals=40)
    assert solver.seed is None and not solver._terrain_fallback


def test_a_seeded_gait_that_fails_down_stairs_is_solved_from_its_optimum_a_rung_nearer_level(models, monkeypatch):
    """Heel-toe down 0.15 m stairs (measured, NEARER_GROUND): no optimum from the ss seed, one
    from heel-toe's own optimum down 0.10 m.  On stairs the nearer ground comes first (no finer
    mesh is tried once it works); the rung is solved seeded on the requested mesh, then this
    ground from the rung's optimum, whose label names the rung; the ``nearer_ground`` event
    and every attempt (the rung's marked with its ground) are kept."""
    import gaits.solve as S
    from gaits.definitions import with_ground
    from gaits.fallback import NEARER_GROUND, ORDER
    from gaits.ground import Ground
    assert NEARER_GROUND == pytest.approx(2 / 3) and ORDER["stair"] == ("nearer_ground", "finer_mesh")
    asked = _failing_below(monkeypatch, None, works_on=("stair -0.1 m",))
    warm = []

    def solve_on(self, mesh, speed, step, guess, cost=None, ipopt=None, robot=()):
        warm.append((self.gait.ground.label, mesh, guess.label))
        return GaitSolution(self.model, self.gait, None, self.method, _fake(292.88, guess.label), self.builder)

    monkeypatch.setattr(S.GaitSolver, "solve_on", solve_on)
    gait = with_ground(get_gait("heel-toe"), Ground(stair=-0.15))
    sol = GaitSolver(models["RK"], gait, cost="joint-torque", intervals=40).solve(0.75, 0.5)
    assert asked == [40, 40] and asked.grounds == ["stair -0.15 m", "stair -0.1 m"]
    assert warm == [("stair -0.15 m", 40, "from heel-toe on stair -0.1 m")]
    assert sol.success and sol.result.cost == 292.88 and sol.gait.ground == Ground(stair=-0.15)
    (event,) = [e for e in sol.events if e["kind"] == "nearer_ground"]
    assert event["ground"] == {"slope": 0.0, "stair": -0.1} and event["near_cost"] == 3951.8
    assert event["failed"] == "Maximum_Iterations_Exceeded" and event["status"] == "Solve_Succeeded"
    starts = [a["start"] for a in sol.attempts]
    assert starts == ["from ss on 40", "on stair -0.1 m: from ss on 40", "from heel-toe on stair -0.1 m"]
    asked = _failing_below(monkeypatch, None)  # the rung fails too: then the finer mesh
    sol = GaitSolver(models["RK"], gait, cost="joint-torque", intervals=40).solve(0.75, 0.5)
    assert asked == [40, 40, 80] and not sol.success
    assert [e["kind"] for e in sol.events] == ["nearer_ground", "finer_mesh"]


def test_a_ground_toward_level_scales_its_slope_or_rise():
    from gaits.ground import Ground
    assert Ground(stair=-0.15).toward_level(2 / 3) == Ground(stair=-0.1)  # rounded: -0.15 * 2 / 3 is not -0.1
    assert Ground(slope=10).toward_level(2 / 3) == Ground(slope=6.666666667)
    assert Ground(slope=9.0).toward_level(1 / 3) == Ground(slope=3.0)
    assert Ground(slope=9.0).toward_level(0).is_level and Ground(stair=0.1).toward_level(1) == Ground(stair=0.1)
    assert [Ground(slope=5).kind, Ground(stair=0.1).kind, Ground().kind] == ["slope", "stair", "level"]
    with pytest.raises(ValueError, match="fraction"):
        Ground(stair=0.1).toward_level(1.5)


def test_a_closed_loop_failure_alone_splits_the_largest_local_errors():
    """Every interval within its thresholds but the closed loop over its own (heel-toe, RK,
    +0.1 m stairs: local error 9.9e-5, closed loop 0.0108): the intervals above a quarter of
    the local-error threshold are split, into pieces by the method's order against it; with
    any other failure, or none, the mesh is left as it is."""
    from gaits.refine import CLOSED_LOOP_SPLIT, split_counts
    rep = Report(local_errors=[np.array([9.9e-5, 2e-5, 1e-6]), np.array([3e-5])],
                 between_margins=[np.zeros(3), np.zeros(1)])
    rep.check("local_error", 9.9e-5, THRESHOLDS["local_error"])
    assert [c.tolist() for c in split_counts(rep, "hermite-simpson")] == [[1, 1, 1], [1]]  # passes
    rep.check("closed_loop_error", 0.0108, THRESHOLDS["closed_loop_error"])
    assert CLOSED_LOOP_SPLIT * THRESHOLDS["local_error"] == pytest.approx(2.5e-5)
    assert [c.tolist() for c in split_counts(rep, "hermite-simpson")] == [[2, 1, 1], [2]]
    rep.check("contact_drift", 1e-3, THRESHOLDS["contact_drift"])  # not of the mesh
    assert [c.tolist() for c in split_counts(rep, "hermite-simpson")] == [[1, 1, 1], [1]]


def test_a_seeded_attempt_that_a_terrain_fallback_would_take_over_is_cpu_limited(models, monkeypatch):
    """On a slope or stairs the seeded attempts stop after SEEDED_CPU_LIMIT s of CPU (Ipopt's
    max_cpu_time), so that the fallbacks start; level, or in a fallback's own solver (no fallback
    behind it), they run to Ipopt's iteration limit as before."""
    import gaits.solve as S
    from gaits.builder import StepTask
    from gaits.definitions import with_ground
    from gaits.fallback import SEEDED_CPU_LIMIT
    from gaits.ground import Ground
    seen = []
    monkeypatch.setattr(S.GaitSolver, "solve_on", lambda self, *a, ipopt=None, **k: seen.append(ipopt) or
                        GaitSolution(self.model, self.gait, None, self.method, _fake(1.0, "x"), self.builder))
    task = StepTask(0.75, 0.5, "torque", 40, ())
    stairs = GaitSolver(models["CK"], with_ground(get_gait("heel-toe"), Ground(stair=-0.15)), intervals=40)
    level = GaitSolver(models["CK"], get_gait("heel-toe"), intervals=40)
    rung = stairs.with_intervals(40, terrain_fallbacks=False)
    for solver in (stairs, level, rung):
        solver._solve_as(task, "torque")(None)
    assert seen == [{"ipopt.max_cpu_time": SEEDED_CPU_LIMIT}, None, None] and SEEDED_CPU_LIMIT == 600.0


def test_an_unverified_terrain_optimum_is_replaced_by_the_nearer_ground_route_when_that_verifies(models, monkeypatch):
    """Heel-toe RK joint torque down 0.15 m stairs (measured): the sibling criterion's optimum,
    1745.6, fails its verification (local error 0.25); the nearer-ground route's, 292.88,
    verifies and is kept with a ``verified_other_route`` event; a solution that came through the
    nearer ground, level ground, or a route that does not verify leave the failed verdict."""
    import gaits.refine as R
    import gaits.solve as S
    from gaits.definitions import with_ground
    from gaits.ground import Ground
    gait = with_ground(get_gait("heel-toe"), Ground(stair=-0.15))
    solver = GaitSolver(models["RK"], gait, cost="joint-torque", intervals=40)
    task = S.StepTask(0.75, 0.5, "joint-torque", 40, ())
    bad = GaitSolution(solver.model, gait, task, solver.method, _fake(1745.6, "from heel-toe as torque"), solver.builder,
                       [], [dict(kind="criterion_homotopy")])
    routes = []

    def nearer(self, failed):
        routes.append(failed.result.cost)
        return GaitSolution(self.model, self.gait, task, self.method, _fake(292.88, "from heel-toe on stair -0.1 m"),
                            self.builder, failed.attempts, failed.events + [dict(kind="nearer_ground")])

    monkeypatch.setattr(S.GaitSolver, "_on_nearer_ground", nearer)
    verdict = {1745.6: False, 292.88: True}
    monkeypatch.setattr(R, "verify_solution", lambda s: Report(passed=verdict[s.result.cost], local_errors=[],
                                                               between_margins=[]))
    monkeypatch.setattr(R, "refine_auto", lambda solver, s, rep, seconds: R.Verified(
        s, rep, [R._entry(0, s, rep, seconds)], "" if rep.passed else "nothing to split"))
    done = R.verify_and_refine(solver, bad)
    assert done.verified and done.solution.result.cost == 292.88 and routes == [1745.6]
    assert done.solution.events[-1]["kind"] == "verified_other_route" and done.solution.events[-1]["rejected_cost"] == 1745.6
    assert bad.events == [dict(kind="criterion_homotopy")]  # the rejected solution is left as it was
    verdict[292.88] = False
    assert not R.verify_and_refine(solver, bad).verified  # the other route fails too: the first verdict
    came = dataclasses.replace(bad, events=[dict(kind="nearer_ground")])
    routes.clear()
    assert not R.verify_and_refine(solver, came).verified and routes == []  # already that route
    flat = GaitSolver(models["RK"], get_gait("heel-toe"), cost="joint-torque", intervals=40)
    assert flat.after_unverified(dataclasses.replace(bad, gait=get_gait("heel-toe"))) is None


def test_a_phase_longer_than_its_intervals_allow_gets_a_mesh_by_duration():
    """duration_mesh: ds-ss gives its double support 10 % of the intervals; a solve whose
    double support takes 40 % of the step (4× its share, above RESPLIT) is re-split 12 / 18 on
    30 intervals, each phase graded as its spec says; at 15 % (1.5×) the gait's own split
    serves (None), as for every committed built-in optimum (at most 1.66×)."""
    from types import SimpleNamespace

    from gaits import GAITS
    from gaits.builder import graded_mesh
    from gaits.meshsplit import RESPLIT, duration_mesh
    gait = GAITS["ds-ss"]
    assert [p.share for p in gait.phases] == [0.1, 0.9]

    def result(*durations):
        return SimpleNamespace(phases=[SimpleNamespace(duration=d) for d in durations])

    mesh = duration_mesh(gait, 30, result(0.8, 1.2))  # [s]: 40 % of a 2 s step
    assert [len(ph) for ph in mesh] == [12, 18]
    assert mesh == (graded_mesh(gait.phases[0], 12), graded_mesh(gait.phases[1], 18))
    assert duration_mesh(gait, 30, result(0.15, 0.85)) is None
    assert duration_mesh(gait, 30, result(RESPLIT * 0.1, 1 - RESPLIT * 0.1)) is None  # at the bound
    assert duration_mesh(GAITS["ss"], 30, result(1.0)) is None
    # on 10 intervals the double support has 2 (its floor: 20 %, not 10 %), so 35 % of the step
    # is 1.75× its intervals and not re-split; 42 % is 2.1× and is
    assert duration_mesh(gait, 10, result(0.7, 1.3)) is None
    assert [len(ph) for ph in duration_mesh(gait, 10, result(0.84, 1.16))] == [4, 6]
