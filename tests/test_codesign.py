"""biped codesign (biped/batch/codesign.py) and the design with every gait and with refinement:
the co-design optimum is no costlier than any fixed-radii point of the landscape, CK's
row is a plain CK solve, co-design solves and verifies on ds-ss and heel-toe, --refine
uniform refines a design; bad input exits 2 naming the option."""
from __future__ import annotations

import csv
import json

import pytest

from biped.cli import main
from gaits.definitions import get_gait
from gaits.design import Design
from gaits.guess import STARTS
from gaits.refine import verify_and_refine
from gaits.solve import GaitSolver, gait_solver
from models import BipedModel, RobotParams

N = 12  # mesh intervals: small
BOUNDS = "r1=0.01:0.15,r2=0.01:0.10"


def run(capsys, *argv) -> tuple[int, str]:
    code = main(list(argv))
    return code, capsys.readouterr().err


def read(path) -> list[dict]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.mark.slow  # 11 small-mesh solves: about 15 s
def test_codesign_optimum_is_no_costlier_than_the_landscape(capsys, tmp_path):
    code, err = run(capsys, "codesign", "--speeds", "0.6", "--landscape-speed", "0.6", "--grid", "2",
                    "--bounds", BOUNDS, "--intervals", str(N), "--refine", "none", "--out", str(tmp_path))
    assert code in (0, 3), err  # a 12-interval mesh may fail the verification
    rows, grid = read(tmp_path / "summary.csv"), read(tmp_path / "landscape.csv")
    assert sorted(r["criterion"] for r in rows) == ["joint-torque", "torque"]
    assert len(grid) == 2 * 4 and all(g["success"] == "True" for g in grid)
    for r in rows:
        points = [float(g["cost"]) for g in grid if g["criterion"] == r["criterion"]]
        assert float(r["cost"]) <= min(points) * (1 + 1e-6), (r["criterion"], r["cost"], points)
        assert float(r["ratio"]) == pytest.approx(float(r["cost"]) / float(r["ck_cost"]))
    # CK's row is an ordinary CK solve at that speed
    code, err = run(capsys, "solve", "--knee", "CK", "--speed", "0.6", "--intervals", str(N), "--refine",
                    "none", "--out", str(tmp_path), "--name", "ck")
    ck = json.loads((tmp_path / "ck.json").read_text())["cost"]
    assert float(rows[0]["ck_cost"]) == pytest.approx(ck, rel=1e-6)
    for fig in ("design_vs_speed.png", "landscape.png"):
        assert (tmp_path / fig).stat().st_size > 10_000


@pytest.mark.parametrize("argv,needle", [
    (["--free", "r9"], "--free"),
    (["--knee", "CK", "--free", "r1"], "--free"),
    (["--bounds", "r1=0.2:0.1"], "--bounds"),
    (["--bounds", "r3=0.1:0.2"], "--bounds"),
    (["--speeds", "0,1"], "--speeds"),
    (["--grid", "1"], "--grid"),
    (["--landscape-speed", "-1"], "--landscape-speed"),
])
def test_bad_codesign_input_exits_2(capsys, tmp_path, argv, needle):
    code, err = run(capsys, "codesign", *argv, "--out", str(tmp_path))
    assert code == 2 and needle in err, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


@pytest.mark.slow  # two co-design solves refined twice: about 20 s
@pytest.mark.parametrize("design_args", [["--free", "r1,r2", "--bounds", BOUNDS], ["--step", "free"]])
def test_refine_uniform_with_a_design(capsys, tmp_path, design_args):
    """--refine uniform doubles the mesh of a design solve, warm-started (the design with
    it); the finest cost equals a direct co-design solve on that mesh."""
    code, err = run(capsys, "solve", "--knee", "RK", *design_args, "--intervals", "10", "--refine", "uniform",
                    "--refine-tol", "0.05", "--out", str(tmp_path), "--name", "u")
    assert code in (0, 3), err
    meta = json.loads((tmp_path / "u.json").read_text())
    meshes = [h["intervals"] for h in meta["refinement"]["history"]]
    assert meshes[:2] == [10, 20] and meta["nodes"] == meshes[-1] and "design" in meta
    free = design_args[1] == "free"
    design = Design.make(RobotParams.default(), step=(0.2, 1.0)) if free else \
        Design.make(RobotParams.default(), ("r1", "r2"), {"r1": (0.01, 0.15), "r2": (0.01, 0.10)})
    model = BipedModel("RK", design.symbolic_params() if design.symbolic else RobotParams.default())
    direct = gait_solver(model, get_gait("ss"), intervals=meshes[-1], design=design)
    sol = direct.solve(0.75, design.step_guess if free else 0.5)
    assert sol.success and meta["cost"] == pytest.approx(sol.result.cost, rel=1e-4)
    assert meta["params"]["r1"] == pytest.approx(sol.model.params.r1, rel=1e-4)


@pytest.mark.slow  # ds-ss and heel-toe with symbolic radii: about 3 min each on a loaded machine
@pytest.mark.parametrize("gait", ["ds-ss", "heel-toe"])
def test_codesign_solves_and_verifies_on_every_gait(gait):
    """--free r1,r2 on ds-ss and heel-toe: an optimum on the optimal robot, verified after
    the verification-driven refinement, and no costlier than the base radii on its mesh."""
    design = Design.make(RobotParams.default(), ("r1", "r2"), {"r1": (0.01, 0.15), "r2": (0.01, 0.10)})
    solver = gait_solver(BipedModel("RK", design.symbolic_params()), get_gait(gait), intervals=24,
                         starts=STARTS[:1], design=design)
    done = verify_and_refine(solver, solver.solve(0.75, 0.5), "auto")
    sol = done.solution
    assert sol.success and done.verified, done.report.failures if done.report else sol.result.status
    assert sol.model.params.r1 == pytest.approx(0.15) and sol.model.params.r2 == pytest.approx(0.01)
    mesh = sol.task.intervals
    base = GaitSolver(BipedModel("RK"), get_gait(gait), intervals=mesh, starts=STARTS[:1])
    fixed = base.solve(0.75, 0.5, sol.result.as_guess())  # the base radii, from the optimum's gait
    assert fixed.success and sol.result.cost <= fixed.result.cost * (1 + 1e-6)
