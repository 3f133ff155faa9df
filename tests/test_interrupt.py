"""An interrupted or killed solve leaves the previous result of the same name intact."""
from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest

from biped import exitcodes
from biped.cli import main


@pytest.mark.slow  # waits 3 s inside a solve
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL])
def test_killed_solve_keeps_previous_files(tmp_path, capsys, sig):
    # 8 intervals reach an optimum that fails the verification (exit 3); only the files matter here
    assert main(["solve", "--intervals", "8", "--out", str(tmp_path), "--name", "g"]) == exitcodes.UNVERIFIED
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    proc = subprocess.Popen([sys.executable, "-m", "biped", "solve", "--intervals", "150", "--refine",
                             "--out", str(tmp_path), "--name", "g"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    time.sleep(3.0)  # well inside the solve: 150 then 300 intervals take far longer
    assert proc.poll() is None, "the solve finished before it could be interrupted"
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode != 0
    if sig == signal.SIGINT:
        assert proc.returncode == 130 and b"interrupted" in err and b"Traceback" not in err
    after = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    assert after == before  # same files, same bytes, no temporary left behind


def test_refine_prints_table_and_keeps_finest(tmp_path, capsys):
    import json
    # the finest mesh, 20 intervals, reaches an optimum that fails the verification: exit 3
    assert main(["solve", "--intervals", "10", "--refine", "--refine-tol", "0.2", "--out", str(tmp_path),
                 "--name", "r"]) == exitcodes.UNVERIFIED
    out = capsys.readouterr().out
    assert "intervals" in out and "change" in out
    data = json.loads((tmp_path / "r.json").read_text())
    assert data["nodes"] == 20 and data["success"]  # 10 -> 20 moves the cost by < 20 %
    assert data["verified"] is False and data["verification"]["local_error"] > 1e-4
