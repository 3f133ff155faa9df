"""Replay a solved gait in MuJoCo: feedforward torques plus feedback, MuJoCo's own contacts.

The plan is one step (``biped solve``'s CSV): left foot in stance at the origin, the step ending
with the right foot landing, after which the legs are relabeled (q0, q1, q2) ↔ (q5, q4, q3).
The replay walks several steps by seeing the robot, at every instant, through that relabeling:

- **plan frame**: the MuJoCo state Xe with the legs relabeled when the right foot is in stance
  (``P·Xe``) and the hip's x measured from the stance footprint, so the stance leg is always
  "L" as in the CSV (and the torques Γ are mapped back by the joints' relabeling);
- **phase** s = (xH − x_footprint − xH_plan(0)) / d: the hip's horizontal progress over the
  stance footprint per step length d indexes the reference (not the time), so a slow or fast
  step meets the plan where the robot actually is; the footprint is the stance ankle's x when
  that foot landed, so the phase is re-aligned at every touchdown to where the foot landed;
- **touchdown switch**: the swing sole's normal force in MuJoCo exceeding ``TOUCHDOWN_FORCE``
  (of the robot's weight), once s > ``TOUCHDOWN_MIN_PHASE``, with the swing ankle more than
  ``TOUCHDOWN_MIN_STEP``·d ahead of the stance ankle and ``TOUCHDOWN_MIN_TIME`` of the planned
  step time after the last touchdown, switches the stance leg and counts a step;
- **the plan's contact set** at the phase s (``Plan.contacts_at``): the contacts whose
  Jacobians and admissible wrenches the computed-torque law uses;
- the control laws, the reference's velocity and the impact window: ``biped.replay.control``;
  the touchdown measurements: ``biped.replay.impacts``; the report: ``biped.replay.report``.

Every motor is clipped at the torque bound; the replay counts the control steps that hit it.
"""
from __future__ import annotations

import bisect
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Callable, Protocol

import mujoco
import numpy as np

from biped.replay.computed_torque import ComputedTorque
from biped.replay.control import IMPACT_WINDOW, Gains, Terms, damping_weight, pd_law, phase_rate, reference
from biped.replay.impacts import ImpactProbe
from biped.replay.mj import SOLES, MjBiped
from biped.replay.placement import FootPlacement, TrunkLean, orbital_energy
from gaits.ground import LEVEL, Ground
from gaits.trajectory import BLOCKS, InputFileError, Trajectory, distinct_instants
from models import COORDINATES, JOINTS, BipedModel, RobotParams
from models.kinematics import other_side
from models.mjcf import MU
from models.terrain import Terrain

INDEXES = ("phase", "time")  # what indexes the reference: the hip's progress, or the time
TOUCHDOWN_FORCE = 0.05  # swing sole normal force that counts as a landing [fraction of m·g]
TOUCHDOWN_MIN_PHASE = 0.5  # no landing is looked for before this phase
TOUCHDOWN_MIN_STEP = 0.5  # ... nor with the swing ankle less than this many d ahead [1]
TOUCHDOWN_MIN_TIME = 0.3  # ... nor sooner than this many planned step times [1]
FALL_HEIGHT = 0.6  # fell when the hip drops below this fraction of the plan's highest hip [1]
STALL_FACTOR = 3.0  # a step taking this many planned step times has stalled [1]
RECORD_EVERY = 0.01  # the ``record`` callback's period [s]
XH = COORDINATES.index("xH")


@dataclass(frozen=True)
class Controller:
    """The replay's controller settings (``biped.replay.control`` describes each part).

    Attributes
    ----------
    control : 'pd' or 'computed-torque'
    gains : feedback gains
    velocity : the reference's rate, 'plan' (velocity field) or 'measured' (phase rate)
    index : 'phase' (the hip's progress) or 'time' (time since the touchdown / (d/v))
    impact_window : velocity feedback off after a touchdown for this long, then ramped in
        over as long again [s]
    torque_bound : |Γ| clip of every motor [N·m]
    placement : swing-foot placement gain k [s] (``biped.replay.placement``); 0: none
    placement_deadband : the hip's speed error below which the placement does nothing [m/s]
    lean : trunk-lean gain k [rad·s/m] (``biped.replay.placement``); 0: none
    lean_deadband : the hip's speed deficit below which the lean does nothing [m/s]
    lean_rate : > 0: the latched lean (``placement.LeanLatch``), moved at most this fast [rad/s];
        0: the lean follows the deficit at once
    """

    control: str = "pd"
    gains: Gains = Gains()
    velocity: str = "plan"
    index: str = "phase"
    impact_window: float = IMPACT_WINDOW
    torque_bound: float = 200.0
    placement: float = 0.0
    placement_deadband: float = 0.0
    lean: float = 0.0
    lean_deadband: float = 0.0
    lean_rate: float = 0.0
    lean_orbit: bool = False


