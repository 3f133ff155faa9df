"""Exact sparse derivatives of a block-structured NLP, assembled from per-block ones.

A direct-collocation NLP is a sum of many copies of one small function: every mesh
interval evaluates the same dynamics, defects and cost on its own slice of the variables.
Differentiating the expanded NLP symbolically rebuilds the same derivative once per
interval; here each :class:`Block` is differentiated once, in SX, and its derivatives are
evaluated with ``Function.map`` over the instances and scattered into the global sparse
matrices by one constant 0/1 matrix:

    g(x)      = [ g_b(z_bi, w_bi, p) ]_{b, i},      f(x) = Σ_{b,i} f_b(z_bi, w_bi, p)
    ∂g/∂x     = the blocks ∂g_b/∂z placed at rows of (b, i) and columns index_b[:, i]
    ∇²L       = Σ_{b,i} P_biᵀ · ∇²_z(σ·f_b + λ_biᵀ·g_b) · P_bi      (upper triangle)

with z_bi = x[index_b[:, i]] = P_bi·x.  Ipopt receives these as its ``grad_f``,
``jac_g`` and ``hess_lag`` Functions; the values are identical to CasADi's own
(tests/test_assembly.py), only built in a fraction of the time.
"""
from __future__ import annotations

import dataclasses
import hashlib
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import casadi as ca
import numpy as np

from ocp import compiled, diskcache, entries
from ocp.entries import (CACHE_FORMAT, FUNCTION_PART, BlockDerivatives, read_entry, write_entry,
                         write_function_entry)

__all__ = ["Block", "BlockDerivatives", "BlockNLP", "CACHE_FORMAT", "block_derivatives", "compiled_function",
           "disk_cache_configured", "read_entry", "use_disk_cache"]


@dataclass(frozen=True)
class Block:
    """``n`` instances of one small SX Function on slices of the NLP variables.

    Parameters
    ----------
    fn : Function (z, w, p) → (g, f): the constraints g and the cost f of one instance,
        from its local variables z, its numeric data w and the NLP parameters p
    index : (nz, n) integer array, the position in x of every local variable, per instance
        (no variable twice in one instance)
    data : (nw, n) array of the numeric data w of every instance
    lbg, ubg : (ng, n) bounds of g, per instance
    """

    fn: ca.Function
    index: np.ndarray
    data: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray

    def __post_init__(self) -> None:
        nz, n = self.index.shape
        if self.fn.size1_in(0) != nz or self.data.shape != (self.fn.size1_in(1), n):
            raise ValueError(f"block {self.fn.name()}: index {self.index.shape} or data "
                             f"{self.data.shape} do not fit the function's inputs")
        for col in self.index.T:
            if len(set(col)) != nz:
                raise ValueError(f"block {self.fn.name()}: a variable appears twice in one instance")

    @property
    def n(self) -> int:
        return self.index.shape[1]

    @property
    def ng(self) -> int:
        return self.fn.size1_out(0)


_CACHE: dict[str, BlockDerivatives] = {}
#: per serialized block function: its entry's digest, until its compiled library is loaded
_UNCOMPILED: dict[str, str] = {}
_DISK: dict = {"dir": None, "salt": "", "compile": False, "configured": False, "cap": None}
#: The code that builds the derivatives and writes the entries is part of every entry's key.
_SOURCE = hashlib.sha256(Path(__file__).read_bytes() + Path(entries.__file__).read_bytes()).hexdigest()


