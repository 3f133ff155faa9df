"""Direct-collocation transcriptions of a second-order system ÿ = a (implicit dynamics).

A transcription fixes, on one mesh interval [t_k, t_k + h], where the dynamics are
collocated, how the states (y, v = ẏ) at the nodes are linked by the accelerations
``a`` (the defects), and how a running cost is integrated.  Both classes share one
interface so that a problem is built once and transcribed by either.
"""
from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
from numpy.polynomial import Polynomial, legendre


def lagrange_basis(taus, j: int, s):
    """The j-th Lagrange basis polynomial through the points ``taus`` at ``s`` (a number, an
    array or a CasADi expression):

        ℓ_j(s) = Π_{k ≠ j} (s − τ_k) / (τ_j − τ_k),   so that ℓ_j(τ_i) = δ_ij and
        p(s) = Σ_j p(τ_j)·ℓ_j(s) for every polynomial p of degree < len(taus).
    """
    out = 1
    for k, tk in enumerate(taus):
        if k != j:
            out = out * (s - tk) / (taus[j] - tk)
    return out


def lagrange_weights(taus, s: float) -> np.ndarray:
    """[ℓ_0(s), …, ℓ_n(s)] (:func:`lagrange_basis`): the values at ``taus`` times these
    weights interpolate at ``s``."""
    return np.array([lagrange_basis(taus, j, s) for j in range(len(taus))])


