"""biped compare / sweep on a small mesh and two speeds: rows, failures, workers, figures, Dask."""
from __future__ import annotations

import contextlib
import csv
import io
import json
import re

import numpy as np
import pytest
from conftest import knee_transmission, require, step_integral, torques

import biped.batch.executor
import biped.figures.comparison
from biped.batch.compare import comparison_series
from biped.batch.executor import run_all, run_series
from biped.batch.series import Series
from biped.cli import exitcodes, main
from gaits.results import read_trajectory
from models import BipedModel, RobotParams

SPEEDS = [0.6, 0.9]
NODES = 8  # mesh intervals: every row reaches an optimum that fails the verification (exit 3)
FIGURE_SPEED = 0.6  # not the default, 0.8, whose nearest solved speed is 0.9
VOLATILE = ("solve_time",)


def stable(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k not in VOLATILE} for r in rows]


@pytest.fixture(scope="module")
def compared(tmp_path_factory) -> dict:
    """`biped compare` in-process with one worker: its folder, rows (as run_all returned them),
    exit code, stdout and stderr, and the speeds of the trajectories drawn step by step."""
    out = tmp_path_factory.mktemp("compare")
    got = {"out": out, "drawn": []}
    run_all_, chrono = biped.batch.executor.run_all, biped.figures.comparison.chronophotography

    def spy_run_all(*args, **kw):
        got["rows"] = run_all_(*args, **kw)
        return got["rows"]

    def spy_chrono(model, data, *args, **kw):
        got["drawn"].append((model.knee, data["speed"]))
        return chrono(model, data, *args, **kw)
    stdout, stderr = io.StringIO(), io.StringIO()
    with pytest.MonkeyPatch.context() as mp, contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        mp.setattr(biped.batch.executor, "run_all", spy_run_all)
        mp.setattr(biped.figures.comparison, "chronophotography", spy_chrono)
        got["code"] = main(["compare", "--speeds", ",".join(map(str, SPEEDS)), "--intervals", str(NODES),
                            "--refine", "none", "--workers", "1", "--figure-speed", str(FIGURE_SPEED), "--out", str(out)])
    got["stdout"], got["stderr"] = stdout.getvalue(), stderr.getvalue()
    return got


def test_compare_exits_with_the_worst_code_and_names_each_row(compared):
    rows = compared["rows"]
    assert all(r["success"] and r["verified"] is False for r in rows)
    assert compared["code"] == exitcodes.UNVERIFIED
    flagged = [line for line in compared["stderr"].splitlines() if "NOT VERIFIED" in line]
    assert len(flagged) == len(rows) == 6
    assert any(line.startswith("  NOT VERIFIED RK joint-torque v=0.9: local error") for line in flagged)
    assert "6 solves: 0 verified, 6 not verified, 0 failed" in compared["stdout"]
    for r in rows:  # each trajectory's JSON carries its own verdict, as biped solve's does
        data = json.loads((compared["out"] / r["csv"].replace(".csv", ".json")).read_text())
        assert data["verified"] is False and data["verification"]["failures"]
        # the command that asked for the row, not the process's (pytest's here, a worker's in a pool)
        assert data["provenance"]["command"][:3] == ["biped", "compare", "--speeds"]


def test_compare_progress_counts_solves(compared):
    ticks = re.findall(r"solves:\s*\d+%\|[^|]*\|\s*(\d+)/(\d+)", compared["stderr"])
    assert ticks and {total for _, total in ticks} == {"6"}
    assert ticks[-1] == ("6", "6") and len({done for done, _ in ticks}) >= 2  # 6 solves, not 2 series


def test_a_row_per_knee_criterion_and_speed(compared):
    rows = compared["rows"]
    keys = {(r["knee"], r["criterion"], r["speed"]) for r in rows}
    assert keys == {(k, c, v) for k, c in (("CK", "torque"), ("RK", "torque"), ("RK", "joint-torque"))
                    for v in SPEEDS}
    assert all(r["success"] for r in rows)
    assert {r["start"] for r in rows} <= {"kinematic", "neighbour below", "neighbour above"}


