"""biped library (biped/batch/library.py, gaits/library.py): each point equals a cold `biped solve`
of it; the file round-trips; the figures do not depend on the workers; bad input exits 2
naming the option; the step-to-step chooser (biped/replay/library.py) picks the gait whose
start is the measured state."""
from __future__ import annotations

import json

import numpy as np
import pytest

from biped.cli import main
from biped.batch.executor import executor
from biped.batch.library import LibraryTask, chains, check_grid, outwards, staged_library
from gaits.library import GaitLibrary
from models import ParameterError, RobotParams

N = 40  # mesh intervals: the default mesh at 0.75 m/s (verified); the cold solves use the same
SMALL = 12  # a small mesh, where only the optima matter


def run(capsys, *argv) -> tuple[int, str]:
    code = main([str(a) for a in argv])
    return code, capsys.readouterr().err


@pytest.fixture(scope="module")
def library_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("library")
    code = main(["library", "--speeds", "0.75,0.8", "--steps", "0.5", "--intervals", str(N), "--refine", "none",
                 "--workers", "1", "--out", str(out), "--name", "lib"])
    assert code == 0
    return out / "lib.json"


@pytest.mark.slow
def test_each_point_equals_a_cold_solve_and_the_first_is_warm(library_file, tmp_path, capsys):
    lib = GaitLibrary.load(library_file)
    assert [(e.speed, e.step) for e in lib.entries] == [(0.75, 0.5), (0.8, 0.5)]
    assert [e.start for e in lib.entries] == ["neighbour", "kinematic"]  # the centre: the upper middle
    assert all(e.usable for e in lib.entries)
    for e in lib.entries:
        code, err = run(capsys, "solve", "--speed", e.speed, "--step", e.step, "--intervals", N,
                        "--refine", "none", "--out", tmp_path, "--name", f"cold{e.speed:g}")
        assert code in (0, 3), err
        cold = json.loads((tmp_path / f"cold{e.speed:g}.json").read_text())
        assert e.cost == pytest.approx(cold["cost"], rel=1e-6)
        assert e.verified == cold["verified"] and (e.reason == "") == (cold["verified"] and cold["success"])
        rows = np.genfromtxt(tmp_path / f"cold{e.speed:g}.csv", delimiter=",", names=True)
        assert np.allclose(lib.trajectory(e).X[:, 7], rows["xH"], atol=1e-6)  # the cold solve's rows


def test_file_round_trips(library_file, tmp_path):
    lib = GaitLibrary.load(library_file)
    again = GaitLibrary.load(lib.save(tmp_path / "again.json"))
    assert json.loads((tmp_path / "again.json").read_text()) == json.loads(library_file.read_text())
    assert again.params == lib.params and again.gait == lib.gait and again.speeds == lib.speeds
    for a, b in zip(lib.entries, again.entries):
        assert a.as_dict() == b.as_dict()


@pytest.mark.slow
def test_figures_do_not_depend_on_workers():
    task = LibraryTask("CK", tuple(RobotParams.default().as_dict().items()), "ss", "torque", (0.7, 0.75),
                       (0.45, 0.5), SMALL, refine="none")
    with executor(1) as serial:
        one = staged_library(task, serial)
    with executor(2) as pool:
        two = staged_library(task, pool)
    figures = lambda entries: [{k: v for k, v in e.as_dict().items() if k != "solve_time"}  # noqa: E731
                               for e in entries]  # every field but the timing
    assert figures(one) == figures(two)
    # on 12 intervals every optimum misses the local-error threshold (biped solve --intervals 12
    # exits 3): recorded with its reason, never in the library
    assert all(e.success and not e.verified and not e.usable and e.trajectory is None for e in one)
    assert all(e.reason.startswith("not verified: local_error") for e in one)


def test_outwards_visits_every_index_once_from_a_visited_neighbour():
    for n in range(1, 7):
        for c in range(n):
            seen = {c}
            for k, near in outwards(c, n):
                assert near in seen and abs(k - near) == 1
                seen.add(k)
            assert seen == set(range(n))
            up, down = chains(c, n)  # two chains, each from the centre, neither needing the other
            assert sorted(up + down) == sorted(outwards(c, n))
            for chain, other in ((up, down), (down, up)):
                reached = {c}
                for k, near in chain:
                    assert near in reached and k not in {m for m, _ in other}
                    reached.add(k)


