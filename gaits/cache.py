"""Where the toolkit's built derivatives persist between processes: the disk cache of
:mod:`ocp.assembly`, configured from the environment once per process.

:func:`configure_cache` sets it explicitly; the first NLP a :class:`gaits.solve.GaitSolver`
builds calls :func:`ensure_cache_configured`, which configures it from the environment
unless it already was (by :func:`configure_cache` or :func:`ocp.assembly.use_disk_cache`),
so that a solver never overrides a configuration it was not asked to change.
"""
from __future__ import annotations

import os
from pathlib import Path

from gaits.version import VERSION
from ocp.assembly import disk_cache_configured, use_disk_cache
from ocp.diskcache import parse_size

#: Environment variable naming the folder of the cache of built derivatives ('none': no disk
#: cache); by default $XDG_CACHE_HOME/biped-gaits, else ~/.cache/biped-gaits.
CACHE_ENV = "BIPED_CACHE_DIR"
#: Environment variable that switches off the compiled derivatives ('off', '0' or 'none');
#: by default they are compiled to C in the background once per cache entry and used by the
#: processes that follow (:mod:`ocp.compiled`; without a C compiler, never).
COMPILE_ENV = "BIPED_COMPILE"
#: Environment variable of the cache's size cap: ``500M``, ``2G``, a number of bytes, or
#: ``none`` (no cap); past it the least recently used entries are evicted (:mod:`ocp.diskcache`).
CAP_ENV = "BIPED_CACHE_MAX"
#: [bytes] the default cap: half of what an hour of ordinary use left without a cap (1.0 GB,
#: issue 22); an entry (derivatives and library) weighs 0.1 to 90 MB.
DEFAULT_CAP = 500 * 10**6


class CacheSettingError(ValueError):
    """An environment variable of the cache holds a value that means nothing."""


def cache_directory() -> Path | None:
    """Where built derivatives persist between processes (:data:`CACHE_ENV`), None if off."""
    given = os.environ.get(CACHE_ENV)
    if given is not None:
        return None if given.strip().lower() in ("", "none", "off") else Path(given)
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "biped-gaits"


def compile_enabled() -> bool:
    """Whether built derivatives are compiled to C (:data:`COMPILE_ENV`)."""
    return os.environ.get(COMPILE_ENV, "on").strip().lower() not in ("off", "0", "none", "no")


def cache_cap() -> int | None:
    """The cache's size cap [bytes] (:data:`CAP_ENV`, default :data:`DEFAULT_CAP`), None for none."""
    given = os.environ.get(CAP_ENV)
    if given is None or not given.strip():
        return DEFAULT_CAP
    try:
        return parse_size(given)
    except ValueError as exc:
        raise CacheSettingError(f"{CAP_ENV}: {exc}") from None


def configure_cache() -> None:
    """The disk cache of this process from the environment (:func:`cache_directory`,
    :func:`compile_enabled`, :func:`cache_cap`), its keys salted with the package version."""
    use_disk_cache(cache_directory(), salt=f"biped-gaits {VERSION}", compile=compile_enabled(), cap=cache_cap())


def ensure_cache_configured() -> None:
    """:func:`configure_cache`, unless the disk cache of this process is configured already."""
    if not disk_cache_configured():
        configure_cache()
