"""The disk cache's size cap (ocp/diskcache.py): least-recently-used eviction of whole
entries, the cache under its cap, eviction safe while other processes read and write, and
``biped cache info|clear``."""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

import ocp.assembly as A
import ocp.diskcache as K
from test_cache import _block, disk  # noqa: F401 -- the fixture: a fresh disk cache in tmp_path

ROOT = Path(__file__).resolve().parents[1]


def _fake(folder: Path, digest: str, sizes: dict[str, int], age: float) -> None:
    """An entry ``digest`` whose files have ``sizes`` [bytes] and were last touched ``age`` s ago."""
    for suffix, size in sizes.items():
        path = folder / f"{digest}{suffix}"
        path.write_bytes(b"x" * size)
        os.utime(path, (time.time() - age, time.time() - age))


def _total(folder: Path) -> int:
    """The size of every file under ``folder`` [bytes], counted by walking it (not by K.usage)."""
    return sum(p.stat().st_size for p in folder.rglob("*") if p.is_file())


@pytest.mark.parametrize("text, size", [("500M", 500 * 10**6), ("2G", 2 * 10**9), ("750k", 750_000),
                                        ("1.5GB", 1_500_000_000), ("1234", 1234), (" none ", None),
                                        ("off", None), ("0", 0)])
def test_sizes_are_read_in_decimal_units(text, size):
    assert K.parse_size(text) == size


@pytest.mark.parametrize("text", ["", "12x", "-5M", "nan", "M", "inf"])
def test_a_size_that_means_nothing_is_refused(text):
    with pytest.raises(ValueError, match="not a size"):
        K.parse_size(text)


def test_eviction_removes_whole_entries_least_recently_used_first(tmp_path):
    _fake(tmp_path, "a" * 64, {".casadi": 400, ".so": 300}, age=50)  # oldest: 700 bytes
    _fake(tmp_path, "b" * 64, {".casadi": 200}, age=40)
    _fake(tmp_path, "c" * 64, {".casadi": 300, ".so.failed": 10}, age=30)
    _fake(tmp_path, "d" * 64, {".casadi": 100}, age=5)  # the newest
    os.utime(tmp_path / f"{'b' * 64}.casadi")  # b used just now: the newest of all
    assert K.evict(tmp_path, 700) == ["a" * 64]  # 1310 → 610 bytes
    assert _total(tmp_path) == 610
    assert K.evict(tmp_path, 350) == ["c" * 64]  # the next least recently used, c, not b
    assert sorted(p.name[:1] for p in tmp_path.iterdir()) == ["b", "d"]
    assert K.evict(tmp_path, None) == [] and K.evict(tmp_path, 10**9) == []


def test_writers_in_progress_keep_their_files_dead_ones_do_not(tmp_path):
    _fake(tmp_path, "a" * 64, {".casadi": 100, ".so.lock": 0}, age=5)  # a compile running
    fresh, stale = tmp_path / f".{'b' * 64}.casadi.x1.tmp", tmp_path / f".{'c' * 64}.casadi.x2.tmp"
    fresh.write_bytes(b"y" * 50)
    stale.write_bytes(b"z" * 50)
    os.utime(stale, (time.time() - 2 * K.STALE, time.time() - 2 * K.STALE))
    assert K.clear(tmp_path) == ["a" * 64]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([f"{'a' * 64}.so.lock", fresh.name])
    assert K.usage(tmp_path) == K.Usage(tmp_path, 50, 0, 0)  # the temporary file still counts


def test_the_cache_stays_under_its_cap_and_keeps_what_it_reuses(disk, monkeypatch):
    folder, builds = disk
    A.block_derivatives(_block(1.0))
    (first,) = folder.glob("*.casadi")
    one = first.stat().st_size
    monkeypatch.setitem(A._DISK, "cap", int(3.5 * one))  # room for three toy entries
    for k in range(2, 9):
        A._CACHE.clear()  # as a new process would start
        os.utime(first, (time.time() - 100, time.time() - 100))  # written long ago ...
        A.block_derivatives(_block(1.0))  # ... but used by every process
        A.block_derivatives(_block(float(k)))
        assert _total(folder) <= 3.5 * one
    assert first.exists()  # kept: it was used again each time (least recently used, not oldest)
    assert len(list(folder.glob("*.casadi"))) == 3
    assert builds.count("toy") == 8  # the reused entry was loaded, never rebuilt