@pytest.mark.parametrize("argv,needle", [
    (["--speeds", "0.9:0.6:0.05"], "--speeds"),  # stop below start: no value
    (["--steps", ","], "--steps"),
    (["--speeds", "0,0.5"], "--speeds"),
    (["--steps", "0.5,0.5"], "--steps"),
    (["--params", "missing.toml"], "--params"),
])
def test_bad_library_input_exits_2_naming_it(capsys, tmp_path, argv, needle):
    code, err = run(capsys, "library", *argv, "--out", tmp_path)
    assert code == 2 and needle in err, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_empty_grid_is_refused():
    with pytest.raises(ParameterError, match="--steps: the grid is empty"):
        check_grid([0.75], [])


# ------------------------------------------------------------------ the chooser
def chooser_of(library_file):
    pytest.importorskip("mujoco")
    from biped.replay.library import LibraryChooser
    return LibraryChooser(GaitLibrary.load(library_file))


def test_a_gait_start_picks_that_gait(library_file):
    chooser = chooser_of(library_file)
    assert len(chooser.plans) >= 1
    for k, plan in enumerate(chooser.plans):
        z = np.concatenate([plan.columns["X"][0], plan.columns["dX"][0]])  # the CSV's first row
        assert chooser.nearest(z) == k and chooser.distances(z)[k] == 0.0


def test_the_nearest_start_in_the_documented_metric(library_file):
    """Between two gaits, a state a quarter of the way from the first picks the first."""
    chooser = chooser_of(library_file)
    assert len(chooser.plans) == 2
    z0, z1 = chooser.starts[0], chooser.starts[1]
    assert chooser.nearest(0.75 * z0 + 0.25 * z1) == 0 and chooser.nearest(0.25 * z0 + 0.75 * z1) == 1
    sigma = np.r_[np.full(9, 0.05), np.full(9, 0.5)]  # the docstring's σ, written out
    z = z0 + 0.01
    assert chooser.distances(z)[0] == pytest.approx(float((((z - z0) / sigma) ** 2).sum()))


# ------------------------------------------------------------------ the replay
@pytest.fixture(scope="module")
def plan_csv(tmp_path_factory):
    """The default gait (0.75 m/s, 0.5 m) on the library's mesh: a cold `biped solve`."""
    out = tmp_path_factory.mktemp("plan")
    assert main(["solve", "--intervals", str(N), "--refine", "none", "--out", str(out), "--name", "ck"]) == 0
    return out / "ck.csv"


def edited(library_file, tmp_path, name: str, edit) -> str:
    data = json.loads(library_file.read_text())
    edit(data)
    path = tmp_path / f"{name}.json"
    path.write_text(json.dumps(data))
    return str(path)


@pytest.mark.parametrize("name,edit,needle", [
    ("knee", lambda d: d.update(knee="RK"), "RK knee"),
    ("robot", lambda d: d["params"].update(m3=d["params"]["m3"] * 1.1), "m3"),
    ("gait", lambda d: d["gait_definition"].update(name="other"), "gait"),
    ("format", lambda d: d.update(format="csv"), "not a gait library"),
])
def test_replay_refuses_a_library_of_another_robot(capsys, tmp_path, library_file, plan_csv, name, edit, needle):
    pytest.importorskip("mujoco")
    path = edited(library_file, tmp_path, name, edit)
    code, err = run(capsys, "replay", plan_csv, "--control", "library", "--library", path, "--out", tmp_path)
    assert code == 2 and "--library" in err and needle in err, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_replay_with_library_control_needs_the_file(capsys, tmp_path, plan_csv):
    pytest.importorskip("mujoco")
    for command in ("replay", "robustness"):
        code, err = run(capsys, command, plan_csv, "--control", "library", "--out", tmp_path)
        assert code == 2 and "--library" in err, err


def test_robustness_refuses_a_library_of_another_knee(capsys, tmp_path, library_file, plan_csv):
    """`biped robustness --control library` checks the file before any replay, as `biped replay`."""
    pytest.importorskip("mujoco")
    path = edited(library_file, tmp_path, "knee", lambda d: d.update(knee="RK"))
    code, err = run(capsys, "robustness", plan_csv, "--control", "library", "--library", path, "--out", tmp_path)
    assert code == 2 and "--library" in err and "RK knee" in err, err
    assert len(err.strip().splitlines()) == 1 and not list(tmp_path.glob("*robustness*"))


