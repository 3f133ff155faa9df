"""The entries of the disk cache of block derivatives: what one holds, how it is read back.

An entry ``DIGEST.casadi`` is one header line and the CasADi serialization of a block's
Function and derivatives (:class:`BlockDerivatives`)::

    ocp-block-derivatives FORMAT DIGEST SHA256(payload)
    payload

or, for one SX Function compiled on its own (:func:`ocp.assembly.compiled_function`: a
right-hand side an integrator evaluates), ``ocp-function FORMAT DIGEST SHA256(payload)``
and that Function's serialization.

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
#: the header's first word of an entry that holds one Function
MAGIC_FUNCTION = "ocp-function"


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


def _payload(folder: Path, digest: str, magic: str) -> str | None:
    """The serialization of the entry ``digest`` when its header is ``magic``'s, of this
    format and digest, and its checksum holds; else None."""
    try:
        text = entry_path(folder, digest).read_text()
    except (OSError, UnicodeDecodeError):
        return None
    header, _, payload = text.partition("\n")
    if header.split() != [magic, str(CACHE_FORMAT), digest, hashlib.sha256(payload.encode()).hexdigest()]:
        return None
    return payload


def _unpacked(payload: str, count: int) -> list | None:
    try:
        ds = ca.StringDeserializer(payload)
        return [ds.unpack() for _ in range(count)]
    except Exception:  # noqa: BLE001 -- a damaged entry is rebuilt, whatever CasADi raises
        return None


def read_entry(folder: Path, digest: str) -> BlockDerivatives | None:
    """The entry ``digest`` of the disk cache in ``folder``, or None when it is absent,
    unreadable, corrupted or another's."""
    payload = _payload(folder, digest, MAGIC)
    objects = None if payload is None else _unpacked(payload, 6)
    if objects is None:
        return None
    fn, grad, jac, jsp, hess, hsp = objects
    kinds = (ca.Function, ca.Function, ca.Function, ca.Sparsity, ca.Function, ca.Sparsity)
    if not all(isinstance(o, k) for o, k in zip((fn, grad, jac, jsp, hess, hsp), kinds)):
        return None
    return BlockDerivatives(fn, grad, jac, jsp, hess, hsp)


def _text(magic: str, digest: str, objects: tuple) -> str:
    """An entry as text: its header line (``magic``, the format, the digest, the payload's
    checksum), then the serialization of ``objects`` (read back by :func:`_payload`)."""
    ss = ca.StringSerializer()
    for obj in objects:
        ss.pack(obj)
    payload = ss.encode()
    return f"{magic} {CACHE_FORMAT} {digest} {hashlib.sha256(payload.encode()).hexdigest()}\n{payload}"


def entry_text(digest: str, d: BlockDerivatives) -> str:
    """The entry ``digest`` of ``d`` as text: its header line, then the serialization."""
    return _text(MAGIC, digest, (d.fn, d.grad, d.jac, d.jac_sparsity, d.hess, d.hess_sparsity))


def write_entry(folder: Path, digest: str, d: BlockDerivatives) -> None:
    """Write the entry atomically (temporary file, then rename); a failure is not an error."""
    _write(folder, digest, entry_text(digest, d))


def _write(folder: Path, digest: str, text: str) -> None:
    try:
        Path(folder).mkdir(parents=True, exist_ok=True)
        atomic_write_text(entry_path(folder, digest), text)
    except OSError:
        pass  # a read-only or full cache only costs the rebuild next time


def read_function_entry(folder: Path, digest: str) -> ca.Function | None:
    """The Function of the one-Function entry ``digest`` (:data:`MAGIC_FUNCTION`), or None
    when it is absent, unreadable, corrupted or another's."""
    payload = _payload(folder, digest, MAGIC_FUNCTION)
    objects = None if payload is None else _unpacked(payload, 1)
    return objects[0] if objects and isinstance(objects[0], ca.Function) else None


def write_function_entry(folder: Path, digest: str, fn: ca.Function) -> None:
    """Write the one-Function entry atomically; a failure is not an error."""
    _write(folder, digest, _text(MAGIC_FUNCTION, digest, (fn,)))


#: the Functions of a block entry that are compiled (``fn`` stays in the VM: Ipopt's
#: multiplier computation differentiates through it)
COMPILED_PARTS = ("grad", "jac", "hess")
#: the part name of a one-Function entry's compiled Function
FUNCTION_PART = "fn"


def compilable(folder: Path, digest: str) -> dict[str, ca.Function] | None:
    """What the entry ``digest`` compiles, by part: a block entry's derivatives
    (:data:`COMPILED_PARTS`), or a one-Function entry's Function (:data:`FUNCTION_PART`);
    None when it is neither."""
    d = read_entry(folder, digest)
    if d is not None:
        return {part: getattr(d, part) for part in COMPILED_PARTS}
    fn = read_function_entry(folder, digest)
    return None if fn is None else {FUNCTION_PART: fn}
