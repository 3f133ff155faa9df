"""The entries of the disk cache of block derivatives: what one holds, how it is read back.

An entry ``DIGEST.casadi`` is one header line and the CasADi serialization of a block's
Function and derivatives (:class:`BlockDerivatives`)::

    ocp-block-derivatives FORMAT DIGEST SHA256(payload)
    payload

Both the cache (:mod:`ocp.assembly`, which builds and writes entries) and the background
compiler (:mod:`ocp.compiled`, which reads them) use this module; it imports neither.
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

from biped_fileio import atomic_write_text

#: Format of the disk cache's entries (bump it to retire them all).
CACHE_FORMAT = 1
MAGIC = "ocp-block-derivatives"


@dataclass(frozen=True)
class BlockDerivatives:
    """A block function after common-subexpression elimination, and its derivatives.

    grad (z, w, p) → ∇_z f;  jac (z, w, p) → nonzeros of ∂g/∂z (``jac_sparsity``);
    hess (z, w, p, σ, λ) → nonzeros of ∇²_z(σ·f + λᵀ·g), both triangles (``hess_sparsity``).
    """

    fn: ca.Function
    grad: ca.Function
    jac: ca.Function
    jac_sparsity: ca.Sparsity
    hess: ca.Function
    hess_sparsity: ca.Sparsity


def entry_path(folder: Path, digest: str) -> Path:
    """Where the entry ``digest`` of the cache in ``folder`` lives."""
    return Path(folder) / f"{digest}.casadi"


def read_entry(folder: Path, digest: str) -> BlockDerivatives | None:
    """The entry ``digest`` of the disk cache in ``folder``, or None when it is absent,
    unreadable, corrupted or another's."""
    try:
        text = entry_path(folder, digest).read_text()
    except (OSError, UnicodeDecodeError):
        return None
    header, _, payload = text.partition("\n")
    if header.split() != [MAGIC, str(CACHE_FORMAT), digest, hashlib.sha256(payload.encode()).hexdigest()]:
        return None
    try:
        ds = ca.StringDeserializer(payload)
        fn, grad, jac, jsp, hess, hsp = (ds.unpack() for _ in range(6))
    except Exception:  # noqa: BLE001 -- a damaged entry is rebuilt, whatever CasADi raises
        return None
    kinds = (ca.Function, ca.Function, ca.Function, ca.Sparsity, ca.Function, ca.Sparsity)
    if not all(isinstance(o, k) for o, k in zip((fn, grad, jac, jsp, hess, hsp), kinds)):
        return None
    return BlockDerivatives(fn, grad, jac, jsp, hess, hsp)


def entry_text(digest: str, d: BlockDerivatives) -> str:
    """The entry ``digest`` of ``d`` as text: its header line, then the serialization."""
    ss = ca.StringSerializer()
    for obj in (d.fn, d.grad, d.jac, d.jac_sparsity, d.hess, d.hess_sparsity):
        ss.pack(obj)
    payload = ss.encode()
    return f"{MAGIC} {CACHE_FORMAT} {digest} {hashlib.sha256(payload.encode()).hexdigest()}\n{payload}"


def write_entry(folder: Path, digest: str, d: BlockDerivatives) -> None:
    """Write the entry atomically (temporary file, then rename); a failure is not an error."""
    try:
        Path(folder).mkdir(parents=True, exist_ok=True)
        atomic_write_text(entry_path(folder, digest), entry_text(digest, d))
    except OSError:
        pass  # a read-only or full cache only costs the rebuild next time
