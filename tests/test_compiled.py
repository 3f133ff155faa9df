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


# ------------------------------------------------------ one Function compiled on its own
def _rhs(scale: float = 2.0) -> ca.Function:
    """A small right-hand side (x, u) → ẋ, with a constant that shapes its values."""
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u")
    return ca.Function("rhs", [x, u], [ca.vertcat(x[1], -scale * ca.sin(x[0]) + u)])


@pytest.fixture
def functions(disk, monkeypatch):
    monkeypatch.setattr(A, "_FUNCTIONS", {})
    return disk


def test_a_compiled_function_serves_the_next_process_and_an_integrator(functions):
    first = A.compiled_function(_rhs())
    assert first.class_name() != "External"  # this process keeps the VM
    (entry,) = functions.glob("*.casadi")
    assert entry.read_text().startswith("ocp-function ")
    _wait(C.library(functions, entry.stem))
    _new_process()
    A._FUNCTIONS.clear()
    fast = A.compiled_function(_rhs())
    assert fast.class_name() == "External"
    for x, u in (([0.3, -0.2], 0.7), ([-1.4, 2.0], -0.1)):  # against the formula, not the VM
        np.testing.assert_allclose(np.array(fast(x, u)).ravel(), [x[1], -2.0 * np.sin(x[0]) + u], rtol=1e-14)
    # an integrator is built on it (its derivative Functions exist) and integrates as the VM's
    xs, us = ca.MX.sym("x", 2), ca.MX.sym("u")
    opts = {"linear_multistep_method": "adams", "nonlinear_solver_iteration": "functional",
            "abstol": 1e-10, "reltol": 1e-10}
    ends = [np.array(ca.integrator("i", "cvodes", {"x": xs, "p": us, "ode": f(xs, us)}, 0.0, 2.0, opts)(
        x0=[0.5, 0.0], p=0.1)["xf"]).ravel() for f in (fast, _rhs())]
    np.testing.assert_allclose(ends[0], ends[1], rtol=1e-12, atol=1e-14)


def test_a_compiled_function_of_another_value_is_not_trusted(functions):
    A.compiled_function(_rhs())
    (entry,) = functions.glob("*.casadi")
    _wait(C.library(functions, entry.stem))
    # a whole library of another right-hand side under this entry's name
    C.compile_entry(functions, entry.stem, {"fn": _rhs(scale=3.0)}, C.compiler())
    _new_process()
    A._FUNCTIONS.clear()
    C._SCHEDULED.add(entry.stem)  # no recompile in this test: the VM must be used
    f = A.compiled_function(_rhs())
    assert f.class_name() != "External" and not C.library(functions, entry.stem).exists()


@pytest.mark.slow  # compiles the CK single-support KKT system: about 1 s
def test_the_verifications_compiled_dynamics_equal_the_models(functions):
    """The verification's forward dynamics, its KKT system compiled, against the model's
    (LU on the virtual machine's system) and against D·Ẍ + H + Q = B·Γ + Acᵀ·F."""
    from gaits.verify import Verifier
    from models import BipedModel
    model, contacts = BipedModel("CK"), (("L", "flat"),)
    Verifier(model).accelerations(contacts)
    (entry,) = functions.glob("*.casadi")
    _wait(C.library(functions, entry.stem))
    _new_process()
    A._FUNCTIONS.clear()
    assert A.compiled_function(model.kkt_system(contacts)).class_name() == "External"
    fwd = Verifier(model).accelerations(contacts)
    rng = np.random.default_rng(7)
    for _ in range(3):
        X, dX, G = rng.uniform(-0.4, 0.4, 9), rng.uniform(-1, 1, 9), rng.uniform(-50, 50, 6)
        ddX, F = (np.array(v).ravel() for v in fwd(X, dX, G))
        ref_ddX, ref_F = (np.array(v).ravel() for v in model.forward_dynamics(contacts)(X, dX, G))
        np.testing.assert_allclose(ddX, ref_ddX, rtol=1e-10, atol=1e-9)
        Ac = np.array(model.contact_jacobian("L", "flat")(X))
        lhs = np.array(model.D(X)) @ ddX + np.array(model.H(X, dX)).ravel() + np.array(model.Q(X)).ravel()
        np.testing.assert_allclose(lhs, np.array(model.B(X)) @ G + Ac.T @ F, rtol=1e-9, atol=1e-7)


def test_a_damaged_function_entry_is_rewritten_and_compiled(functions):
    A.compiled_function(_rhs())
    (entry,) = functions.glob("*.casadi")
    _wait(C.library(functions, entry.stem))
    C.library(functions, entry.stem).unlink()
    entry.write_text(entry.read_text()[:200])  # truncated
    _new_process()
    A._FUNCTIONS.clear()
    assert A.compiled_function(_rhs()).class_name() != "External"
    _wait(C.library(functions, entry.stem))
    _new_process()
    A._FUNCTIONS.clear()
    assert A.compiled_function(_rhs()).class_name() == "External"