def use_disk_cache(directory: str | Path | None, salt: str = "", compile: bool = False,
                   cap: int | None = None) -> None:
    """Persist the block derivatives between processes under ``directory`` (None: only in
    this process).  ``salt`` (e.g. the caller's package version) enters every key.
    ``compile``: also compile them to C in the background, once per entry, and use the
    compiled ones once they exist (:mod:`ocp.compiled`).  ``cap`` [bytes]: after every
    entry or library written, the least recently used entries are evicted until the folder
    holds at most ``cap`` bytes (:func:`ocp.diskcache.evict`; None: no cap).

    An entry is the CasADi serialization of the derivatives, keyed by the SHA-256 of the
    serialized block function (which holds every constant of its expressions: model
    parameters, constraint values, weights), the cache format, this module's source, the
    CasADi version and ``salt``; it is written to a temporary file and renamed (atomic:
    concurrent writers leave one whole entry), and an entry that is corrupted, truncated or
    of another key is rebuilt and rewritten, never used.
    """
    _DISK["dir"] = None if directory is None else Path(directory)
    _DISK["salt"] = salt
    _DISK["compile"] = bool(compile)
    _DISK["cap"] = cap
    _DISK["configured"] = True


def disk_cache_configured() -> bool:
    """Whether :func:`use_disk_cache` was called in this process (else: no disk cache)."""
    return bool(_DISK["configured"])


def block_derivatives(fn: ca.Function) -> BlockDerivatives:
    """Derivatives of a block function, built once per distinct function.

    The coarse and the fine mesh of a phase share their block functions (the mesh enters
    only through the data w), so the cache, keyed by the serialized function, builds them
    once per process, and with :func:`use_disk_cache` once per machine.  ``ca.cse`` before
    and after differentiating removes the repeated subexpressions (measured on the biped's
    Hermite–Simpson interval: 33 k → 18 k instructions in the CK Hessian, 61 k → 30 k in
    the RK one).
    """
    key = fn.serialize()
    if key not in _CACHE:
        digest = _digest(key)
        d = _load(digest) if digest else None
        if d is None:
            d = _build(fn)
            if digest:
                _store(digest, d)
        _CACHE[key] = d
        if digest:
            _UNCOMPILED[key] = digest
    if _DISK["compile"] and key in _UNCOMPILED:
        _CACHE[key] = _compiled(key, _CACHE[key])
    return _CACHE[key]


def _compiled(key: str, d: BlockDerivatives) -> BlockDerivatives:
    """``d`` with its derivatives from the entry's compiled library if it exists and can be
    trusted; else ``d``, with the library's background compile started once."""
    digest, folder = _UNCOMPILED[key], _DISK["dir"]
    parts = {part: getattr(d, part) for part in compiled.COMPILED}
    loaded = compiled.load(folder, digest, parts)
    if loaded is None:
        if entries.entry_path(folder, digest).exists():  # the compile reads the entry
            compiled.schedule(folder, digest, _DISK["cap"])
        return d
    del _UNCOMPILED[key]
    return dataclasses.replace(d, **loaded)


#: per serialized Function of :func:`compiled_function`: its compiled version, once loaded
_FUNCTIONS: dict[str, ca.Function] = {}


def compiled_function(fn: ca.Function) -> ca.Function:
    """``fn``, an SX Function evaluated many times outside Ipopt (the right-hand side that
    an integrator calls), compiled to C: the library of its disk-cache entry when it
    exists and agrees with ``fn`` (:func:`ocp.compiled.load`); else ``fn`` itself, with
    its entry written and its background compile started once (:mod:`ocp.compiled`), so
    that the next process uses the library.

    The compiled Function's derivatives are finite differences (``enable_fd``): enough
    for an integrator whose iteration needs none (CVODES' Adams method with functional
    iteration) but that builds their Functions.  Without a disk cache, with compiling off
    or without a C compiler: ``fn``.
    """
    folder = _DISK["dir"]
    if not _DISK["compile"] or folder is None or compiled.compiler() is None:
        return fn
    key = fn.serialize()
    if key not in _FUNCTIONS:
        digest = _digest("function\n" + key)
        loaded = compiled.load(folder, digest, {FUNCTION_PART: fn}, {"enable_fd": True})
        if loaded is None:
            if entries.read_function_entry(folder, digest) is None:  # absent or damaged: (re)written
                write_function_entry(folder, digest, fn)
                diskcache.evict(folder, _DISK["cap"])
            compiled.schedule(folder, digest, _DISK["cap"])
            return fn
        diskcache.touch(folder, digest)
        _FUNCTIONS[key] = loaded[FUNCTION_PART]
    return _FUNCTIONS[key]


