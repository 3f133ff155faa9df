"""Disturbances of a replay, and one survival trial under them.

- **push** (:class:`Push`): a horizontal force F = J/τ [N] on the trunk, at its centre of
  mass (MuJoCo's ``xfrc_applied``), positive forward, for τ = ``duration`` [s] (round(τ/Δt)
  time steps of Δt = 0.2 ms), starting at
  ``fraction`` of the planned step time d/v after the touchdown that starts step
  ``push_step`` (step 1 starts at the plan's first row, step k at the (k − 1)-th touchdown;
  the envelope pushes in step :data:`PUSH_STEP`, the third, so that two steps of the closed
  loop come first);
- **unexpected step** (``step_height`` H [m], positive up): one riser of the ground
  (``models.terrain``) under the foot that lands at the end of step :data:`RISER_STEP`, at
  :meth:`Disturbance.riser_x`, midway between that step's nominal stance toe and the nominal
  landing heel, with the footprints at k·d from the first stance ankle (x = 0);
- **model error**: the trunk's mass and rotational inertia × ``mass_scale`` in MuJoCo (a
  denser trunk of the same shape; the plan and the controller's model unchanged), and the
  friction coefficient μ of every MuJoCo geom (the computed-torque law keeps assuming 0.7).

"Survives" (:func:`survived`): :meth:`Disturbance.steps` touchdowns reached, i.e.
:data:`STEPS_AFTER` steps completed from the push step on, with no fall of the replay's own
kind (no body but a sole on the ground, the hip above 60 % of the plan's highest hip, no step
taking three planned step times).  A trial stops as soon as it has failed.
"""
from __future__ import annotations

import copy
import functools
from dataclasses import dataclass, field
from pathlib import Path

import mujoco

from biped.replay.mj import MjBiped
from biped.replay.walk import Controller, Plan, Run, advance, start
from biped.replay.control import Gains
from biped.replay.impacts import ImpactProbe
from biped.replay.library import LibraryChooser, library_chooser
from models import ParameterError
from models.mjcf import MU
from models.terrain import Terrain

PUSH_STEP = 3  # the step the envelope pushes in (1: the plan's first step) [1]
PUSH_DURATION = 0.1  # [s]
STEPS_AFTER = 10  # survival: steps completed from the push step on [1]
RISER_STEP = 3  # the unexpected step is under the foot landing at the end of this step [1]


@dataclass(frozen=True)
class Push:
    """A push on the trunk: ``impulse`` [N·s] (positive forward) over ``duration`` [s],
    starting at ``fraction`` ∈ [0, 1) of the push step's planned time."""

    impulse: float
    fraction: float
    duration: float = PUSH_DURATION

    def __post_init__(self) -> None:
        if not 0.0 <= self.fraction < 1.0:
            raise ValueError(f"push fraction must be in [0, 1), got {self.fraction}")
        if not self.duration > 0.0:
            raise ValueError(f"push duration must be > 0, got {self.duration}")

    @property
    def force(self) -> float:
        """F = J/τ [N]."""
        return self.impulse / self.duration


