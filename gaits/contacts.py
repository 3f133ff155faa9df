"""Contact sets and the transitions between them, as data: the one description of which
foot points are on the ground that drives the charts, the anchors, the force sizes, the
constraints and the verification.

Frame of a step: the left footprint is at the origin, the right one (the rear foot,
before it swings) at −d; a footprint is where its ankle lies when the foot is flat, so
the contact points of a foot with its footprint at x₀ are

    flat: the ankle at (x₀, hp), foot angle 0;   heel: (x₀ − lp, 0);   toe: (x₀ + Lp − lp, 0).

The step ends with the right foot landing at its front footprint, +d, and the legs
relabeled, (q0, q1, q2) ↔ (q5, q4, q3).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from models.kinematics import COORDINATES, TRUNK, other_side

MODES = ("none", "flat", "heel", "toe")
SIDES = ("L", "R")
FOOT = {"L": 0, "R": 5}
SHIN = {"L": 1, "R": 4}
#: Size of the contact force of a foot in each mode: (Fx, Fz, M) flat, (Fx, Fz) on a point.
FORCE_SIZE = {"none": 0, "flat": 3, "heel": 2, "toe": 2}
#: The points of a foot (heel, toe) that are on the ground in each mode.
ON_GROUND = {"none": (), "flat": ("heel", "toe"), "heel": ("heel",), "toe": ("toe",)}


def force_slices(modes: dict[str, str]) -> dict[str, slice]:
    """Where each foot's force lies in a stacked force vector (F_L, F_R) of feet in ``modes``
    (side → mode, a missing side in the air): sizes :data:`FORCE_SIZE`, left first."""
    nL, nR = (FORCE_SIZE[modes.get(side, "none")] for side in SIDES)
    return {"L": slice(0, nL), "R": slice(nL, nL + nR)}


class ContactError(ValueError):
    """An impossible contact set or transition; the message names the phase."""


#: The other foot: 'R' for 'L', 'L' for 'R' (:func:`models.kinematics.other_side`).
other = other_side


@dataclass(frozen=True)
class ContactSet:
    """Which part of each foot is on the ground: ``modes`` = (mode of L, mode of R)."""

    L: str
    R: str

    def __post_init__(self) -> None:
        for side in SIDES:
            if self.mode(side) not in MODES:
                raise ContactError(f"contact_{side} must be one of {MODES}, got {self.mode(side)!r}")

    def mode(self, side: str) -> str:
        return getattr(self, side)

    @property
    def grounded(self) -> tuple[str, ...]:
        """The sides on the ground, left first."""
        return tuple(side for side in SIDES if self.mode(side) != "none")

    @property
    def double(self) -> bool:
        return len(self.grounded) == 2

    @property
    def flight(self) -> bool:
        """Both feet in the air: no contact force, all nine coordinates free."""
        return not self.grounded

    @property
    def force_sizes(self) -> tuple[int, int]:
        """Sizes of the left and right contact forces (3 flat, 2 heel or toe, 0 in the air)."""
        return FORCE_SIZE[self.L], FORCE_SIZE[self.R]

    def force_slices(self) -> dict[str, slice]:
        """Where each foot's force lies in the phase's stacked force vector f = (F_L, F_R):
        ``f[force_slices()["R"]]`` is F_R (empty for a foot in the air)."""
        return force_slices({side: self.mode(side) for side in SIDES})

    def split_forces(self, f):
        """(F_L, F_R) of one stacked force vector f = (F_L, F_R) (an array or a CasADi
        column), by :meth:`force_slices`."""
        where = self.force_slices()
        return f[where["L"]], f[where["R"]]

    def stack_forces(self, FL, FR):
        """The stacked force vector (F_L, F_R) of this contact set from full per-foot forces
        (Fx, Fz, M) (last axis 3: one row or many): each foot's first ``force_sizes`` components."""
        nL, nR = self.force_sizes
        return np.concatenate([np.asarray(FL)[..., :nL], np.asarray(FR)[..., :nR]], axis=-1)

    @property
    def coordinates(self) -> tuple[int, ...]:
        """Indices in X of the chart's independent coordinates y, in increasing order.

        Single support: every segment angle but a flat stance foot's (its angle is 0).
        Double support: the angles of the feet not flat, both shins and the trunk; the
        thighs close the chain.  Flight: all of X, the seven angles and the hip (xH, zH).
        """
        if self.flight:
            return tuple(range(len(COORDINATES)))
        if self.double:
            feet = [FOOT[s] for s in SIDES if self.mode(s) != "flat"]
            return tuple(sorted(feet + [SHIN["L"], SHIN["R"], TRUNK]))
        (side,) = self.grounded
        fixed = {FOOT[side]} if self.mode(side) == "flat" else set()
        return tuple(i for i in range(7) if i not in fixed)

    def off_ground(self, side: str) -> tuple[str, ...]:
        """Points of foot ``side`` ('heel', 'toe') that are not on the ground."""
        return tuple(n for n in ("heel", "toe") if n not in ON_GROUND[self.mode(side)])

    def relabeled(self) -> "ContactSet":
        return ContactSet(self.R, self.L)

    def __str__(self) -> str:
        return f"L {self.L}, R {self.R}"


