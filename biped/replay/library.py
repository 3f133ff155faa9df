"""``--control library``: a step-to-step controller that picks each step's plan from a gait library.

The plan of ``biped replay`` fixes every footstep; after a push it can only be tracked back.
With a gait library (:class:`gaits.library.GaitLibrary`, ``biped library``), at every
touchdown the next step's reference is the library gait whose **start state is nearest to
the measured post-impact state** (rule ``state``, :class:`LibraryChooser`) or the gait
nearest in (speed, step) to the replayed plan's scaled by the measured hip rate (rule
``speed``, the default, :class:`SpeedChooser`); within the step that gait is tracked by the
law :data:`WITHIN_STEP` of ``biped.replay.control`` (phase-indexed, as any plan).

The measured post-impact state, in the new plan frame (the landed foot is the stance foot,
the hip's x from its ankle), is

    X⁺ = the MuJoCo positions just after the switch (positions do not jump),
    Ẋ⁺ = P·Δ(X⁻, Ẋ⁻),

with Δ the rigid impact map of the gait's closing impact (``BipedModel.impact_map``, the
same map every library gait's own start obeys), applied to MuJoCo's state just before the
impact, and P the legs' relabeling.  Measuring Ẋ⁺ in MuJoCo instead would have to wait for
the soft contact to finish the jump (about 2 ms, ``IMPACT_WINDOW``).

The metric, over the 18 coordinates z = (X, Ẋ) = (q0 … q6, xH, zH, their rates), is

    δ(z, z₀) = Σ_i ((z_i − z₀,i) / σ_i)²,

σ = :data:`SIGMA_POSITION` for the angles [rad] and lengths [m] and :data:`SIGMA_RATE` for
their rates [rad/s, m/s]: an error of 0.05 rad counts as one of 0.5 rad/s.  The library
gait with the least δ is the next step's plan (the first in grid order on a tie), so that a
state equal to one gait's start picks that gait, and a one-gait library is the plain law.
"""
from __future__ import annotations

import copy
from pathlib import Path

import numpy as np

from biped.replay.control import Terms
from biped.replay.mj import MjBiped
from biped.replay.walk import Plan, Walk
from gaits.library import GaitLibrary, LibraryError
from models import COORDINATES, BipedModel, ParameterError

#: the law that tracks the chosen gait within a step: PD, whose push envelope is measured
#: (docs/library.md); computed torque's is not (its replays cost 4× PD's CPU time)
WITHIN_STEP = "pd"
SIGMA_POSITION = 0.05  # [rad] or [m]
SIGMA_RATE = 0.5  # [rad/s] or [m/s]
SIGMA_GRID = np.array([0.1, 0.1])  # rule speed: σ of (v [m/s], d [m])
#: the choice rules: ``speed`` (the default: :class:`SpeedChooser`, the better measured,
#: docs/library.md) and ``state`` (:class:`LibraryChooser`, the nearest start state)
RULES = ("speed", "state")


def start_state(plan: Plan) -> np.ndarray:
    """z₀ = (X, Ẋ) of a plan's first row (plan frame: the hip's x from the stance ankle)."""
    return np.concatenate([plan.columns["X"][0], plan.columns["dX"][0]])


def metric_scale(position: float = SIGMA_POSITION, rate: float = SIGMA_RATE) -> np.ndarray:
    """σ of the module's metric, per coordinate of z = (X, Ẋ): ``position`` [rad or m] for
    the 9 coordinates, ``rate`` [rad/s or m/s] for their rates."""
    return np.r_[np.full(9, position), np.full(9, rate)]