@dataclass(frozen=True)
class Disturbance:
    """Everything a trial changes against the plain replay (the module's docstring)."""

    pushes: tuple[Push, ...] = ()
    push_step: int = PUSH_STEP
    step_height: float = 0.0  # [m], positive up
    mass_scale: float = 1.0  # trunk mass and inertia × this [1]
    mu: float = MU  # friction coefficient of every geom [1]
    steps_after: int = STEPS_AFTER  # survival: steps completed from the push step on [1]

    def steps(self) -> int:
        """Touchdowns a survivor reaches: the push step's and ``steps_after`` − 1 more."""
        return self.push_step - 1 + self.steps_after

    @staticmethod
    def riser_x(plan: Plan) -> float:
        """x of the riser [m]: midway between the nominal stance toe of step
        :data:`RISER_STEP`, (k − 1)·d + (Lp − lp), and the nominal landing heel, k·d − lp."""
        p, k = plan.params, RISER_STEP
        toe, heel = (k - 1) * plan.step + float(p.Lp - p.lp), k * plan.step - float(p.lp)
        return 0.5 * (toe + heel)

    def terrain(self, plan: Plan, steps: int) -> Terrain:
        """The plan's ground built for ``steps`` steps (level, a slope or stairs), or on level
        ground one unexpected riser of ``step_height`` at :meth:`riser_x`."""
        ground = plan.terrain(steps)
        if not self.step_height:
            return ground
        if not ground.is_flat:
            raise ParameterError("--step-height: an unexpected step is only built on a level plan's ground")
        return Terrain.single_step(self.riser_x(plan), self.step_height)

    def replay_args(self) -> list[str]:
        """The ``biped replay`` options that reproduce this disturbance (defaults left out)."""
        out: list[str] = []
        for push in self.pushes:
            out.append(f"--push={push.impulse!r}@{push.fraction!r}")  # "=": J may be negative
        if self.pushes and any(p.duration != PUSH_DURATION for p in self.pushes):
            out += ["--push-duration", repr(self.pushes[0].duration)]
        if self.push_step != PUSH_STEP:
            out += ["--push-step", str(self.push_step)]
        for option, value, default in (("--step-height", self.step_height, 0.0),
                                       ("--mass-scale", self.mass_scale, 1.0), ("--mu", self.mu, MU)):
            if value != default:
                out += [option, repr(float(value))]
        return out


def make_sim(plan: Plan, ctrl: Controller, dist: Disturbance, steps: int | None = None) -> MjBiped:
    """The plan's robot in MuJoCo on the disturbance's ground (built for ``steps`` steps,
    default the disturbance's), with its trunk and friction."""
    sim = MjBiped(plan.params, plan.knee, ctrl.torque_bound, dist.terrain(plan, steps or dist.steps()))
    if dist.mass_scale != 1.0:
        trunk = sim.model.body("trunk").id
        sim.model.body_mass[trunk] *= dist.mass_scale
        sim.model.body_inertia[trunk] *= dist.mass_scale
        mujoco.mj_setConst(sim.model, sim.data)  # the constants derived from the masses
    if dist.mu != MU:
        sim.model.geom_friction[:, 0] = dist.mu
    return sim


def push_start(walk_touchdowns: list[float], push_step: int) -> float | None:
    """When the push step began [s] (None: not yet)."""
    if push_step == 1:
        return 0.0
    return walk_touchdowns[push_step - 2] if len(walk_touchdowns) >= push_step - 1 else None


#: a push starts at the first control step at or after its time, to within this [s]
TIME_EPS = 1e-9


def push_due(run: Run, push_step: int, fraction: float, duration: float) -> bool:
    """Has fraction ``fraction`` of step ``push_step`` (planned time ``duration`` [s]) begun?"""
    t0 = push_start(run.walk.touchdowns, push_step)
    return t0 is not None and float(run.sim.data.time) >= t0 + fraction * duration - TIME_EPS


@dataclass
class PushHook:
    """Sets the trunk's external force before every MuJoCo step (:class:`Push`): each push
    is on for round(τ/Δt) time steps from the first control step at or after its start, so
    that it delivers F·round(τ/Δt)·Δt, exactly J when τ is a multiple of Δt."""

    dist: Disturbance
    duration: float  # the planned step time d/v [s]
    started: dict[int, int] = field(default_factory=dict)  # push index → MuJoCo step it began

    def force(self, run: Run) -> float:
        """The summed force of the pushes on at this control step [N]."""
        total, dt = 0.0, float(run.sim.model.opt.timestep)
        for i, p in enumerate(self.dist.pushes):
            if i not in self.started:
                if not push_due(run, self.dist.push_step, p.fraction, self.duration):
                    continue
                self.started[i] = run.k
            if run.k - self.started[i] < max(1, round(p.duration / dt)):
                total += p.force
        return total

    def before(self, run: Run) -> None:
        run.sim.data.xfrc_applied[run.sim.model.body("trunk").id, 0] = self.force(run)

    def after(self, run: Run) -> bool:
        return False


