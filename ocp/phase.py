"""Declarative pieces of a multi-phase optimal control problem of a second-order system.

Inside a phase the unknowns at every collocation point are the coordinates ``y``,
their rates ``v = ẏ``, the accelerations ``a``, the controls ``u`` and the
constraint forces ``f``; the dynamics are the implicit residual

    r(y, v, a, u, f) = 0,

enforced at every collocation point (no inverse of the mass matrix is needed).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

PATH_WHERE = ("all", "after_start", "nodes", "start", "end", "middle")


@dataclass(frozen=True)
class Constraint:
    """lb ≤ fn(…) ≤ ub.

    Attributes
    ----------
    name : label used in reports
    fn : Function of (y, v, a, u, f, p) for a phase, or of
        (y_minus, v_minus, y_plus, v_plus, lam, p) for a transition
    lb, ub : bounds (scalars broadcast to the output size); equal for an equality
    where : for a phase, 'all' collocation points, the mesh 'nodes', the nodes after
        the first ('after_start', for what the incoming transition already fixes), or
        the 'start', 'end' or 'middle' node
    timed : for a phase, ``fn`` takes two more inputs after p: the point's normalized
        time s ∈ [0, 1] in its phase, and τ, the duration of every phase of the problem as
        a fraction of the period (n_phases × 1; decision variables where free), so that a
        constraint may follow a profile in time, even across phases: the point's time
        since the start of phase k's predecessor j is (τ_j + s·τ_k)·T
    """

    name: str
    fn: ca.Function
    lb: float | np.ndarray = 0.0
    ub: float | np.ndarray = np.inf
    where: str = "all"
    timed: bool = False

    def __post_init__(self) -> None:
        if self.where not in PATH_WHERE:
            raise ValueError(f"{self.name}: where must be one of {PATH_WHERE}, got {self.where!r}")
        if self.timed and (self.fn.n_in() != 8 or self.fn.size1_in(6) != 1):
            raise ValueError(f"{self.name}: a timed constraint takes (y, v, a, u, f, p, s, tau)")

    def __call__(self, point: list, s=None, tau=None):
        """The constraint at a collocation point (y, v, a, u, f, p), at time s with the
        duration fractions tau when it is timed."""
        return self.fn(*point, s, tau) if self.timed else self.fn(*point)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        n = self.fn.size1_out(0)
        return (np.broadcast_to(np.asarray(self.lb, float), (n,)).copy(),
                np.broadcast_to(np.asarray(self.ub, float), (n,)).copy())


@dataclass(frozen=True)
class Phase:
    """One phase: implicit dynamics, running cost, path constraints and a mesh.

    Attributes
    ----------
    name : label
    ny, nu, nf : sizes of the coordinates, controls and constraint forces
    dynamics : Function (y, v, a, u, f, p) → residual, zero on the motion
    running_cost : Function (y, v, a, u, f, p) → L (scalar); the cost is ∫ L dt
    intervals : number of mesh intervals
    duration : fixed fraction of the problem's period, or (lower, upper) bounds of a
        free fraction
    constraints : path and point constraints
    bounds : optional box bounds {'y'|'v'|'a'|'u'|'f': (lb, ub)}
    mesh : optional relative widths of the ``intervals`` (any positive scale); uniform if
        ``None``.  A mesh graded towards where the solution changes fast (say, before an
        impact) cuts the integration error there.
    """

    name: str
    ny: int
    nu: int
    nf: int
    dynamics: ca.Function
    running_cost: ca.Function
    intervals: int
    duration: float | tuple[float, float]
    constraints: tuple[Constraint, ...] = ()
    bounds: dict = field(default_factory=dict)
    mesh: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if self.intervals < 1:
            raise ValueError(f"{self.name}: intervals must be >= 1, got {self.intervals}")
        if self.mesh is not None and (len(self.mesh) != self.intervals or min(self.mesh) <= 0):
            raise ValueError(f"{self.name}: mesh needs {self.intervals} positive widths")
        sizes = (self.ny, self.ny, self.ny, self.nu, self.nf)
        for fn in (self.dynamics, self.running_cost):
            got = tuple(fn.size1_in(i) for i in range(fn.n_in() - 1))
            if got != sizes:
                raise ValueError(f"{self.name}: {fn.name()} takes sizes {got}, expected {sizes}")

    @property
    def widths(self) -> np.ndarray:
        """Interval widths as fractions of the phase duration (they sum to 1)."""
        w = np.ones(self.intervals) if self.mesh is None else np.asarray(self.mesh, float)
        return w / w.sum()

    @property
    def edges(self) -> np.ndarray:
        """Normalized node times s_k ∈ [0, 1]."""
        return np.concatenate([[0.0], np.cumsum(self.widths)])

    def inner_times(self, taus: tuple[float, ...]) -> np.ndarray:
        """Normalized times of the inner collocation points at ``taus`` of every interval,
        interval by interval (the order of the inner decision variables)."""
        e, w = self.edges, self.widths
        return (e[:-1, None] + w[:, None] * np.asarray(taus, float)[None, :]).ravel()

    @property
    def free_duration(self) -> bool:
        return isinstance(self.duration, tuple)


@dataclass(frozen=True)
class Transition:
    """Links the end of a phase to the start of the next (the last one to the first).

    ``residual(y_minus, v_minus, y_plus, v_plus, lam, p) = 0`` with ``lam`` extra unknowns
    (for example impact impulses).  A continuous transition is y⁺ = y⁻, v⁺ = v⁻.
    """

    name: str
    residual: ca.Function
    n_lambda: int = 0
    constraints: tuple[Constraint, ...] = ()

    @staticmethod
    def continuous(name: str, ny: int, n_params: int = 0) -> "Transition":
        ym, vm, yp, vp = (ca.SX.sym(s, ny) for s in ("ym", "vm", "yp", "vp"))
        lam, p = ca.SX.sym("lam", 0), ca.SX.sym("p", n_params)
        fn = ca.Function(name, [ym, vm, yp, vp, lam, p], [ca.vertcat(yp - ym, vp - vm)])
        return Transition(name, fn, 0)
