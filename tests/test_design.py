"""Design in the loop (gaits/design.py, biped solve --free/--step free): the co-design
optimum against fixed designs, the free step against fixed steps, and bad input."""
from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from biped.cli import main
from gaits.definitions import get_gait
from gaits.design import Design, concretize
from gaits.solve import GaitSolver
from models import BipedModel, RobotParams

N = 16  # mesh intervals: small, the same for every solve compared
SPEED = 0.75
BOUNDS = {"r1": (0.01, 0.15), "r2": (0.01, 0.10)}


def run(capsys, *argv) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def fixed_cost(params: RobotParams, step: float = 0.5, knee: str = "RK") -> float:
    sol = GaitSolver(BipedModel(knee, params), get_gait("ss"), intervals=N).solve(SPEED, step)
    assert sol.success
    return sol.result.cost


@pytest.fixture(scope="module")
def codesign():
    design = Design.make(RobotParams.default(), ("r1", "r2"), BOUNDS)
    solver = GaitSolver(BipedModel("RK", design.symbolic_params()), get_gait("ss"), intervals=N,
                        design=design)
    sol = solver.solve(SPEED, 0.5)
    assert sol.success
    return design, concretize(sol, design)


def test_codesign_solution_is_on_the_optimal_robot(codesign):
    design, sol = codesign
    r1, r2 = sol.model.params.r1, sol.model.params.r2
    assert BOUNDS["r1"][0] <= r1 <= BOUNDS["r1"][1] and BOUNDS["r2"][0] <= r2 <= BOUNDS["r2"][1]
    assert sol.model.parameter_symbols.numel() == 0
    # the rows satisfy the numeric optimal robot's equation of motion
    rows, m = sol.rows, sol.model
    k = len(rows["t"]) // 2
    X, dX, ddX, G = rows["X"][k], rows["dX"][k], rows["ddX"][k], rows["G"][k]
    Ac = np.array(m.contact_jacobian("L", "flat")(X))
    res = np.array(m.D(X) @ ddX + m.H(X, dX) + m.Q(X) - m.B(X) @ G).ravel() - Ac.T @ rows["FL"][k]
    assert np.max(np.abs(res)) < 1e-6


def test_fixed_at_the_optimum_gives_the_same_cost(codesign, capsys, tmp_path):
    """Re-solving with the radii fixed at the optimum, from a TOML file, by the CLI."""
    _, sol = codesign
    sol.model.params.to_toml(tmp_path / "opt.toml")
    code, _, err = run(capsys, "solve", "--knee", "RK", "--params", str(tmp_path / "opt.toml"),
                       "--intervals", str(N), "--refine", "none", "--out", str(tmp_path), "--name", "fixed")
    assert code in (0, 3), err  # a 16-interval mesh may fail the verification's thresholds
    cost = json.loads((tmp_path / "fixed.json").read_text())["cost"]
    assert cost == pytest.approx(sol.result.cost, rel=1e-4)


@pytest.mark.slow  # 9 fixed-radii solves: about 10 s
def test_codesign_no_higher_than_a_grid_around_it(codesign):
    _, sol = codesign
    p = sol.model.params
    grid = []
    for f1 in (0.85, 1.0, 1.15):
        for f2 in (0.85, 1.0, 1.15):
            r1 = float(np.clip(f1 * p.r1, *BOUNDS["r1"]))
            r2 = float(np.clip(f2 * p.r2, *BOUNDS["r2"]))
            grid.append(fixed_cost(p.replace(r1=r1, r2=r2)))
    assert sol.result.cost <= min(grid) * (1 + 1e-6), (sol.result.cost, grid)


def test_free_step_is_stationary():
    """dC/dd = 0 at the free step's optimum: fixed-step solves at d ± δ on the same mesh
    cost more, by amounts that agree to a small fraction of their curvature term."""
    design = Design.make(RobotParams.default(), step=(0.2, 1.0))
    solver = GaitSolver(BipedModel("CK"), get_gait("ss"), intervals=N, design=design)
    sol = concretize(solver.solve(SPEED, design.step_guess), design)
    assert sol.success
    d, C = sol.task.step, sol.result.cost
    assert 0.2 < d < 1.0
    delta = 0.02
    fixed = GaitSolver(BipedModel("CK"), get_gait("ss"), intervals=N)
    c0 = fixed.solve(SPEED, d).result.cost
    cm, cp = (fixed.solve(SPEED, d + s * delta).result.cost for s in (-1, 1))
    assert c0 == pytest.approx(C, rel=1e-4)
    curvature = cp + cm - 2 * C  # ≈ C''·δ²
    assert curvature > 0
    slope = (cp - cm) / (2 * delta)  # ≈ C'(d), zero at a stationary point
    assert abs(slope) * delta < 0.1 * curvature, (cm, C, cp)