def test_a_resumed_library_trial_is_a_fresh_replay(library_file, plan_csv):
    """A push trial of `biped robustness --control library` resumed from the stored prefix
    (MuJoCo's data, the plan being walked and the chooser's state forked) is the replay from
    the plan's start with a fresh chooser: the same touchdown times to the bit, the same gaits
    chosen; and its recorded command replays it with the same library."""
    pytest.importorskip("mujoco")
    import shlex

    from biped.cli.app import build_parser
    from biped.robustness.perturb import Case, Disturbance, Prefix, Push, PushHook, make_sim
    from biped.replay.walk import Controller, advance, start
    case = Case(str(plan_csv), str(plan_csv.with_suffix(".json")), Controller(), str(library_file), "speed")
    plan = case.plan()
    prefix = Prefix(plan, case.ctrl, 0.5, push_step=2, chooser=case.chooser())
    dist = Disturbance(pushes=(Push(20.0, 0.5),), push_step=2, steps_after=2)
    assert prefix.trial(dist).survived  # (the stored chooser is not advanced: forked)
    resumed = list(prefix.run.walk.touchdowns)
    fresh_chooser = case.chooser()
    fresh = start(plan, case.ctrl, make_sim(plan, case.ctrl, dist))
    advance(fresh, dist.steps(), hooks=(PushHook(dist, plan.duration), fresh_chooser))
    assert fresh.walk.touchdowns == resumed and len(resumed) == dist.steps()
    assert len(prefix.chooser.chosen) == 1 and len(fresh_chooser.chosen) == dist.steps()
    args = build_parser().parse_args(shlex.split(case.command(dist))[1:])
    assert (args.control, args.library, args.library_rule) == ("library", str(library_file), "speed")


@pytest.mark.slow
def test_a_one_gait_library_replays_as_the_plain_law(capsys, tmp_path, library_file, plan_csv):
    """The library of the replayed gait alone: every touchdown picks it, and the replay is the
    plain law's, step for step."""
    pytest.importorskip("mujoco")
    one = edited(library_file, tmp_path, "one", lambda d: d.update(
        entries=[e for e in d["entries"] if e["speed"] == 0.75], speeds=[0.75]))
    reports = {}
    for control, extra in (("pd", []), ("library", ["--library", one])):
        code, err = run(capsys, "replay", plan_csv, "--steps", 3, "--control", control, *extra, "--out", tmp_path,
                        "--name", control)
        assert code == 0, err
        reports[control] = json.loads((tmp_path / f"{control}.json").read_text())
    # the library's gait is the cold solve's optimum to Ipopt's tolerance (it was warm-started
    # from the 0.8 m/s point), not bit for bit: the same steps, to 1e-6
    lib, pd = reports["library"], reports["pd"]
    assert lib["touchdown_times"] == pytest.approx(pd["touchdown_times"], abs=1e-6)
    assert lib["hip_x_at_touchdown"] == pytest.approx(pd["hip_x_at_touchdown"], abs=1e-6)
    assert [c["speed"] for c in reports["library"]["library"]["chosen"]] == [0.75] * 3


def test_the_speed_rule_scales_the_plan_by_the_measured_hip_rate(library_file):
    """Rule speed: (v*, d*) = r·(v, d) of the replayed plan, r = ẋH⁺/ẋH⁺_plan; the nearest
    grid gait in (v/0.1 m/s, d/0.1 m) wins."""
    pytest.importorskip("mujoco")
    from biped.replay.library import SpeedChooser
    lib = GaitLibrary.load(library_file)
    nominal = chooser_of(library_file).plans[0]  # 0.75 m/s, 0.5 m
    chooser = SpeedChooser(lib, nominal)
    z = np.concatenate([nominal.columns["X"][0], nominal.columns["dX"][0]])
    assert (chooser.plans[chooser.nearest(z)].speed, chooser.plans[chooser.nearest(z)].step) == (0.75, 0.5)
    faster = z.copy()
    faster[9 + 7] *= 0.8 / 0.75  # ẋH⁺ (index 9 + 7: the rate of xH) as the 0.8 m/s gait's target
    r = faster[16] / nominal.columns["dX"][0][7]
    expected = [((v - 0.75 * r) / 0.1) ** 2 + ((d - 0.5 * r) / 0.1) ** 2 for v, d in ((0.75, 0.5), (0.8, 0.5))]
    assert chooser.distances(faster) == pytest.approx(expected)
    assert chooser.plans[chooser.nearest(faster)].speed == 0.8
