"""The command line: exit codes, one-line messages, outputs, and failures reported as such."""
from __future__ import annotations

import json

import pytest

from biped.cli import main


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
    (["solve", "--nodes", "2"], "--nodes"),
    (["solve", "--nodes", "100000"], "--nodes"),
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
    from biped.io import COLUMNS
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


def test_solve_writes_csv_and_json(capsys, tmp_path):
    code, out, _ = run(capsys, "solve", "--nodes", "8", "--out", str(tmp_path), "--name", "g")
    assert code == 0
    data = json.loads((tmp_path / "g.json").read_text())
    assert data["success"] is True and data["ipopt_status"] == "Solve_Succeeded"
    assert data["knee"] == "CK" and data["gait"] == "ss" and data["nodes"] == 8
    assert sum(data["cost_shares"].values()) == pytest.approx(1.0)
    assert data["params"]["m3"] == pytest.approx(47.46)
    assert (tmp_path / "g.csv").stat().st_size > 0 and "cost" in out


def test_infeasible_request_fails_cleanly(capsys, tmp_path):
    (tmp_path / "fast.csv").write_text("earlier good result\n")
    code, _, err = run(capsys, "solve", "--speed", "20", "--nodes", "6", "--out", str(tmp_path), "--name", "fast")
    assert code == 1 and "solve failed" in err
    data = json.loads((tmp_path / "fast.json").read_text())
    assert data["success"] is False and data["ipopt_status"] != "Solve_Succeeded"
    assert (tmp_path / "fast.failed.csv").exists()
    assert (tmp_path / "fast.csv").read_text() == "earlier good result\n"