@pytest.mark.parametrize("argv,needle", [
    (["--free", "g"], "--free"),
    (["--free", "l3"], "--free"),
    (["--free", "r9"], "--free"),
    (["--free", "r1,r1"], "--free"),
    (["--free", "r1,"], "--free"),
    (["--knee", "CK", "--free", "r1"], "--free"),
    (["--free", "r1", "--bounds", "r1=0.2:0.1"], "--bounds"),
    (["--free", "r1", "--bounds", "r1=0.01:0.9"], "--bounds"),  # r1 < l1
    (["--free", "r1", "--bounds", "r2=0.01:0.1"], "--bounds"),
    (["--free", "r1", "--bounds", "r1:0.1"], "--bounds"),
    (["--bounds", "r1=0.01:0.1"], "--bounds"),
    (["--step-bounds", "0.2:1"], "--step-bounds"),
    (["--step", "free", "--step-bounds", "1:0.2"], "--step-bounds"),
    (["--step", "fre"], "--step"),
])
def test_bad_design_input_exits_2(capsys, tmp_path, argv, needle):
    argv = (["--knee", "RK"] if "--knee" not in argv else []) + argv
    code, out, err = run(capsys, "solve", *argv, "--out", str(tmp_path))
    assert code == 2, err
    assert needle in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


# ------------------------------------------------------------- a failed free step, again from fixed steps
@dataclasses.dataclass
class _Result:
    status: str
    cost: float
    step: float | None = None

    @property
    def success(self) -> bool:
        return self.status == "Solve_Succeeded"

    def as_guess(self):
        return self  # the free solve reads the fixed optimum's step from it


@dataclasses.dataclass
class _Sol:
    result: _Result
    attempts: list
    events: list

    @property
    def success(self) -> bool:
        return self.result.success


class _Scripted:
    """A GaitSolver scripted: the free step fails from its own starts; a fixed step d solves
    (or fails where ``fixed_fails``); the free step from the fixed optimum at d costs
    ``free_cost[d]``.  ``calls`` records every solve."""

    def __init__(self, free_cost: dict, fixed_fails=(), fixed=False, calls=None, free_ok=False):
        self.free_cost, self.fixed_fails, self.fixed, self.free_ok = free_cost, fixed_fails, fixed, free_ok
        self.calls = [] if calls is None else calls

    def on_fixed_step(self):
        return _Scripted(self.free_cost, self.fixed_fails, True, self.calls)

    def solve(self, speed, step, warm_start=None, cost=None, robot=()):
        kind = "fixed" if self.fixed else "free" if warm_start is None else "free from fixed"
        self.calls.append((kind, round(step if warm_start is None else warm_start.step, 6)))
        if self.fixed:
            ok = round(step, 6) not in self.fixed_fails
            res = _Result("Solve_Succeeded" if ok else "Restoration_Failed", 10 * step, step)
        elif warm_start is None:
            res = _Result("Solve_Succeeded" if self.free_ok else "Restoration_Failed", 3e4)
        else:
            res = _Result("Solve_Succeeded", self.free_cost[round(warm_start.step, 6)])
        return _Sol(res, [dict(start=kind, step=step)], [])


def test_a_failed_free_step_is_solved_again_from_fixed_steps(monkeypatch):
    """Heel-toe at 1.0 m/s, CK, free step (measured): from ss's seed Restoration_Failed; from
    the fixed 0.6 m step's optimum 2212.1, from 0.4 m's 1344.7.  The cheapest free optimum
    is the solution, every attempt is kept and the ``fixed_step_start`` event lists both
    starts; when every fixed step fails, the failure stands with the event; a converged free
    step or a warm start never falls back."""
    import gaits.design as D
    monkeypatch.setattr(D.DesignSolver, "concrete", lambda self, sol: sol)
    design = Design.make(RobotParams.default(), step=(0.2, 1.0), step_guess=0.6)
    inner = _Scripted({0.6: 2212.1, 0.4: 1344.7})
    sol = D.DesignSolver(inner, design).solve(1.0, 0.6)
    assert sol.success and sol.result.cost == 1344.7
    assert inner.calls == [("free", 0.6), ("fixed", 0.6), ("free from fixed", 0.6), ("fixed", 0.4),
                           ("free from fixed", 0.4)]
    assert len(sol.attempts) == 5
    (event,) = sol.events
    assert event["kind"] == "fixed_step_start" and event["failed"] == "Restoration_Failed"
    assert [(s["step"], s["cost"]) for s in event["starts"]] == [(pytest.approx(0.6), 2212.1), (pytest.approx(0.4), 1344.7)]
    inner = _Scripted({}, fixed_fails=(0.6, 0.4))
    sol = D.DesignSolver(inner, design).solve(1.0, 0.6)
    assert not sol.success and sol.result.status == "Restoration_Failed" and sol.result.cost == 3e4
    assert [s["fixed_status"] for s in sol.events[0]["starts"]] == ["Restoration_Failed"] * 2
    inner = _Scripted({0.6: 1.0})
    D.DesignSolver(inner, design).solve(1.0, 0.6, warm_start=_Result("Solve_Succeeded", 1.0, 0.6))
    assert inner.calls == [("free from fixed", 0.6)]  # a warm start: no fallback
    inner = _Scripted({}, free_ok=True)
    assert D.DesignSolver(inner, design).solve(1.0, 0.6).success and inner.calls == [("free", 0.6)]