READER_WRITER = textwrap.dedent("""
    import sys, numpy as np, ocp.assembly as A
    from test_cache import _block
    A.use_disk_cache(sys.argv[1], salt="race", cap=int(sys.argv[2]))
    rng = np.random.default_rng(int(sys.argv[3]))
    z, w, p = np.array([0.3, -0.7, 1.1]), 0.5, 2.0
    for _ in range(40):
        A._CACHE.clear()  # every call goes to the disk: read, or build, write and evict
        scale = float(rng.integers(1, 9))
        d = A.block_derivatives(_block(scale))
        jac = np.array(d.jac(z, w, p)).ravel()  # nonzeros of dg/dz, column-major
        exact = [np.cos(z[0]) * z[1], np.sin(z[0]), 3 * scale * z[2] ** 2]  # by hand
        assert np.allclose(jac, exact, rtol=1e-14), (scale, jac, exact)
    print("ok")
""")


def test_two_processes_on_a_full_cache(disk):  # noqa: F811 -- the fixture
    """Two processes read, write and evict eight entries in a cache with room for three:
    every derivative either of them gets is right, and the cache ends under its cap."""
    folder, _ = disk
    A.block_derivatives(_block(8.0))  # the largest of the toy entries (its constants have most digits)
    (entry,) = folder.glob("*.casadi")
    cap = int(3.5 * entry.stat().st_size)
    entry.unlink()
    runs = [subprocess.Popen([sys.executable, "-c", READER_WRITER, str(folder), str(cap), str(seed)], cwd=ROOT,
                             env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            for seed in (1, 2)]
    for run in runs:
        out, err = run.communicate(timeout=300)
        assert run.returncode == 0 and out.strip() == "ok", err
    assert _total(folder) <= cap
    assert not [p for p in folder.iterdir() if p.name.startswith(".")]  # no temporary file left


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(ROOT / "tests")])}


def _biped(monkeypatch, capsys, *argv: str, **env: str) -> tuple[int, str, str]:
    """``biped ARGV`` in this process under the environment ``env``: (exit code, stdout, stderr)."""
    from biped.cli.app import main
    for key, value in env.items():
        monkeypatch.setenv(key, value)
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_cache_info_and_clear(tmp_path, monkeypatch, capsys):
    _fake(tmp_path, "a" * 64, {".casadi": 2_000_000, ".so": 500_000}, age=10)
    _fake(tmp_path, "b" * 64, {".casadi": 1_000_000}, age=5)
    code, out, err = _biped(monkeypatch, capsys, "cache", "info", BIPED_CACHE_DIR=str(tmp_path),
                            BIPED_CACHE_MAX="20M")
    assert code == 0, err
    assert f"folder:    {tmp_path}" in out and "size:      3.5 MB" in out
    assert "entries:   2 (1 compiled)" in out and "cap:       20.0 MB" in out
    _, out, _ = _biped(monkeypatch, capsys, "cache", "info", BIPED_CACHE_MAX="")
    assert "cap:       500.0 MB" in out
    code, out, _ = _biped(monkeypatch, capsys, "cache", "clear")
    assert code == 0 and "removed 2 entries" in out
    assert "size:      0.0 MB" in out and not list(tmp_path.iterdir())


def test_a_bad_cap_exits_2_naming_the_variable(tmp_path, monkeypatch, capsys):
    code, _, err = _biped(monkeypatch, capsys, "cache", "info", BIPED_CACHE_DIR=str(tmp_path),
                          BIPED_CACHE_MAX="lots")
    assert code == 2 and err.count("\n") == 1 and "BIPED_CACHE_MAX" in err
    code, out, _ = _biped(monkeypatch, capsys, "cache", "info", BIPED_CACHE_DIR="none", BIPED_CACHE_MAX="")
    assert code == 0 and "no disk cache" in out


def test_the_cap_follows_the_environment(monkeypatch):
    from gaits.cache import CAP_ENV, DEFAULT_CAP, CacheSettingError, cache_cap
    monkeypatch.delenv(CAP_ENV, raising=False)
    assert cache_cap() == DEFAULT_CAP == 500 * 10**6
    monkeypatch.setenv(CAP_ENV, "none")
    assert cache_cap() is None
    monkeypatch.setenv(CAP_ENV, "1G")
    assert cache_cap() == 10**9
    monkeypatch.setenv(CAP_ENV, "big")
    with pytest.raises(CacheSettingError, match=CAP_ENV):
        cache_cap()
