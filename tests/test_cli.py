"""The command line: exit codes, one-line messages, outputs, and failures reported as such."""
from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import knee_transmission, solve_cli, states, step_integral, torques

from biped.cli import exitcodes
from biped.cli import main
from gaits.verify import THRESHOLDS
from models import BipedModel, RobotParams


def run(capsys, *argv) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("argv,needle", [
    (["solve", "--knee", "XK"], "--knee"),
    (["solve", "--gait", "hop"], "--gait"),
    (["solve", "--speed", "-1"], "--speed"),
    (["solve", "--speed", "nan"], "--speed"),
    (["solve", "--step", "0"], "--step"),
    (["solve", "--intervals", "2"], "--intervals"),
    (["solve", "--intervals", "100000"], "--intervals"),
    (["solve", "--intervals", "ten"], "--intervals"),
    (["solve", "--nodes", "2"], "--nodes"),  # the deprecated alias names itself
    (["compare", "--intervals", "2"], "--intervals"),
    (["sweep", "--param", "m3", "--values", "1", "--intervals", "2"], "--intervals"),
    (["solve", "--torque-bound", "-5"], "--torque-bound"),
    (["solve", "--method", "euler"], "--method"),
    (["solve", "--cost", "fun"], "--cost"),
])
def test_bad_option_exits_2_with_one_line(capsys, argv, needle):
    code, out, err = run(capsys, *argv)
    assert code == 2
    assert needle in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


@pytest.mark.parametrize("text,needle", [("m9 = 1.0\n", "m9: unknown parameter"),
                                         ("m0 = -2.0\n", "m0: must be finite and > 0"),
                                         ("m0 = = 1\n", "malformed TOML")])
def test_bad_params_file_exits_2(capsys, tmp_path, text, needle):
    path = tmp_path / "p.toml"
    path.write_text(text)
    code, _, err = run(capsys, "solve", "--params", str(path), "--out", str(tmp_path))
    assert code == 2 and needle in err


def test_missing_params_file_exits_2(capsys, tmp_path):
    code, _, err = run(capsys, "solve", "--params", str(tmp_path / "none.toml"), "--out", str(tmp_path))
    assert code == 2 and "not found" in err


@pytest.mark.parametrize("text,needle", [("t,phase\n0,ss\n", "missing columns"), ("", "empty")])
def test_bad_warm_start_exits_2(capsys, tmp_path, text, needle):
    path = tmp_path / "ws.csv"
    path.write_text(text)
    code, _, err = run(capsys, "solve", "--warm-start", str(path), "--out", str(tmp_path))
    assert code == 2 and "--warm-start" in err and needle in err


def test_unreadable_params_exits_2(capsys, tmp_path):
    code, _, err = run(capsys, "solve", "--params", str(tmp_path), "--out", str(tmp_path))
    assert code == 2 and "cannot read params file" in err


def _good_csv(tmp_path) -> str:
    from gaits.results import COLUMNS
    header = ",".join(COLUMNS)
    row = lambda t: ",".join([str(t), "ss", "flat", "none"] + ["0.1"] * (len(COLUMNS) - 4))  # noqa: E731
    return header + "\n" + "\n".join(row(0.1 * k) for k in range(6)) + "\n"


def test_warm_start_with_nan_exits_2(capsys, tmp_path):
    path = tmp_path / "ws.csv"
    path.write_text(_good_csv(tmp_path).replace("0.1,0.1,0.1\n", "0.1,nan,0.1\n", 1))
    code, _, err = run(capsys, "solve", "--warm-start", str(path), "--out", str(tmp_path))
    assert code == 2 and "NaN" in err


def test_warm_start_with_too_few_rows_exits_2(capsys, tmp_path):
    path = tmp_path / "ws.csv"
    path.write_text("\n".join(_good_csv(tmp_path).splitlines()[:3]) + "\n")
    code, _, err = run(capsys, "solve", "--warm-start", str(path), "--out", str(tmp_path))
    assert code == 2 and "at least 4 rows" in err


