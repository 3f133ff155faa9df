"""Block derivatives compiled to C (ocp/compiled.py): equal to CasADi's own derivatives,
used by the next process, never trusted when damaged, and skipped without a compiler."""
from __future__ import annotations

import os
import time

import casadi as ca
import numpy as np
import pytest

import ocp.assembly as A
import ocp.compiled as C
from test_cache import _block

pytestmark = pytest.mark.skipif(C.compiler() is None, reason="no C compiler")


@pytest.fixture
def disk(tmp_path, monkeypatch):
    """A fresh disk cache (test_cache's) with compiling on."""
    monkeypatch.setattr(A, "_UNCOMPILED", {})
    monkeypatch.setattr(C, "_SCHEDULED", set())
    monkeypatch.setattr(C, "DEFER_IN_MAIN", False)  # compiles start at once (as in a worker)
    monkeypatch.setattr(A, "_CACHE", {})
    for key, value in (("dir", tmp_path), ("salt", "test"), ("compile", True), ("cap", None)):
        monkeypatch.setitem(A._DISK, key, value)
    return tmp_path


def _new_process() -> None:
    A._CACHE.clear()
    A._UNCOMPILED.clear()
    C._SCHEDULED.clear()


def _wait(path, seconds: float = 60.0) -> None:
    """Until the library ``path`` exists and its compile has let go of its lock."""
    lock = path.with_suffix(".so.lock")
    t0 = time.time()
    while (not path.exists() or lock.exists()) and time.time() - t0 < seconds:
        time.sleep(0.1)


def _is_compiled(d: A.BlockDerivatives) -> bool:
    return all(getattr(d, part).class_name() == "External" for part in C.COMPILED)


def _casadi_reference(fn: ca.Function, z, w, p, sigma, lam):
    """Gradient, Jacobian and Hessian of the toy by CasADi's AD of its expressions."""
    zs = ca.SX.sym("z", 3)
    g, f = fn(zs, w, p)
    H = ca.hessian(sigma * f + ca.dot(ca.DM(lam), g), zs)[0]
    ref = ca.Function("ref", [zs], [ca.gradient(f, zs), ca.jacobian(g, zs), H])
    return [np.array(ca.densify(v)) for v in ref(z)]


def test_the_background_compile_serves_the_next_process(disk):
    first = A.block_derivatives(_block())
    assert not _is_compiled(first)  # this process keeps the VM: nobody waits for the compiler
    (entry,) = disk.glob("*.casadi")
    library = C.library(disk, entry.stem)
    _wait(library)
    assert library.exists() and not list(disk.glob("*.lock"))
    _new_process()
    again = A.block_derivatives(_block())
    assert _is_compiled(again)
    z, w, p, sigma, lam = [0.3, -0.7, 1.1], [0.5], [2.0], 1.5, [0.4, -1.2]
    grad, jac, hess = _casadi_reference(_block(), z, w, p, sigma, lam)
    np.testing.assert_allclose(np.array(again.grad(z, w, p)).ravel(), grad.ravel(), rtol=1e-12)
    J = ca.DM(again.jac_sparsity, again.jac(z, w, p))
    np.testing.assert_allclose(np.array(ca.densify(J)), jac, rtol=1e-12)
    H = ca.DM(again.hess_sparsity, again.hess(z, w, p, sigma, lam))
    np.testing.assert_allclose(np.array(ca.densify(H)), hess, rtol=1e-12)


@pytest.mark.parametrize("damage", ["garbage", "another entry's library"])
def test_a_damaged_library_is_deleted_not_trusted(disk, damage):
    A.block_derivatives(_block())
    (entry,) = disk.glob("*.casadi")
    _wait(C.library(disk, entry.stem))
    if damage == "garbage":
        C.library(disk, entry.stem).write_bytes(b"\x7fELF not a library")
    else:  # a whole, loadable library of other derivatives under this entry's name
        A.block_derivatives(_block(scale=3.0))
        other = next(e for e in disk.glob("*.casadi") if e != entry)
        _wait(C.library(disk, other.stem))
        C.compile_entry(disk, entry.stem, {part: getattr(A.read_entry(disk, other.stem), part)
                                           for part in C.COMPILED}, C.compiler())
        # the names inside are this entry's; the values are the other block's
    _new_process()
    C._SCHEDULED.add(entry.stem)  # no recompile in this test: the VM must be used
    d = A.block_derivatives(_block())
    assert not _is_compiled(d)
    assert not C.library(disk, entry.stem).exists()  # deleted: the next compile rebuilds it
    np.testing.assert_allclose(np.array(d.grad([0.3, -0.7, 1.1], [0.5], [2.0])).ravel(),
                               2 * 2.0 * np.array([0.3, -0.7, 1.1]))


def test_no_compiler_means_the_virtual_machine(disk, monkeypatch):
    monkeypatch.setenv("CC", "/nonexistent/cc")
    d = A.block_derivatives(_block())
    time.sleep(0.5)
    assert not _is_compiled(d) and not list(disk.glob("*.so*"))


