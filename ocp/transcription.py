"""Direct-collocation transcriptions of a second-order system ÿ = a (implicit dynamics).

A transcription fixes, on one mesh interval [t_k, t_k + h], where the dynamics are
collocated, how the states (y, v = ẏ) at the nodes are linked by the accelerations
``a`` (the defects), and how a running cost is integrated.  Both classes share one
interface so that a problem is built once and transcribed by either.
"""
from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np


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

    @property
    def n_inner(self) -> int:
        return len(self.inner_tau)

    @abstractmethod
    def inner_states(self, h, y0, v0, a0, y1, v1, a1) -> list[tuple]:
        """States (y, v) at the inner points, from the interpolant of the node values."""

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

    def inner_states(self, h, y0, v0, a0, y1, v1, a1):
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

    def inner_states(self, h, y0, v0, a0, y1, v1, a1):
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


TRANSCRIPTIONS: dict[str, type[Transcription]] = {
    cls.name: cls for cls in (HermiteSimpson, Trapezoidal)
}


def make_transcription(name: str) -> Transcription:
    """The transcription called ``name`` ('hermite-simpson' or 'trapezoidal')."""
    try:
        return TRANSCRIPTIONS[name]()
    except KeyError:
        raise ValueError(f"method: must be one of {', '.join(TRANSCRIPTIONS)}, got {name!r}") from None
