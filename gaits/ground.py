"""The ground a step is asked to walk on (issue 20): level, a slope, or stairs, as task data.

A :class:`Ground` is the rule that builds the one description of the ground,
:class:`models.terrain.Terrain`, for a step length d; the builder's constraints, the
verification's margins and MuJoCo's floor all read that description (the builder through
the same rule, with d a CasADi symbol when the step is free).

Frame of a step: the left footprint (footprint 0) at the origin, the rear one (−1) behind
it, the landing one (+1) ahead, each d [m] from the next *along the ground*:

    slope α:  footprint k at k·d·(cos α, sin α), the ground z = tan α·x;
    stairs H: footprint k at (k·d, k·H), on a tread of length d at z = k·H.

A stair's riser between footprints k−1 and k sits midway between the rear foot's toe and
the front foot's heel, both flat on their footprints:

    x_riser = (k − 1)·d + (d + Lp)/2 − lp,

so that each foot has (d − Lp)/2 of tread between it and either riser.  The speed v is
along the ground too: the period is T = d/v.  A flat foot lies at the ground's angle α
(its absolute angle q_foot = α), its sole on the ground, its ankle hp along the normal
n = (−sin α, cos α) above its footprint.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca

from gaits.contacts import anchor
from models.terrain import Terrain

#: The steepest slope a task may ask for [deg] (exclusive): beyond it the feet would need
#: μ > 1 just to stand.
MAX_SLOPE = 45.0
#: Width w [m] over which the stair profile of a swinging foot rises to (or falls from) a
#: tread's height before (after) its riser (:meth:`Ground.profile`).
NOSING_RAMP = 0.02
#: How far inside :meth:`Ground.terrain`'s refusal a free step's tread room is held [m]:
#: Ipopt may end on its bound up to its constraint tolerance.
TREAD_MARGIN = 1e-3


class GroundError(ValueError):
    """An impossible ground; the message names the option (``--slope``, ``--stair``)."""


def smoothstep(x):
    """S(x) = 10x³ − 15x⁴ + 6x⁵ of x clamped to [0, 1]: 0 to 1 with S′, S″ zero at both ends.
    The one smoothstep: the stair profile's ramp (:meth:`Ground.profile`) and the swing
    clearance's (:meth:`gaits.definitions.Constraints.required_clearance`)."""
    x = ca.fmin(ca.fmax(x, 0), 1)
    return x**3 * (10 - 15 * x + 6 * x**2)