# ------------------------------------------------------------------- the plan
@dataclass
class Plan:
    """One solved step, indexed by its phase s ∈ [0, 1] (rows of the CSV in time order)."""

    knee: str
    gait: str
    params: RobotParams
    step: float  # d [m]
    speed: float  # [m/s]
    #: the step's closing impact: the right foot's landing mode and the rear foot's mode
    #: through it (None: it leaves), e.g. ("heel", "toe") for heel-toe
    closing_impact: tuple[str, str | None]
    s: np.ndarray  # (n,) phase of each row
    columns: dict[str, np.ndarray]  # (n, k) blocks: X, dX, ddX, G, FL, FR, t (the time from the step's start [s])
    #: (n,) the plan's contact set of each row, {side: mode}, the row's own phase
    contacts: list[dict[str, str]] = field(default_factory=list)
    #: the ground the step was solved on (the result's [terrain])
    ground: Ground = LEVEL

    @classmethod
    def load(cls, csv_path: Path, json_path: Path) -> "Plan":
        """Read ``biped solve``'s CSV and JSON; raises :class:`InputFileError`."""
        return cls.from_trajectory(Trajectory.from_csv(csv_path, json_path), csv_path)

    @classmethod
    def from_trajectory(cls, tr: Trajectory, source: Path | str = "trajectory") -> "Plan":
        """The plan of a solved :class:`Trajectory` (its knee, parameters, step, speed and gait
        known); raises :class:`InputFileError` naming ``source``."""
        if tr.knee is None or tr.gait is None or tr.step is None or tr.speed is None:
            raise InputFileError(f"{source}: the solve summary (knee, gait, step, speed) is needed")
        keep = distinct_instants(tr.t)  # phase boundaries appear twice
        cols = {k: getattr(tr, k)[keep] for k in BLOCKS}
        cols["t"] = (tr.t[keep] - tr.t[0])[:, None]  # the plan's time at each row [s]
        xH = cols["X"][:, COORDINATES.index("xH")]
        s = (xH - xH[0]) / tr.gait.ground.footprint(1, float(tr.step))[0]
        if np.any(np.diff(s) <= 0):
            raise InputFileError(f"{source}: the hip does not move forward at every row; "
                                 "the replay indexes the plan by the hip's progress")
        contacts = [{"L": str(a), "R": str(b)} for a, b in zip(tr.contact_L[keep], tr.contact_R[keep])]
        closing = tr.gait.impact(len(tr.gait.phases) - 1)
        return cls(tr.knee, tr.gait.name, tr.params or RobotParams.default(), float(tr.step),
                   float(tr.speed), (closing.mode, closing.other_mode), s, cols, contacts, tr.gait.ground)

    @cached_property
    def run(self) -> float:
        """The hip's planned horizontal progress per step [m]: d, or d·cos α on a slope."""
        return float(self.ground.footprint(1, self.step)[0])

    def terrain(self, steps: int) -> Terrain:
        """The ground of a replay of ``steps`` steps: the plan's, a riser ahead of each."""
        return self.ground.terrain(self.params, self.step, count=steps + 2)

    @cached_property
    def hip_x0(self) -> float:
        """xH at the step's start, from the stance ankle [m]."""
        return float(self.columns["X"][0, COORDINATES.index("xH")])

    @property
    def duration(self) -> float:
        """Planned step time d / v [s]."""
        return self.step / self.speed

    @cached_property
    def _table(self) -> tuple[list[float], np.ndarray, list[tuple[str, slice]]]:
        """The phases as a list and every block side by side (one interpolation per call)."""
        blocks, start = [], 0
        for k, v in self.columns.items():
            blocks.append((k, slice(start, start + v.shape[1])))
            start += v.shape[1]
        return self.s.tolist(), np.hstack(list(self.columns.values())), blocks

    def at(self, s: float) -> dict[str, np.ndarray]:
        """Every block linearly interpolated at phase s (clipped to [0, 1])."""
        s = min(max(s, 0.0), 1.0)
        phases, table, blocks = self._table
        i = min(max(bisect.bisect_left(phases, s) - 1, 0), len(phases) - 2)
        w = (s - phases[i]) / (phases[i + 1] - phases[i])
        row = (1 - w) * table[i] + w * table[i + 1]
        return {k: row[cut] for k, cut in blocks}

    def contacts_at(self, s: float) -> dict[str, str]:
        """The plan's contact set {side: mode} at phase s: that of the row ending the interval
        that holds s (a boundary row is the end of the phase before it)."""
        phases = self._table[0]
        return self.contacts[min(max(bisect.bisect_left(phases, s), 0), len(phases) - 1)]


