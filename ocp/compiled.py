"""Block derivatives compiled to C once per machine, beside their entries in the disk cache.

Ipopt spends about half of its time in the derivative callbacks, which CasADi's SX virtual
machine evaluates instruction by instruction.  The same Functions generated as C and
compiled (``-O0``: measured 3.3× faster callbacks on the biped's blocks for a compile of
about 2 s per block) are loaded with ``ca.external`` in their place.

First use must not wait for a compiler, so the compile runs in a detached background
process (niced) once the block's entry is on disk, started when a main process exits (a
pool's worker: at once, :data:`DEFER_IN_MAIN`): this process keeps the virtual machine
(the NLPs it builds after the compile is done use the library), and the next ones load
``DIGEST.so``.  Every step is safe under concurrent processes:

* one compile per entry: a lock file ``DIGEST.so.lock`` created exclusively (a lock older
  than :data:`STALE_LOCK` seconds is a dead compile and is taken over);
* the library is written to a temporary name and renamed, so a reader sees a whole one;
* a library is trusted only after its Functions have the VM's sparsity and agree with the
  VM at a pseudo-random point (:data:`CHECK_RTOL`); one that fails to load or to agree is
  deleted (rebuilt by the next compile) and the VM is used.

No compiler (``$CC``, else ``cc``), or ``compile`` off in :func:`ocp.assembly.use_disk_cache`:
the virtual machine, as before.
"""
from __future__ import annotations

import atexit
import multiprocessing
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np

from ocp import diskcache
from ocp.entries import COMPILED_PARTS, compilable

#: Compiler flags: -O0 keeps the compile near 2 s for the biped's largest Hessian (18 k
#: instructions; -O1 took 12 s) and already gives most of the gain.
CFLAGS = ("-O0", "-shared", "-fPIC")
#: [s] a lock file older than this belongs to a compile that died
STALE_LOCK = 600.0
#: at most this many background compiles run at once on one cache (their live locks counted):
#: measured, a `biped discover` pool, whose every new contact sequence is a new block, had
#: 49 compilers queued at nice 19 and 9 GB of memory within 8 minutes; a block whose compile
#: is skipped is compiled when a later process uses it
MAX_COMPILES = 2
#: relative agreement of a compiled Function with the virtual machine at the check point
CHECK_RTOL = 1e-9
#: the derivative Functions of a block that are compiled (:data:`ocp.entries.COMPILED_PARTS`)
COMPILED = COMPILED_PARTS


#: A main process (a `biped` command) leaves its compiles for its exit: measured, a compile
#: started at once slowed the first default solve from 1.37 s to 1.88 s on 2 cores.  A
#: pool's worker (which exits without running ``atexit``, and may serve many solves)
#: starts them at once, so the later NLPs of a long run use the library.
DEFER_IN_MAIN = True

_SCHEDULED: set[str] = set()  # the compiles this process started or left for its exit
_PENDING: list[tuple[Path, str, int | None]] = []  # (folder, digest, cap) to compile at this process's exit


def compiler() -> str | None:
    """The C compiler to use ($CC, else cc), or None when there is none."""
    return shutil.which(os.environ.get("CC", "cc"))


def library(folder: Path, digest: str) -> Path:
    return folder / f"{digest}.so"


def symbol(digest: str, part: str) -> str:
    """The compiled Function's name: unique per entry (several libraries in one process)."""
    return f"b{digest[:24]}_{part}"


def load(folder: Path, digest: str, functions: dict[str, ca.Function],
         options: dict | None = None) -> dict[str, ca.Function] | None:
    """The compiled versions of ``functions`` (by part) from the entry's library, checked
    against them; None if there is no library, or if it cannot be trusted (then deleted).
    ``options``: of ``ca.external`` (e.g. ``enable_fd``)."""
    path = library(folder, digest)
    if not path.exists():
        return None
    try:
        out = {part: ca.external(symbol(digest, part), str(path), options or {}) for part in functions}
        if all(_agrees(out[part], f) for part, f in functions.items()):
            return out
    except Exception:  # noqa: BLE001 -- a damaged library is rebuilt, whatever CasADi raises
        pass
    path.unlink(missing_ok=True)
    return None


def _agrees(ext: ca.Function, vm: ca.Function) -> bool:
    """Same inputs and outputs (sizes and sparsity) and the same values at a fixed
    pseudo-random point."""
    if ext.n_in() != vm.n_in() or ext.n_out() != vm.n_out():
        return False
    if any(ext.sparsity_in(k) != vm.sparsity_in(k) for k in range(vm.n_in())) or \
            any(ext.sparsity_out(k) != vm.sparsity_out(k) for k in range(vm.n_out())):
        return False
    rng = np.random.default_rng(12345)
    args = [ca.DM(vm.sparsity_in(k), rng.uniform(0.2, 0.8, vm.sparsity_in(k).nnz())) for k in range(vm.n_in())]
    for a, b in zip(ext.call(args), vm.call(args)):
        a, b = np.array(a.nonzeros()), np.array(b.nonzeros())
        if not np.all(np.isfinite(b)):
            continue  # the point is outside the domain: sparsity checked, values cannot be
        scale = 1.0 + np.abs(b).max(initial=0.0)
        if a.shape != b.shape or not np.allclose(a, b, rtol=CHECK_RTOL, atol=CHECK_RTOL * scale):
            return False
    return True