#: Index k of each foot's footprint in the step's frame (the right foot lands on k = +1).
FOOTPRINT = {"L": 0, "R": -1}


def footprint(side: str, step: float) -> float:
    """x [m] of a foot's footprint in the step's frame on level ground: 0 for the left, −d
    for the right (:data:`FOOTPRINT`; :meth:`gaits.ground.Ground.footprint` on others)."""
    return FOOTPRINT[side] * step


def anchor(params, side: str, mode: str, x0: float, z0: float = 0.0, angle: float = 0.0) -> tuple:
    """Where the contact point of a foot in ``mode`` lies, its footprint at (x₀, z₀) [m] on
    ground inclined by ``angle`` α [rad] (tangent t = (cos α, sin α), normal n = (−sin α,
    cos α)): the ankle at footprint + hp·n (flat), the heel at footprint − lp·t, the toe at
    footprint + (Lp − lp)·t.  Level ground (α = 0, z₀ = 0) gives the module's anchors."""
    if not angle:
        return {"flat": (x0, z0 + params.hp), "heel": (x0 - params.lp, z0),
                "toe": (x0 + params.Lp - params.lp, z0)}[mode]
    c, s = np.cos(angle), np.sin(angle)
    along = {"flat": 0.0, "heel": -params.lp, "toe": params.Lp - params.lp}[mode]
    up = params.hp if mode == "flat" else 0.0
    return (x0 + along * c - up * s, z0 + along * s + up * c)


#: Continuous changes of one foot: nothing touches down (points may leave, at zero speed).
LEAVES = {("flat", "heel"), ("flat", "toe"), ("flat", "none"), ("heel", "none"), ("toe", "none")}
#: Changes of one foot at an impact: points touch down.
LANDS = {("none", "flat"), ("none", "heel"), ("none", "toe"), ("heel", "flat"), ("toe", "flat")}


@dataclass(frozen=True)
class Impact:
    """What happens at an impact, in the pre-impact labels.

    side : the foot that touches down; mode : its contact after the impact
    other_mode : the other foot's contact after the impact (None: it leaves or is in the air)
    landing : the points of ``side`` that touch down (they arrive from above)
    leaving : (side, points) of the other foot that leave at the impact (they move up)
    new_contact : True when ``side`` was in the air (its whole contact is new), False when
        a heel or toe stance comes down flat (only the foot angle becomes fixed)
    closing : the step's closing impact, followed by the relabeling
    """

    side: str
    mode: str
    other_mode: str | None
    landing: tuple[str, ...]
    leaving: tuple[str, ...]
    new_contact: bool
    closing: bool

    @property
    def after(self) -> ContactSet:
        modes = {self.side: self.mode, other(self.side): self.other_mode or "none"}
        return ContactSet(modes["L"], modes["R"])


def classify(name: str, before: ContactSet, after: ContactSet, kind: str,
             closing: bool) -> Impact | None:
    """Check the passage ``before`` → ``after`` of a transition of ``kind`` and describe it.

    ``after`` is in the pre-impact labels (for the closing impact, the first phase's
    contacts relabeled).  Continuous: every foot keeps its contact or lifts part of it off.
    Impact: exactly one foot touches down (a landing, or a heel or toe stance coming down
    flat), the other keeps its contact or leaves.  Returns the :class:`Impact`, or None for
    a continuous transition; raises :class:`ContactError` naming the transition.
    """
    changes = {s: (before.mode(s), after.mode(s)) for s in SIDES}
    if kind == "continuous":
        for side, change in changes.items():
            if change[0] != change[1] and change not in LEAVES:
                raise ContactError(f"{name}: foot {side} goes {change[0]} → {change[1]}, which "
                                   + ("needs an impact" if change in LANDS else "is not a contact change"))
        return None
    landing = [s for s, c in changes.items() if c in LANDS]
    if len(landing) != 1:
        raise ContactError(f"{name}: an impact needs exactly one foot touching down, got "
                           f"{before} → {after}")
    (side,) = landing
    rest = changes[other(side)]
    if rest[0] != rest[1] and rest[1] != "none":
        raise ContactError(f"{name}: at the impact foot {other(side)} goes {rest[0]} → {rest[1]}; "
                           "it can only keep its contact or leave")
    if closing and side != "R":
        raise ContactError(f"{name}: the step must end with the right foot touching down")
    if closing and before.mode(side) != "none":
        raise ContactError(f"{name}: the step must end with the right foot landing from the air at its "
                           f"new footprint +d, but it is on the ground ({before}) before the landing")
    was, now = changes[side]
    landing_points = tuple(n for n in ON_GROUND[now] if n not in ON_GROUND[was])
    leaving = ON_GROUND[rest[0]] if rest[1] == "none" else ()
    return Impact(side, now, None if rest[1] == "none" else rest[1], landing_points,
                  leaving, was == "none", closing)
