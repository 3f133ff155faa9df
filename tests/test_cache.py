"""The disk cache of block derivatives (ocp/assembly.py): reused across processes, never
trusted when damaged or of another key."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import ocp.assembly as A


def _block(scale: float = 2.0) -> ca.Function:
    """A small block (z, w, p) → (g, f) with a constant that shapes its derivatives."""
    z, w, p = ca.SX.sym("z", 3), ca.SX.sym("w", 1), ca.SX.sym("p", 1)
    g = ca.vertcat(ca.sin(z[0]) * z[1], scale * z[2] ** 3 + w[0] * p[0])
    return ca.Function("toy", [z, w, p], [g, ca.sumsqr(z) * p[0]])


@pytest.fixture
def disk(tmp_path, monkeypatch):
    """A fresh disk cache in tmp_path, an empty in-process cache, and a count of builds."""
    monkeypatch.setattr(A, "_CACHE", {})
    monkeypatch.setitem(A._DISK, "dir", tmp_path)
    monkeypatch.setitem(A._DISK, "salt", "test")
    monkeypatch.setitem(A._DISK, "cap", None)  # no cap unless a test sets one
    builds, build = [], A._build

    def counting(fn):
        builds.append(fn.name())
        return build(fn)
    monkeypatch.setattr(A, "_build", counting)
    return tmp_path, builds


def _values(d: A.BlockDerivatives) -> list[np.ndarray]:
    z, w, p = [0.3, -0.7, 1.1], [0.5], [2.0]
    return [np.array(d.jac(z, w, p)), np.array(d.hess(z, w, p, 1.0, [0.4, -1.2])), np.array(d.grad(z, w, p))]


def _reload(folder) -> None:
    A._CACHE.clear()  # as a new process would start


def test_an_entry_is_written_once_and_reused(disk):
    folder, builds = disk
    first = A.block_derivatives(_block())
    (entry,) = folder.glob("*.casadi")
    assert not list(folder.glob("*.tmp"))  # written to a temporary file, then renamed
    _reload(folder)
    again = A.block_derivatives(_block())
    assert builds == ["toy"]  # loaded, not rebuilt
    for a, b in zip(_values(first), _values(again)):
        assert np.array_equal(a, b)
    assert again.jac_sparsity == first.jac_sparsity and again.hess_sparsity == first.hess_sparsity
    A.block_derivatives(_block(scale=3.0))  # another constant: another key, another entry
    assert builds == ["toy", "toy"] and len(list(folder.glob("*.casadi"))) == 2


@pytest.mark.parametrize("damage", ["garbage", "truncated", "other key", "bad payload"])
def test_a_corrupted_or_stale_entry_is_rebuilt_not_trusted(disk, damage):
    folder, builds = disk
    good = _values(A.block_derivatives(_block()))
    (entry,) = folder.glob("*.casadi")
    text = entry.read_text()
    header, _, payload = text.partition("\n")
    if damage == "garbage":
        entry.write_text("not an entry")
    elif damage == "truncated":
        entry.write_text(text[: len(text) // 2])
    elif damage == "other key":  # an entry of another key under this name: stale
        words = header.split()
        words[2] = "0" * 64
        entry.write_text(" ".join(words) + "\n" + payload)
    else:  # a payload that matches its checksum but is not derivatives
        import hashlib
        junk = "x" * 100
        words = header.split()
        words[3] = hashlib.sha256(junk.encode()).hexdigest()
        entry.write_text(" ".join(words) + "\n" + junk)
    _reload(folder)
    again = A.block_derivatives(_block())
    assert builds == ["toy", "toy"]  # rebuilt
    for a, b in zip(good, _values(again)):
        assert np.array_equal(a, b)
    _reload(folder)
    A.block_derivatives(_block())
    assert builds == ["toy", "toy"]  # and rewritten whole: the next process loads it


def test_the_key_holds_the_versions(disk, monkeypatch):
    folder, builds = disk
    A.block_derivatives(_block())
    _reload(folder)
    monkeypatch.setattr(A.ca, "__version__", "0.0.0")  # another CasADi
    A.block_derivatives(_block())
    _reload(folder)
    monkeypatch.setitem(A._DISK, "salt", "biped-gaits 9.9")  # another package version
    A.block_derivatives(_block())
    assert builds == ["toy"] * 3 and len(list(folder.glob("*.casadi"))) == 3


def test_an_unwritable_cache_only_costs_the_rebuild(disk, monkeypatch):
    folder, builds = disk
    monkeypatch.setitem(A._DISK, "dir", folder / "file" / "sub")
    (folder / "file").write_text("in the way")
    A.block_derivatives(_block())
    assert builds == ["toy"]


def test_the_cache_folder_follows_the_environment(monkeypatch, tmp_path):
    from gaits.solve import CACHE_ENV, cache_directory
    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    assert cache_directory() == tmp_path
    monkeypatch.setenv(CACHE_ENV, "none")
    assert cache_directory() is None
    monkeypatch.delenv(CACHE_ENV)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_directory() == tmp_path / "xdg" / "biped-gaits"
