"""Declarative pieces of a multi-phase optimal control problem of a second-order system.

Inside a phase the unknowns at every collocation point are the coordinates ``y``,
their rates ``v = ẏ``, the accelerations ``a``, the controls ``u`` and the
constraint forces ``f``; the dynamics are the implicit residual

    r(y, v, a, u, f) = 0,

enforced at every collocation point (no inverse of the mass matrix is needed).

Calling convention of the Functions.  A phase's Functions take the point
(y, v, a, u, f, p), with p the NLP parameters; a timed constraint then takes (s, τ); a
transition's take (y⁻, v⁻, y⁺, v⁺, λ, p).  A :class:`Phase` or :class:`Transition` that
declares static vectors (``static``, names of :class:`~ocp.static.StaticVariable`) passes
their values θ after those, in the declared order, to each of its Functions that has the
inputs for them; a Function with none of them keeps the signature above.  Each Function
takes all the declared vectors or none.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ocp.names import function_name

PATH_WHERE = ("all", "after_start", "nodes", "start", "end", "middle")


def call(fn: ca.Function, args: list, static: tuple = ()):
    """``fn(*args, *static)`` if ``fn`` takes the static values, else ``fn(*args)``."""
    return fn(*args, *static) if fn.n_in() > len(args) else fn(*args)


def check_arity(fn: ca.Function, base: int, static: tuple[str, ...], what: str) -> None:
    """Refuse a Function that takes neither ``base`` inputs nor ``base`` + one per static
    vector."""
    if fn.n_in() not in (base, base + len(static)):
        raise ValueError(f"{what}: {fn.name()} takes {fn.n_in()} inputs, expected {base} or "
                         f"{base + len(static)} (with the static vectors {list(static)})")


def check_static_names(owner: str, static: tuple[str, ...]) -> None:
    if len(set(static)) != len(static):
        raise ValueError(f"{owner}: static names repeat: {list(static)}")


@dataclass(frozen=True)
class Constraint:
    """lb ≤ fn(…) ≤ ub.

    Attributes
    ----------
    name : label used in reports
    fn : Function of (y, v, a, u, f, p) for a phase, or of
        (y_minus, v_minus, y_plus, v_plus, lam, p) for a transition, then of the owner's
        static vectors if it takes them (see the module docstring)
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
        if self.timed and (self.fn.n_in() < 8 or self.fn.size1_in(6) != 1):
            raise ValueError(f"{self.name}: a timed constraint takes (y, v, a, u, f, p, s, tau)")

    @property
    def arity(self) -> int:
        """Number of inputs before the static vectors: 6, or 8 when timed."""
        return 8 if self.timed else 6

    def __call__(self, point: list, s=None, tau=None, static: tuple = ()):
        """The constraint at a collocation point (y, v, a, u, f, p), at time s with the
        duration fractions tau when it is timed, with the owner's static values
        ``static`` if it takes them."""
        return call(self.fn, list(point) + ([s, tau] if self.timed else []), static)

    def check(self, owner: str, static: tuple[str, ...]) -> None:
        check_arity(self.fn, self.arity, static, f"{owner}: {self.name}")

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
    dynamics : Function (y, v, a, u, f, p[, θ…]) → residual, zero on the motion
    running_cost : Function (y, v, a, u, f, p[, θ…]) → L (scalar); the cost is ∫ L dt
    intervals : number of mesh intervals
    duration : fixed fraction of the problem's period, or (lower, upper) bounds of a
        free fraction
    constraints : path and point constraints
    bounds : optional box bounds {'y'|'v'|'a'|'u'|'f': (lb, ub)}
    mesh : optional relative widths of the ``intervals`` (any positive scale); uniform if
        ``None``.  A mesh graded towards where the solution changes fast (say, before an
        impact) cuts the integration error there.
    static : names of the static vectors θ… that this phase's Functions take after p
        (after s, τ for a timed constraint), in this order; see the module docstring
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
    static: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.intervals < 1:
            raise ValueError(f"{self.name}: intervals must be >= 1, got {self.intervals}")
        if self.mesh is not None and (len(self.mesh) != self.intervals or min(self.mesh) <= 0):
            raise ValueError(f"{self.name}: mesh needs {self.intervals} positive widths")
        sizes = (self.ny, self.ny, self.ny, self.nu, self.nf)
        check_static_names(self.name, self.static)
        for fn in (self.dynamics, self.running_cost):
            check_arity(fn, 6, self.static, self.name)
            got = tuple(fn.size1_in(i) for i in range(5))
            if got != sizes:
                raise ValueError(f"{self.name}: {fn.name()} takes sizes {got}, expected {sizes}")
        for c in self.constraints:
            c.check(self.name, self.static)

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

    ``residual(y_minus, v_minus, y_plus, v_plus, lam, p[, θ…]) = 0`` with ``lam`` extra
    unknowns (for example impact impulses), and the static vectors θ named in ``static``
    if it takes them; its constraints follow the same rule.  A continuous transition is
    y⁺ = y⁻, v⁺ = v⁻.
    """

    name: str
    residual: ca.Function
    n_lambda: int = 0
    constraints: tuple[Constraint, ...] = ()
    static: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        check_static_names(self.name, self.static)
        check_arity(self.residual, 6, self.static, self.name)
        for c in self.constraints:
            if c.timed:
                raise ValueError(f"{self.name}: {c.name}: a transition has no timed constraints")
            c.check(self.name, self.static)

    @staticmethod
    def continuous(name: str, ny: int, n_params: int = 0) -> "Transition":
        ym, vm, yp, vp = (ca.SX.sym(s, ny) for s in ("ym", "vm", "yp", "vp"))
        lam, p = ca.SX.sym("lam", 0), ca.SX.sym("p", n_params)
        fn = ca.Function(function_name(name), [ym, vm, yp, vp, lam, p], [ca.vertcat(yp - ym, vp - vm)])
        return Transition(name, fn, 0)