def schedule(folder: Path, digest: str, cap: int | None = None) -> bool:
    """Start the background compile of the entry ``digest`` unless one runs already or
    there is no compiler; returns whether one was started (or, see :data:`DEFER_IN_MAIN`,
    left for this process's exit).  ``cap`` [bytes]: the compile evicts down to it once its
    library is written (:func:`ocp.diskcache.evict`; None: no cap)."""
    cc = compiler()
    if cc is None or digest in _SCHEDULED or Path(f"{library(folder, digest)}.failed").exists():
        return False
    if DEFER_IN_MAIN and multiprocessing.parent_process() is None:
        if not _PENDING:
            atexit.register(launch_pending)
        _SCHEDULED.add(digest)
        _PENDING.append((folder, digest, cap))
        return True
    return _launch(folder, digest, cc, cap)


def launch_pending() -> None:
    """Start the compiles this process left for its exit (:data:`DEFER_IN_MAIN`)."""
    cc = compiler()
    while _PENDING and cc is not None:
        folder, digest, cap = _PENDING.pop(0)
        _launch(folder, digest, cc, cap)


def _launch(folder: Path, digest: str, cc: str, cap: int | None = None) -> bool:
    """Take the entry's lock and start its compile in a detached process, unless
    :data:`MAX_COMPILES` compiles already run on this cache."""
    lock = Path(f"{library(folder, digest)}.lock")
    if running_compiles(folder) >= MAX_COMPILES or not _take(lock):
        return False
    _SCHEDULED.add(digest)
    try:
        subprocess.Popen([sys.executable, "-m", "ocp.compiled", str(folder), digest, cc, str(cap)],
                         stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                         start_new_session=True, cwd=str(Path(__file__).resolve().parents[1]))
    except OSError:
        lock.unlink(missing_ok=True)
        return False
    return True


def running_compiles(folder: Path) -> int:
    """How many compiles run on the cache ``folder``: its lock files younger than
    :data:`STALE_LOCK` (an older one is a compile that died)."""
    now, live = time.time(), 0
    for lock in folder.glob("*.so.lock"):
        try:
            live += now - lock.stat().st_mtime < STALE_LOCK
        except FileNotFoundError:  # its compile just ended
            pass
    return live


def _take(lock: Path) -> bool:
    """Create the lock file exclusively (taking over a stale one); False if it is held."""
    for _ in range(2):
        try:
            os.close(os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
            return True
        except FileExistsError:
            try:
                if time.time() - lock.stat().st_mtime < STALE_LOCK:
                    return False
                lock.unlink()
            except FileNotFoundError:
                pass
        except OSError:
            return False
    return False


def compile_entry(folder: Path, digest: str, functions: dict[str, ca.Function], cc: str) -> Path:
    """Generate C for ``functions`` (renamed by :func:`symbol`), compile it with ``cc`` and
    rename the library into place; returns its path."""
    with tempfile.TemporaryDirectory(dir=folder, prefix=f".{digest[:16]}.cc.") as tmp:
        name = f"b{digest[:24]}"
        gen = ca.CodeGenerator(f"{name}.c", {"with_header": False})
        for part, f in functions.items():
            gen.add(_renamed(f, symbol(digest, part)))
        cwd = os.getcwd()
        try:
            os.chdir(tmp)
            gen.generate()
        finally:
            os.chdir(cwd)
        built = Path(tmp) / f"{name}.so"
        subprocess.run([cc, *CFLAGS, str(Path(tmp) / f"{name}.c"), "-o", str(built), "-lm"],
                       check=True, capture_output=True)
        os.replace(built, library(folder, digest))
    return library(folder, digest)


def _renamed(f: ca.Function, name: str) -> ca.Function:
    """The SX Function ``f`` under another name (same inputs, outputs and sparsity)."""
    args = f.sx_in()
    return ca.Function(name, args, f.call(args), f.name_in(), f.name_out())


def compile_now(folder: Path, digest: str, cc: str) -> Path | None:
    """Compile the entry ``digest`` of the disk cache in ``folder`` (read back from its
    file: a block's derivatives or one Function, :func:`ocp.entries.compilable`) in this
    process; None if the entry cannot be read."""
    functions = compilable(Path(folder), digest)
    if functions is None:
        return None
    return compile_entry(Path(folder), digest, functions, cc)


def _main(folder: str, digest: str, cc: str, cap: str = "None") -> None:
    """The background compile; a failure leaves ``DIGEST.so.failed`` (no retry by later
    processes) and no library.  Then the cache is evicted down to ``cap`` [bytes] ('None': no cap)."""
    lock = Path(f"{library(Path(folder), digest)}.lock")
    try:
        os.nice(19)  # in the background: the solves that started it come first
        compile_now(Path(folder), digest, cc)
    except Exception as exc:  # noqa: BLE001 -- recorded for the user, the VM is used instead
        Path(f"{library(Path(folder), digest)}.failed").write_text(f"{type(exc).__name__}: {exc}\n")
    finally:
        try:  # before the lock goes: whoever waits for the compile sees the cache under its cap
            diskcache.evict(Path(folder), None if cap == "None" else int(cap))
        finally:
            lock.unlink(missing_ok=True)


if __name__ == "__main__":
    _main(*sys.argv[1:5])