def test_warm_start_of_another_gait_exits_2(capsys, tmp_path):
    path = tmp_path / "ws.csv"
    path.write_text(_good_csv(tmp_path))
    code, _, err = run(capsys, "solve", "--gait", "ds-ss", "--warm-start", str(path), "--out", str(tmp_path))
    assert code == 2 and "phase 'ds'" in err


def test_unwritable_out_exits_2(capsys, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code, _, err = run(capsys, "solve", "--out", str(blocker / "sub"))
    assert code == 2 and "--out" in err


def test_solve_writes_csv_and_json_and_passes_verification(default_solve):
    """At its defaults (40 intervals) a solve passes the default verification: exit 0.
    (8 to 24 intervals do not: local error 2.4e-2 to 2.2e-4 against 1e-4.)"""
    code, data, rows, out = default_solve
    assert code == exitcodes.OK
    assert data["success"] is True and data["ipopt_status"] == "Solve_Succeeded"
    assert data["verified"] is True and data["verification"]["passed"] is True
    assert data["verification"]["failures"] == []
    for k in ("local_error", "closed_loop_error", "contact_drift"):
        assert data["verification"][k] <= THRESHOLDS[k], k
    assert data["knee"] == "CK" and data["gait"] == "ss" and data["nodes"] == 40
    assert sum(data["cost_shares"].values()) == pytest.approx(1.0)
    assert data["params"]["m3"] == pytest.approx(47.46)
    assert len(rows["t"]) == 2 * 40 + 1  # Hermite-Simpson: nodes and midpoints


@pytest.fixture(scope="module")
def ck8(tmp_path_factory):
    """CK, ss, 0.75 m/s on 8 intervals: an optimum that fails the verification."""
    return solve_cli(tmp_path_factory.mktemp("ck8"), "g", "--intervals", "8", "--refine", "none")


def test_an_unverified_optimum_exits_3_and_says_so(capsys, tmp_path):
    code, out, err = run(capsys, "solve", "--intervals", "8", "--refine", "none", "--out", str(tmp_path),
                         "--name", "g")
    assert code == exitcodes.UNVERIFIED
    data = json.loads((tmp_path / "g.json").read_text())
    assert data["success"] is True and data["verified"] is False  # Ipopt's verdict kept apart
    assert data["verification"]["passed"] is False and data["verification"]["failures"]
    assert data["verification"]["local_error"] > THRESHOLDS["local_error"]
    assert "fails its verification" in err and "local_error" in err and "Traceback" not in err
    assert "verification FAILED" in out and (tmp_path / "g.csv").exists()


def test_thresholds_the_gait_cannot_meet_exit_3(capsys, tmp_path, monkeypatch, default_solve):
    """The default gait passes at the default thresholds (above); at a local-error threshold
    below its own figure the same solve exits 3 (unrefined: refinement would split the mesh to meet it)."""
    monkeypatch.setitem(THRESHOLDS, "local_error", default_solve[1]["verification"]["local_error"] / 10)
    code, out, err = run(capsys, "solve", "--refine", "none", "--out", str(tmp_path), "--name", "g")
    assert code == exitcodes.UNVERIFIED and "local_error" in err
    assert json.loads((tmp_path / "g.json").read_text())["verified"] is False


def test_nodes_is_a_deprecated_alias_of_intervals(capsys, tmp_path, ck8):
    code, out, err = run(capsys, "solve", "--nodes", "8", "--refine", "none", "--out", str(tmp_path), "--name", "g")
    assert code == exitcodes.UNVERIFIED  # as ck8: 8 intervals fail the verification
    notes = [line for line in err.splitlines() if "--nodes" in line]
    assert len(notes) == 1 and "deprecated" in notes[0] and "--intervals" in notes[0]
    data = json.loads((tmp_path / "g.json").read_text())
    assert data["nodes"] == 8 and data["cost"] == pytest.approx(ck8[1]["cost"], rel=1e-9)


def test_every_help_lists_the_exit_codes(capsys):
    helps = {}
    for argv in ([], ["solve"], ["verify"], ["compare"], ["sweep"], ["summary"]):
        with pytest.raises(SystemExit):
            main([*argv, "--help"])
        helps[tuple(argv)] = out = capsys.readouterr().out
        for line in ("| 0    | success", "| 1    | the solver did not reach an optimum", "| 2    | bad input",
                     "| 3    | a result was found but fails its verification", "worst code"):
            assert line in out, (argv, line)
    for argv in (("solve",), ("compare",), ("sweep",)):
        assert "--intervals" in helps[argv] and "--nodes" not in helps[argv]  # the alias is not advertised


def test_worst_exit_code_orders_a_failed_solve_above_a_failed_verification():
    assert exitcodes.worst([]) == 0 and exitcodes.worst([0, 0]) == 0
    assert exitcodes.worst([0, 3, 0]) == 3 and exitcodes.worst([3, 1, 0]) == 1 and exitcodes.worst([1, 3]) == 1
    assert exitcodes.solution_code(False, False) == 1 and exitcodes.solution_code(True, False) == 3
    assert exitcodes.solution_code(True, True) == 0


@pytest.mark.slow  # 3 starts that Ipopt cannot bring to an optimum: 4-5 s
def test_infeasible_request_fails_cleanly(capsys, tmp_path):
    (tmp_path / "fast.csv").write_text("earlier good result\n")
    code, _, err = run(capsys, "solve", "--speed", "20", "--intervals", "6", "--out", str(tmp_path),
                       "--name", "fast")
    assert code == exitcodes.SOLVE_FAILED and "solve failed" in err
    data = json.loads((tmp_path / "fast.json").read_text())
    assert data["success"] is False and data["ipopt_status"] != "Solve_Succeeded"
    assert data["verified"] is False and "verification" not in data
    assert (tmp_path / "fast.failed.csv").exists()
    assert (tmp_path / "fast.csv").read_text() == "earlier good result\n"


# ------------------------------------------------------------ paths of the command line
def _printed_params(text: str) -> dict[str, dict[str, float]]:
    """`biped summary`'s output: per knee, {name: value}."""
    out, knee = {}, None
    for line in text.splitlines():
        if line.startswith("BipedModel knee="):
            knee = line.split("=")[1].split(":")[0]
            out[knee] = {}
        elif " = " in line:
            k, v = line.strip().split(" = ")
            out[knee][k] = float(v.split()[0])
    return out


def test_summary_prints_every_parameter_of_both_knees(capsys):
    code, out, _ = run(capsys, "summary")
    assert code == 0
    got, default = _printed_params(out), RobotParams.default().as_dict()
    assert set(got) == {"CK", "RK"}
    for knee in got:
        assert {k: got[knee][k] for k in default} == pytest.approx(default, rel=1e-5)
        assert got[knee]["total mass"] == pytest.approx(70.0, rel=1e-3)


def test_summary_with_a_params_file(capsys, tmp_path):
    path = tmp_path / "p.toml"
    path.write_text("m3 = 60.0\nr1 = 0.05\n")
    code, out, _ = run(capsys, "summary", "--params", str(path), "--knee", "RK")
    assert code == 0
    got = _printed_params(out)
    assert set(got) == {"RK"}
    assert got["RK"]["m3"] == 60.0 and got["RK"]["r1"] == 0.05
    assert got["RK"]["m2"] == pytest.approx(RobotParams.default().m2, rel=1e-5)  # the rest: defaults
    assert got["RK"]["total mass"] == pytest.approx(70.0 - 47.46 + 60.0, rel=1e-3)


def test_a_params_file_changes_the_model_solved(tmp_path, ck8):
    path = tmp_path / "p.toml"
    path.write_text("m3 = 60.0\n")  # a heavier trunk
    code, data, _ = solve_cli(tmp_path, "heavy", "--params", str(path), "--intervals", "8", "--refine", "none")
    assert code == exitcodes.solution_code(data["success"], data["verified"]) and data["success"]
    assert data["params"]["m3"] == 60.0
    assert {k: v for k, v in data["params"].items() if k != "m3"} == \
        {k: v for k, v in ck8[1]["params"].items() if k != "m3"}
    assert data["cost"] > 1.1 * ck8[1]["cost"]  # more weight to carry: more torque


@pytest.fixture
def phase_bounds(monkeypatch):
    """The box bounds of every phase the builder makes, as the solver gets them."""
    from gaits.builder import GaitBuilder
    seen, original = [], GaitBuilder.phase

    def spy(self, spec, *mesh):
        phase, terms = original(self, spec, *mesh)
        seen.append(dict(phase.bounds))
        return phase, terms
    monkeypatch.setattr(GaitBuilder, "phase", spy)
    return seen


def test_torque_bound_none_removes_the_bound(tmp_path, phase_bounds):
    code, free, rows_free = solve_cli(tmp_path, "free", "--torque-bound", "none", "--intervals", "8",
                                      "--refine", "none")
    assert free["success"] and phase_bounds and all("u" not in b for b in phase_bounds)
    peak = np.abs(torques(rows_free)).max()
    bound = round(0.8 * peak, 6)  # a bound that the unbounded optimum violates
    phase_bounds.clear()
    code, tight, rows_tight = solve_cli(tmp_path, "tight", "--torque-bound", str(bound), "--intervals", "8",
                                        "--refine", "none")
    assert tight["success"] and phase_bounds and all(b["u"] == (-bound, bound) for b in phase_bounds)
    assert np.abs(torques(rows_tight)).max() == pytest.approx(bound, rel=1e-6)  # active
    assert peak > bound and tight["cost"] > free["cost"]


def test_rk_joint_torque_cost_is_recomputed_from_the_csv(tmp_path):
    """The JSON cost of the joint-torque criterion equals (1/d)∫Σ wi·Γi² dt computed here from
    the CSV rows, with w_knee = (dφ/dθ)² measured on the RK model's B (= (r1/(r1+r2))²),
    and the RK model is the one solved: its stance ankle stays at (0, hp) in every row."""
    code, data, rows = solve_cli(tmp_path, "rk", "--knee", "RK", "--cost", "joint-torque", "--intervals", "8",
                                 "--refine", "none")
    assert data["success"] and data["knee"] == "RK" and data["cost_criterion"] == "joint-torque"
    assert code == exitcodes.solution_code(True, data["verified"])
    rk = BipedModel("RK")
    ratio = knee_transmission(rk)
    p = rk.params
    assert ratio == pytest.approx(p.r1 / (p.r1 + p.r2), rel=1e-12)  # the geometry, by virtual work
    w = np.ones(6)
    w[[1, 4]] = ratio**2
    G = torques(rows)
    per_joint = [step_integral(rows, w[j] * G[:, j] ** 2, "hermite-simpson") / data["step"] for j in range(6)]
    assert data["cost"] == pytest.approx(sum(per_joint), rel=1e-6)
    assert list(data["cost_shares"].values()) == pytest.approx(np.array(per_joint) / sum(per_joint), abs=1e-6)
    wrong = w.copy()
    wrong[[1, 4]] = (p.r2 / (p.r1 + p.r2)) ** 2  # a weight below 1 that is not the transmission's
    assert sum(step_integral(rows, wrong[j] * G[:, j] ** 2, "hermite-simpson") for j in range(6)) / data["step"] \
        < 0.9 * data["cost"]
    X, _ = states(rows)
    ankle = np.array([np.array(rk.contact_point("L", "flat")(x)).ravel() for x in X])
    assert np.abs(ankle - [0.0, p.hp]).max() < 1e-9
    ck_ankle = np.array([np.array(BipedModel("CK").contact_point("L", "flat")(x)).ravel() for x in X])
    assert np.abs(ck_ankle - [0.0, p.hp]).max() > 1e-4  # not CK's geometry (measured 4.8e-4; knees bend < 15°)


def test_trapezoidal_end_to_end(capsys, tmp_path):
    """Rows only at the nodes, the cost is the trapezoidal quadrature of the CSV's torques, and
    the verification (which trapezoidal states fail at this mesh) gives the exit code."""
    code, data, rows = solve_cli(tmp_path, "tr", "--method", "trapezoidal", "--intervals", "10",
                                 "--refine", "none")
    assert data["success"] and data["method"] == "trapezoidal"
    assert len(rows["t"]) == 10 + 1
    G = torques(rows)
    assert data["cost"] == pytest.approx(step_integral(rows, (G**2).sum(axis=1), "trapezoidal") / data["step"],
                                         rel=1e-6)
    assert data["verified"] is False and code == exitcodes.UNVERIFIED  # local error 7.7e-2
    capsys.readouterr()
    assert main(["verify", str(tmp_path / "tr.csv")]) == exitcodes.UNVERIFIED


@pytest.mark.slow
def test_energy_cost_is_the_absolute_work_of_the_csv(tmp_path):
    """The JSON cost of the energy criterion equals Σ∫(|Γi·φ̇i| + ρ·Γi²)dt/(M·g·d) from the CSV
    rows, with φ̇ = Bᵀ·Ẋ from the model (takes 2-5 s: 3 starts of a 3x wider NLP)."""
    from gaits.builder import ENERGY_REGULARIZATION as rho
    code, data, rows = solve_cli(tmp_path, "en", "--cost", "energy", "--intervals", "8", "--refine", "none")
    assert data["success"] and data["cost_criterion"] == "energy"
    assert code == exitcodes.solution_code(True, data["verified"])
    m = BipedModel("CK")
    X, dX = states(rows)
    G = torques(rows)
    power = np.array([G[k] * (np.array(m.B(X[k])).T @ dX[k]) for k in range(len(X))])
    weight = float(m.params.total_mass) * m.params.g
    integrand = (np.abs(power) + rho * G**2).sum(axis=1)
    assert data["cost"] == pytest.approx(step_integral(rows, integrand, "hermite-simpson") / (weight * data["step"]),
                                         rel=1e-4)


@pytest.mark.slow
def test_ds_ss_from_the_command_line(tmp_path):
    """Double support then single support (takes 3-12 s: the straight start needs 600+ iterations)."""
    code, data, rows = solve_cli(tmp_path, "ds", "--gait", "ds-ss", "--intervals", "10", "--refine", "none")
    assert data["success"] and data["gait"] == "ds-ss"
    assert code == exitcodes.solution_code(True, data["verified"])
    assert [p["name"] for p in data["phases"]] == ["ds", "ss"]
    period = data["step"] / data["speed"]
    assert sum(p["duration"] for p in data["phases"]) == pytest.approx(period, rel=1e-9)
    assert 0.05 * period - 1e-9 <= data["phases"][0]["duration"] <= 0.4 * period + 1e-9
    ds = rows["phase"] == "ds"
    assert ds.any() and set(rows["contact_R"][ds]) == {"flat"} and set(rows["contact_R"][~ds]) == {"none"}
    assert np.all(rows["FRz"][ds] >= -1e-6) and np.all(rows["FRz"][~ds] == 0)
    assert len(data["impacts"]) == 1 and data["impacts"][0]["other"] == "flat"


@pytest.mark.parametrize("argv, option", [(["solve", "--speed=--"], "--speed"),
                                          (["replay", "g.csv", "--push=--"], "--push"),
                                          (["replay", "g.csv", "--mu=--"], "--mu")])
def test_an_option_given_a_bare_double_dash_is_bad_input(argv, option, capsys):
    """``--option=--``: argparse drops the value before its type sees it; the command line
    refuses it in one line naming the option, instead of failing later with a traceback."""
    assert main(argv) == exitcodes.BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"biped: error: {option}:") and "\n" not in err
