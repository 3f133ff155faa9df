"""Disturbances, the Poincaré map and the robustness envelope (biped/robustness/, issue 19).

Each check is against something the code does not compute itself: the ground MuJoCo's ray
casting finds, the momentum MuJoCo's dynamics give a pushed robot in the air, MuJoCo's own
total mass, the command-line parser reading back a recorded replay command, a fresh replay
against a resumed one, and for the multipliers the decay of a simulated perturbation.
"""
from __future__ import annotations

import json
import math
import shlex

import numpy as np
import pytest

from biped.cli import main
from biped.cli.app import build_parser
from conftest import require
from models import COORDINATES, RobotParams
from models.terrain import Terrain


@pytest.fixture(scope="module")
def small_gait(tmp_path_factory):
    """A coarse CK gait (12 intervals; it may fail its verification, exit 3), solved once."""
    require("mujoco")
    out = tmp_path_factory.mktemp("gait")
    assert main(["solve", "--knee", "CK", "--intervals", "12", "--out", str(out), "--name", "ck"]) in (0, 3)
    return out / "ck.csv"


@pytest.fixture(scope="module")
def plan(small_gait):
    from biped.replay.walk import Plan
    return Plan.load(small_gait, small_gait.with_suffix(".json"))


# ------------------------------------------------------------------ terrain
@pytest.mark.parametrize("terrain", [Terrain.flat(), Terrain(slope=math.radians(7)),
                                     Terrain.single_step(1.3, 0.04), Terrain.single_step(1.3, -0.06),
                                     Terrain(risers=((0.5, 0.1), (1.0, 0.1), (1.5, -0.05)))])
def test_terrain_normal_is_perpendicular_to_the_ground(terrain):
    """n is a unit vector, up, and perpendicular to the tangent (1, dz/dx) of z(x) measured by
    central differences on each tread."""
    for x in (-0.7, 0.2, 0.8, 1.2, 1.7, 3.0):
        h = 1e-6
        slope = (terrain.height(x + h) - terrain.height(x - h)) / (2 * h)
        nx, nz = terrain.normal(x)
        assert abs(math.hypot(nx, nz) - 1) < 1e-12 and nz > 0
        assert abs(nx + nz * slope) < 1e-6  # n · (1, z') = 0


def test_terrain_rejects_unordered_risers():
    with pytest.raises(ValueError, match="increase"):
        Terrain(risers=((1.0, 0.1), (0.5, 0.1)))


@pytest.mark.parametrize("terrain", [Terrain.flat(), Terrain(slope=math.radians(-6)),
                                     Terrain.single_step(1.3, 0.04), Terrain.single_step(1.3, -0.06),
                                     Terrain(risers=((0.5, 0.1), (1.0, 0.1), (1.5, -0.05)))])
def test_mujoco_ground_is_the_terrain(terrain):
    """MuJoCo's ray cast straight down (beside the robot, y = 0.5) hits the ground at z(x)."""
    require("mujoco")
    import mujoco

    from biped.replay.mj import MjBiped
    sim = MjBiped(RobotParams.default(), "CK", 200.0, terrain)
    mujoco.mj_forward(sim.model, sim.data)
    geomid = np.zeros(1, np.int32)
    for x in (-1.0, 0.3, 0.7, 1.2, 1.31, 1.6, 4.0):
        d = mujoco.mj_ray(sim.model, sim.data, np.array([x, 0.5, 3.0]), np.array([0.0, 0.0, -1.0]),
                          None, 1, -1, geomid)
        assert geomid[0] in sim.ground
        assert abs((3.0 - d) - terrain.height(x)) < 1e-9, x


