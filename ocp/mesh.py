"""Meshes of a multi-phase problem: how many intervals, and how wide, in each phase.

A mesh is either a number of intervals for the whole problem (its split between the
phases is the caller's), or per phase the relative widths of its intervals, any positive
scale (a phase's widths w_1 … w_n give interval j the share w_j / Σ w of the phase's duration).
"""
from __future__ import annotations

import numpy as np

from ocp.solution import Result

#: A mesh: intervals in all, or per phase the relative widths of its intervals.
Mesh = int | tuple[tuple[float, ...], ...]


def mesh_key(mesh: Mesh) -> Mesh:
    """A hashable, scale-free form of ``mesh``: each phase's widths w_j / Σ w, rounded to
    12 digits, so that the same mesh given twice (at any scale) has one key."""
    if isinstance(mesh, (int, np.integer)):
        return int(mesh)
    return tuple(tuple(round(w / sum(ph), 12) for w in ph) for ph in mesh)


def mesh_size(mesh: Mesh) -> int:
    """Intervals of a mesh, over all its phases."""
    return int(mesh) if isinstance(mesh, (int, np.integer)) else sum(len(ph) for ph in mesh)


def result_mesh(res: Result) -> tuple[tuple[float, ...], ...]:
    """Per phase, the relative widths s_{k+1} − s_k of the intervals a result was solved on
    (s ∈ [0, 1], the normalized time of its nodes)."""
    return tuple(tuple(np.diff(ph.s[ph.is_node]).tolist()) for ph in res.phases)


def split_mesh(mesh: tuple[tuple[float, ...], ...], counts: list[np.ndarray]) -> tuple[tuple[float, ...], ...]:
    """``mesh`` (per phase, relative widths) with interval j of each phase cut into
    ``counts[phase][j]`` equal pieces of width w_j / counts[phase][j]."""
    if len(counts) != len(mesh) or any(len(c) != len(ph) for c, ph in zip(counts, mesh)):
        raise ValueError("split_mesh: one count per interval of every phase")
    return tuple(tuple(w / k for w, k in zip(ph, c) for _ in range(int(k))) for ph, c in zip(mesh, counts))


def counts_by_share(total: int, shares, least: int = 2) -> list[int]:
    """``total`` intervals split between phases in proportion to ``shares`` (any positive
    scale), each phase at least ``least``: n_k = max(least, ⌊total·s_k⌋), then one more to the
    largest remainders total·s_k − n_k (or one less from the smallest, above ``least``) until
    Σ n_k = total."""
    s = np.asarray(shares, dtype=float)
    if s.ndim != 1 or len(s) == 0 or not np.all(s > 0):
        raise ValueError("counts_by_share: shares must be positive")
    if total < least * len(s):
        raise ValueError(f"counts_by_share: {total} intervals cannot give {len(s)} phases {least} each")
    exact = total * s / s.sum()
    counts = np.maximum(least, np.floor(exact)).astype(int)
    while counts.sum() < total:
        counts[int(np.argmax(exact - counts))] += 1
    while counts.sum() > total:
        above = np.where(counts > least, exact - counts, np.inf)
        counts[int(np.argmin(above))] -= 1
    return counts.tolist()