class LibraryChooser:
    """The nearest library gait at each touchdown, a :class:`biped.replay.walk.Hook` of the
    replay (``run.plan`` switched after each touchdown).

    Attributes
    ----------
    plans : the library's gaits as plans, in grid order
    starts : (n, 18) their start states z₀
    chosen : per touchdown, (index of the plan chosen, δ to it)
    """

    def __init__(self, library: GaitLibrary, sigma_position: float = SIGMA_POSITION,
                 sigma_rate: float = SIGMA_RATE) -> None:
        gaits = library.gaits()
        if not gaits:
            raise LibraryError("it holds no optimal and verified gait")
        self.library = library
        self.plans = [Plan.from_trajectory(library.trajectory(e), "library") for e in gaits]
        self.starts = np.array([start_state(p) for p in self.plans])
        self.scale = metric_scale(sigma_position, sigma_rate)
        model = BipedModel(library.knee, library.params)
        closing = library.gait.impact(len(library.gait.phases) - 1)
        self._impact = model.impact_map("R", closing.mode, closing.other_mode)
        self._terms = Terms(model)
        self.chosen: list[tuple[int, float]] = []
        self._seen, self._footprint = 0, 0.0  # touchdowns seen; the stance footprint [m]

    def distances(self, z: np.ndarray) -> np.ndarray:
        """δ(z, z₀) of every library gait."""
        return (((self.starts - z) / self.scale) ** 2).sum(axis=1)

    def nearest(self, z: np.ndarray) -> int:
        """Index of the library gait whose start is nearest to z (the first on a tie)."""
        return int(np.argmin(self.distances(z)))

    def post_impact_state(self, sim: MjBiped, walk: Walk, X_before: np.ndarray,
                          dX_before: np.ndarray) -> np.ndarray:
        """z = (X⁺, Ẋ⁺) in the new plan frame (module docstring), after the switch."""
        X, _ = self._terms.to_plan(*sim.state(), walk.stance, walk.footprint)
        dX = self._terms.P @ np.array(self._impact(X_before, dX_before)[0]).ravel()
        return np.concatenate([X, dX])

    def __call__(self, sim: MjBiped, walk: Walk, X_before: np.ndarray, dX_before: np.ndarray) -> Plan:
        z = self.post_impact_state(sim, walk, X_before, dX_before)
        k = self.nearest(z)
        self.chosen.append((k, float(self.distances(z)[k])))
        return self.plans[k]

    # the Hook of biped.replay.walk.advance: the plan switched after each touchdown
    def before(self, run) -> None:
        """Nothing before a MuJoCo step."""

    def after(self, run) -> bool:
        """After a touchdown (the switch done), ``run.plan`` becomes the chosen gait, from the
        state at the touchdown in the old plan frame (stance and footprint before the switch)."""
        walk = run.walk
        if len(walk.touchdowns) > self._seen:
            old = "R" if walk.stance == "L" else "L"
            before = self._terms.to_plan(*run.sim.state(), old, self._footprint)
            run.plan = self(run.sim, walk, *before)
        self._seen, self._footprint = len(walk.touchdowns), walk.footprint
        return False

    def fork(self) -> "LibraryChooser":
        """A copy that goes on from this one's state with its own record (the plans shared):
        a push trial resumed from a stored prefix (``biped.robustness.perturb.Prefix``)."""
        other = copy.copy(self)
        other.chosen = list(self.chosen)
        return other

    def report(self) -> dict:
        """The replay report's ``library`` entry: the gaits chosen at each touchdown."""
        gaits = [(p.speed, p.step) for p in self.plans]
        return {"gaits": len(self.plans), "metric_sigma": {"position": float(self.scale[0]),
                                                           "rate": float(self.scale[-1])},
                "within_step": WITHIN_STEP,
                "chosen": [{"speed": gaits[k][0], "step": gaits[k][1], "distance": d} for k, d in self.chosen]}


class SpeedChooser(LibraryChooser):
    """Rule ``speed``: the library gait nearest in (v, d) to the replayed plan's scaled by the
    measured hip rate, r = ẋH⁺/ẋH⁺_plan, (v*, d*) = r·(v_plan, d_plan) (a step time held, as
    a capture step lengthens with the speed), δ = ((v − v*)/σ_v)² + ((d − d*)/σ_d)² with
    σ_v = 0.1 m/s, σ_d = 0.1 m."""

    def __init__(self, library: GaitLibrary, nominal: Plan, **sigma: float) -> None:
        super().__init__(library, **sigma)
        self.nominal = np.array([nominal.speed, nominal.step])
        self.rate = float(nominal.columns["dX"][0][COORDINATES.index("xH")])
        self.grid = np.array([(p.speed, p.step) for p in self.plans])

    def distances(self, z: np.ndarray) -> np.ndarray:
        r = z[len(COORDINATES) + COORDINATES.index("xH")] / self.rate
        return (((self.grid - r * self.nominal) / SIGMA_GRID) ** 2).sum(axis=1)


def library_chooser(path: str | Path, plan: Plan, rule: str = "speed", **sigma: float) -> LibraryChooser:
    """The chooser of the library file ``path`` for replaying ``plan`` by ``rule`` (:data:`RULES`):
    ParameterError naming ``--library`` when the file is unusable or is for another knee,
    robot or gait."""
    try:
        library = GaitLibrary.load(path)
        library.check_robot(plan.knee, plan.params)
        if library.gait.name != plan.gait:
            raise LibraryError(f"its gait is {library.gait.name}, the replayed plan's {plan.gait}")
        return SpeedChooser(library, plan, **sigma) if rule == "speed" else LibraryChooser(library, **sigma)
    except LibraryError as exc:
        raise ParameterError(f"--library: {path}: {exc}") from None


def controller_parts(control: str, library: str | None, plan: Plan,
                     **options) -> tuple[str, LibraryChooser | None]:
    """(the law within a step, the touchdown chooser or None) of ``biped replay --control``:
    ``library`` is :data:`WITHIN_STEP` with the chooser of the ``--library`` file; any other
    law has none.  ParameterError naming ``--library`` when it is missing or unusable."""
    if control != "library":
        return control, None
    if library is None:
        raise ParameterError("--library: give the library file (biped library) with --control library")
    return WITHIN_STEP, library_chooser(library, plan, **options)