class _FakeSolver:
    """Stands in for GaitSolver: the cost of a solve is given per (speed, start), where the
    start is 'kinematic' or the speed whose optimum warm-started it."""

    def __init__(self, table: dict, fails: set) -> None:
        self.table, self.fails, self.calls = table, fails, []

    def solve(self, v, step, guess, criterion):
        from types import SimpleNamespace
        start = "kinematic" if guess is None else guess.speed
        self.calls.append((v, start))
        cost = self.table.get((v, start), 1000.0)
        res = SimpleNamespace(cost=cost, as_guess=lambda v=v: SimpleNamespace(speed=v))
        return SimpleNamespace(success=(v, start) not in self.fails, result=res, speed=v,
                               coarse_optima=[])

    def solve_near(self, v, step, guess, criterion, known):  # no coarse mesh: solved as given
        return self.solve(v, step, guess, criterion)


def test_continuation_keeps_the_cheapest_optimum_and_names_its_start():
    from biped.batch.compare import continuation
    speeds = (0.5, 0.6, 0.7, 0.8)
    table = {(0.5, "kinematic"): 10.0, (0.6, "kinematic"): 30.0, (0.6, 0.5): 20.0,
             (0.7, "kinematic"): 50.0, (0.7, 0.5): 45.0, (0.8, "kinematic"): 5.0,
             (0.7, 0.8): 40.0, (0.6, 0.7): 25.0}
    fake = _FakeSolver(table, fails={(0.7, "kinematic"), (0.7, 0.6)})
    best = continuation(lambda v: fake, speeds, 0.5, "torque")
    assert [(start, sol.result.cost) for start, sol in best] == [
        ("kinematic", 10.0), ("neighbour below", 20.0), ("neighbour above", 40.0), ("kinematic", 5.0)]
    # 0.7: its cold solve and the start from 0.6 fail -> kept as failed until 0.8 warm-starts it;
    # 0.8 is warm-started from 0.6, the nearest optimum below, as 0.7 had none
    assert (0.8, 0.6) in fake.calls and (0.7, 0.8) in fake.calls
    # a failed warm start never replaces a solution, and 0.6's own optimum from 0.7 (25) loses
    assert best[1][1].result.cost == 20.0


def test_rk_costs_are_their_criteria_of_the_written_torques(compared):
    """Each RK row's cost is its criterion recomputed from its trajectory CSV: motor torque
    (1/d)∫ΣΓi² dt, or joint torque with the knee terms times (dφ/dθ)² = (r1/(r1+r2))², the
    transmission measured on the model's B (the knee motor needs (r1+r2)/r1 times the torque
    about the knee's rotation); the row's knee share follows.  A knee weight of
    (r2/(r1+r2))², also below 1, would miss the cost by far."""
    p = RobotParams.default()
    ratio = knee_transmission(BipedModel("RK", p))
    for r in (r for r in compared["rows"] if r["knee"] == "RK"):
        rows = read_trajectory(compared["out"] / r["csv"])
        G = torques(rows)
        I = np.array([step_integral(rows, G[:, j] ** 2, "hermite-simpson") for j in range(6)]) / r["step"]
        w = np.ones(6)
        if r["criterion"] == "joint-torque":
            w[[1, 4]] = ratio**2
        assert r["cost"] == pytest.approx(w @ I, rel=1e-6), (r["criterion"], r["speed"])
        assert r["share_knee_L"] == pytest.approx(w[1] * I[1] / r["cost"], abs=1e-6)
        if r["criterion"] == "joint-torque":
            wrong = np.where(w < 1, (p.r2 / (p.r1 + p.r2)) ** 2, 1.0)
            assert wrong @ I < 0.95 * r["cost"]


@pytest.mark.slow  # 3 s
def test_results_do_not_depend_on_workers(compared, tmp_path, capsys):
    rows1 = compared["rows"]
    series = comparison_series("ss", SPEEDS, 0.5, RobotParams.default(), NODES, tmp_path, refine="none")
    rows2 = run_all(series, workers=2)
    assert stable(rows1) == stable(rows2)
    assert re.search(r"solves: 100%\|[^|]*\| 6/6", capsys.readouterr().err)  # ticks from the processes