def _build(fn: ca.Function) -> BlockDerivatives:
    name = fn.name()
    z, w, p = (ca.SX.sym(s, fn.size1_in(k)) for k, s in enumerate("zwp"))
    lam, sigma = ca.SX.sym("lam", fn.size1_out(0)), ca.SX.sym("sigma")
    g, f = ca.cse(fn(z, w, p))
    J = ca.jacobian(g, z)
    H = ca.hessian(sigma * f + ca.dot(lam, g), z)[0]
    return BlockDerivatives(
        ca.Function(name, [z, w, p], [g, f]),
        ca.Function(f"{name}_grad", [z, w, p], [ca.densify(ca.gradient(f, z))]),
        ca.Function(f"{name}_jac", [z, w, p], [ca.cse(_nonzeros(J))]), J.sparsity(),
        ca.Function(f"{name}_hess", [z, w, p, sigma, lam], [ca.cse(_nonzeros(H))]), H.sparsity())


def _digest(key: str) -> str | None:
    """The entry's name for a serialized block function, or None without a disk cache."""
    if _DISK["dir"] is None:
        return None
    head = f"{CACHE_FORMAT}\n{_SOURCE}\n{ca.__version__}\n{_DISK['salt']}\n"
    return hashlib.sha256(head.encode() + key.encode()).hexdigest()


def _load(digest: str) -> BlockDerivatives | None:
    """The entry ``digest``, or None when it is absent, unreadable, corrupted or another's;
    a hit is marked used now (the least recently used entries are the ones evicted)."""
    d = read_entry(_DISK["dir"], digest)
    if d is not None:
        diskcache.touch(_DISK["dir"], digest)
    return d


def _store(digest: str, d: BlockDerivatives) -> None:
    """Write the entry, then evict down to the cap (:func:`ocp.diskcache.evict`)."""
    write_entry(_DISK["dir"], digest, d)
    diskcache.evict(_DISK["dir"], _DISK["cap"])


def _nonzeros(expr: ca.SX) -> ca.SX:
    return expr.nz[:] if expr.nnz() else ca.SX(0, 1)


