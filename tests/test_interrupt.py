"""An interrupted or killed solve leaves the previous result of the same name intact."""
from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from biped.cli import exitcodes
from biped.cli import main


@pytest.mark.slow  # waits 3 s inside a solve
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL])
def test_killed_solve_keeps_previous_files(tmp_path, capsys, sig):
    # 8 intervals reach an optimum that fails the verification (exit 3); only the files matter here
    assert main(["solve", "--intervals", "8", "--refine", "none", "--out", str(tmp_path),
                 "--name", "g"]) == exitcodes.UNVERIFIED
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    proc = subprocess.Popen([sys.executable, "-m", "biped", "solve", "--intervals", "150", "--refine",
                             "--out", str(tmp_path), "--name", "g"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, preexec_fn=_as_typed_at_a_terminal)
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


# ------------------------------------------------------ a kill in the middle of a write
#: Runs ``biped`` with the atomic writer of biped_fileio slowed down: each file's first KiB is
#: written and flushed, a marker goes to stdout, and the write then blocks, so the parent
#: kills the process while the temporary file of NAME.csv is half written.
SLOW_WRITER = r'''
import os, sys, time
import biped_fileio.atomic as io

class SlowFile:
    def __init__(self, fh):
        self._fh = fh
    def write(self, text):
        self._fh.write(text[:1024])
        self._fh.flush()
        print("@@mid-write@@", flush=True)
        time.sleep(600)
        return self._fh.write(text[1024:])
    def __enter__(self):
        return self
    def __exit__(self, *exc):
        return self._fh.__exit__(*exc)
    def __getattr__(self, name):
        return getattr(self._fh, name)

class SlowOs:
    def __getattr__(self, name):
        return getattr(os, name)
    @staticmethod
    def fdopen(*args, **kw):
        return SlowFile(os.fdopen(*args, **kw))

io.os = SlowOs()
from biped.cli import main
sys.exit(main(sys.argv[1:]))
'''
ROOT = Path(__file__).resolve().parents[1]


def _as_typed_at_a_terminal() -> None:
    """A child's SIGINT as a user's Ctrl-C finds it: the default disposition, whatever the
    test runner inherited (a background job of a non-interactive shell ignores SIGINT, and
    Python then keeps ignoring it)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _kill_mid_write(folder: Path, sig: int) -> tuple[dict, dict, list]:
    """Write g.csv/g.json, then re-solve another speed into the same name and kill that
    process with ``sig`` while it writes g.csv; (files before, files after, names seen
    while the write was blocked)."""
    # 8 intervals fail the verification (exit 3); only the files matter here
    assert main(["solve", "--intervals", "8", "--refine", "none", "--out", str(folder),
                 "--name", "g"]) == exitcodes.UNVERIFIED
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    proc = subprocess.Popen([sys.executable, "-c", SLOW_WRITER, "solve", "--intervals", "8", "--speed", "0.8",
                             "--refine", "none", "--out", str(folder), "--name", "g"],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            preexec_fn=_as_typed_at_a_terminal)
    try:
        for line in proc.stdout:  # blocks until the writer is midway, or the process ends
            if line.strip() == b"@@mid-write@@":
                break
        else:
            pytest.fail(f"the write never started: {proc.stderr.read().decode()[-2000:]}")
        during = sorted(p.name for p in folder.iterdir())
        proc.send_signal(sig)
        proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode != 0
    return before, {p.name: p.read_bytes() for p in folder.iterdir()}, during


@pytest.fixture(scope="module", params=[signal.SIGINT, signal.SIGKILL], ids=["SIGINT", "SIGKILL"])
def killed_write(request, tmp_path_factory):
    folder = tmp_path_factory.mktemp(f"kill_{request.param.name}")
    return request.param, *_kill_mid_write(folder, request.param)


def test_write_killed_midway_keeps_previous_files(killed_write):
    """g.csv and g.json are byte-identical to the previous run's: the half-written data was
    in a temporary file beside them (seen while the write was blocked), never in g.csv."""
    _, before, after, during = killed_write
    assert any(n.startswith(".g.csv.") and n.endswith(".tmp") for n in during), during
    assert {n: b for n, b in after.items() if not n.endswith(".tmp")} == before


def test_write_killed_midway_leaves_no_temporary(killed_write):
    """SIGINT: the writer removes its temporary file (KeyboardInterrupt).  SIGKILL cannot be
    caught, and mkstemp + os.replace leaves the half-written .g.csv.*.tmp behind."""
    sig, before, after, _ = killed_write
    if sig == signal.SIGKILL and set(after) != set(before):
        pytest.xfail(f"known limitation: a SIGKILL mid-write leaves {sorted(set(after) - set(before))}")
    assert set(after) == set(before)


# ------------------------------------------------------ Ctrl-C around Ipopt
def _sigint_inside_interruptible() -> None:
    from ocp.ipopt import interruptible
    import os
    with interruptible():
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.05)  # the handler runs between bytecodes; inside Ipopt it would be recorded


def test_sigint_inside_ipopt_reaches_the_caller():
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            _sigint_inside_interruptible()
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        signal.signal(signal.SIGINT, previous)


def test_an_ignored_sigint_stays_ignored():
    """A background job of a non-interactive shell inherits SIGINT ignored; a solve must not
    turn it back on (it would stop on a Ctrl-C meant for the foreground job)."""
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        _sigint_inside_interruptible()  # no KeyboardInterrupt
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, previous)