# ------------------------------------------------------------------ disturbances
def test_push_gives_the_robot_its_impulse(plan):
    """In the air (no contact) and with gravity only along z, the robot's horizontal momentum
    (MuJoCo: total mass × the centre of mass's velocity) changes by exactly J during the push
    and not otherwise, whatever the motors do (internal forces)."""
    import mujoco

    from biped.replay.walk import Controller, advance, start
    from biped.robustness.perturb import Disturbance, Push, PushHook, make_sim

    dist = Disturbance(pushes=(Push(12.5, 0.2, 0.05), Push(-4.0, 0.5)), push_step=1)
    ctrl = Controller()
    run = start(plan, ctrl, make_sim(plan, ctrl, dist))
    run.sim.data.qpos[run.sim.model.joint("hip_z").qposadr[0]] += 1.5  # in the air
    mujoco.mj_forward(run.sim.model, run.sim.data)
    mass = mujoco.mj_getTotalmass(run.sim.model)
    seen = []

    class Momentum:
        def before(self, r):
            pass

        def after(self, r):
            mujoco.mj_forward(r.sim.model, r.sim.data)  # the velocity stages at the new state
            mujoco.mj_subtreeVel(r.sim.model, r.sim.data)
            seen.append((float(r.sim.data.time), mass * float(r.sim.data.subtree_linvel[0, 0])))
            assert not r.contacts
            return r.sim.data.time > 0.5 * plan.duration + 0.15

    advance(run, 5, hooks=(PushHook(dist, plan.duration), Momentum()))
    t, p = np.array(seen).T
    T = plan.duration
    before1 = p[t <= 0.2 * T][-1]
    after1 = p[(t > 0.2 * T + 0.05) & (t <= 0.5 * T)][0]
    after2 = p[t > 0.5 * T + 0.1][0]
    assert after1 - before1 == pytest.approx(12.5, abs=0.02)
    assert after2 - after1 == pytest.approx(-4.0, abs=0.02)
    # no push: the momentum holds, to the integrator's drift (M(q) changes within each time
    # step: 1e-3 N·s in 0.13 s, against 59 N·s)
    assert np.ptp(p[t <= 0.2 * T]) < 5e-3


def test_trunk_mass_and_friction_in_mujoco(plan):
    """MuJoCo's total mass grows by (S − 1)·m3, every geom's friction is μ."""
    import mujoco

    from biped.replay.walk import Controller
    from biped.robustness.perturb import Disturbance, make_sim
    base = mujoco.mj_getTotalmass(make_sim(plan, Controller(), Disturbance()).model)
    sim = make_sim(plan, Controller(), Disturbance(mass_scale=1.3, mu=0.25))
    assert mujoco.mj_getTotalmass(sim.model) - base == pytest.approx(0.3 * plan.params.m3, rel=1e-12)
    assert np.all(sim.model.geom_friction[:, 0] == 0.25)
    assert base == pytest.approx(plan.params.total_mass, rel=1e-12)