class _Scatter:
    """Sums a stacked vector of local nonzeros into a global sparse matrix."""

    def __init__(self, shape: tuple[int, int]) -> None:
        self.shape, self.rows, self.cols, self.src, self.size = shape, [], [], [], 0

    def add(self, rows: np.ndarray, cols: np.ndarray, keep: np.ndarray | None = None) -> None:
        """Local nonzeros (rows, cols, both (nnz, n)) of one mapped block, stacked next."""
        src = self.size + np.arange(rows.size).reshape(rows.shape, order="F")
        keep = np.ones(rows.shape, bool) if keep is None else keep
        self.rows.append(rows[keep])
        self.cols.append(cols[keep])
        self.src.append(src[keep])
        self.size += rows.size

    def matrix(self, stacked: ca.MX) -> ca.MX:
        nr, nc = self.shape
        rows, cols, src = (np.concatenate(v).astype(int) if v else np.zeros(0, int)
                           for v in (self.rows, self.cols, self.src))
        keys = cols * nr + rows
        uniq, where = np.unique(keys, return_inverse=True)  # column-major order, as CasADi
        sp = ca.Sparsity.triplet(nr, nc, (uniq % nr).tolist(), (uniq // nr).tolist())
        M = ca.DM(ca.Sparsity.triplet(len(uniq), self.size, where.tolist(), src.tolist()),
                  np.ones(len(src)))
        return ca.MX(sp, ca.mtimes(M, stacked)) if len(uniq) else ca.MX(nr, nc)


class BlockNLP:
    """The NLP  min Σ f_b  s.t.  lbg ≤ g ≤ ubg  of a list of blocks, and its derivatives.

    The rows of g are the blocks' in list order, instance-major within a block.
    """

    def __init__(self, blocks: list[Block], n_x: int, n_p: int) -> None:
        self.blocks, self.n_x, self.n_p = blocks, n_x, n_p
        self.x, self.p = ca.MX.sym("x", n_x), ca.MX.sym("p", n_p)
        self.lbg = np.concatenate([b.lbg.ravel(order="F") for b in blocks])
        self.ubg = np.concatenate([b.ubg.ravel(order="F") for b in blocks])
        self.n_g = self.lbg.size

    def local(self, index: np.ndarray, data: np.ndarray) -> list[ca.MX]:
        """Mapped inputs (z, w, p) of the instances with variables ``index`` and ``data``."""
        nz, n = index.shape
        z = ca.reshape(self.x[index.ravel(order="F").tolist()], nz, n)
        return [z, ca.DM(data), ca.repmat(self.p, 1, n)]

    @cached_property
    def _fg(self) -> tuple[ca.MX, ca.MX]:
        f, g = 0, []
        for b in self.blocks:
            gb, fb = block_derivatives(b.fn).fn.map(b.n)(*self.local(b.index, b.data))
            g.append(ca.vec(gb))
            f += ca.sum2(fb)
        return f, ca.vertcat(*g)

    def expressions(self) -> tuple[ca.MX, ca.MX]:
        """(f, g) as MX expressions of (x, p), built once."""
        return self._fg

    def derivatives(self) -> dict[str, ca.Function]:
        """Ipopt's ``grad_f``, ``jac_g`` and ``hess_lag`` Functions, assembled per block."""
        f, g = self.expressions()
        lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", self.n_g)
        grad, jac = _Scatter((self.n_x, 1)), _Scatter((self.n_g, self.n_x))
        hess = _Scatter((self.n_x, self.n_x))
        gnz, jnz, hnz, row = [], [], [], 0
        for b in self.blocks:
            d = block_derivatives(b.fn)
            local = self.local(b.index, b.data)
            lam_b = ca.reshape(lam_g[row:row + b.ng * b.n], b.ng, b.n)
            gnz.append(ca.vec(d.grad.map(b.n)(*local)))
            jnz.append(ca.vec(d.jac.map(b.n)(*local)))
            hnz.append(ca.vec(d.hess.map(b.n)(*local, ca.repmat(lam_f, 1, b.n), lam_b)))
            J, H = d.jac_sparsity, d.hess_sparsity
            idx = b.index
            grad.add(idx, np.zeros_like(idx))
            jr, jc = (np.array(v, int) for v in J.get_triplet())
            inst = np.arange(b.n)
            jac.add(row + inst[None, :] * b.ng + jr[:, None], idx[jc, :])
            hr, hc = (np.array(v, int) for v in H.get_triplet())
            gr, gc = idx[hr, :], idx[hc, :]
            hess.add(np.minimum(gr, gc), np.maximum(gr, gc), keep=gr <= gc)
            row += b.ng * b.n
        args, names = [self.x, self.p], ["x", "p"]
        return {
            "grad_f": ca.Function("nlp_grad_f", args, [f, grad.matrix(ca.vertcat(*gnz))],
                                  names, ["f", "grad_f_x"]),
            "jac_g": ca.Function("nlp_jac_g", args, [g, jac.matrix(ca.vertcat(*jnz))],
                                 names, ["g", "jac_g_x"]),
            "hess_lag": ca.Function("nlp_hess_l", args + [lam_f, lam_g],
                                    [hess.matrix(ca.vertcat(*hnz))],
                                    names + ["lam_f", "lam_g"], ["triu_hess_gamma_x_x"]),
        }