def test_a_main_process_compiles_at_its_exit(disk, monkeypatch):
    """In a main process the compile waits for the exit (first use is not slowed by it)."""
    monkeypatch.setattr(C, "DEFER_IN_MAIN", True)
    monkeypatch.setattr(C, "_PENDING", [])
    monkeypatch.setattr(C.atexit, "register", lambda fn: None)  # this test runs the exit itself
    A.block_derivatives(_block())
    (entry,) = disk.glob("*.casadi")
    time.sleep(0.5)
    assert not list(disk.glob("*.so*")) and C._PENDING == [(disk, entry.stem, None)]
    C.launch_pending()  # what the exit does
    _wait(C.library(disk, entry.stem))
    assert C.library(disk, entry.stem).exists() and not C._PENDING


def test_a_held_lock_means_one_compile(disk):
    A.block_derivatives(_block())
    (entry,) = disk.glob("*.casadi")
    lock = C.library(disk, entry.stem).with_suffix(".so.lock")
    _wait(C.library(disk, entry.stem))
    C.library(disk, entry.stem).unlink()
    lock.touch()  # another process compiles it
    C._SCHEDULED.clear()
    assert not C.schedule(disk, entry.stem)
    old = time.time() - 2 * C.STALE_LOCK
    os.utime(lock, (old, old))  # a compile that died long ago: taken over
    assert C.schedule(disk, entry.stem)
    _wait(C.library(disk, entry.stem))
    assert C.library(disk, entry.stem).exists()


def test_no_more_than_max_compiles_run_at_once(disk, monkeypatch):
    """Two other entries' live locks (compiles running) stop a third compile from starting;
    a dead one (older than STALE_LOCK) does not count."""
    started = []
    monkeypatch.setattr(C.subprocess, "Popen", lambda *a, **kw: started.append(a))
    monkeypatch.setattr(C, "MAX_COMPILES", 2)
    for name in ("a", "b"):
        (disk / f"{name}.so.lock").touch()
    assert C.running_compiles(disk) == 2
    assert not C.schedule(disk, "c", None) and started == []
    old = time.time() - 2 * C.STALE_LOCK
    os.utime(disk / "b.so.lock", (old, old))
    assert C.running_compiles(disk) == 1
    assert C.schedule(disk, "c", None) and len(started) == 1
    assert (disk / "c.so.lock").exists()


def test_the_background_compile_evicts_down_to_the_cap(disk, monkeypatch):
    """The library is written after the entry: its compile evicts the least recently used
    entries so that the cache stays under the cap with it."""
    stale = disk / f"{'0' * 64}.casadi"
    stale.write_bytes(b"x" * 50_000)
    os.utime(stale, (time.time() - 100, time.time() - 100))
    A.block_derivatives(_block())  # no cap in this process: the stale entry stays
    (entry,) = (e for e in disk.glob("*.casadi") if e != stale)
    _wait(C.library(disk, entry.stem))
    assert stale.exists()
    size = entry.stat().st_size + C.library(disk, entry.stem).stat().st_size
    C.library(disk, entry.stem).unlink()
    C._SCHEDULED.clear()
    assert C.schedule(disk, entry.stem, cap=size + 1000)  # room for the entry and its library only
    _wait(C.library(disk, entry.stem))
    assert not stale.exists() and C.library(disk, entry.stem).exists() and entry.exists()


@pytest.mark.slow  # compiles the RK blocks: about 5 s
def test_compiled_gait_nlp_derivatives_match_casadi(tmp_path, monkeypatch):
    """The biped's blocks compiled: the assembled derivatives equal CasADi's own of the
    whole NLP (tests/test_assembly.py's reference)."""
    from gaits.builder import GaitBuilder
    from gaits.definitions import get_gait
    from gaits.solve import build_problem
    from models import BipedModel
    from test_assembly import _compare

    monkeypatch.setattr(A, "_CACHE", {})
    monkeypatch.setattr(A, "_UNCOMPILED", {})
    monkeypatch.setattr(C, "_SCHEDULED", set())
    monkeypatch.setitem(A._DISK, "dir", tmp_path)
    monkeypatch.setitem(A._DISK, "compile", False)
    builder = GaitBuilder(BipedModel("RK"), get_gait("ss"))
    build_problem(builder, 6, "hermite-simpson")
    for entry in tmp_path.glob("*.casadi"):
        C.compile_now(tmp_path, entry.stem, C.compiler())
    _new_process()
    monkeypatch.setitem(A._DISK, "compile", True)
    problem = build_problem(builder, 6, "hermite-simpson")
    assert all(_is_compiled(A.block_derivatives(b.fn)) for b in problem._nlp.blocks)
    p = np.r_[0.8, 0.5, np.linspace(0.5, 1.5, 6)]
    _compare(problem._nlp, np.random.default_rng(2), scale=0.3, p_fixed=p)
