"""The disk cache's size cap: least-recently-used eviction of whole entries, and its usage.

An entry of the cache (:mod:`ocp.entries`) is the group of files named by one digest D:

* ``D.casadi``, the serialized derivatives;
* ``D.so``, their compiled library, and ``D.so.failed``, a failed compile's record
  (:mod:`ocp.compiled`).

Its last use is the newest modification time of its files: every hit of
:func:`ocp.assembly.block_derivatives` on disk touches ``D.casadi`` (:func:`touch`), because
access times are not kept on most mounts (``relatime``, ``noatime``).  :func:`evict` removes
whole entries, the least recently used first, until the files sum to at most the cap:

    size = Σ_entries Σ_files st_size  ≤  cap  [bytes]

Eviction is safe while other processes read or write the same folder:

* a reader opens ``D.casadi`` and reads it whole (:func:`ocp.entries.read_entry`): an entry
  removed before the open is absent (rebuilt, then rewritten), one removed after it is read
  whole (POSIX keeps an open file's data until it is closed);
* a library already loaded stays mapped when it is removed; one removed between its
  ``exists`` and its ``dlopen`` fails to load, and the virtual machine is used instead;
* a running compile's lock ``D.so.lock`` and the temporary files of writers in progress
  (``.NAME.*.tmp``, ``.DIGEST.cc.*/``) are never removed unless older than
  :data:`STALE` seconds (a writer that died), so no writer loses its file before its rename;
* two processes that evict at once only race on ``unlink``, and a file already gone is skipped.
"""
from __future__ import annotations

import os
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

#: [s] a temporary file or lock older than this belongs to a writer that died
STALE = 600.0
#: suffixes of the files of one entry (``DIGEST`` + suffix)
ENTRY_SUFFIXES = (".casadi", ".so", ".so.failed")
#: suffix of a running compile's lock (never counted as the entry's, never evicted while fresh)
LOCK_SUFFIX = ".so.lock"


@dataclass(frozen=True)
class Entry:
    """One entry of the cache: its digest, files, total size [bytes] and last use [s since the epoch]."""

    digest: str
    files: tuple[Path, ...]
    size: int
    last_use: float


@dataclass(frozen=True)
class Usage:
    """What the cache in ``folder`` holds.

    size [bytes] is the sum over every file, the temporary ones included; ``entries`` the
    number of entries (digests), ``libraries`` how many of them are compiled.
    """

    folder: Path
    size: int
    entries: int
    libraries: int


def _digest_of(name: str) -> tuple[str, str] | None:
    """(digest, suffix) of an entry's file name, None for any other file."""
    for suffix in sorted(ENTRY_SUFFIXES, key=len, reverse=True):
        if name.endswith(suffix) and not name.startswith("."):
            return name[: -len(suffix)], suffix
    return None


def _stat(path: Path) -> os.stat_result | None:
    try:
        return path.stat()
    except OSError:
        return None


def entries(folder: str | Path) -> list[Entry]:
    """The entries of the cache in ``folder``, least recently used first (none if it is absent)."""
    files: dict[str, list[tuple[Path, os.stat_result]]] = {}
    try:
        names = os.listdir(folder)
    except OSError:
        return []
    for name in names:
        parsed = _digest_of(name)
        st = _stat(Path(folder) / name) if parsed else None
        if parsed and st is not None:
            files.setdefault(parsed[0], []).append((Path(folder) / name, st))
    out = [Entry(d, tuple(p for p, _ in fs), sum(st.st_size for _, st in fs), max(st.st_mtime for _, st in fs))
           for d, fs in files.items()]
    return sorted(out, key=lambda e: (e.last_use, e.digest))


def _tree_size(path: Path) -> int:
    """The bytes of the file ``path``, or of every file under the folder ``path`` (0 for one
    that another process removed meanwhile)."""
    try:
        if path.is_dir():
            return sum(_tree_size(p) for p in path.iterdir())
    except OSError:
        return 0
    st = _stat(path)
    return 0 if st is None else st.st_size


def usage(folder: str | Path) -> Usage:
    """The size of everything in ``folder`` [bytes], its entries and compiled libraries."""
    folder = Path(folder)
    listed = entries(folder)
    size = _tree_size(folder) if folder.is_dir() else 0
    libraries = sum(any(p.name.endswith(".so") for p in e.files) for e in listed)
    return Usage(folder, size, len(listed), libraries)


def touch(folder: str | Path, digest: str) -> None:
    """Mark the entry ``digest`` used now (its ``.casadi``'s modification time); a read-only
    cache is not an error."""
    try:
        os.utime(Path(folder) / f"{digest}.casadi")
    except OSError:
        pass


def _remove(path: Path) -> None:
    try:
        shutil.rmtree(path) if path.is_dir() else path.unlink()
    except FileNotFoundError:
        pass


def _remove_stale(folder: Path, now: float) -> None:
    """Remove the temporary files and locks of writers that died (older than :data:`STALE`)."""
    for path in folder.iterdir():
        if path.name.startswith(".") or path.name.endswith(LOCK_SUFFIX):
            st = _stat(path)
            if st is not None and now - st.st_mtime > STALE:
                _remove(path)


def evict(folder: str | Path, cap: int | None) -> list[str]:
    """Remove whole entries, least recently used first, until the cache in ``folder`` holds
    at most ``cap`` bytes (None: no cap); returns the digests removed.

    The temporary files of writers in progress count in the size but are not removed (see
    the module's docstring), so a cache can stay above its cap by them until they are renamed.
    """
    folder = Path(folder)
    if cap is None or not folder.is_dir():
        return []
    _remove_stale(folder, time.time())
    size = usage(folder).size
    removed = []
    for entry in entries(folder):
        if size <= cap:
            break
        for path in entry.files:
            _remove(path)
        size -= entry.size
        removed.append(entry.digest)
    return removed


def clear(folder: str | Path) -> list[str]:
    """Remove every entry of the cache in ``folder`` (and dead writers' leftovers); returns
    the digests removed.  A running compile's lock and fresh temporary files stay."""
    return evict(folder, 0)


def parse_size(text: str) -> int | None:
    """A size [bytes] written as ``500M``, ``2G``, ``750k``, ``1.5GB`` or a plain number of
    bytes (decimal units: k = 10³, M = 10⁶, G = 10⁹, T = 10¹²); ``none`` or ``off``: no cap (None).

    Raises ValueError for anything else, or a negative size.
    """
    word = text.strip().lower()
    if word in ("none", "off", "unlimited"):
        return None
    word = word[:-1] if word.endswith("b") else word
    scale = {"k": 10**3, "m": 10**6, "g": 10**9, "t": 10**12}.get(word[-1:], 1)
    number = word[:-1] if scale != 1 else word
    try:
        value = float(number)
    except ValueError:
        raise ValueError(f"{text!r} is not a size (e.g. 500M, 2G, or none)") from None
    if not value >= 0 or value == float("inf"):
        raise ValueError(f"{text!r} is not a size (e.g. 500M, 2G, or none)")
    return int(value * scale)
