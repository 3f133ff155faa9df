"""Gaits as declarative data: phases, contacts, transitions, constraints and costs.

A step is a sequence of phases, each with the contact of each foot (none, flat, heel or
toe), and a transition after each: continuous where a foot or part of it leaves the
ground, an impact where one touches down (:mod:`gaits.contacts`).  The left foot is the
stance foot of the first phase, its footprint at the origin; the rear (right) footprint is
at −d.  The step ends with the right foot landing at +d, and the legs are relabeled,
(q0, q1, q2) ↔ (q5, q4, q3), so that the next step is the same problem.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import casadi as ca

from gaits.contacts import ContactError, ContactSet, Impact, classify
from gaits.ground import LEVEL, Ground, smoothstep
from models.params import FRICTION_COEFFICIENT
from ocp.names import function_name

COSTS = ("torque", "energy", "joint-torque")


class GaitError(ValueError):
    """A gait definition or a gait option is invalid; the message names it."""


@dataclass(frozen=True)
class PhaseSpec:
    """One phase of a step.

    Attributes
    ----------
    name : label ('ss', 'ds', …)
    contact_L, contact_R : contact mode of each foot, one of ``gaits.contacts.MODES``
    share : share of the step's mesh intervals given to this phase
    duration : ``None`` for a fixed share of the step time ``d/v``, or the bounds
        (lower, upper) of a free duration as fractions of the step time
    time_share : the fixed share of the step time when ``duration`` is ``None``
    end_grading : relative width of the last quarter of the phase's intervals (1: uniform).
        Before an impact the torques peak; 0.5 halves the intervals there.
    start_grading : the same for the first quarter (after a lift-off the rear foot's
        force drops to zero and the torques change fast).
    """

    name: str
    contact_L: str
    contact_R: str
    share: float = 1.0
    duration: tuple[float, float] | None = None
    time_share: float = 1.0
    end_grading: float = 1.0
    start_grading: float = 1.0

    @property
    def contacts(self) -> ContactSet:
        return ContactSet(self.contact_L, self.contact_R)

    def __post_init__(self) -> None:
        try:
            ContactSet(self.contact_L, self.contact_R)
        except ContactError as exc:
            raise GaitError(f"{self.name}: {exc}") from None
        for name in ("start_grading", "end_grading"):
            if not 0 < getattr(self, name) <= 1:
                raise GaitError(f"{self.name}: {name} must be in (0, 1], got {getattr(self, name)}")
        if not 0 < self.share <= 1:
            raise GaitError(f"{self.name}: share must be in (0, 1], got {self.share}")
        if self.duration is not None:
            lo, hi = self.duration
            if not 0 < lo < hi <= 1:
                raise GaitError(f"{self.name}: duration bounds must satisfy 0 < lo < hi <= 1, got {self.duration}")


@dataclass(frozen=True)
class TransitionSpec:
    """The passage from one phase to the next: 'continuous' (a foot, or part of it, leaves
    the ground) or 'impact' (a foot, or part of it, touches down).  What touches down and
    what leaves follows from the two phases' contacts (:func:`gaits.contacts.classify`);
    the last transition of a step is the right foot's landing, then the relabeling."""

    kind: str

    def __post_init__(self) -> None:
        if self.kind not in ("continuous", "impact"):
            raise GaitError(f"transition kind must be 'continuous' or 'impact', got {self.kind!r}")


