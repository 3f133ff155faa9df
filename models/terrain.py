"""The ground under the robot: one description, read by the MuJoCo model and by the tests.

The ground is a profile in the (x, z) plane, uniform along y:

    z(x) = z_0 + tan(α)·x + Σ_i  h_i·[x ≥ x_i]

with z_0 the base height (the ground before the first riser), α the slope (uphill positive) and each riser i a vertical face at x_i [m] raising the
ground by h_i [m] (negative: a step down).  On a tread the outward unit normal is

    n(x) = (−sin α, cos α),

and a riser's face (x = x_i exactly) is where z(x) jumps; ``height`` gives the tread beyond it.
Flat ground is α = 0 with no risers; an unexpected single step is one riser; the stairs of
issue 20 are one riser per footprint.  (A slope together with risers is not built yet:
:func:`models.mjcf.mjcf_xml` raises for it.)
"""
from __future__ import annotations

import math
from dataclasses import dataclass

#: how far the stepped ground's boxes reach behind the start and ahead of the last riser [m]
EXTENT = 50.0
#: thickness of the boxes under the highest tread of a stepped ground, below its lowest [m]
BASE_DEPTH = 0.5


@dataclass(frozen=True)
class Terrain:
    """A ground profile (the module's docstring).

    Attributes
    ----------
    slope : inclination α of the ground [rad], uphill (in +x) positive
    risers : ((x_i, h_i), …) the vertical faces, x_i increasing [m], each raising the
        ground by h_i [m] beyond it
    base : z_0, the height of the ground before the first riser (at x = 0 without one) [m]
    """

    slope: float = 0.0
    risers: tuple[tuple[float, float], ...] = ()
    base: float = 0.0

    def __post_init__(self) -> None:
        xs = [x for x, _ in self.risers]
        if any(b <= a for a, b in zip(xs, xs[1:])):
            raise ValueError(f"terrain: riser positions must increase, got {xs}")
        if not abs(self.slope) < math.pi / 2:
            raise ValueError(f"terrain: slope must be within ±90°, got {self.slope} rad")

    @classmethod
    def flat(cls) -> "Terrain":
        """Level ground at z = 0."""
        return cls()

    @classmethod
    def single_step(cls, x: float, height: float) -> "Terrain":
        """Level ground at z = 0 up to ``x`` [m], at ``height`` [m] beyond (negative: down)."""
        return cls(risers=((float(x), float(height)),))

    @property
    def is_flat(self) -> bool:
        return self.slope == 0.0 and self.base == 0.0 and not any(h for _, h in self.risers)

    def height(self, x: float) -> float:
        """z(x) [m]: the ground's height at x (beyond a riser at x exactly)."""
        return self.base + math.tan(self.slope) * x + sum(h for xi, h in self.risers if x >= xi)

    def normal(self, x: float) -> tuple[float, float]:
        """(n_x, n_z): the outward unit normal of the tread at x [1]."""
        return (-math.sin(self.slope), math.cos(self.slope))

    def nosings(self) -> list[tuple[float, float]]:
        """(x_i, z_i) [m]: the top edge of each riser, where its face meets the higher of
        its two treads, z_i = max(z(x_i⁻), z(x_i⁺)) (slope 0 only)."""
        out, z = [], self.base
        for x, h in self.risers:
            out.append((x, max(z, z + h)))
            z += h
        return out

    def treads(self) -> list[tuple[float, float, float]]:
        """Level ground as pieces (x_start, x_end, z) [m], from −EXTENT behind the origin to
        EXTENT beyond the last riser (slope 0 only)."""
        edges = [-EXTENT] + [x for x, _ in self.risers] + [max([0.0] + [x for x, _ in self.risers]) + EXTENT]
        out, z = [], self.base
        for i, (a, b) in enumerate(zip(edges, edges[1:])):
            if i > 0:
                z += self.risers[i - 1][1]
            out.append((a, b, z))
        return out
