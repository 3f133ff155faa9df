"""biped compare / sweep on a small mesh and two speeds: rows, failures, workers, figures, Dask."""
from __future__ import annotations

import csv
from pathlib import Path

import pytest

from biped.cli import main
from biped.compare import Series, comparison_series, run_all, run_series, summary_csv
from biped.plots import comparison_figures
from models import RobotParams

SPEEDS = [0.6, 0.9]
NODES = 8
VOLATILE = ("solve_time",)


def stable(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k not in VOLATILE} for r in rows]


@pytest.fixture(scope="module")
def compared(tmp_path_factory) -> tuple[Path, list[dict]]:
    out = tmp_path_factory.mktemp("compare")
    series = comparison_series("ss", SPEEDS, 0.5, RobotParams.default(), NODES, out)
    rows = run_all(series, workers=1, progress=False)
    (out / "summary.csv").write_text(summary_csv(rows))
    return out, rows


def test_a_row_per_knee_criterion_and_speed(compared):
    _, rows = compared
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
        return SimpleNamespace(success=(v, start) not in self.fails, result=res, speed=v)


def test_continuation_keeps_the_cheapest_optimum_and_names_its_start():
    from biped.compare import continuation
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


def test_rk_transmission_costs_motor_torque(compared):
    """RK motor torque: the knee motor needs (r1+r2)/r1 times the joint torque, so the
    motor-torque cost of RK is above its own joint-torque cost at every speed."""
    _, rows = compared
    by = {(r["criterion"], r["speed"]): r["cost"] for r in rows if r["knee"] == "RK"}
    for v in SPEEDS:
        assert by["torque", v] > by["joint-torque", v]


def test_results_do_not_depend_on_workers(compared, tmp_path):
    _, rows1 = compared
    series = comparison_series("ss", SPEEDS, 0.5, RobotParams.default(), NODES, tmp_path)
    rows2 = run_all(series, workers=2, progress=False)
    assert stable(rows1) == stable(rows2)


def test_dask_local_cluster_gives_the_same_rows(compared, tmp_path):
    distributed = pytest.importorskip("distributed")
    _, rows1 = compared
    series = comparison_series("ss", SPEEDS, 0.5, RobotParams.default(), NODES, tmp_path)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        rows = run_all(series, dask=cluster.scheduler_address, progress=False)
    assert stable(rows) == stable(rows1)


def test_unreachable_dask_scheduler_exits_2(capsys, tmp_path):
    pytest.importorskip("distributed")
    code = main(["compare", "--speeds", "0.6", "--nodes", "8", "--dask", "tcp://127.0.0.1:1",
                 "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2 and "--dask" in err and "Traceback" not in err


def test_failure_is_reported_not_dropped(tmp_path):
    s = Series("CK", ("torque",), "ss", (0.6, 20.0), 0.5, RobotParams.default().as_dict(), NODES, str(tmp_path))
    rows = run_series(s)
    assert [r["speed"] for r in rows] == [0.6, 20.0]
    assert rows[0]["success"] and not rows[1]["success"]
    assert rows[1]["start"] == "kinematic" and rows[1]["status"] != "Solve_Succeeded"
    assert rows[1]["csv"].endswith(".failed.csv")


def test_figures_are_written_and_not_empty(compared):
    out, _ = compared
    figs = comparison_figures(out, RobotParams.default(), 0.6, 0.5)
    names = {f.name for f in figs}
    assert {"cost_vs_speed.png", "torques.png", "joint_angles.png", "ground_reaction.png",
            "chronophotography_CK.png", "chronophotography_RK.png", "walking_CK.gif"} <= names
    for f in figs:
        assert f.stat().st_size > 10_000, f


def test_summary_csv_columns(compared):
    out, rows = compared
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
    code = main(["sweep", "--param", "m3", "--values", "40,50", "--knee", "CK", "--nodes", str(NODES),
                 "--workers", "1", "--out", str(tmp_path)])
    assert code == 0
    with open(tmp_path / "summary.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [(r["param"], float(r["value"])) for r in rows] == [("m3", 40.0), ("m3", 50.0)]
    assert float(rows[1]["cost"]) > float(rows[0]["cost"])  # a heavier trunk costs more torque
    assert (tmp_path / "sweep_m3.png").stat().st_size > 10_000