# -------------------------------------------------------------- the replay
@dataclass
class Walk:
    """What happens during a replay (world frame unless said)."""

    stance: str = "L"
    footprint: float = 0.0  # stance ankle x when it landed [m]
    footprint_z: float = 0.0  # the stance sole's height when it landed [m]
    touchdowns: list[float] = field(default_factory=list)  # [s]
    hip_x_at_touchdown: list[float] = field(default_factory=list)  # [m]
    step_error: list[float] = field(default_factory=list)  # worst joint error of each step [rad]
    t_step: float = 0.0  # when the current step began [s]
    fell_at: float | None = None
    fall_reason: str | None = None
    worst_error: np.ndarray = field(default_factory=lambda: np.zeros(len(JOINTS)))  # plan frame [rad]
    current_error: float = 0.0  # worst joint error of the current step [rad]
    peak_torque: np.ndarray = field(default_factory=lambda: np.zeros(len(JOINTS)))  # plan frame [N·m]
    peak_demand: np.ndarray = field(default_factory=lambda: np.zeros(len(JOINTS)))  # before the clip [N·m]
    clipped: np.ndarray = field(default_factory=lambda: np.zeros(len(JOINTS), int))  # control steps per motor
    clipped_steps: int = 0  # control steps with any motor at the bound
    control_steps: int = 0
    fallbacks: int = 0  # computed torque: control steps its QP had no solution (clipped instead)


def initial_state(sim: MjBiped, plan: Plan) -> None:
    """The CSV's first row, lifted so that the stance sole rests on the floor (z = 0)."""
    X, dX = plan.columns["X"][0].copy(), plan.columns["dX"][0]
    sim.set_state(X, dX)
    lowest = min(sim.site("heel_L")[1], sim.site("toe_L")[1])
    X[COORDINATES.index("zH")] -= lowest
    sim.set_state(X, dX)


def _fall(contacts: dict[str, float], zH: float, low: float) -> str | None:
    others = sorted(set(contacts) - set(SOLES.values()))
    if others:
        return f"{', '.join(others)} touched the floor"
    if zH < low:
        return f"hip height {zH:.3f} m below {low:.3f} m"
    return None


def _landed(sim: MjBiped, plan: Plan, walk: Walk, s: float, force: float) -> bool:
    """A touchdown of the swing foot: its sole's normal force ``force`` [fraction of m·g] over
    ``TOUCHDOWN_FORCE``, late enough in the step (phase and time) and a step ahead of the
    stance foot, so that a skimming swing foot or a shuffle is never counted as a step."""
    swing = other_side(walk.stance)
    if not (force > TOUCHDOWN_FORCE and s > TOUCHDOWN_MIN_PHASE):  # the cheap tests first
        return False
    if not (sim.data.time - walk.t_step) / plan.duration > TOUCHDOWN_MIN_TIME:
        return False
    ahead = (sim.site(f"ankle_{swing}")[0] - sim.site(f"ankle_{walk.stance}")[0]) / plan.step
    return ahead > TOUCHDOWN_MIN_STEP


