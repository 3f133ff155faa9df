"""Static vectors: unknowns (or constants) that hold over the whole problem, all phases.

A static vector θ ∈ ℝⁿ is declared once, by name, and any block may use it: the mesh
intervals, the end nodes and node constraints of a phase, the transitions.  Examples are a
design parameter (a spring stiffness, a knee radius), a constant force, the step length,
and the phases' duration fractions τ, which :class:`~ocp.problem.MultiPhaseProblem`
declares itself under the name :data:`DURATIONS`.

Entry by entry, with the scale σ > 0:

* a **free** entry (lb < ub) is the NLP variable ξ = θ/σ, bounded by lb/σ ≤ ξ ≤ ub/σ
  and started at guess/σ; the blocks see θ = σ·ξ, so that a scale of the order of the
  value gives Ipopt a variable of order one;
* a **fixed** entry (lb = ub) is a constant θ = lb: no NLP variable, it reaches the blocks
  as numeric data (like a fixed phase duration).

A block that uses θ holds the free entries its expressions depend on among its local
variables z, once per instance, and the fixed ones in its data w; the derivatives of the
many blocks that share an entry are summed by the assembly (:mod:`ocp.assembly`) like
those of any shared variable:

    ∂g/∂ξ_j = σ_j·∂g/∂θ_j,      ∇²_ξ L = Σ_{blocks b, instances i} P_biᵀ·∇²_z L_bi·P_bi.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import casadi as ca
import numpy as np

#: Name of the static vector of the phases' duration fractions τ (n_phases × 1).
DURATIONS = "tau"


@dataclass(frozen=True)
class StaticVariable:
    """A vector constant over the whole problem, with bounds, a scale and a guess.

    Attributes
    ----------
    name : how phases and transitions name it (a Python identifier; not ``"tau"``, which
        is the duration fractions')
    size : n, its number of entries
    lb, ub : bounds of the value θ (scalars broadcast to n entries); an entry with
        lb = ub is a constant, not an NLP variable
    scale : σ > 0 (broadcast); the NLP variable is ξ = θ/σ
    guess : the value θ where the solve starts unless the guess carries another
    """

    name: str
    size: int = 1
    lb: float | np.ndarray = -np.inf
    ub: float | np.ndarray = np.inf
    scale: float | np.ndarray = 1.0
    guess: float | np.ndarray = 0.0

    def __post_init__(self) -> None:
        if not self.name.isidentifier():
            raise ValueError(f"static {self.name!r}: the name must be an identifier")
        if self.size < 1:
            raise ValueError(f"static {self.name}: size must be >= 1, got {self.size}")
        for key in ("lb", "ub", "scale", "guess"):
            try:
                self.vector(getattr(self, key))
            except ValueError:
                raise ValueError(f"static {self.name}: {key} does not broadcast to "
                                 f"{self.size} entries") from None
        lb, ub, scale = self.vector(self.lb), self.vector(self.ub), self.vector(self.scale)
        if np.any(lb > ub) or np.any(np.isinf(lb) & (lb == ub)):
            raise ValueError(f"static {self.name}: needs lb <= ub, finite where they are equal")
        if not np.all((scale > 0) & np.isfinite(scale)):
            raise ValueError(f"static {self.name}: scale must be positive and finite")

    def vector(self, value) -> np.ndarray:
        """``value`` broadcast to the n entries (float)."""
        return np.broadcast_to(np.asarray(value, float).ravel(), (self.size,)).copy()

    @property
    def free(self) -> np.ndarray:
        """Mask of the entries that are NLP variables (lb < ub)."""
        return self.vector(self.lb) < self.vector(self.ub)


@dataclass(frozen=True)
class StaticInputs:
    """The static vectors that one kind of block uses, split into its z and w.

    Attributes
    ----------
    names : the vectors, in order, each once
    index : positions in x of their free entries (the block's local variables, one per
        instance)
    data : values of their fixed entries (the block's data, the same in every instance)
    build : ``build(z_s, w_s)`` → {name: θ as an SX column}, θ = σ·ξ on the free entries
        z_s and the constants w_s on the fixed ones
    """

    names: tuple[str, ...]
    index: np.ndarray
    data: np.ndarray
    build: Callable[[ca.SX, ca.SX], dict[str, ca.SX]]


class StaticLayout:
    """Where the static vectors' free entries lie in x, and how blocks and results read them.

    Parameters
    ----------
    variables : the static vectors, each name once
    add : ``add(shape, lb, ub)`` → positions in x, the NLP's variable allocator; called
        once per vector with free entries, for (n_free, 1) scaled variables
    """

    def __init__(self, variables: list[StaticVariable], add) -> None:
        names = [v.name for v in variables]
        if len(set(names)) != len(names):
            raise ValueError(f"static: names must be unique, got {names}")
        self.variables = {v.name: v for v in variables}
        self.index: dict[str, np.ndarray] = {}
        for v in variables:
            free, scale = v.free, v.vector(v.scale)
            lb, ub = v.vector(v.lb)[free] / scale[free], v.vector(v.ub)[free] / scale[free]
            self.index[v.name] = add((int(free.sum()), 1), lb, ub)[:, 0] if free.any() \
                else np.zeros(0, int)

    def __contains__(self, name: str) -> bool:
        return name in self.variables

    def inputs(self, names) -> StaticInputs:
        """The :class:`StaticInputs` of a block that uses the vectors ``names`` (repeats
        are dropped, so that no variable appears twice in one instance)."""
        names = tuple(dict.fromkeys(names))
        unknown = [n for n in names if n not in self.variables]
        if unknown:
            raise ValueError(f"static: {unknown} not declared (have {list(self.variables)})")
        vs = [self.variables[n] for n in names]
        index = np.concatenate([self.index[n] for n in names]).astype(int) if names \
            else np.zeros(0, int)
        data = np.concatenate([v.vector(v.lb)[~v.free] for v in vs]) if vs else np.zeros(0)

        def build(z_s: ca.SX, w_s: ca.SX) -> dict[str, ca.SX]:
            out, kz, kw = {}, 0, 0
            for v in vs:
                scale, entries = v.vector(v.scale), []
                for j, free in enumerate(v.free):
                    if free:  # θ = σ·ξ (written as ξ itself when σ = 1)
                        entries.append(z_s[kz] if scale[j] == 1 else float(scale[j]) * z_s[kz])
                        kz += 1
                    else:
                        entries.append(w_s[kw])
                        kw += 1
                out[v.name] = ca.vertcat(*entries)
            return out
        return StaticInputs(names, index, data, build)

    def start(self, name: str, value=None) -> np.ndarray:
        """The start θ₀ of ``name``: ``value`` (its declared guess when ``None``) clipped to
        the bounds, so the constant on the fixed entries."""
        v = self.variables[name]
        return np.clip(v.vector(v.guess if value is None else value), v.vector(v.lb), v.vector(v.ub))

    def initial(self, name: str, value=None) -> np.ndarray:
        """Start ξ₀ = θ₀/σ of the free entries of ``name`` (see :meth:`start`)."""
        v = self.variables[name]
        return (self.start(name, value) / v.vector(v.scale))[v.free]

    def values(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """Every vector's value θ at the NLP point x: σ·ξ where free, the constant where
        fixed."""
        out = {}
        for name, v in self.variables.items():
            theta, free = v.vector(v.lb), v.free
            theta[free] = v.vector(v.scale)[free] * np.asarray(x, float)[self.index[name]]
            out[name] = theta
        return out