@dataclass
class StopAt:
    """Stops a replay once fraction ``fraction`` of step ``push_step`` has begun (:func:`push_due`)."""

    push_step: int
    fraction: float
    duration: float

    def before(self, run: Run) -> None:
        pass

    def after(self, run: Run) -> bool:
        return push_due(run, self.push_step, self.fraction, self.duration)


@dataclass(frozen=True)
class Outcome:
    """A trial's verdict: survived, the touchdowns reached, why it stopped (None: survived)."""

    survived: bool
    steps: int
    reason: str | None


def survived(run: Run, dist: Disturbance) -> Outcome:
    n = len(run.walk.touchdowns)
    ok = n >= dist.steps() and run.walk.fell_at is None
    return Outcome(ok, n, None if ok else run.walk.fall_reason or "stopped early")


def trial(plan: Plan, ctrl: Controller, dist: Disturbance, chooser: LibraryChooser | None = None) -> Outcome:
    """One replay from the plan's start under ``dist``: did it survive?  ``chooser``: the
    step-to-step controller's (``--control library``; a fresh one per replay)."""
    run = start(plan, ctrl, make_sim(plan, ctrl, dist))
    advance(run, dist.steps(), hooks=(PushHook(dist, plan.duration),) + ((chooser,) if chooser else ()))
    return survived(run, dist)


@dataclass
class Snapshot:
    """A replay's state, to resume it as often as needed (MuJoCo's data copied whole)."""

    data: mujoco.MjData
    walk: object
    k: int
    contacts: dict[str, float] = field(default_factory=dict)
    plan: Plan | None = None  # the plan being walked (a library chooser switches it)
    lean: object = None  # the trunk lean's state (its latch)


def snapshot(run: Run) -> Snapshot:
    return Snapshot(copy.copy(run.sim.data), copy.deepcopy(run.walk), run.k, dict(run.contacts), run.plan,
                    copy.deepcopy(run.lean))


def restore(run: Run, snap: Snapshot) -> Run:
    """``run`` put back at ``snap``: MuJoCo's data, the walk, the step count, the plan walked; a
    fresh impact probe (it only measures: the dynamics never read it), the trunk lean's latch."""
    mujoco.mj_copyData(run.sim.data, run.sim.model, snap.data)
    run.walk, run.k, run.contacts = copy.deepcopy(snap.walk), snap.k, dict(snap.contacts)
    run.plan = snap.plan or run.plan
    run.lean = copy.deepcopy(snap.lean)
    run.probe = ImpactProbe(run.terms, run.plan.columns, run.plan.closing_impact, run.weight)
    return run


class Prefix:
    """The replay up to a push's start, simulated once; each push trial resumes from it.

    A resumed trial is the same computation as :func:`trial` from the plan's start: the
    prefix runs the same loop with no force on, and MuJoCo's data are restored whole.
    """

    def __init__(self, plan: Plan, ctrl: Controller, fraction: float, push_step: int = PUSH_STEP,
                 chooser: LibraryChooser | None = None) -> None:
        self.plan, self.ctrl, self.push_step, self.chooser = plan, ctrl, push_step, chooser
        base = Disturbance(push_step=push_step, steps_after=1)
        self.run = start(plan, ctrl, make_sim(plan, ctrl, base))
        advance(self.run, base.steps(), hooks=(StopAt(push_step, fraction, plan.duration),)
                + ((chooser,) if chooser else ()))
        self.failed = survived(self.run, base) if self.run.walk.fell_at is not None else None
        self.snap = snapshot(self.run)

    def trial(self, dist: Disturbance) -> Outcome:
        """:func:`trial` for ``dist`` (pushes only, in this prefix's step), from the prefix."""
        assert dist.push_step == self.push_step and not dist.step_height
        assert dist.mass_scale == 1.0 and dist.mu == MU
        if self.failed is not None:  # fell before the push
            return self.failed
        run = restore(self.run, self.snap)
        chooser = (self.chooser.fork(),) if self.chooser else ()
        advance(run, dist.steps(), hooks=(PushHook(dist, self.plan.duration),) + chooser)
        return survived(run, dist)