@pytest.mark.parametrize("argv, option", [
    (["--push", "3"], "--push"), (["--push", "3@1"], "--push"), (["--push=-3@-0.1"], "--push"),
    (["--push", "x@0.5"], "--push"), (["--push-duration", "0"], "--push-duration"),
    (["--push-duration", "-0.1"], "--push-duration"), (["--mu", "0"], "--mu"),
    (["--mass-scale", "-1"], "--mass-scale"), (["--step-height", "inf"], "--step-height"),
    (["--push-step", "0"], "--push-step"),
])
def test_replay_disturbance_bad_input_exits_2(small_gait, tmp_path, capsys, argv, option):
    assert main(["replay", str(small_gait), *argv, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert option in err and len(err.splitlines()) == 1


@pytest.mark.parametrize("argv, option", [
    (["--control", "lqr"], "--control"), (["--workers", "0"], "--workers"), (["--name", "a/b"], "--name"),
])
def test_robustness_bad_input_exits_2(small_gait, tmp_path, capsys, argv, option):
    assert main(["robustness", str(small_gait), *argv, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert option in err and len(err.splitlines()) == 1


def test_recorded_command_reads_back_as_the_same_disturbance(small_gait):
    """The replay command a bisection records, parsed by biped's own parser, is the trial."""
    require("mujoco")
    from biped.replay.walk import Controller
    from biped.robustness.perturb import Case, Disturbance, Push, disturbance
    from biped.cli.args import lever_settings
    laws = (Controller(control="computed-torque", placement=0.25, placement_deadband=0.05, lean=0.75,
                       lean_deadband=0.125),
            Controller(control="pd", index="time", velocity="measured", lean=1.0, lean_rate=10.0, lean_orbit=True))
    dists = (Disturbance(pushes=(Push(-23.25, 0.75),)), Disturbance(step_height=-0.0425),
             Disturbance(mass_scale=1.375, mu=0.31, pushes=(Push(4.0, 0.0, 0.2),), push_step=2))
    for ctrl in laws:
        case = Case(str(small_gait), str(small_gait.with_suffix(".json")), ctrl)
        for dist in dists:
            argv = shlex.split(case.command(dist))
            assert argv[:2] == ["biped", "replay"]
            args = build_parser().parse_args(argv[1:])
            assert disturbance(args) == dist and args.steps == dist.steps()
            # the replay's law, built as `biped replay` builds it, is the trial's
            assert Controller(control=args.control, torque_bound=args.torque_bound, **lever_settings(args)) == ctrl


def test_a_resumed_push_trial_is_a_fresh_replay(plan, monkeypatch):
    """The prefix simulated once and MuJoCo's data restored give the very replay that runs
    from the plan's start with the push (same touchdown times to the bit)."""
    from biped.replay.walk import Controller, advance, start
    from biped.robustness.perturb import Disturbance, Prefix, Push, PushHook, make_sim
    ctrl = Controller()
    prefix = Prefix(plan, ctrl, 0.5, push_step=2)
    for J in (-10.0,):
        dist = Disturbance(pushes=(Push(J, 0.5),), push_step=2, steps_after=2)
        out = prefix.trial(dist)
        resumed = list(prefix.run.walk.touchdowns)
        fresh = start(plan, ctrl, make_sim(plan, ctrl, dist))
        advance(fresh, dist.steps(), hooks=(PushHook(dist, plan.duration),))
        assert fresh.walk.touchdowns == resumed and out.steps == len(resumed)
    no_push = Disturbance(push_step=2, steps_after=2)
    plain = start(plan, ctrl)
    advance(plain, no_push.steps())
    assert plain.walk.touchdowns != resumed  # the push did change the walk


def test_a_resumed_trial_does_not_inherit_the_latched_lean(plan):
    """Two push trials from one prefix under the latched lean: the first (pushed back at the
    touchdown, it leans and is released in the pushed step, and stops at the next touchdown) must
    not leave its latch to the second, which is the fresh replay with its push (the same
    touchdowns to the bit).  Broken on purpose by not restoring the lean's state (``restore``
    without ``run.lean``), it fails."""
    from biped.replay.walk import Controller, advance, start
    from biped.robustness.perturb import Disturbance, Prefix, Push, PushHook, make_sim
    ctrl = Controller(placement=0.3, placement_deadband=0.1, lean=1.0, lean_deadband=0.1, lean_rate=10.0)
    prefix = Prefix(plan, ctrl, 0.0, push_step=2)
    first = prefix.trial(Disturbance(pushes=(Push(-40.0, 0.0),), push_step=2, steps_after=1))
    assert first.survived and prefix.run.lean.latch.released  # released, still in step 2
    dist = Disturbance(pushes=(Push(-30.0, 0.0),), push_step=2, steps_after=1)
    prefix.trial(dist)
    fresh = start(plan, ctrl, make_sim(plan, ctrl, dist))
    advance(fresh, dist.steps(), hooks=(PushHook(dist, plan.duration),))
    assert fresh.walk.touchdowns == prefix.run.walk.touchdowns


# ------------------------------------------------------------------ Floquet
@pytest.mark.slow  # about 35 s idle: 72 returns for DP, 6 for the decay
def test_leading_multiplier_is_the_decay_along_its_eigenvector(small_gait):
    """Start the closed loop on the section at ±3ε along the leading eigenvector of the
    linearized return map: over 3 steps the deviation between the two replays, halved and
    measured at the section in the eigenvector's line (a complex pair: its plane), shrinks
    like |λ|^k within 25 %.  The decay is simulated; only the direction comes from the
    eigen-solver.  (± as the linearization's central differences: the map's even part
    cancels.)  With one pair at ±ε (the fit over ±1, 2, 3 ε undone) the touchdown's jitter
    put the multiplier at 0.386 and the decay ran 1.03, 1.14, 1.32 × |λ|^k."""
    from biped.batch.executor import executor
    from biped.replay.walk import Controller
    from biped.robustness import floquet as fq
    from biped.robustness.perturb import Case
    case = Case(str(small_gait), str(small_gait.with_suffix(".json")), Controller())
    template = fq.converge(case)[-1]
    E, D = fq.section_basis(case, template), fq.scales()
    with executor(2) as pmap:
        DP = fq.linearize(case, template, E, pmap)
        lam, V = np.linalg.eig(DP)
        i = int(np.argmax(np.abs(lam)))
        v = V[:, i]
        pair = abs(v.imag).max() > 1e-9 * abs(v).max()
        plane = np.column_stack([v.real, v.imag]) if pair else v.real[:, None]
        start = 3.0 * plane[:, 0] / np.linalg.norm(plane[:, 0])  # 3ε along the eigenvector
        plus, minus = pmap(fq.return_job, [(case, template, template.y + sgn * D * (E @ start), 3)
                                           for sgn in (1.0, -1.0)])
    assert len(plus) == len(minus) == 3

    def size(z):
        return float(np.linalg.norm(np.linalg.lstsq(plane, z, rcond=None)[0]))

    first = size(start)
    for k, (a, b) in enumerate(zip(plus, minus), start=1):
        ratio = size(E.T @ ((a - b) / (2 * D))) / first
        assert ratio == pytest.approx(abs(lam[i]) ** k, rel=0.25), (k, ratio, abs(lam[i]))


# ------------------------------------------------------------------ the envelope
@pytest.mark.slow  # a few minutes: one bisection to 0.5 N·s and two 12-step replays
def test_the_bisection_is_honest(small_gait, tmp_path):
    """The forward push at 50 % of step 3: `biped replay` with the recorded command at 0.9 ×
    the reported limit completes its steps (exit 0), at 1.1 × it does not (exit 1)."""
    from biped.replay.walk import Controller
    from biped.robustness.envelope import Bisection, bisect
    from biped.robustness.perturb import Case
    case = Case(str(small_gait), str(small_gait.with_suffix(".json")), Controller())
    res = bisect(case, Bisection("push", 0.5, 1))
    limit = res["limit"]
    assert not res["capped"] and res["first_failed"]["value"] - limit <= 0.5 and limit > 5.0
    assert res["trials"][-1]["magnitude"] in (limit, res["first_failed"]["value"])
    argv = shlex.split(res["last_survived"]["command"])[1:]
    push = [i for i, a in enumerate(argv) if a.startswith("--push=")]
    assert len(push) == 1 and argv[push[0]] == f"--push={limit!r}@0.5"
    for factor, code in ((0.9, 0), (1.1, 1)):
        argv[push[0]] = f"--push={factor * limit!r}@0.5"
        assert main([*argv, "--out", str(tmp_path), "--name", f"x{factor}"]) == code, factor
        rep = json.loads((tmp_path / f"x{factor}.json").read_text())
        assert rep["disturbance"]["pushes"][0]["impulse"] == pytest.approx(factor * limit)


@pytest.mark.slow  # two --quick --pushes-only envelopes under PD
def test_same_figures_with_one_and_two_workers(small_gait, tmp_path):
    """`biped robustness --quick --pushes-only` gives the same JSON with 1 and 2 workers (but
    its timing); the multipliers' finite differences run on the same executor (the eigenvector
    test runs them with 2 workers).  PD: with --foot-placement the small gait survives pushes
    up to the bisection's cap, and the test took 8 min under load (the recorded command with
    the lever is test_recorded_command_reads_back_as_the_same_disturbance's)."""
    reps = []
    for workers in (1, 2):
        assert main(["robustness", str(small_gait), "--quick", "--pushes-only", "--workers", str(workers),
                     "--out", str(tmp_path), "--name", f"w{workers}"]) == 0
        rep = json.loads((tmp_path / f"w{workers}.json").read_text())
        assert (tmp_path / f"w{workers}.png").stat().st_size > 0
        reps.append({k: v for k, v in rep.items() if k not in ("timing", "command")})
    assert reps[0] == reps[1]
    rep = reps[0]
    assert set(rep["push"]["forward"]) == {"0.5"} and rep["definitions"]["survival_steps"] == 4
    assert rep["floquet"]["multipliers"] is None and rep["step_down"] is None and rep["mass_scale"] is None
    assert rep["controller"]["foot_placement"] is None
    assert all(b["last_survived"]["command"].startswith("biped replay ") for b in rep["bisections"])


# ------------------------------------------------------------------ the replay loop's speed
@pytest.mark.parametrize("knee", ["ck", "rk"])
def test_the_fast_replay_loop_walks_the_recorded_trajectory(knee):
    """The replay loop made faster (tests/golden/replay_ss_v0.75.json: the touchdowns and the
    MuJoCo state at each, recorded with the loop as it was at commit dd1787d, 3 steps of the
    ss gaits of tests/golden/replay/ under PD, copies of results/robustness/gaits/ at c3bea85)
    walks the same replay: the same touchdown times to the bit
    (one time step is 0.2 ms) and the same states to 1e-4 (G⁻ᵀ precomputed instead of a solve
    per step rounds differently: 3.5e-5 after 12 steps, measured)."""
    require("mujoco")
    from pathlib import Path

    from biped.replay.walk import Controller, Plan, advance, start
    root = Path(__file__).resolve().parents[1]
    want = json.loads((root / "tests/golden/replay_ss_v0.75.json").read_text())
    csv = root / f"tests/golden/replay/{knee}_ss_v0.75.csv"
    plan = Plan.load(csv, csv.with_suffix(".json"))
    states = []

    class Record:
        def before(self, run):
            pass

        def after(self, run):
            if len(run.walk.touchdowns) > len(states):
                states.append(np.concatenate([run.sim.data.qpos, run.sim.data.qvel]))
            return False

    run = advance(start(plan, Controller(), steps=want["steps"]), want["steps"], hooks=(Record(),))
    assert run.walk.touchdowns == want[knee]["touchdowns"] and run.k == want[knee]["mujoco_steps"]
    np.testing.assert_allclose(np.array(states), np.array(want[knee]["qpos_qvel_at_touchdowns"]), rtol=0, atol=1e-4)


# ------------------------------------------------------------------ swing-foot placement
def test_placement_columns_move_the_ankle_forward(plan):
    """The tabulated (Δq3, Δq4) per metre (biped/replay/placement.py) against the definition:
    J by central differences of the model's ankle position (not CasADi's Jacobian), and the
    damped least-squares step as the least-squares solution of the stacked system
    [J; λI]·Δq = [e_x; 0] (numpy's lstsq, another algorithm); where the knee is bent (J well
    conditioned) the ankle really moves by (Δx, 0) to first order."""
    from biped.replay.placement import DAMPING, SWING, ankle_columns
    from models import BipedModel
    model = BipedModel(plan.knee, plan.params)
    ankle = model.point("ankle_R")
    columns = ankle_columns(model, plan.columns["X"])
    h, bent = 1e-6, 0
    for X, col in zip(plan.columns["X"], columns):
        J = np.zeros((2, 2))
        for j, i in enumerate(SWING):
            dq = np.zeros(len(X))
            dq[i] = h
            J[:, j] = (np.array(ankle(X + dq)).ravel() - np.array(ankle(X - dq)).ravel()) / (2 * h)
        want = np.linalg.lstsq(np.vstack([J, DAMPING * np.eye(2)]), [1.0, 0.0, 0.0, 0.0], rcond=None)[0]
        np.testing.assert_allclose(col, want, rtol=1e-6, atol=1e-8)
        if np.linalg.cond(J) < 5:  # knee bent: the ankle moves by (1 cm, 0) to first order
            bent += 1
            dq = np.zeros(len(X))
            dq[list(SWING)] = 0.01 * col
            moved = np.array(ankle(X + dq)).ravel() - np.array(ankle(X)).ravel()
            assert moved[0] == pytest.approx(0.01 * (1 - DAMPING ** 2 / np.linalg.svd(J)[1][-1] ** 2), rel=0.2)
            assert abs(moved[1]) < 0.3 * moved[0]
    assert bent > 0


def test_placement_lands_the_pushed_step_further(plan):
    """After a forward push in step 2, the foot that ends step 2 lands further ahead with
    swing-foot placement than without (measured in MuJoCo: the new stance ankle's x), with and
    without a dead band; before the push the dead band leaves the walk to PD (the same first
    touchdown, to the bit, where the lever without a band already moves it), and the trunk's
    lean, with no dead band but its lateness gate, leaves it alone through the push (the same two
    touchdowns; broken on purpose by dropping the gate, it fails)."""
    from biped.replay.walk import Controller, advance, start
    from biped.robustness.perturb import Disturbance, Push, PushHook, make_sim
    dist = Disturbance(pushes=(Push(15.0, 0.3),), push_step=2, steps_after=1)
    landed, first, touchdowns = {}, {}, {}
    for gain, band, lean in ((0.0, 0.0, 0.0), (0.3, 0.0, 0.0), (0.3, 0.1, 0.0), (0.3, 0.1, 1.0), (0.3, 0.1, 2.0)):
        # lean 2.0: the latched law (gain 1, at most 10 rad/s), keyed apart
        ctrl = Controller(placement=gain, placement_deadband=band, lean=min(lean, 1.0), lean_rate=10.0 * (lean > 1))
        run = start(plan, ctrl, make_sim(plan, ctrl, dist))
        advance(run, 2, hooks=(PushHook(dist, plan.duration),))
        assert len(run.walk.touchdowns) == 2
        landed[gain, band, lean], first[gain, band, lean] = run.walk.footprint, run.walk.touchdowns[0]
        touchdowns[gain, band, lean] = run.walk.touchdowns
    assert first[0.3, 0.1, 0.0] == first[0.0, 0.0, 0.0] != first[0.3, 0.0, 0.0]
    assert touchdowns[0.3, 0.1, 1.0] == touchdowns[0.3, 0.1, 0.0]  # pushed forward: never late
    assert touchdowns[0.3, 0.1, 2.0] == touchdowns[0.3, 0.1, 0.0]  # nor under the latched law
    assert landed[0.3, 0.0, 0.0] - landed[0.0, 0.0, 0.0] > 0.02, landed
    assert landed[0.3, 0.1, 0.0] - landed[0.0, 0.0, 0.0] > 0.01, landed


def test_lever_bad_input_exits_2(small_gait, tmp_path, capsys):
    for cmd in ("replay", "robustness"):
        for option in ("--foot-placement", "--placement-deadband", "--trunk-lean", "--lean-deadband"):
            assert main([cmd, str(small_gait), option, "-0.1", "--out", str(tmp_path)]) == 2
            err = capsys.readouterr().err.strip()
            assert option in err and len(err.splitlines()) == 1


# ------------------------------------------------------------------ trunk lean
def test_trunk_lean_carries_an_early_backward_push_over_mid_stance(plan):
    """A backward push at the touchdown that starts step 2 stalls the small gait before
    mid-stance under PD with the swing-foot placement's dead band (its hip never reaches the
    plan's phase 0.5 within 1.6 s); with the trunk's lean the step ends in a touchdown, MuJoCo's
    trunk having leaned forward of the plan's by more than 0.1 rad.  (Unpushed, the lean leaves
    the walk PD's: test_placement_lands_the_pushed_step_further.)"""
    from biped.replay.walk import Controller, advance, start
    from biped.robustness.perturb import Disturbance, Push, PushHook, make_sim

    class Watch:  # the lowest trunk angle against the plan's, and a stop 1.6 s into step 2
        lean, phase = 0.0, 0.0

        def before(self, run):
            pass

        def after(self, run):
            if len(run.walk.touchdowns) == 1 and run.k % 10 == 0:
                X, _ = run.terms.to_plan(*run.sim.state(), run.walk.stance, run.walk.footprint)
                s = (X[COORDINATES.index("xH")] - plan.hip_x0) / plan.run
                ahead = plan.at(s)["X"][COORDINATES.index("q6")] - X[COORDINATES.index("q6")]
                self.lean, self.phase = max(self.lean, ahead), max(self.phase, s)
            return bool(run.walk.touchdowns) and run.sim.data.time > run.walk.touchdowns[0] + 1.6

    band = Controller(placement=0.3, placement_deadband=0.1)
    lean = Controller(placement=0.3, placement_deadband=0.1, lean=1.0, lean_deadband=0.1)
    dist = Disturbance(pushes=(Push(-30.0, 0.0),), push_step=2, steps_after=1)
    watches = {}
    for name, ctrl in (("band", band), ("lean", lean)):
        run, watches[name] = start(plan, ctrl, make_sim(plan, ctrl, dist)), Watch()
        advance(run, 2, hooks=(PushHook(dist, plan.duration), watches[name]))
        watches[name].touchdowns = len(run.walk.touchdowns)
    assert watches["band"].touchdowns == 1 and watches["band"].phase < 0.5, vars(watches["band"])
    assert watches["lean"].touchdowns == 2 and watches["lean"].lean > 0.1, vars(watches["lean"])


def test_the_latched_lean_is_its_definition():
    """LeanLatch against its definition, step by step (docs/robustness.md): nothing at s < 0
    however late and slow; at s >= 0 the lean moves towards k·(deficit − V) by at most R·dt per
    control step; once the deficit is back within V it goes back to 0 at the same rate and stays
    there for the step whatever the deficit does; the next touchdown arms it again."""
    from biped.replay.placement import MAX_LEAN, TrunkLean
    k, V, R, dt = 1.0, 0.1, 10.0, 2e-4
    lean = TrunkLean(k, V, R)
    def step(deficit, s, late=0.05, n=1, touchdowns=1):
        for _ in range(n):
            out = lean.latch.update(lean, deficit, late, s, touchdowns, dt)
        return out
    assert step(0.8, -0.05, n=100) == 0.0  # behind the plan's start: no lateness is defined
    assert step(0.8, 0.1, late=0.01, n=10) == 0.0  # not late enough (the 20 ms gate)
    assert step(0.8, 0.1, n=10) == pytest.approx(10 * R * dt)  # rate-limited: 0.02 rad
    assert step(0.8, 0.1, n=1000) == pytest.approx(MAX_LEAN)  # k·(0.8 − V) = 0.7, clipped at 0.3
    assert step(0.3, 0.1, n=1000) == pytest.approx(k * (0.3 - V))  # follows the target: 0.2
    assert step(0.05, 0.1, n=10) == pytest.approx(0.2 - 10 * R * dt)  # recovered: released, ramps out
    assert step(0.8, 0.1, n=1000) == 0.0  # released for the rest of the step
    assert step(0.8, 0.1, n=10, touchdowns=2) == pytest.approx(10 * R * dt)  # armed again
    assert step(0.8, 0.3, n=1000, touchdowns=2) == pytest.approx(0.5 * MAX_LEAN)  # ramp 0.25 → 0.35


def test_the_orbital_energy_tells_a_stall_from_a_vault_like_the_pendulum_it_comes_from():
    """orbital_energy against the linear inverted pendulum integrated (RK4, ẍ = g/h·x at constant
    height h, x the hip's position from the ankle): a hip behind the ankle with E < 0 turns back
    before reaching it, with E > 0 it passes over; past the ankle the energy is +∞ (no stall)."""
    from biped.replay.placement import orbital_energy
    g, h, ankle = 9.81, 0.9, np.array([0.3, 0.07])

    def reaches_the_ankle(x0: float, v0: float) -> bool:
        x, v, dt = x0, v0, 1e-3
        for _ in range(5000):
            if x >= 0.0:
                return True
            if v <= 0.0:
                return False
            f = lambda xx, vv: (vv, g / h * xx)  # noqa: E731
            k1 = f(x, v); k2 = f(x + dt / 2 * k1[0], v + dt / 2 * k1[1])
            k3 = f(x + dt / 2 * k2[0], v + dt / 2 * k2[1]); k4 = f(x + dt * k3[0], v + dt * k3[1])
            x += dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            v += dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        raise AssertionError("undecided")

    rng = np.random.default_rng(3)
    for behind, v in zip(rng.uniform(0.02, 0.3, 40), rng.uniform(0.05, 1.2, 40)):
        E = orbital_energy(np.array([ankle[0] - behind, ankle[1] + h]), ankle, v, g)
        if abs(E) > 1e-3:  # the boundary itself is the pendulum's saddle
            assert (E > 0) == reaches_the_ankle(-behind, v), (behind, v, E)
    assert orbital_energy(np.array([0.35, 0.97]), ankle, 0.0, g) == np.inf


def test_the_orbit_gated_latch_engages_only_on_a_stall_and_then_holds():
    """With ``orbit`` the latched lean does nothing while the energy is non-negative however late
    and slow the robot; on a negative energy it engages as the latch does, and holds once engaged
    when the energy turns positive (the lean it started raises that energy); the CLI refuses
    --lean-orbit without the latched lean, naming the option."""
    from biped.cli.args import lever_settings
    from biped.cli.common import UsageError
    from biped.replay.placement import TrunkLean
    k, V, R, dt = 1.0, 0.1, 10.0, 2e-4
    lean = TrunkLean(k, V, R, orbit=True)
    at = {"dX": np.zeros(9), "t": np.array([0.0])}
    at["dX"][COORDINATES.index("xH")] = 0.8
    from dataclasses import dataclass

    @dataclass
    class Ref:  # the one field TrunkLean changes
        X: np.ndarray

    ref = Ref(np.zeros(9))
    for _ in range(100):
        lean(ref, at, np.zeros(9), 0.05, 0.1, 1, dt, energy=0.2)
    assert lean.lean == 0.0
    for _ in range(10):
        lean(ref, at, np.zeros(9), 0.05, 0.1, 1, dt, energy=-0.1)
    assert lean.lean == pytest.approx(10 * R * dt)
    for _ in range(10):
        lean(ref, at, np.zeros(9), 0.05, 0.1, 1, dt, energy=0.3)
    assert lean.lean == pytest.approx(20 * R * dt)
    args = build_parser().parse_args(["replay", "x.csv", "--lean-orbit", "--trunk-lean", "1"])
    with pytest.raises(UsageError, match="--lean-orbit"):
        lever_settings(args)


def test_the_knee_figure_draws_full_reports_only(tmp_path):
    """knees.png (make robustness) compares full reports: a --pushes-only row (no multipliers
    or terrain figures) is left out, and with none but those nothing is written."""
    from biped.figures.robustness import full_rows, knee_figure
    base = {"gait": "ss", "control": "pd", "push_smallest": "27", "step_up": "0.015", "cost": "628"}
    rows = [dict(base, knee=k, speed=v, max_modulus="0.44", step_down="0.05") for k in ("CK", "RK") for v in ("0.5", "0.75")]
    pushes_only = dict(base, knee="CK", speed="1.0", max_modulus="", step_down="")
    assert full_rows(rows + [pushes_only]) == rows
    path = knee_figure(rows + [pushes_only], tmp_path / "knees.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert knee_figure([pushes_only], tmp_path / "none.png") is None and not (tmp_path / "none.png").exists()


def test_the_knee_figure_marks_a_walk_that_fails_unpushed(tmp_path, monkeypatch):
    """A report whose undisturbed replay fails has no figure; knees.png marks it with a × at 0
    on its gait's push panel, in its knee's colour, and on no other panel."""
    import biped.figures.robustness as fr
    drawn = {}
    monkeypatch.setattr(fr, "save_figure", lambda fig, path: drawn.setdefault("fig", fig) and path)
    base = {"gait": "ss", "control": "pd", "push_smallest": "27", "step_up": "0.015", "cost": "628",
            "max_modulus": "0.44", "step_down": "0.05", "baseline_survived": "True"}
    rows = [dict(base, knee=k, speed="0.75") for k in ("CK", "RK")]
    failed = dict(base, knee="RK", speed="0.5", push_smallest="", max_modulus="", step_down="", step_up="",
                  baseline_survived="False")
    fr.knee_figure(rows + [failed], tmp_path / "knees.png")
    crosses = [(j, line) for j, ax in enumerate(drawn["fig"].axes) for line in ax.get_lines() if line.get_marker() == "x"]
    assert len(crosses) == 1
    j, line = crosses[0]
    assert j == 0 and list(line.get_xdata()) == [0.5] and list(line.get_ydata()) == [0.0]
    assert line.get_color() == fr.KNEE_COLORS["RK"]


def test_a_walk_that_is_not_period_one_is_not_called_stable():
    """The summary of a report whose section returns miss their start by 19 ε (heel-toe's
    limp: steps alternating 0.467 / 0.529 m) says it is not period one, and its text says
    the multipliers judge nothing, whatever their modulus; a converged walk (0.08 ε) is."""
    from biped.robustness.floquet import PERIOD_ONE_TOL, period_one
    from biped.robustness.report import summary_lines, summary_row
    assert period_one(0.08) and not period_one(19.0) and not period_one(None) and period_one(PERIOD_ONE_TOL)
    rep = {"result": "missing.csv", "knee": "CK", "gait": "heel-toe", "speed": 0.75, "controller": {"control": "pd"},
           "definitions": {"survival_steps": 12}, "baseline": {"survived": True}, "push": None,
           "step_down": None, "step_up": None, "mass_scale": None, "mu_min": None,
           "floquet": {"max_modulus": 0.5, "fixed_point_residual": 19.0, "step_check": 0.1, "stable": True}}
    row = summary_row(rep)
    assert row["period_one"] is False and row["fixed_point_residual"] == 19.0
    assert "NOT period one" in "\n".join(summary_lines(rep))
    rep["floquet"]["fixed_point_residual"] = 0.08
    assert summary_row(rep)["period_one"] is True and "(stable" in "\n".join(summary_lines(rep))