@dataclass(frozen=True)
class Constraints:
    """Switchable constraints of a gait, with their defaults.

    Attributes
    ----------
    unilateral : normal force Fz ≥ 0 on every foot in contact, and impulse Λz ≥ 0
    friction : |Fx| ≤ mu·Fz (and for impulses)
    mu : Coulomb friction coefficient [-]
    cop : centre of pressure inside the sole, −lp + m ≤ ξ ≤ Lp − lp − m, ξ = (M − hp·Fx)/Fz [m],
        for every flat foot's force and impulse, with m = ``cop_margin``
    cop_margin : m [m], how far inside the heel and the toe the centre of pressure stays
        (default 0: anywhere on the sole).  A margin leaves the ankle a reserve of moment,
        (m·Fz either way) for a controller's corrections; below half the sole, 2m < Lp
        (:meth:`check_cop_margin`)
    ground : heel and toe of every foot part off the ground at or above it, at every
        collocation point
    clearance : c [m], the swing clearance (``None`` to switch off): heel and toe of a foot
        in the air stay at least :meth:`required_clearance` above the ground at every
        collocation point of its swing, c over its middle and ramped to 0 at lift-off and
        touchdown (:meth:`required_clearance`)
    clearance_ramp : r, the fraction of the swing's duration at each end over which the
        clearance rises from 0 to c [-]
    landing_down : every point that touches down at an impact (heel and toe of a flat
        landing) has a vertical velocity ≤ 0 just before it: no foot arrives skimming or
        rising (zero, a soft landing, is allowed)
    landing_descent : v_min [m/s], or ``None`` (default): with ``landing_down``, every point
        that touches down at an impact comes down at least this fast just before it, ż ≤ −v_min.
        A torque-optimal landing may arrive slowing to a graze (CK ss at 1.0 m/s: the heel at
        0.12 m/s over its last 3 mm), which makes a tracking controller's touchdown late by a
        step's percent per millimetre of error (docs/robustness.md); v_min keeps it definite
    landing_speed : s_max [m/s], or ``None``: every point that touches down at an impact
        arrives at a speed |ṗ| ≤ s_max just before it (both components: a foot that comes
        down slowly while still swinging forward at 9 m/s scuffs and slams all the same)
    flight_landing_speed : the same bound for the landing that ends a flight phase only,
        default 1.0 m/s (the tighter of the two applies; see :meth:`landing_bound`).
        Without it the torque criterion lands a run's swing foot at up to 11 m/s, because
        the inelastic impact stops the swinging leg for free (docs/running.md)
    knee_limit : no knee hyperextension, θ2 ≥ 0 and θ5 ≥ 0
    liftoff_up : the foot that leaves the ground at an impact moves up (heel and toe)
    ankle_range : |θ1|, |θ6| ≤ ankle_range [rad]; keeps the swing foot from spinning
        about its ankle, which a coarse mesh would otherwise exploit (``None`` to switch off)
    torque_bound : |Γi| ≤ torque_bound [N·m], or ``None``.  The default, 200 N·m, is
        above the peak joint torques of human walking and of every default gait here; it
        makes physically absurd requests (say 20 m/s) fail instead of "succeeding" with
        kilonewton-metre torques
    joint_range : |θi| ≤ joint_range [rad] for every joint, or ``None``
    hip_range : |θ3|, |θ4| ≤ hip_range [rad], the hips' flexion and extension (the thigh
        against the trunk), or ``None`` (default): a robot's hip stop.  Without it the CK
        free-step run at 2.5 m/s swings its thigh to 122° from the trunk, a windmill kick
        (docs/running.md)
    """

    unilateral: bool = True
    friction: bool = True
    mu: float = FRICTION_COEFFICIENT
    cop: bool = True
    cop_margin: float = 0.0
    ground: bool = True
    clearance: float | None = 0.01
    clearance_ramp: float = 0.1
    landing_down: bool = True
    landing_descent: float | None = None
    landing_speed: float | None = None
    flight_landing_speed: float | None = 1.0
    knee_limit: bool = True
    liftoff_up: bool = True
    ankle_range: float | None = 0.8
    torque_bound: float | None = 200.0
    joint_range: float | None = None
    hip_range: float | None = None

    def __post_init__(self) -> None:
        if not self.mu > 0:
            raise GaitError(f"mu: must be > 0, got {self.mu}")
        if not 0 < self.clearance_ramp <= 0.5:
            raise GaitError(f"clearance_ramp: must be in (0, 0.5], got {self.clearance_ramp}")
        for name in ("clearance", "ankle_range", "torque_bound", "joint_range", "landing_speed",
                     "flight_landing_speed", "hip_range", "landing_descent"):
            v = getattr(self, name)
            if v is not None and not v > 0:
                raise GaitError(f"{name}: must be > 0 or None, got {v}")
        if self.landing_descent is not None and not self.landing_down:
            raise GaitError("landing_descent: needs landing_down (the landing's points coming down)")
        if not (math.isfinite(self.cop_margin) and self.cop_margin >= 0):
            raise GaitError(f"cop_margin: must be a finite length >= 0 [m], got {self.cop_margin}")

    def check_cop_margin(self, foot_length: float, name: str = "cop_margin") -> None:
        """GaitError naming ``name`` unless the margin leaves the centre of pressure room on
        a sole of length ``foot_length`` (Lp) [m]: 2·cop_margin < Lp."""
        if not 2 * self.cop_margin < foot_length:
            raise GaitError(f"{name}: must be below half the foot's length ({foot_length / 2:.4g} m), "
                            f"got {self.cop_margin:g}")

    def as_dict(self) -> dict:
        """The settings by field name (as the solve JSON records them)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, values: dict) -> "Constraints":
        """Settings from a mapping of field names; an unknown key is refused by name."""
        known = {f.name for f in dataclasses.fields(cls)}
        for key in values:
            if key not in known:
                raise GaitError(f"constraints: unknown key {key!r} (known: {', '.join(sorted(known))})")
        return cls(**values)

    @property
    def landing_rate_bound(self) -> float:
        """The upper bound of a landing point's vertical rate just before its impact [m/s]:
        ż ≤ −v_min with ``landing_descent`` v_min, else ż ≤ 0."""
        return -(self.landing_descent or 0.0)

    def landing_bound(self, from_flight: bool) -> float | None:
        """s_max [m/s] of a landing's points, |ṗ| ≤ s_max just before the impact:
        ``landing_speed``, or for a landing that ends a flight phase (``from_flight``) the
        smaller of it and ``flight_landing_speed``; ``None`` when neither applies."""
        bounds = [b for b in (self.landing_speed, self.flight_landing_speed if from_flight else None)
                  if b is not None]
        return min(bounds) if bounds else None

    def required_clearance(self, swing_fraction):
        """Least height [m] of the heel and toe of a swinging foot at ``swing_fraction``
        σ ∈ [0, 1] of its swing's duration (0 at lift-off, 1 at touchdown):

            h_min(σ) = c·S(min(σ, 1 − σ, r) / r),   S(x) = 10x³ − 15x⁴ + 6x⁵,

        with r = ``clearance_ramp``: c over the middle of the swing, σ ∈ [r, 1 − r], rising
        from 0 at lift-off and falling to 0 at touchdown along the quintic smoothstep S
        (S(0) = 0, S(1) = 1, S′ and S″ zero at both ends, so h_min is twice continuously
        differentiable and a foot that lifts off or lands at rest can follow it).  The
        profile is in the swing's time, not in the foot's position: a position profile lets
        the foot linger on the ground where it lifted off or will land (on the ss gait at
        0.3 m/s the swing heel stayed at 0.0 mm for over 10 % of the swing).  A swing that
        spans several phases measures σ over all of them (:meth:`Gait.swing_phases`), and one
        that crosses the step's end (the rear foot in flight at the right foot's landing) over
        both steps (:meth:`Gait.carried_swing`): its h_min does not fall to 0 at the landing.
        Works on numbers, arrays and CasADi expressions (returns a CasADi value).
        """
        if self.clearance is None:
            raise GaitError("clearance: switched off (None), no profile")
        return self.clearance * smoothstep(ca.fmin(swing_fraction, 1 - swing_fraction) / self.clearance_ramp)


@dataclass(frozen=True)
class Gait:
    """A cyclic gait: phases and the transitions after each (the last closes the cycle)."""

    name: str
    description: str
    phases: tuple[PhaseSpec, ...]
    transitions: tuple[TransitionSpec, ...]
    constraints: Constraints = field(default_factory=Constraints)
    #: a built-in gait whose optimum seeds this one (homotopy) instead of the kinematic
    #: starts: its rows are cut into this gait's phases (:func:`gaits.guess.guess_from_rows`)
    seed: str | None = None
    #: the ground the step walks on (:mod:`gaits.ground`): level by default
    ground: Ground = LEVEL

    def __post_init__(self) -> None:
        if len(self.transitions) != len(self.phases):
            raise GaitError(f"{self.name}: needs one transition per phase")
        if self.transitions[-1].kind != "impact":
            raise GaitError(f"{self.name}: the step must end with an impact (the right foot's landing)")
        names = [p.name for p in self.phases]
        if len(set(names)) != len(names):
            raise GaitError(f"{self.name}: phase names must be unique, got {names}")
        self._internal_names_distinct()
        if self.phases[0].contact_L == "none":
            raise GaitError(f"{self.phases[0].name}: the left foot is the stance foot of the first phase")
        for i in range(len(self.phases)):
            try:
                self.impact(i)
            except ContactError as exc:
                raise GaitError(str(exc)) from None
        self._left_stays_until_it_leaves()
        fixed = sum(p.time_share for p in self.phases if p.duration is None)
        if all(p.duration is None for p in self.phases) and abs(fixed - 1) > 1e-12:
            raise GaitError(f"{self.name}: fixed time shares must add up to 1")
        self._durations_can_fill_the_step(fixed)

    def _internal_names_distinct(self) -> None:
        """Two phase names that give the same internal Function name
        (:func:`ocp.names.function_name`: ``heel-off`` and ``heel off`` both give ``heel_off``)
        are refused by name."""
        seen: dict[str, str] = {}
        for p in self.phases:
            ident = function_name(p.name)
            if ident in seen:
                raise GaitError(f"{self.name}: phase names {seen[ident]!r} and {p.name!r} both give the "
                                f"internal name {ident!r}; rename one")
            seen[ident] = p.name

    def _durations_can_fill_the_step(self, fixed: float) -> None:
        """The phases' durations τ_k (fractions of the step time) must add up to 1, so with
        free bounds [lo_k, hi_k] and fixed shares s_j a step exists only if

            Σ lo_k + Σ s_j ≤ 1 ≤ Σ hi_k + Σ s_j;

        otherwise the gait is refused here, naming the phases and the sums, before any solve."""
        free = [p for p in self.phases if p.duration is not None]
        if not free:
            return
        fixed_txt = f" + fixed shares {fixed:.4g}" if fixed else ""
        lower = sum(p.duration[0] for p in free) + fixed
        upper = sum(p.duration[1] for p in free) + fixed
        for word, k, total, wrong in (("lower", 0, lower, lower > 1 + 1e-12), ("upper", 1, upper, upper < 1 - 1e-12)):
            if wrong:
                terms = " + ".join(f"{p.name} {p.duration[k]:.4g}" for p in free)
                raise GaitError(f"{self.name}: the phase durations cannot fill the step time: {word} bounds "
                                f"{terms}{fixed_txt} = {total:.4g} {'>' if k == 0 else '<'} 1")

    def _left_stays_until_it_leaves(self) -> None:
        """Within a step a foot that left the ground does not come back (only the right
        foot's closing landing does, relabeled), and the right foot, once off, swings to it."""
        for side in ("L", "R"):
            air = [getattr(p, f"contact_{side}") == "none" for p in self.phases]
            for k in range(1, len(air)):
                if air[k - 1] and not air[k]:
                    raise GaitError(f"{self.phases[k].name}: foot {side} touches down again within the "
                                    "step; only the right foot's landing, which closes it, is allowed")

    def transition_name(self, i: int) -> str:
        n = len(self.phases)
        return f"{self.phases[i].name}_to_{self.phases[(i + 1) % n].name}"

    def impact(self, i: int) -> Impact | None:
        """What touches down and what leaves at transition ``i`` (None if it is continuous);
        the last one lands the right foot on the first phase's contacts, relabeled."""
        n, closing = len(self.phases), i == len(self.phases) - 1
        before = self.phases[i].contacts
        after = self.phases[0].contacts.relabeled() if closing else self.phases[(i + 1) % n].contacts
        return classify(self.transition_name(i), before, after, self.transitions[i].kind, closing)

    def as_dict(self) -> dict:
        """The whole definition, as a gait file or the solve JSON holds it."""
        return {"name": self.name, "description": self.description,
                "phases": [dataclasses.asdict(p) for p in self.phases],
                "transitions": [dataclasses.asdict(t) for t in self.transitions],
                "constraints": self.constraints.as_dict(), "seed": self.seed,
                "terrain": self.ground.as_dict()}

    def swing_phases(self, index: int, side: str = "R") -> tuple[int, ...]:
        """Indices of the phases of the swing of foot ``side`` that phase ``index`` is in:
        the run of consecutive phases with that foot in the air.  A swing never crosses
        the step's end, which is the right foot's landing (and, relabeled, the rear foot's
        lift-off)."""
        air = [getattr(p, f"contact_{side}") == "none" for p in self.phases]
        if not air[index]:
            raise GaitError(f"{self.phases[index].name}: contact_{side} is on the ground, no swing")
        first, last = index, index
        while first > 0 and air[first - 1]:
            first -= 1
        while last < len(air) - 1 and air[last + 1]:
            last += 1
        return tuple(range(first, last + 1))

    def carried_swing(self, index: int, side: str = "R") -> tuple[tuple[int, ...], tuple[int, ...]]:
        """(before, after): the phases of the neighbouring steps over which the swing of foot
        ``side`` that phase ``index`` is in continues, as indices of this step's phases.  The
        step is repeated mirrored, so a left foot in the air at the step's end (the rear foot
        in flight when the right lands) is the next step's right foot in the air from its
        start: its swing goes on over that step's leading right swing (``after``), and that
        right swing began over the previous step's trailing left one (``before``).  Else
        both are empty (the swing ends at its own landing and starts at its own lift-off)."""
        swing, last = self.swing_phases(index, side), len(self.phases) - 1
        crosses = self.phases[last].contact_L == "none" and self.phases[0].contact_R == "none"
        if side == "L" and crosses and swing[-1] == last:
            return (), self.swing_phases(0, "R")
        if side == "R" and crosses and swing[0] == 0:
            return self.swing_phases(last, "L"), ()
        return (), ()


SS = Gait(
    name="ss",
    description="single support on a flat foot, then a flat-foot impact; the rear foot lifts off",
    phases=(PhaseSpec("ss", "flat", "none", end_grading=0.5),),
    transitions=(TransitionSpec("impact"),),
)

DS_SS = Gait(
    name="ds-ss",
    description="double support (both feet flat, free duration), single support, flat-foot impact",
    phases=(PhaseSpec("ds", "flat", "flat", share=0.1, duration=(0.05, 0.4)),
            PhaseSpec("ss", "flat", "none", share=0.9, duration=(0.5, 0.95), end_grading=0.5,
                      start_grading=0.5)),
    transitions=(TransitionSpec("continuous"), TransitionSpec("impact")),
)

#: Experimental, not in GAITS (so not on the command line): the heel/toe stance machinery's
#: example.  Its optima depend strongly on the start (CK, 0.75 m/s, 40 intervals: 2844 from
#: the kinematic starts, 1257 from the RK optimum), and the toe phase sits at its lower bound:
#: under the torque criterion heel-off only costs, as the toe cannot take an ankle moment.
SS_TOE = Gait(
    name="ss-toe",
    description="single support on a flat foot, then on its toe (heel off), then a flat-foot "
                "impact; the rear foot leaves from its toe",
    phases=(PhaseSpec("ss", "flat", "none", share=0.6, duration=(0.2, 0.9)),
            PhaseSpec("toe", "toe", "none", share=0.4, duration=(0.1, 0.8), end_grading=0.5)),
    transitions=(TransitionSpec("continuous"), TransitionSpec("impact")),
)

#: The double support's 15 % upper bound is active at 1.2–1.35 m/s but kept: with 30 % the
#: optimizer spreads impulses over a few mesh intervals (the front heel at 1567 N after a
#: landing at rest, CK 1.3 m/s) and Ipopt never converges, even at 1.2 m/s (README, *Heel-toe
#: above 1.2 m/s*).  Its heel strike lands at rest: the rear toe stays, and an inelastic
#: landing would have to pull it down (``tests/test_heel_toe.py``).
HEEL_TOE = Gait(
    name="heel-toe",
    description="human-like step from heel strike to heel strike: double support on the front "
                "heel and the rear toe, the rear toe leaves, the front sole comes down (impact), "
                "heel-off, the other heel strikes",
    phases=(PhaseSpec("ds", "heel", "toe", share=0.1, duration=(0.01, 0.15)),
            PhaseSpec("heel", "heel", "none", share=0.1, duration=(0.01, 0.15)),
            PhaseSpec("flat", "flat", "none", share=0.6, duration=(0.4, 0.97), start_grading=0.5),
            PhaseSpec("toe", "toe", "none", share=0.2, duration=(0.01, 0.25), end_grading=0.5)),
    transitions=(TransitionSpec("continuous"), TransitionSpec("impact"), TransitionSpec("continuous"),
                 TransitionSpec("impact")),
    seed="ss",
)

#: A running step: the left foot's flat stance, its take-off (continuous, its normal force
#: down to zero), a flight with both feet in the air, and the right foot's flat landing.
RUN = Gait(
    name="run",
    description="flat-foot stance, take-off, flight (both feet in the air), flat-foot landing of the "
                "other foot",
    phases=(PhaseSpec("stance", "flat", "none", share=0.6, duration=(0.1, 0.9), end_grading=0.5),
            PhaseSpec("flight", "none", "none", share=0.4, duration=(0.1, 0.8), end_grading=0.5)),
    transitions=(TransitionSpec("continuous"), TransitionSpec("impact")),
)

GAITS: dict[str, Gait] = {g.name: g for g in (SS, DS_SS, HEEL_TOE, RUN)}


def with_constraints(gait: Gait, **settings) -> Gait:
    """``gait`` with some :class:`Constraints` fields changed (validated)."""
    return dataclasses.replace(gait, constraints=Constraints.from_dict({**gait.constraints.as_dict(),
                                                                        **settings}))


def with_ground(gait: Gait, ground: Ground) -> Gait:
    """``gait`` walked on ``ground`` (a slope or stairs)."""
    return dataclasses.replace(gait, ground=ground)


def get_gait(name: str) -> Gait:
    try:
        return GAITS[name]
    except KeyError:
        raise GaitError(f"gait: must be one of {', '.join(GAITS)}, got {name!r}") from None