@pytest.mark.slow  # 5 s
def test_dask_local_cluster_gives_the_same_rows(compared, tmp_path):
    distributed = require("distributed")
    rows1 = compared["rows"]
    series = comparison_series("ss", SPEEDS, 0.5, RobotParams.default(), NODES, tmp_path, refine="none")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        rows = run_all(series, dask=cluster.scheduler_address, progress=False)
    assert stable(rows) == stable(rows1)


@pytest.mark.slow  # waits for the 10 s connection timeout
def test_unreachable_dask_scheduler_exits_2(capsys, tmp_path, monkeypatch):
    require("distributed")
    import biped.batch.executor as executor
    monkeypatch.setattr(executor, "DASK_CONNECT_TIMEOUT", 1.0)  # distributed retries a refused port until then
    code = main(["compare", "--speeds", "0.6", "--intervals", "8", "--dask", "tcp://127.0.0.1:1",
                 "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2 and "--dask" in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1  # no progress bar before the error


def test_a_missing_optional_dependency_fails_under_ci(monkeypatch):
    import sys
    monkeypatch.setitem(sys.modules, "distributed", None)  # import fails
    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match="CI is set but distributed cannot be imported"):
        require("distributed")
    monkeypatch.delenv("CI")
    with pytest.raises(pytest.skip.Exception):
        require("distributed")


@pytest.mark.slow  # the 20 m/s solves fail after many iterations: 15 s
def test_failure_is_reported_not_dropped(tmp_path):
    s = Series(knee="CK", criteria=("torque",), gait="ss", speeds=(0.6, 20.0), step=0.5,
               params=RobotParams.default().as_dict(), intervals=NODES, out=str(tmp_path))
    rows = run_series(s)
    assert [r["speed"] for r in rows] == [0.6, 20.0]
    assert rows[0]["success"] and not rows[1]["success"]
    assert rows[1]["start"] == "kinematic" and rows[1]["status"] != "Solve_Succeeded"
    assert rows[1]["csv"].endswith(".failed.csv")


def test_figures_are_written_and_not_empty(compared):
    out = compared["out"]
    names = ("cost_vs_speed.png", "swing_heights.png", "torques.png", "joint_angles.png",
             "ground_reaction.png", "chronophotography_CK.png", "chronophotography_RK.png",
             "walking_CK.gif", "walking_RK.gif")
    for name in names:
        assert (out / name).stat().st_size > 10_000, name
    assert f"{len(names)} figures" in compared["stdout"]


def test_figure_speed_picks_the_step_drawn(compared):
    assert compared["drawn"] == [("CK", FIGURE_SPEED), ("RK", FIGURE_SPEED)]


def test_a_failed_solve_in_compare_exits_1(tmp_path, capsys, monkeypatch):
    """Solves that cannot reach an optimum (Ipopt stopped after 2 iterations) are rows that
    failed: exit 1, each named on stderr, and the figures are still drawn."""
    from gaits.solve import GaitSolver
    monkeypatch.setattr(biped.batch.executor, "GaitSolver",
                        lambda *a, **kw: GaitSolver(*a, ipopt={"ipopt.max_iter": 2}, **kw))
    code = main(["compare", "--speeds", "0.6", "--intervals", str(NODES), "--workers", "1", "--out", str(tmp_path)])
    out, err = capsys.readouterr()
    assert code == exitcodes.SOLVE_FAILED
    assert "3 solves: 0 verified, 0 not verified, 3 failed" in out
    assert len(re.findall(r"FAILED \(no optimum\) (CK torque|RK torque|RK joint-torque) v=0.6: Ipopt returned "
                          r"Maximum_Iterations_Exceeded", err)) == 3
    assert (tmp_path / "cost_vs_speed.png").exists()


def _row(knee, success, verified, **kw):
    return dict(knee=knee, criterion="torque", speed=0.6, param=kw.get("param", ""), value=kw.get("value"),
                success=success, verified=verified if success else "", status="Solve_Succeeded" if success
                else "Infeasible_Problem_Detected", local_error=2e-3, closed_loop_error=1e-2, csv=f"t/{knee}.csv")


@pytest.mark.parametrize("verdicts,code", [
    ([(True, True), (True, True)], exitcodes.OK),
    ([(True, True), (True, False)], exitcodes.UNVERIFIED),
    ([(True, False), (False, False), (True, True)], exitcodes.SOLVE_FAILED),
    ([(False, False), (True, False)], exitcodes.SOLVE_FAILED),
])
def test_compare_and_sweep_exit_with_the_worst_row(tmp_path, capsys, monkeypatch, verdicts, code):
    monkeypatch.setattr(biped.figures.comparison, "comparison_figures", lambda *a, **kw: [])
    monkeypatch.setattr(biped.figures.comparison, "param_sweep", lambda *a, **kw: None)
    for argv, extra in ((["compare", "--speeds", "0.6"], {}),
                        (["sweep", "--param", "m3", "--values", "50", "--knee", "CK"], {"param": "m3", "value": 50.0})):
        fake = [_row(f"K{i}", s, v, **extra) for i, (s, v) in enumerate(verdicts)]
        monkeypatch.setattr(biped.batch.executor, "run_all", lambda *a, fake=fake, **kw: fake)
        assert main(argv + ["--out", str(tmp_path)]) == code, argv
        err = capsys.readouterr().err
        assert err.count("FAILED (no optimum)") == sum(not s for s, _ in verdicts)
        assert err.count("NOT VERIFIED") == sum(s and not v for s, v in verdicts)


def test_summary_csv_columns(compared):
    out, rows = compared["out"], compared["rows"]
    with open(out / "summary.csv", newline="") as fh:
        got = list(csv.DictReader(fh))
    assert len(got) == len(rows)
    for col in ("knee", "gait", "speed", "step", "status", "cost", "share_knee_L", "peak_hip_L",
                "work", "iterations", "solve_time", "verified", "local_error"):
        assert col in got[0]
    assert all(r["verified"] in ("True", "False") for r in got)
    assert all(float(r["local_error"]) > 0 for r in got)


@pytest.mark.parametrize("argv,needle", [
    (["compare", "--speeds", "1:0.5:0.1"], "--speeds"),
    (["compare", "--speeds", "0,0.5"], "--speeds"),
    (["compare", "--workers", "0"], "--workers"),
    (["sweep", "--param", "mass", "--values", "1,2"], "--param"),
    (["sweep", "--param", "r1", "--values", "0.5"], "r1"),
])
def test_bad_sweep_input_exits_2(capsys, tmp_path, argv, needle):
    code = main(argv + ["--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2 and needle in err and "Traceback" not in err


def test_sweep_writes_rows_and_figure(tmp_path, capsys):
    code = main(["sweep", "--param", "m3", "--values", "40,50", "--knee", "CK", "--intervals", str(NODES),
                 "--refine", "none", "--workers", "1", "--out", str(tmp_path)])
    assert code == exitcodes.UNVERIFIED  # 8 intervals: optima that fail the verification
    err = capsys.readouterr().err
    assert "NOT VERIFIED CK torque v=0.75 m3=40" in err and "NOT VERIFIED CK torque v=0.75 m3=50" in err
    with open(tmp_path / "summary.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [(r["param"], float(r["value"])) for r in rows] == [("m3", 40.0), ("m3", 50.0)]
    assert float(rows[1]["cost"]) > float(rows[0]["cost"])  # a heavier trunk costs more torque
    assert (tmp_path / "sweep_m3.png").stat().st_size > 10_000


def test_a_frozen_solution_thaws_to_the_same_solution():
    """What crosses between processes is the whole solution but what the receiver rebuilds:
    a field added to GaitSolution and forgotten in Frozen fails here, not in a pool."""
    import dataclasses

    from biped.batch.executor import Frozen
    from gaits import GAITS, GaitSolution, GaitSolver
    rebuilt = {"model", "gait", "builder"}
    assert {f.name for f in dataclasses.fields(Frozen)} | rebuilt == {f.name for f in dataclasses.fields(GaitSolution)}
    solver = GaitSolver(BipedModel("CK", RobotParams.default()), GAITS["ss"], intervals=8)
    sol = solver.solve(0.75, 0.5)
    back = Frozen.of(sol).thaw(solver)
    for f in dataclasses.fields(GaitSolution):
        assert getattr(back, f.name) == getattr(sol, f.name) or getattr(back, f.name) is getattr(sol, f.name), f.name
    back.attempts.append({})
    assert len(sol.attempts) == len(back.attempts) - 1  # the thawed lists are the receiver's own
