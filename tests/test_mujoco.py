"""The MJCF export against the model, and the MuJoCo replay of solved gaits.

MuJoCo's qpos holds relative angles (and two hinges per RK knee), so its terms are mapped to
Xe by the constant J = ∂qpos/∂Xe (J̇ = 0):  D = Jᵀ·M·J,  H + Q = Jᵀ·qfrc_bias,
B·Γ = Jᵀ·qfrc_actuator.  The RK rolling equality is a constraint, not part of M: J already
eliminates the bar/shin hinge pair by the rolling relation.
"""
from __future__ import annotations

import importlib
import os
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from biped.cli import main
from conftest import random_params, random_state
from models import BipedModel, RobotParams
from models.mjcf import joint_layout, mjcf_xml


def require_mujoco():
    """mujoco, or a skip; when the environment variable CI is set a missing mujoco is an error."""
    if os.environ.get("CI"):
        return importlib.import_module("mujoco")
    return pytest.importorskip("mujoco")


KNEES = ("CK", "RK")
RTOL = 1e-9


def relative_error(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


@pytest.fixture(scope="module")
def mj():
    require_mujoco()
    from biped.mj import MjBiped
    return {k: MjBiped(RobotParams.default(), k) for k in KNEES}


# ------------------------------------------------------------ no mujoco needed
@pytest.mark.parametrize("knee", KNEES)
def test_mjcf_is_well_formed_and_names_every_joint(knee):
    root = ET.fromstring(mjcf_xml(RobotParams.default(), knee))
    joints = [j.get("name") for j in root.iter("joint") if j.get("name") and j.get("type")]
    assert joints == [j.name for j in joint_layout(RobotParams.default(), knee)]
    assert all(j.get("axis") == "0 -1 0" for j in root.iter("joint") if j.get("type") == "hinge")
    assert len(list(root.iter("motor"))) == 6
    assert len(list(root.find("equality") or [])) == (2 if knee == "RK" else 0)


def test_export_writes_the_file(tmp_path):
    assert main(["export", "--knee", "RK", "--out", str(tmp_path), "--name", "robot"]) == 0
    assert ET.parse(tmp_path / "robot.xml").getroot().get("model") == "biped_RK"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # atomic: no leftovers


@pytest.mark.parametrize("argv, option", [
    (["--knee", "XK"], "--knee"),
    (["--name", "a/b"], "--name"),
    (["--params", "/no/such/file.toml"], "--params"),
])
def test_export_bad_input_exits_2(tmp_path, capsys, argv, option):
    assert main(["export", "--out", str(tmp_path), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert option in err and len(err.splitlines()) == 1


def test_export_rejects_rk_without_radius(tmp_path, capsys):
    (tmp_path / "p.toml").write_text("r1 = 0.0\n")
    assert main(["export", "--knee", "RK", "--params", str(tmp_path / "p.toml"),
                 "--out", str(tmp_path)]) == 2
    assert "r1" in capsys.readouterr().err


# ------------------------------------------------------------ against the model
@pytest.mark.parametrize("knee", KNEES)
def test_mass_matrix_and_bias_equal_the_model(mj, models, knee):
    rng = np.random.default_rng(14)
    model, sim = models[knee], mj[knee]
    worst = [0.0, 0.0]
    for _ in range(20):
        X, dX = random_state(rng)
        sim.set_state(X, dX)
        D, bias = sim.reduced_dynamics()
        HQ = np.array(model.H(X, dX) + model.Q(X)).ravel()
        worst = [max(worst[0], relative_error(D, np.array(model.D(X)))),
                 max(worst[1], relative_error(bias, HQ))]
    assert worst[0] < RTOL and worst[1] < RTOL, worst


@pytest.mark.parametrize("knee", KNEES)
def test_other_parameters_too(knee):
    require_mujoco()
    from biped.mj import MjBiped
    rng = np.random.default_rng(3)
    for _ in range(3):
        p = random_params(rng)
        model, sim = BipedModel(knee, p), MjBiped(p, knee)
        X, dX = random_state(rng)
        sim.set_state(X, dX)
        D, bias = sim.reduced_dynamics()
        assert relative_error(D, np.array(model.D(X))) < RTOL
        assert relative_error(bias, np.array(model.H(X, dX) + model.Q(X)).ravel()) < RTOL


@pytest.mark.parametrize("knee", KNEES)
def test_gravity_alone_is_Q(mj, models, knee):
    rng = np.random.default_rng(5)
    for _ in range(5):
        X, _ = random_state(rng)
        mj[knee].set_state(X, np.zeros(9))
        _, bias = mj[knee].reduced_dynamics()
        assert relative_error(bias, np.array(models[knee].Q(X)).ravel()) < RTOL


@pytest.mark.parametrize("knee", KNEES)
def test_motors_are_B(mj, models, knee):
    rng = np.random.default_rng(7)
    sim = mj[knee]
    for _ in range(5):
        X, dX = random_state(rng)
        G = rng.uniform(-150, 150, 6)
        sim.set_torques(G)
        sim.set_state(X, dX)
        BG = np.array(models[knee].B(X) @ G).ravel()
        assert relative_error(sim.actuator_force(), BG) < RTOL


@pytest.mark.parametrize("knee", KNEES)
def test_sole_points_and_hinge_sign(mj, models, knee):
    """Sites at ankle, heel and toe sit where the model puts them: this fixes the hinge sign."""
    rng = np.random.default_rng(9)
    for _ in range(5):
        X, dX = random_state(rng)
        mj[knee].set_state(X, dX)
        for side in "LR":
            for point in ("ankle", "heel", "toe"):
                want = np.array(models[knee].point(f"{point}_{side}")(X)).ravel()
                assert np.allclose(mj[knee].site(f"{point}_{side}"), want, atol=1e-12)


def test_only_the_floor_collides(mj):
    m = mj["CK"].model
    floor = m.geom("floor").id
    robot = [g for g in range(m.ngeom) if g != floor]
    for a in robot:
        assert m.geom_contype[a] == 0  # robot geoms never collide with each other
    assert m.geom_contype[floor] == 1 and m.geom_conaffinity[floor] == 0
    assert {m.geom(g).name for g in robot if m.geom_conaffinity[g]} >= {"sole_L", "sole_R"}
    assert np.all(m.geom_friction[[floor, m.geom("sole_L").id], 0] == 0.7)


# ------------------------------------------------------------------ replay
@pytest.fixture(scope="module")
def small_gait(tmp_path_factory):
    """A coarse CK gait (12 intervals), solved once for the replay tests."""
    require_mujoco()
    out = tmp_path_factory.mktemp("gait")
    # 12 intervals reach an optimum that fails its verification (exit 3): enough for a replay
    assert main(["solve", "--knee", "CK", "--intervals", "12", "--out", str(out), "--name", "ck"]) in (0, 3)
    return out / "ck.csv"


REPORT_FIELDS = {"steps_requested", "steps_completed", "completed", "fell", "fell_at", "fall_reason",
                 "mean_speed", "planned_speed", "worst_tracking_error", "tracking_error",
                 "peak_torque", "planned_peak_torque", "touchdown_times"}


@pytest.mark.slow
@pytest.mark.parametrize("argv", [[], ["--control", "computed-torque"], ["--torque-bound", "5"]])
def test_replay_report_and_exit_code(small_gait, tmp_path, capsys, argv):
    import json
    code = main(["replay", str(small_gait), "--steps", "2", "--out", str(tmp_path), *argv])
    rep = json.loads((tmp_path / "ck_replay.json").read_text())
    assert REPORT_FIELDS <= set(rep)
    assert code == (0 if rep["steps_completed"] >= 2 else 1)
    assert rep["completed"] == (code == 0) and rep["steps_requested"] == 2
    assert len(rep["touchdown_times"]) == rep["steps_completed"]
    if code:
        assert rep["fell"] and rep["fall_reason"]
    bound = float(argv[-1]) if "--torque-bound" in argv else 200.0
    assert max(rep["peak_torque"].values()) <= bound + 1e-9
    assert "steps" in capsys.readouterr().out
    if "--torque-bound" in argv:  # 5 N·m cannot hold the robot up
        assert code == 1


@pytest.mark.parametrize("argv, option", [
    (["/no/such.csv"], "/no/such"),
    (["RESULT", "--steps", "0"], "--steps"),
    (["RESULT", "--control", "lqr"], "--control"),
])
def test_replay_bad_input_exits_2(small_gait, tmp_path, capsys, argv, option):
    argv = [str(small_gait) if a == "RESULT" else a for a in argv]
    assert main(["replay", *argv, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert option in err and len(err.splitlines()) == 1


def test_plan_phase_runs_from_0_to_1(small_gait):
    require_mujoco()
    from biped.replay import Plan
    plan = Plan.load(small_gait, small_gait.with_suffix(".json"))
    assert plan.s[0] == 0 and abs(plan.s[-1] - 1) < 1e-6 and np.all(np.diff(plan.s) > 0)
    mid = plan.at(0.5)
    assert set(mid) == {"X", "dX", "ddX", "G", "FL", "FR"} and mid["X"].shape == (9,)