def _control_step(sim: MjBiped, plan: Plan, terms: Terms, walk: Walk, ctrl: Controller,
                  law: Callable[..., np.ndarray], X: np.ndarray, dX: np.ndarray,
                  placement: FootPlacement | None = None, lean: TrunkLean | None = None) -> float:
    """Set the motors for the plan-frame state (X, Ẋ) (the swing foot's reference moved by
    ``placement``, the trunk's leaned by ``lean``, if given); returns the phase s."""
    if ctrl.index == "phase":
        s = (X[XH] - plan.hip_x0) / plan.run
    else:
        s = (sim.data.time - walk.t_step) / plan.duration
    at = plan.at(s)
    ref = reference(at, phase_rate(at, dX, ctrl.velocity), s)
    if placement is not None:
        ref = placement(plan, ref, at, dX, s, plan.contacts_at(s))
    if lean is not None:
        energy = orbital_energy(sim.hip(), sim.site(f"ankle_{walk.stance}"), float(dX[XH]), float(plan.params.g)) \
            if lean.orbit else -np.inf
        ref = lean(ref, at, dX, sim.data.time - walk.t_step, s, len(walk.touchdowns),
                   float(sim.model.opt.timestep), energy)
    since = sim.data.time - walk.t_step if walk.touchdowns else None
    damp = damping_weight(since, ctrl.impact_window)
    demand = law(terms, ref, X, dX, plan.contacts_at(s), ctrl.gains, damp)
    G = np.maximum(np.minimum(demand, ctrl.torque_bound), -ctrl.torque_bound)  # np.clip, cheaper
    over = np.abs(demand) >= ctrl.torque_bound * (1 - 1e-9)  # at the bound (QP) or over it
    if over.any():
        walk.clipped += over
        walk.clipped_steps += 1
    walk.control_steps += 1
    error = np.abs(terms.T.dot(ref.X - X))
    walk.worst_error = np.maximum(walk.worst_error, error)
    walk.current_error = max(walk.current_error, float(error.max()))
    walk.peak_torque = np.maximum(walk.peak_torque, np.abs(G))
    walk.peak_demand = np.maximum(walk.peak_demand, np.abs(demand))
    sim.set_torques(terms.torques_to_world(G, walk.stance))
    return s


def _switch(sim: MjBiped, walk: Walk) -> None:
    """Count the step and make the landed foot the stance foot."""
    swing = other_side(walk.stance)
    walk.touchdowns.append(float(sim.data.time))
    walk.hip_x_at_touchdown.append(float(sim.state()[0][COORDINATES.index("xH")]))
    walk.step_error.append(walk.current_error)
    walk.current_error = 0.0
    walk.stance, walk.footprint = swing, float(sim.site(f"ankle_{swing}")[0])
    walk.footprint_z = min(float(sim.site(f"{n}_{swing}")[1]) for n in ("heel", "toe"))
    walk.t_step = float(sim.data.time)


def make_law(control: str, torque_bound: float | None, mu: float,
             terrain: Terrain = Terrain()) -> Callable[..., np.ndarray]:
    """The law named ``control`` (:data:`biped.replay.control.CONTROLS`), called as
    ``law(terms, ref, X, dX, contacts, gains, damp) → Γ`` [N·m]: :func:`pd_law`, or a new
    :class:`ComputedTorque` (one per replay, it counts its fallbacks) whose wrenches are
    admissible on ``terrain``, the plan's ground in the plan's frame."""
    return pd_law if control == "pd" else ComputedTorque(torque_bound, mu, terrain)


class Hook(Protocol):
    """Called around every MuJoCo step of :func:`advance` (e.g. a push, a Poincaré section)."""

    def before(self, run: "Run") -> None:
        """After the motors are set, before ``mj_step``."""

    def after(self, run: "Run") -> bool:
        """After ``mj_step``, the fall check (a fall stops the replay before it) and the
        touchdown switch; True stops the replay, which :func:`advance` can then resume."""


@dataclass
class Run:
    """A replay in progress: the simulation, the controller and what has happened so far."""

    plan: Plan
    ctrl: Controller
    sim: MjBiped
    terms: Terms
    walk: Walk
    law: Callable[..., np.ndarray]
    probe: ImpactProbe
    weight: float  # m·g [N]
    low: float  # the fall height [m]
    k: int = 0  # MuJoCo steps taken
    contacts: dict[str, float] = field(default_factory=dict)  # the ground's normal forces [N]
    placement: FootPlacement | None = None  # the swing foot's shift (Controller.placement)
    lean: TrunkLean | None = None  # the trunk's lean (Controller.lean)