@dataclass(frozen=True)
class Ground:
    """The task's ground.

    Attributes
    ----------
    slope : inclination of the ground [deg], uphill (in +x) positive; |slope| < 45
    stair : rise H of each footprint above the previous one [m], negative down
    """

    slope: float = 0.0
    stair: float = 0.0

    def __post_init__(self) -> None:
        for name in ("slope", "stair"):
            if not math.isfinite(getattr(self, name)):
                raise GroundError(f"--{name}: expected a finite number, got {getattr(self, name)}")
        if not abs(self.slope) < MAX_SLOPE:
            raise GroundError(f"--slope: must be within ±{MAX_SLOPE:g}° (exclusive), got {self.slope:g}")
        if self.slope and self.stair:
            raise GroundError("--slope and --stair: a slope with stairs is not supported, give one")

    @property
    def angle(self) -> float:
        """α [rad], the ground's inclination (0 on stairs: the treads are level)."""
        return math.radians(self.slope)

    @property
    def is_level(self) -> bool:
        return not self.slope and not self.stair

    @property
    def kind(self) -> str:
        """'level', 'slope' or 'stair'."""
        return "slope" if self.slope else "stair" if self.stair else "level"

    @property
    def label(self) -> str:
        """The ground as the options give it: 'level ground', 'slope 10°', 'stair -0.1 m'."""
        return {"level": "level ground", "slope": f"slope {self.slope:g}°", "stair": f"stair {self.stair:g} m"}[self.kind]

    def toward_level(self, fraction: float) -> "Ground":
        """This ground scaled toward level: slope α·f, stair rise H·f, for f = ``fraction``
        in [0, 1] (0: level; a rung of :mod:`gaits.fallback`'s homotopy in the terrain), rounded
        to 1e-9 [deg, m] so that a rung is the ground a user would ask for: −0.15 m × 2/3 is
        −0.1, not −0.09999999999999999.  (Measured: heel-toe CK on the unrounded rung reached
        another optimum, 425.0 on 40 intervals, than ``--stair -0.1``'s 47.3: the nonconvex NLP
        follows a different path from a seed that differs in the last bit.)"""
        if not 0.0 <= fraction <= 1.0:
            raise ValueError(f"fraction: expected a value in [0, 1], got {fraction:g}")
        return Ground(round(self.slope * fraction, 9) + 0.0, round(self.stair * fraction, 9) + 0.0)

    def check_reach(self, params) -> None:
        """Refuse a stair the swing leg cannot reach: |H| ≥ l1 + l2, the leg's length [m]."""
        leg = float(params.l1 + params.l2)
        if abs(self.stair) >= leg:
            raise GroundError(f"--stair: |{self.stair:g}| m is beyond the leg's reach (l1 + l2 = {leg:.3f} m)")

    def as_dict(self) -> dict:
        """The [terrain] table of a gait file and of the solve JSON."""
        return {"slope": self.slope, "stair": self.stair}

    # ------------------------------------------------------------ geometry
    def footprint(self, k: int, step):
        """(x, z) [m] of footprint k (−1 rear, 0 left, +1 landing) for step length ``step``
        [m] (a number or a CasADi expression)."""
        a = self.angle
        if not a:
            return (k * step, k * self.stair)
        return (k * step * math.cos(a), k * step * math.sin(a))

    def anchor(self, params, side: str, mode: str, k: int, step) -> tuple:
        """Where the contact point of a foot in ``mode`` lies on footprint k
        (:func:`gaits.contacts.anchor` on this ground)."""
        x, z = self.footprint(k, step)
        return anchor(params, side, mode, x, z, self.angle)

    def risers(self, params, step, first: int = 0, count: int = 2) -> tuple:
        """((x_i, H), …): ``count`` risers, the first one before footprint ``first``
        (the module's x_riser), none on a slope."""
        if not self.stair:
            return ()
        offset = (step + params.Lp) / 2 - params.lp
        return tuple(((k - 1) * step + offset, self.stair) for k in range(first, first + count))

    def terrain(self, params, step: float, first: int = 0, count: int = 2) -> Terrain:
        """The :class:`Terrain` of a step of length ``step`` [m]: by default the step's
        window, footprints −1, 0, +1 with their two risers; ``first``/``count`` choose
        others (MuJoCo's staircase), footprint 0 always at z = 0."""
        if not self.stair:
            return Terrain(slope=self.angle)
        step = float(step)
        if not float(self.tread_room(params, step)) > 2 * NOSING_RAMP:
            raise GroundError(f"--stair: the step ({step:g} m) must exceed the foot ({float(params.Lp):g} m) "
                              f"by {2 * NOSING_RAMP:g} m, so that a foot fits on its tread")
        risers = tuple((float(x), float(h)) for x, h in self.risers(params, step, first, count))
        return Terrain(risers=risers, base=(first - 1) * self.stair)

    @staticmethod
    def tread_room(params, step):
        """d − Lp [m]: what a tread of length d leaves beside a foot of length Lp; on stairs
        it must exceed 2w (w = :data:`NOSING_RAMP`) for the foot to fit between the ramps of
        :meth:`profile` (a number, or an expression of a free step or foot)."""
        return step - params.Lp

    def step_rules(self, params, step) -> list[tuple[str, ca.SX, float, float]]:
        """A free step's constraints (name, expression, lb, ub) on this ground: on stairs the
        tread room d − Lp ≥ 2w + :data:`TREAD_MARGIN`, so that the optimum's stairs can be
        built (:meth:`terrain`); none elsewhere."""
        if not self.stair:
            return []
        return [("stair_tread_room", self.tread_room(params, step), 2 * NOSING_RAMP + TREAD_MARGIN, math.inf)]

    def normal(self) -> tuple[float, float]:
        """n = (−sin α, cos α), the treads' outward unit normal [1]."""
        return (-math.sin(self.angle), math.cos(self.angle))

    def profile(self, params, step, heel: ca.SX, toe: ca.SX) -> ca.SX:
        """Φ [m]: the least height of the points of a foot with heel and toe at (x, z) on the
        step's stairs (footprints −1 … +1), never below the treads under them:

            Φ = −H + Σ_i H·S((x_toe − x_i + w)/w)   for a rise (H > 0),
            Φ = −H + Σ_i H·S((x_heel − x_i)/w)      for a drop (H < 0),

        w = :data:`NOSING_RAMP`, S :func:`smoothstep`.  Going up, the whole foot is above a
        tread as soon as its toe is within w of the tread's riser; going down, until its heel
        is w past it.  So while the sole spans a riser both its ends are above the nosing, and
        the sole, a straight segment, is too (the toe assumed in front of the heel)."""
        H, w = self.stair, NOSING_RAMP
        lead = toe[0] + w if H > 0 else heel[0]
        return -H + sum(H * smoothstep((lead - x) / w) for x, _ in self.risers(params, step))

    def heights(self, params, step, heel: ca.SX, toe: ca.SX, names: tuple[str, ...]) -> ca.SX:
        """The named points' (heel, toe) distances [m] above the step's ground, along its
        normal: n·p on a slope (its plane passes through footprint 0, the origin),
        z − :meth:`profile` on stairs (level treads)."""
        pts = {"heel": heel, "toe": toe}
        if self.stair:
            floor = self.profile(params, step, heel, toe)
            return ca.vertcat(*[pts[n][1] - floor for n in names])
        return ca.vertcat(*[self.across(pts[n]) for n in names])

    def across(self, v):
        """n·v [m, or m/s]: a point's or a velocity's component along the normal n (its z
        on level ground and stairs)."""
        if not self.angle:
            return v[1]
        nx, nz = self.normal()
        return nx * v[0] + nz * v[1]

    def frame(self, F):
        """(F_t, F_n): a contact force's components along the ground's tangent t = (cos α,
        sin α) and normal n [N, or N·s for an impulse]."""
        if not self.angle:
            return F[0], F[1]
        c, s = math.cos(self.angle), math.sin(self.angle)
        return c * F[0] + s * F[1], -s * F[0] + c * F[1]


LEVEL = Ground()


def ground_from_dict(values: dict) -> Ground:
    """A ground from a [terrain] table; an unknown key or a non-number is refused by name."""
    if not isinstance(values, dict):
        raise GroundError(f"terrain: expected a table, got {type(values).__name__}")
    for key, value in values.items():
        if key not in ("slope", "stair"):
            raise GroundError(f"terrain: unknown key {key!r} (known: slope, stair)")
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise GroundError(f"terrain.{key}: expected a number, got {value!r}")
    return Ground(**{k: float(v) for k, v in values.items()})