def replay_command(result: Path | str, ctrl: Controller, dist: Disturbance,
                   library: tuple[str, str] | None = None) -> str:
    """The ``biped replay`` command line that runs this trial by hand; ``library`` = (file,
    rule) of ``--control library`` (``ctrl.control`` is then its law within a step)."""
    law = ["library", "--library", library[0], "--library-rule", library[1]] if library else [ctrl.control]
    argv = ["biped", "replay", str(result), "--control", *law, "--steps", str(dist.steps())]
    if ctrl.velocity != Controller.velocity:
        argv += ["--velocity", ctrl.velocity]
    if ctrl.index != Controller.index:
        argv += ["--index", ctrl.index]
    if ctrl.torque_bound != Controller.torque_bound:
        argv += ["--torque-bound", repr(ctrl.torque_bound)]
    if ctrl.placement:
        argv += ["--foot-placement", repr(ctrl.placement)]
        if ctrl.placement_deadband:
            argv += ["--placement-deadband", repr(ctrl.placement_deadband)]
    if ctrl.lean:
        argv += ["--trunk-lean", repr(ctrl.lean)]
        if ctrl.lean_deadband:
            argv += ["--lean-deadband", repr(ctrl.lean_deadband)]
        if ctrl.lean_rate:
            argv += ["--lean-rate", repr(ctrl.lean_rate)]
        if ctrl.lean_orbit:
            argv += ["--lean-orbit"]
    if ctrl.gains != Gains():
        raise ValueError("replay_command: biped replay has no options for other gains")
    return " ".join(argv + dist.replay_args())


def disturbance(args) -> Disturbance:
    """The :class:`Disturbance` of ``biped replay``'s parsed options."""
    pushes = tuple(Push(j, f, args.push_duration) for j, f in args.push)
    return Disturbance(pushes, args.push_step, args.step_height, args.mass_scale,
                       MU if args.mu is None else args.mu)


def disturbance_fields(dist: Disturbance, plan: Plan) -> dict:
    """The disturbance for a replay's report (JSON-ready; SI units)."""
    return {"pushes": [{"impulse": p.impulse, "fraction": p.fraction, "duration": p.duration,
                        "force": p.force} for p in dist.pushes],
            "push_step": dist.push_step, "step_height": dist.step_height,
            "riser_x": dist.riser_x(plan) if dist.step_height else None,
            "mass_scale": dist.mass_scale, "mu": dist.mu, "survival_steps": dist.steps()}


@dataclass(frozen=True)
class Case:
    """What a robustness job needs, picklable for the executor: the solved gait (its CSV and
    JSON) and the controller."""

    result: str
    summary: str
    ctrl: Controller = Controller()
    library: str | None = None  # --control library: the library file (ctrl: the law within a step)
    rule: str = "speed"  # --library-rule

    def plan(self) -> Plan:
        """The plan, read once per process."""
        return _plan(self.result, self.summary)

    def chooser(self) -> LibraryChooser | None:
        """A fresh step-to-step chooser of ``--control library`` (None for another law)."""
        return library_chooser(self.library, self.plan(), self.rule) if self.library else None

    def command(self, dist: Disturbance) -> str:
        """:func:`replay_command` of a trial (``--json`` when the summary is not beside the CSV)."""
        cmd = replay_command(self.result, self.ctrl, dist, (self.library, self.rule) if self.library else None)
        if Path(self.summary) != Path(self.result).with_suffix(".json"):
            cmd += f" --json {self.summary}"
        return cmd


@functools.lru_cache(maxsize=8)
def _plan(result: str, summary: str) -> Plan:
    return Plan.load(Path(result), Path(summary))