def start(plan: Plan, ctrl: Controller = Controller(), sim: MjBiped | None = None, steps: int = 10) -> Run:
    """A replay at the plan's first row (:func:`initial_state`), on ``sim`` (default: the
    plan's robot on the plan's ground, built for ``steps`` steps; give one to change the
    ground or the model in MuJoCo)."""
    sim = sim or MjBiped(plan.params, plan.knee, ctrl.torque_bound, plan.terrain(steps))
    terms = Terms(BipedModel(plan.knee, plan.params))
    weight = float(plan.params.total_mass) * float(plan.params.g)
    probe = ImpactProbe(terms, plan.columns, plan.closing_impact, weight)
    initial_state(sim, plan)
    low = FALL_HEIGHT * float(plan.columns["X"][:, COORDINATES.index("zH")].max())
    placement = FootPlacement(terms.model, ctrl.placement, ctrl.placement_deadband) if ctrl.placement else None
    return Run(plan, ctrl, sim, terms, Walk(), make_law(ctrl.control, ctrl.torque_bound, MU,
                                                      plan.ground.terrain(plan.params, plan.step)),
               probe, weight, low, 0, sim.floor_contacts(), placement,
               TrunkLean(ctrl.lean, ctrl.lean_deadband, ctrl.lean_rate, ctrl.lean_orbit) if ctrl.lean else None)


def _failure(run: Run) -> str | None:
    """Why the replay stops after a MuJoCo step (fell or stalled), or None."""
    walk, sim = run.walk, run.sim
    # the hip above the stance sole's height when it landed (the plan's footprint is at z = 0)
    reason = _fall(run.contacts, sim.data.qpos[sim.hip_z_address] - walk.footprint_z, run.low)
    t = float(sim.data.time)
    if reason is None and t - walk.t_step > STALL_FACTOR * run.plan.duration:
        reason = f"step {len(walk.touchdowns) + 1} not finished after {t - walk.t_step:.2f} s"
    return reason


def advance(run: Run, steps: int, record: Callable[[MjBiped], None] | None = None,
            hooks: tuple[Hook, ...] = ()) -> Run:
    """Walk until ``steps`` touchdowns in all, a fall or stall, or a hook's stop.

    Parameters
    ----------
    run : the replay (:func:`start`), continued in place
    steps : number of touchdowns to reach, counted from the replay's start
    record : called with the simulation every ``RECORD_EVERY`` (e.g. to draw frames)
    hooks : called around every MuJoCo step (:class:`Hook`)
    """
    sim, plan, terms, walk = run.sim, run.plan, run.terms, run.walk
    every = max(1, int(round(RECORD_EVERY / sim.model.opt.timestep)))
    while len(walk.touchdowns) < steps:
        plan = run.plan  # a hook may switch it at a touchdown (biped.replay.library)
        X, dX = terms.to_plan(*sim.state(), walk.stance, walk.footprint)
        run.probe.update(sim, dX, run.contacts)
        s = _control_step(sim, plan, terms, walk, run.ctrl, run.law, X, dX, run.placement, run.lean)
        for hook in hooks:
            hook.before(run)
        mujoco.mj_step(sim.model, sim.data)
        run.k += 1
        if record is not None and run.k % every == 0:
            record(sim)
        run.contacts = sim.floor_contacts()
        reason = _failure(run)
        if reason is not None:
            walk.fell_at, walk.fall_reason = float(sim.data.time), reason
            break
        swing = other_side(walk.stance)
        if _landed(sim, plan, walk, s, run.contacts.get(SOLES[swing], 0.0) / run.weight):
            run.probe.touchdown(sim, *terms.to_plan(*sim.state(), walk.stance, walk.footprint),
                                walk.stance, s)
            _switch(sim, walk)
        if any([hook.after(run) for hook in hooks]):
            break
    return run


def simulate(plan: Plan, steps: int, ctrl: Controller = Controller(),
             record: Callable[[MjBiped], None] | None = None, sim: MjBiped | None = None,
             hooks: tuple[Hook, ...] = ()) -> tuple[Walk, MjBiped, ImpactProbe]:
    """Walk ``steps`` steps of ``plan`` in MuJoCo until they are done, it falls or stalls
    (:func:`start`, then :func:`advance`; ``sim``, ``record``, ``hooks`` as there)."""
    run = advance(start(plan, ctrl, sim, steps), steps, record, hooks)
    run.probe.close()
    run.walk.fallbacks = getattr(run.law, "fallbacks", 0)
    return run.walk, run.sim, run.probe