class Transcription(ABC):
    """Interface of a collocation scheme on one interval of length h [s]."""

    #: Short name used on the command line.
    name: str = ""
    #: Normalized times τ ∈ (0, 1) of the collocation points strictly inside an interval.
    inner_tau: tuple[float, ...] = ()
    #: Order of accuracy of the state trajectory (global error O(h^order)).
    order: int = 0
    #: Conditions on the controls u imposed at a phase's first node only (each of u's size;
    #: Radau: its control at the first node, which no collocation point of the interval
    #: holds, from the interval's interpolant, :meth:`start_rows`).
    start_conditions: int = 0

    @property
    def n_inner(self) -> int:
        return len(self.inner_tau)

    @property
    def control_points(self) -> tuple[int, ...]:
        """The points of an interval (0: its start node, 1…n_inner: the inner points,
        n_inner + 1: its end node) whose accelerations and controls the scheme's interpolant
        passes through: all of them, by default."""
        return tuple(range(self.n_inner + 2))

    @property
    def control_tau(self) -> tuple[float, ...]:
        """The normalized times of :attr:`control_points`."""
        taus = (0.0, *self.inner_tau, 1.0)
        return tuple(taus[k] for k in self.control_points)

    @abstractmethod
    def inner_states(self, h, y0, v0, a0, y1, v1, a1, a_inner=()) -> list[tuple]:
        """States (y, v) at the inner points, from the interpolant of the node values (and
        of the inner accelerations, for the schemes that need them)."""

    def start_rows(self, u0, u_inner: list, u1) -> list:
        """The :attr:`start_conditions` expressions that vanish at a phase's first node."""
        return []

    @abstractmethod
    def defects(self, h, y0, v0, a0, y1, v1, a1, a_inner: list) -> list:
        """Expressions that vanish when the interval is integrated consistently."""

    @abstractmethod
    def quadrature(self, h, L0, L_inner: list, L1):
        """∫ L dt over the interval from the values at the collocation points."""

    @abstractmethod
    def interpolate(self, tau: np.ndarray, h: float, y0, v0, a0, y1, v1, a1, a_inner: list,
                    u0, u_inner: list, u1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(y, v, u) at normalized times ``tau`` ∈ [0, 1], from the scheme's own interpolant."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class Trapezoidal(Transcription):
    """Trapezoidal collocation, second order.

    Defects on [t_k, t_{k+1}], h = t_{k+1} − t_k:

        y_{k+1} − y_k − h/2·(v_k + v_{k+1}) = 0
        v_{k+1} − v_k − h/2·(a_k + a_{k+1}) = 0

    Cost quadrature ∫L dt ≈ h/2·(L_k + L_{k+1}).  Accelerations, controls and forces are
    linear between the nodes; the position is the quadratic with those velocities.
    """

    name = "trapezoidal"
    inner_tau = ()
    order = 2

    def inner_states(self, h, y0, v0, a0, y1, v1, a1, a_inner=()):
        return []

    def defects(self, h, y0, v0, a0, y1, v1, a1, a_inner):
        return [y1 - y0 - h / 2 * (v0 + v1), v1 - v0 - h / 2 * (a0 + a1)]

    def quadrature(self, h, L0, L_inner, L1):
        return h / 2 * (L0 + L1)

    def interpolate(self, tau, h, y0, v0, a0, y1, v1, a1, a_inner, u0, u_inner, u1):
        t = np.asarray(tau)[:, None] * h
        v = v0 + (v1 - v0) * t / h
        y = y0 + v0 * t + (v1 - v0) * t**2 / (2 * h)
        u = u0 + (u1 - u0) * t / h
        return y, v, u


class HermiteSimpson(Transcription):
    """Hermite–Simpson collocation (compressed form), fourth order.

    The midpoint states come from the cubic Hermite interpolant of the node values,

        y_m = (y_k + y_{k+1})/2 + h/8·(v_k − v_{k+1})
        v_m = (v_k + v_{k+1})/2 + h/8·(a_k − a_{k+1}),

    the dynamics are collocated at the nodes and the midpoint (with its own a_m, u_m, F_m),
    and Simpson's rule gives the defects

        y_{k+1} − y_k − h/6·(v_k + 4·v_m + v_{k+1}) = 0
        v_{k+1} − v_k − h/6·(a_k + 4·a_m + a_{k+1}) = 0

    and the cost ∫L dt ≈ h/6·(L_k + 4·L_m + L_{k+1}).  Controls are quadratic in time
    through (u_k, u_m, u_{k+1}).
    """

    name = "hermite-simpson"
    inner_tau = (0.5,)
    order = 4

    def inner_states(self, h, y0, v0, a0, y1, v1, a1, a_inner=()):
        ym = (y0 + y1) / 2 + h / 8 * (v0 - v1)
        vm = (v0 + v1) / 2 + h / 8 * (a0 - a1)
        return [(ym, vm)]

    def defects(self, h, y0, v0, a0, y1, v1, a1, a_inner):
        (ym, vm), = self.inner_states(h, y0, v0, a0, y1, v1, a1)
        am = a_inner[0]
        return [y1 - y0 - h / 6 * (v0 + 4 * vm + v1), v1 - v0 - h / 6 * (a0 + 4 * am + a1)]

    def quadrature(self, h, L0, L_inner, L1):
        return h / 6 * (L0 + 4 * L_inner[0] + L1)

    def interpolate(self, tau, h, y0, v0, a0, y1, v1, a1, a_inner, u0, u_inner, u1):
        s = np.asarray(tau)[:, None]
        am, um = a_inner[0], u_inner[0]
        # acceleration: quadratic through (a0, am, a1); integrate twice from (y0, v0)
        c1 = -3 * a0 + 4 * am - a1
        c2 = 2 * a0 - 4 * am + 2 * a1
        v = v0 + h * (a0 * s + c1 * s**2 / 2 + c2 * s**3 / 3)
        y = y0 + h * v0 * s + h**2 * (a0 * s**2 / 2 + c1 * s**3 / 6 + c2 * s**4 / 12)
        u = u0 + (-3 * u0 + 4 * um - u1) * s + (2 * u0 - 4 * um + 2 * u1) * s**2
        return y, v, u


def radau_points(stages: int) -> tuple[float, ...]:
    """The Legendre–Gauss–Radau points τ_1 < … < τ_s = 1 of [0, 1] (Radau IIA): the roots
    of P_s(x) − P_{s−1}(x), P the Legendre polynomials, at τ = (x + 1)/2."""
    x = legendre.Legendre.basis(stages) - legendre.Legendre.basis(stages - 1)
    tau = np.sort((np.real(x.roots()) + 1) / 2)
    return (*(float(t) for t in tau[:-1]), 1.0)  # the last root is 1 up to rounding


def _combine(weights, values):
    """Σ_j weights_j·values_j, for numbers, arrays or CasADi expressions."""
    out = 0
    for w, x in zip(weights, values):
        out = out + float(w) * x
    return out


class Radau(Transcription):
    """Legendre–Gauss–Radau collocation (Radau IIA) with s stages, order 2s − 1.

    The s collocation points of an interval are the Radau points τ_1 < … < τ_s = 1
    (:func:`radau_points`): s − 1 inner points and the end node (the start node is the end
    of the interval before).  With ℓ_j the Lagrange basis through them and
    A_ij = ∫_0^{τ_i} ℓ_j(σ) dσ, b_j = A_sj, the stages of the first-order system (y, v)
    with v̇ = a are

        V_i = v_0 + h·Σ_j A_ij·a_j,
        Y_i = y_0 + h·Σ_k A_ik·V_k = y_0 + h·τ_i·v_0 + h²·Σ_j (A²)_ij·a_j,

    the inner states (compressed form: only a, u, f are variables at the inner points);
    the defects are (y_1, v_1) = (Y_s, V_s), and the cost ∫L dt ≈ h·Σ_j b_j·L(τ_j), exact
    for polynomials of degree 2s − 2.  The interpolant: a and u are the polynomials of
    degree s − 1 through their values at the τ_j, v(τ) = v_0 + h·Σ_j a_j·∫_0^τ ℓ_j and
    y(τ) = y_0 + h·Σ_k V_k·∫_0^τ ℓ_k, which meet (Y_i, V_i) at every point.  The start
    node is no collocation point of its interval: at a phase's first node (where no
    interval ends) the control is the interval's polynomial extrapolated to τ = 0,
    u_0 = Σ_j ℓ_j(0)·u_j (:meth:`start_rows`), which leaves the accelerations and forces
    there to the dynamics.  Between intervals u (and a) may jump, as in every Radau scheme.
    """

    stages: int = 3
    start_conditions = 1

    def __init__(self) -> None:
        self.tau = radau_points(self.stages)
        self.inner_tau = self.tau[:-1]
        self.order = 2 * self.stages - 1
        self.basis = [Polynomial.fromroots([t for t in self.tau if t != tj])
                      / np.prod([tj - t for t in self.tau if t != tj]) for tj in self.tau]
        #: A_ij = ∫_0^{τ_i} ℓ_j(σ) dσ, the Radau IIA matrix (s, s), and A² [dimensionless]
        self.A = np.array([[lj.integ()(ti) for lj in self.basis] for ti in self.tau])
        self.A2 = self.A @ self.A

    @property
    def control_points(self) -> tuple[int, ...]:
        return tuple(range(1, self.n_inner + 2))

    def inner_states(self, h, y0, v0, a0, y1, v1, a1, a_inner=()):
        a = [*a_inner, a1]
        return [(y0 + h * ti * v0 + h**2 * _combine(self.A2[i], a), v0 + h * _combine(self.A[i], a))
                for i, ti in enumerate(self.inner_tau)]

    def defects(self, h, y0, v0, a0, y1, v1, a1, a_inner):
        a = [*a_inner, a1]
        return [y1 - y0 - h * v0 - h**2 * _combine(self.A2[-1], a), v1 - v0 - h * _combine(self.A[-1], a)]

    def quadrature(self, h, L0, L_inner, L1):
        return h * _combine(self.A[-1], [*L_inner, L1])

    def start_rows(self, u0, u_inner, u1):
        return [u0 - _combine([lj(0.0) for lj in self.basis], [*u_inner, u1])]

    def interpolate(self, tau, h, y0, v0, a0, y1, v1, a1, a_inner, u0, u_inner, u1):
        s = np.asarray(tau, float)
        a, u = [np.asarray(x) for x in (*a_inner, a1)], [np.asarray(x) for x in (*u_inner, u1)]
        V = [v0 + h * _combine(row, a) for row in self.A]
        integ = [lj.integ()(s)[:, None] for lj in self.basis]  # ∫_0^τ ℓ_j
        v = v0 + h * _combine(np.ones(self.stages), [w * aj for w, aj in zip(integ, a)])
        y = y0 + h * _combine(np.ones(self.stages), [w * Vk for w, Vk in zip(integ, V)])
        return y, v, _combine(np.ones(self.stages), [lj(s)[:, None] * uj for lj, uj in zip(self.basis, u)])


class Radau3(Radau):
    """Radau collocation with 3 points per interval (degree 3), order 5."""

    name, stages = "radau3", 3


class Radau4(Radau):
    """Radau collocation with 4 points per interval (degree 4), order 7."""

    name, stages = "radau4", 4


class Radau5(Radau):
    """Radau collocation with 5 points per interval (degree 5), order 9."""

    name, stages = "radau5", 5


TRANSCRIPTIONS: dict[str, type[Transcription]] = {
    cls.name: cls for cls in (HermiteSimpson, Trapezoidal, Radau3, Radau4, Radau5)
}


def make_transcription(name: str) -> Transcription:
    """The transcription called ``name`` (:data:`TRANSCRIPTIONS`: 'hermite-simpson',
    'trapezoidal', 'radau3', 'radau4' or 'radau5')."""
    try:
        return TRANSCRIPTIONS[name]()
    except KeyError:
        raise ValueError(f"method: must be one of {', '.join(TRANSCRIPTIONS)}, got {name!r}") from None
