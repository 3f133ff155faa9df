"""The MJCF export against the model, and the MuJoCo replay of solved gaits.

MuJoCo's qpos holds relative angles (and two hinges per RK knee), so its terms are mapped to
Xe by the constant J = ∂qpos/∂Xe (J̇ = 0):  D = Jᵀ·M·J,  H + Q = Jᵀ·qfrc_bias,
B·Γ = Jᵀ·qfrc_actuator.  The RK rolling equality is a constraint, not part of M: J already
eliminates the bar/shin hinge pair by the rolling relation.
"""
from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from biped.cli import main
from conftest import random_params, random_state, require
from models import BipedModel, RobotParams
from models.mjcf import joint_layout, mjcf_xml


def require_mujoco():
    """mujoco, or a skip; when the environment variable CI is set a missing mujoco fails."""
    return require("mujoco")


KNEES = ("CK", "RK")
RTOL = 1e-9


def relative_error(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


@pytest.fixture(scope="module")
def mj():
    require_mujoco()
    from biped.replay.mj import MjBiped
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


WITHOUT_MUJOCO = "import sys; sys.modules['mujoco'] = None  # an import of mujoco now fails\n"


def test_without_mujoco_the_replay_package_says_what_to_install():
    """The optional import sits at biped.replay's boundary: any of its modules, imported
    without mujoco, raises one ImportError naming mujoco and the extra to install."""
    code = WITHOUT_MUJOCO + (
        "for name in ('biped.replay', 'biped.replay.control', 'biped.replay.walk'):\n"
        "    try:\n"
        "        __import__(name)\n"
        "    except ImportError as exc:\n"
        "        assert exc.name == 'mujoco' and \"pip install 'biped-gaits[mujoco]'\" in str(exc), exc\n"
        "    else:\n"
        "        raise SystemExit(name + ' imported without mujoco')\n")
    run = subprocess.run([sys.executable, "-c", code], cwd=Path(__file__).resolve().parents[1],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr


def test_replay_without_mujoco_exits_2_with_one_line(tmp_path):
    code = WITHOUT_MUJOCO + "from biped.cli import main\nraise SystemExit(main(['replay', 'gait.csv']))\n"
    run = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True)
    assert run.returncode == 2, run.stderr
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and "needs mujoco" in lines[0] and "biped-gaits[mujoco]" in lines[0], run.stderr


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
    from biped.replay.mj import MjBiped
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
    """A coarse CK gait (12 intervals), solved once for the replay tests.  At 12 intervals it
    may fail its verification (exit 3); its CSV is written all the same."""
    require_mujoco()
    out = tmp_path_factory.mktemp("gait")
    # 12 intervals reach an optimum that fails its verification (exit 3): enough for a replay
    assert main(["solve", "--knee", "CK", "--intervals", "12", "--out", str(out), "--name", "ck"]) in (0, 3)
    return out / "ck.csv"


REPORT_FIELDS = {"steps_requested", "steps_completed", "completed", "fell", "fell_at", "fall_reason",
                 "mean_speed", "planned_speed", "speed_ratio", "worst_tracking_error", "tracking_error",
                 "step_tracking_error", "peak_torque", "peak_demand", "planned_peak_torque",
                 "touchdown_times", "step_lengths", "progress_vs_plan", "clipping", "within_bound",
                 "touchdowns", "torque_bound"}


def check_report(rep: dict, code: int, steps: int) -> None:
    """The report's fields and the exit code's relation to the steps completed."""
    assert REPORT_FIELDS <= set(rep)
    assert code == (0 if rep["steps_completed"] >= steps else 1)
    assert rep["completed"] == (code == 0) and rep["steps_requested"] == steps
    n = rep["steps_completed"]
    assert len(rep["touchdown_times"]) == len(rep["step_lengths"]) == len(rep["touchdowns"]) == n
    assert rep["fell"] == (code == 1) and bool(rep["fall_reason"]) == (code == 1)
    assert max(rep["peak_torque"].values()) <= rep["torque_bound"] + 1e-9
    assert rep["within_bound"] == (rep["clipping"]["clipped_steps"] == 0)


@pytest.mark.parametrize("argv, steps", [([], 2), (["--torque-bound", "5"], 2)])
def test_replay_report_and_exit_code(small_gait, tmp_path, capsys, argv, steps):
    import json
    code = main(["replay", str(small_gait), "--steps", str(steps), "--out", str(tmp_path), *argv])
    rep = json.loads((tmp_path / "ck_replay.json").read_text())
    check_report(rep, code, steps)
    assert "steps" in capsys.readouterr().out
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # atomic: no leftovers
    if "--torque-bound" in argv:  # 5 N·m cannot hold the robot up
        assert code == 1 and rep["steps_completed"] < steps


@pytest.mark.slow
def test_replay_computed_torque_and_gif(small_gait, tmp_path):
    import json
    code = main(["replay", str(small_gait), "--steps", "1", "--control", "computed-torque",
                 "--gif", "--out", str(tmp_path), "--name", "ct"])
    check_report(json.loads((tmp_path / "ct.json").read_text()), code, 1)
    assert (tmp_path / "ct.gif").stat().st_size > 0


@pytest.mark.parametrize("argv, option", [
    (["/no/such.csv"], "/no/such"),
    (["RESULT", "--steps", "0"], "--steps"),
    (["RESULT", "--control", "lqr"], "--control"),
    (["RESULT", "--velocity", "fast"], "--velocity"),
    (["RESULT", "--name", "a/b"], "--name"),
])
def test_replay_bad_input_exits_2(small_gait, tmp_path, capsys, argv, option):
    argv = [str(small_gait) if a == "RESULT" else a for a in argv]
    assert main(["replay", *argv, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert option in err and len(err.splitlines()) == 1


def test_plan_phase_runs_from_0_to_1(small_gait):
    require_mujoco()
    from biped.replay.walk import Plan
    plan = Plan.load(small_gait, small_gait.with_suffix(".json"))
    assert plan.s[0] == 0 and abs(plan.s[-1] - 1) < 1e-6 and np.all(np.diff(plan.s) > 0)
    mid = plan.at(0.5)
    assert set(mid) == {"X", "dX", "ddX", "G", "FL", "FR", "t"} and mid["X"].shape == (9,)
    # the plan's time block (the trunk lean's lateness): 0 at the touchdown, d/v at the landing
    assert plan.at(0.0)["t"][0] == 0.0 and plan.at(1.0)["t"][0] == pytest.approx(plan.duration, rel=1e-9)


def _row_repeated(tr, k: int, dt: float):
    """``tr`` with row k written twice, the copy ``dt`` [s] later (a phase boundary's two rows)."""
    import dataclasses
    rows = np.r_[np.arange(k + 1), k, np.arange(k + 1, len(tr.t))]
    arrays = {f: getattr(tr, f)[rows] for f in ("t", "phase", "contact_L", "contact_R", "X", "dX", "ddX",
                                               "G", "FL", "FR")}
    arrays["t"] = arrays["t"].copy()
    arrays["t"][k + 1:k + 2] += dt
    return dataclasses.replace(tr, **arrays)


def test_plan_takes_a_boundary_written_twice_as_one_row(small_gait):
    """A phase boundary's two rows can differ in time by a few ulp (its times are sums of the
    durations in different orders: 0.989999999001383 and 0.9899999990013834 in CK heel-toe at
    0.5 m/s); the plan keeps one of them.  A hip that really stalls between two rows is refused."""
    require_mujoco()
    from biped.replay.walk import Plan
    from gaits.trajectory import InputFileError, Trajectory
    tr = Trajectory.from_csv(small_gait, small_gait.with_suffix(".json"))
    k = len(tr.t) // 2
    ulp = 4 * np.spacing(tr.t[k])
    plan, twice = Plan.from_trajectory(tr), Plan.from_trajectory(_row_repeated(tr, k, ulp))
    assert np.array_equal(twice.s, plan.s) and np.all(np.diff(twice.s) > 0)
    with pytest.raises(InputFileError, match="hip does not move forward"):
        Plan.from_trajectory(_row_repeated(tr, k, 1e-3))  # 1 ms at the same hip position: a stall


def test_computed_torque_reproduces_the_plan_on_its_own_states(small_gait, models):
    """On the plan's state, with the stance foot in contact, the law returns the plan's torques:
    the plan's accelerations already satisfy the contact and the equations of motion."""
    require_mujoco()
    from biped.replay.walk import Plan
    from biped.replay.control import Gains, Terms, reference
    from biped.replay.walk import make_law
    plan = Plan.load(small_gait, small_gait.with_suffix(".json"))
    terms, law = Terms(models["CK"]), make_law("computed-torque", 200.0, 0.7)
    for s in plan.s[1:-1:7]:
        at = plan.at(float(s))
        G = law(terms, reference(at, 1.0), at["X"], at["dX"], plan.contacts_at(float(s)), Gains())
        assert np.allclose(G, at["G"], atol=1e-6 * max(1.0, np.abs(at["G"]).max()))


@pytest.fixture(scope="module")
def default_gaits(tmp_path_factory):
    """The default CK and RK ss gaits (biped solve at its defaults), solved once."""
    require_mujoco()
    out = tmp_path_factory.mktemp("default_gaits")
    for knee in KNEES:
        assert main(["solve", "--knee", knee, "--out", str(out), "--name", knee.lower()]) == 0
    return out


@pytest.mark.slow
# computed torque (a QP per time step, ~45 s for 10 steps) on RK, the knee whose transmission it
# inverts; CK's 10 computed-torque steps are make replay's (results/replay), and a small CK
# gait's short computed-torque replay is test_computed_torque_short_replay_tracks'
@pytest.mark.parametrize(("knee", "control"), [("CK", "pd"), ("RK", "pd"), ("RK", "computed-torque")])
def test_default_gaits_walk_ten_steps_within_the_torque_bound(default_gaits, tmp_path, knee, control):
    """The issue's goal, with either law: at least 10 steps in MuJoCo, every motor within the
    200 N·m bound (PD's clip is hit only in the first milliseconds after a few touchdowns: under
    1 % of the time), the hip within 5 % of the planned 5 m and tracking errors under 0.1 rad."""
    import json
    code = main(["replay", str(default_gaits / f"{knee.lower()}.csv"), "--steps", "10",
                 "--control", control, "--out", str(tmp_path), "--name", "r"])
    rep = json.loads((tmp_path / "r.json").read_text())
    check_report(rep, code, 10)
    assert code == 0 and rep["steps_completed"] >= 10 and not rep["fell"]
    assert max(rep["peak_torque"].values()) <= 200.0 + 1e-9
    assert rep["clipping"]["fraction"] < 0.01
    assert abs(rep["distance"] - rep["planned_distance"]) < 0.05 * rep["planned_distance"]
    assert rep["worst_tracking_error"] < 0.1
    assert rep["clipping"]["qp_fallbacks"] == 0


# ------------------------------------------------------- computed torque
def _qp(rng, n: int = 18, m: int = 12, k: int = 5):
    """A strictly convex QP of the law's shape: H, g, the equalities (eq, beq) and W·z ≥ 0 rows
    on the last 3 unknowns, with a feasible point z0 (torques, z[9:15], of a few N·m)."""
    M = rng.normal(size=(n, n))
    H, g = M @ M.T + np.eye(n), rng.normal(size=n)
    eq, z0 = rng.normal(size=(m, n)), rng.normal(size=n)
    W = np.zeros((k, n))
    W[:, -3:] = rng.normal(size=(k, 3))
    W *= np.sign(W @ z0)[:, None]  # every row holds at z0
    return H, g, eq, eq @ z0, W


def test_the_laws_qp_is_the_qp_solved_and_a_qp_without_solution_falls_back():
    """ComputedTorque._solve (its one-vector DAQP call, then its feasibility test) against
    another solver: Ipopt on the same QP in full, min ½zᵀHz + gᵀz s.t. eq·z = beq, W·z ≥ 0,
    |z_torque| ≤ the bound.  A QP whose rows contradict each other on its equalities has no
    solution: the law counts a fallback and returns the equality-constrained minimizer, which the KKT
    system [[H, eqᵀ], [eq, 0]] gives independently."""
    import casadi as ca
    from biped.replay.computed_torque import TORQUE, ComputedTorque
    rng = np.random.default_rng(11)
    law = ComputedTorque(30.0, 0.7)
    plain_calls = []

    def counted(key):  # the plain call is the slow path: a feasible x must not need it
        plain, flat = law._solver(*key)
        law._solvers[key] = (lambda **kw: plain_calls.append(key) or plain(**kw), flat)
        law._solvers[key][0].stats = plain.stats
    for key in [(6, 11), (6, 13)]:  # (unknowns left after the 12 equalities, rows)
        counted(key)
    for _ in range(5):
        H, g, eq, beq, W = _qp(rng)
        got = law._solve(H, g, eq, beq, W)
        z = ca.SX.sym("z", len(g))
        lo, hi = np.full(len(g), -np.inf), np.full(len(g), np.inf)
        lo[TORQUE], hi[TORQUE] = -30.0, 30.0
        nlp = ca.nlpsol("qp", "ipopt", {"x": z, "f": 0.5 * ca.bilin(H, z, z) + ca.dot(g, z),
                                        "g": ca.vertcat(eq @ z, W @ z)},
                        {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes", "ipopt.tol": 1e-12})
        ref = nlp(x0=np.zeros(len(g)), lbx=lo, ubx=hi, lbg=np.r_[beq, np.zeros(len(W))],
                  ubg=np.r_[beq, np.full(len(W), np.inf)])
        assert nlp.stats()["success"]
        np.testing.assert_allclose(got, np.array(ref["x"]).ravel(), atol=1e-6)
    assert law.fallbacks == 0 and plain_calls == []
    H, g, eq, beq, W = _qp(rng)
    c = rng.normal(size=len(eq))
    r = eq.T @ c / (c @ beq)  # r·z = 1 on every z of the equalities
    v = np.linalg.svd(eq)[2][-1]  # eq·v = 0: v·z is free there
    W = np.vstack([W, v - r, -v - r])  # v·z ≥ 1 and v·z ≤ −1
    got = law._solve(H, g, eq, beq, W)
    kkt = np.block([[H, eq.T], [eq, np.zeros((len(eq), len(eq)))]])
    want = np.linalg.solve(kkt, np.r_[-g, beq])[:len(g)]
    assert law.fallbacks == 1 and plain_calls == [(6, 13)]
    np.testing.assert_allclose(got, want, atol=1e-8)


def _off_plan_state(plan, s: float, rng, size: float) -> tuple:
    """The plan's state at phase s with every angle and rate but the flat stance foot's (q0)
    perturbed (plan frame)."""
    at = plan.at(s)
    X, dX = at["X"].copy(), at["dX"].copy()
    X[1:7] += rng.uniform(-size, size, 6)
    dX[1:7] += rng.uniform(-10 * size, 10 * size, 6)
    return at, X, dX


def _mujoco_inverse_dynamics(sim, X, dX, ddX):
    """Jᵀ·(M·q̈ + bias) in Xe from mj_inverse (contacts and the rolling equality off), and the
    ankle_L site's linear and angular accelerations [m/s², rad/s²] from MuJoCo's own kinematics."""
    import mujoco
    m, d = sim.model, sim.data
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT) | int(mujoco.mjtDisableBit.mjDSBL_EQUALITY)
    sim.set_state(X, dX)
    d.qacc[:] = sim.J @ ddX
    mujoco.mj_inverse(m, d)
    mujoco.mj_rnePostConstraint(m, d)
    acc = np.zeros(6)  # (angular, linear), world orientation, classical linear acceleration
    mujoco.mj_objectAcceleration(m, d, mujoco.mjtObj.mjOBJ_SITE, m.site("ankle_L").id, acc, 0)
    acc[3:] += m.opt.gravity  # MuJoCo's accelerations hold −gravity (the world accelerates up)
    return sim.J.T @ d.qfrc_inverse, acc


def _site_wrench(sim, F):
    """Jᵀ·(generalized force) of a flat-foot wrench (Fx, Fz, M) at the ankle_L site, through
    MuJoCo's site Jacobians; M counter-clockwise in (x, z) is about −y."""
    import mujoco
    jacp, jacr = np.zeros((3, sim.model.nv)), np.zeros((3, sim.model.nv))
    mujoco.mj_jacSite(sim.model, sim.data, jacp, jacr, sim.model.site("ankle_L").id)
    return sim.J.T @ (jacp.T @ np.array([F[0], 0.0, F[1]]) + jacr.T @ np.array([0.0, -F[2], 0.0]))


@pytest.mark.parametrize("knee", KNEES)
def test_computed_torque_is_mujocos_inverse_dynamics(small_gait, models, knee):
    """Off the plan, on the stance foot, the law's torques Γ and wrench λ are what MuJoCo's own
    inverse dynamics needs for the law's accelerations: Jᵀ·(M·q̈ + bias) = Jᵀ·(qfrc_actuator(Γ)
    + J_siteᵀ·λ), and those accelerations hold the stance ankle and foot still."""
    require_mujoco()
    from biped.replay.mj import MjBiped
    from biped.replay.walk import Plan
    from biped.replay.control import Gains, Terms, reference
    from biped.replay.walk import make_law
    plan = Plan.load(small_gait, small_gait.with_suffix(".json"))
    terms, law = Terms(models[knee]), make_law("computed-torque", None, 0.7)
    sim, rng = MjBiped(plan.params, knee, torque_bound=None), np.random.default_rng(3)
    for s in (0.3, 0.5, 0.7):
        at, X, dX = _off_plan_state(plan, s, rng, 0.02)
        assert plan.contacts_at(s) == {"L": "flat", "R": "none"}
        G = law(terms, reference(at, 1.0, s), X, dX, plan.contacts_at(s), Gains())
        ddX, F = law.last["ddX"], law.last["F"]["L"]
        sim.data.ctrl[:] = 0
        sim.set_torques(G)
        sim.set_state(X, dX)  # mj_forward: qfrc_actuator of Γ
        motors = sim.actuator_force()
        needed, acc = _mujoco_inverse_dynamics(sim, X, dX, ddX)
        given = motors + _site_wrench(sim, F)
        assert np.allclose(needed, given, rtol=0, atol=1e-8 * np.abs(needed).max())
        assert np.abs(acc).max() < 1e-8  # the stance foot does not accelerate


def test_computed_torque_realizes_the_servo_accelerations(small_gait, models):
    """One flat foot, a small error of the swing leg and the trunk (the stance foot's centre of
    pressure stays inside the sole): fully actuated, so every segment angle accelerates as the
    computed-torque servo says, q̈ = q̈_ref + 2ζω·(q̇_ref − q̇) + ω²·(q_ref − q)."""
    require_mujoco()
    from biped.replay.walk import Plan
    from biped.replay.control import Gains, Terms, reference
    from biped.replay.walk import make_law
    plan = Plan.load(small_gait, small_gait.with_suffix(".json"))
    terms, law, gains = Terms(models["CK"]), make_law("computed-torque", None, 0.7), Gains()
    rng, w = np.random.default_rng(9), gains.omega
    for s in (0.3, 0.4, 0.5):  # the plan's CoP is > 4 cm inside the sole there
        at = plan.at(s)
        X, dX = at["X"].copy(), at["dX"].copy()
        X[3:7] += rng.uniform(-2e-3, 2e-3, 4)
        dX[3:7] += rng.uniform(-2e-2, 2e-2, 4)
        law(terms, reference(at, 1.0, s), X, dX, plan.contacts_at(s), gains)
        servo = at["ddX"] + 2 * gains.zeta * w * (at["dX"] - dX) + w * w * (at["X"] - X)
        assert np.allclose(law.last["ddX"][1:7], servo[1:7], atol=1e-3)  # regularized at 1e-8


def test_computed_torque_never_asks_for_an_inadmissible_wrench(small_gait, models):
    """Far off the plan, where tracking would need the centre of pressure outside the sole, the
    law's wrench is admissible by the margins' own definition (gaits.margins.wrench_margins):
    Fz ≥ 0, friction, CoP at least COP_MARGIN inside; the tracking gives way instead."""
    require_mujoco()
    from biped.replay.walk import Plan
    from biped.replay.control import Gains, Terms, reference
    from biped.replay.walk import make_law
    from biped.replay.computed_torque import COP_MARGIN
    from gaits.definitions import Constraints
    from gaits.margins import wrench_margins
    plan = Plan.load(small_gait, small_gait.with_suffix(".json"))
    terms, law = Terms(models["CK"]), make_law("computed-torque", None, 0.7)
    c, rng, given_up = Constraints(), np.random.default_rng(5), 0
    for _ in range(20):
        s = float(rng.uniform(0.1, 0.9))
        at, X, dX = _off_plan_state(plan, s, rng, 0.2)
        law(terms, reference(at, 1.0, s), X, dX, {"L": "flat", "R": "none"}, Gains())
        F = law.last["F"]["L"]
        m = wrench_margins(models["CK"], c, "L", "flat", X, F)
        assert m["normal"] >= -1e-6 and m["friction"] >= -1e-6
        assert m["cop"] >= COP_MARGIN * F[1] - 1e-6
        given_up += law.last["residual"] > 1.0
    assert given_up >= 5  # the perturbations were large enough to need it


# the wrench rows against the margins, level (RK) and on slopes and stairs (CK):
# tests/test_terrain.py::test_computed_torque_wrench_rows_are_the_margins_on_the_terrain


@pytest.mark.slow  # about 9 s
def test_computed_torque_short_replay_tracks(small_gait):
    """Two steps in MuJoCo with computed torque: completed, small tracking error, the QP solved
    at every control step and the torques within the bound."""
    require_mujoco()
    from biped.replay.walk import Controller, Plan, simulate
    plan = Plan.load(small_gait, small_gait.with_suffix(".json"))
    walk, _, _ = simulate(plan, 2, Controller(control="computed-torque"))
    assert len(walk.touchdowns) == 2 and walk.fell_at is None
    assert walk.worst_error.max() < 0.05
    assert walk.fallbacks == 0 and walk.peak_torque.max() <= 200.0
