"""Turn a :class:`~gaits.definitions.Gait` and a biped model into ``ocp`` phases.

Every phase is written in the chart of its contact set (:mod:`gaits.charts`), whose
coordinates hold the contacts exactly, and its dynamics residual at every collocation
point is the model's implicit equation

    D(X)·Ẍ + H(X, Ẋ) + Q(X) − B(X)·Γ − Σ_{feet on the ground} Acᵀ·F = 0.

Transitions (:mod:`gaits.contacts` says which is which): continuous when a foot or part
of it leaves the ground (the new chart's coordinates of the same X, Ẋ); an impact when one
touches down,

    D(X⁻)·(Ẋ⁺ − Ẋ⁻) = Σ_{contacts after} Acᵀ·Λ,

with X⁺ = X⁻ and Ẋ⁺ from the next chart (the contacts after hold by construction), the
new contact at its anchor at X⁻, and, at the step's closing impact, the legs relabeled.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from gaits.charts import Chart, make_chart
from gaits.contacts import FOOT, SIDES, ContactSet, Impact, other
from gaits.definitions import COSTS, Gait, GaitError, PhaseSpec
from gaits.design import BoundModel, Design
from models import BipedModel
from models.kinematics import PAIRED_JOINTS, REACH, joint_angles, knee_gap, knee_ratio, relabel_matrix
from ocp.names import function_name
from ocp.phase import Constraint, Phase, Transition
from ocp.problem import Guess, PhaseGuess

NU = BipedModel.nu  # motor torques


def coordinates(spec: PhaseSpec) -> tuple[int, ...]:
    """Indices in X of a phase's coordinates y (its contact set's chart)."""
    return spec.contacts.coordinates


def force_sizes(spec: PhaseSpec) -> tuple[int, int]:
    """Sizes of the left and right contact forces: 3 for a flat foot (Fx, Fz, M), 2 for a
    heel or toe (Fx, Fz), 0 for a foot in the air."""
    return spec.contacts.force_sizes


#: Layout of the NLP parameters p = (v [m/s], d [m], w1 … w6 joint weights of the cost).
SPEED, STEP, WEIGHTS = 0, 1, slice(2, 2 + NU)
N_PARAMS = WEIGHTS.stop
#: The inputs of a phase's point Functions before the static vectors: (y, v, a, u, f, p).
POINT_INPUTS = 6


def family(cost: str) -> str:
    """Criteria that share one NLP: the quadratic torque ones, or the energy one."""
    return "energy" if cost == "energy" else "quadratic"


ENERGY_REGULARIZATION = 1e-3  # [1/(N·m)·s], weight of Σ Γi² that makes the energy optimum unique


@dataclass(frozen=True)
class StepTask:
    """What is asked of one step: speed v [m/s], step length d [m] (the start of a free
    step), cost, mesh, and the values of the robot fields that are NLP parameters,
    ((field, value), …) (the design's base values where not given)."""

    speed: float
    step: float
    cost: str = "torque"
    intervals: int = 40
    robot: tuple[tuple[str, float], ...] = ()

    @property
    def period(self) -> float:
        return self.step / self.speed


def graded_mesh(spec: PhaseSpec, intervals: int) -> tuple[float, ...]:
    """Relative interval widths of a phase: its last quarter at ``end_grading``, its first
    quarter at ``start_grading`` (when that is not 1 and the phase has room), the rest 1."""
    fine = max(1, intervals // 4)
    first = fine if spec.start_grading != 1 and intervals >= 2 * fine + 1 else 0
    return (spec.start_grading,) * first + (1.0,) * (intervals - fine - first) + (spec.end_grading,) * fine


class GaitBuilder:
    """Symbolic pieces shared by all phases of a gait for one biped model.

    Speed v, step length d and the cost's joint weights w are not constants of the
    expressions but the NLP parameters p = (v, d, w1 … w6), so that one solver serves a
    whole speed sweep and both torque criteria.

    A model whose chosen fields are SX symbols (:meth:`Design.symbolic_params`) needs the
    :class:`~gaits.design.Design` that says how each enters: NLP parameters follow w in p,
    free fields are the static vector ``robot``, a free step the static vector ``step``
    (then p[1] is unused and T = d/v takes it).  Every Function of the phases and
    transitions takes (…, p, θ…) with θ those static vectors (:attr:`static_names`).
    """

    def __init__(self, model: BipedModel, gait: Gait, cost: str = "torque",
                 design: Design | None = None) -> None:
        self.model, self.gait, self.cost = model, gait, cost
        if cost not in COSTS:
            raise GaitError(f"cost: must be one of {', '.join(COSTS)}, got {cost!r}")
        self.design = design = design or Design(model.params)
        gait.constraints.check_cop_margin(float(design.base.Lp))
        self._symbols(design)
        self.weight = float(design.base.total_mass) * float(design.base.g)
        self._charts: dict[ContactSet, Chart] = {}
        self.P = np.array(relabel_matrix())
        # controls: the motor torques Γ, and for the energy criterion the positive and
        # negative parts of each motor's power, P⁺, P⁻ ≥ 0 with Γi·φ̇i = P⁺i − P⁻i
        self.nu = NU if family(cost) == "quadratic" else 3 * NU
        self.u = ca.SX.sym("u", self.nu)
        self.torque = self.u[:NU]

    def on_model(self, model: BipedModel) -> "GaitBuilder":
        """A builder of the same gait and criterion on another (numeric) model, with no
        design: what :func:`gaits.design.concretize` puts in a solution on its optimal robot."""
        return GaitBuilder(model, self.gait, self.cost)

    def _symbols(self, design: Design) -> None:
        """p, the static symbols θ, the step d and the period T = d/v of the design."""
        m = self.model
        names = m.params.symbol_names()
        if sorted(names) != sorted(design.free_names + design.parameters):
            raise GaitError(f"params: the model's symbols {names} are not the design's free fields "
                            f"{list(design.free_names)} and parameters {list(design.parameters)}")
        syms = dict(zip(names, ca.vertsplit(m.parameter_symbols))) if names else {}
        self.m = BoundModel(m)
        base = ca.SX.sym("p", N_PARAMS)
        self.prm = ca.vertcat(base, *[syms[n] for n in design.parameters])
        self.n_params = N_PARAMS + len(design.parameters)
        self.speed, self.step, self.weights = base[SPEED], base[STEP], base[WEIGHTS]
        self.theta, names = [], []
        if design.free:
            self.theta.append(ca.vertcat(*[syms[n] for n in design.free_names]))
            names.append("robot")
        if design.step is not None:
            self.step = ca.SX.sym("d")
            self.theta.append(self.step)
            names.append("step")
        self.static_names = tuple(names)
        self.static_variables = design.static_variables()
        self.period_static = ("step",) if design.step is not None else ()
        self.period = ca.Function("period", [self.prm] + ([self.step] if self.period_static else []),
                                  [self.step / self.speed])

    def numeric_inputs(self, task: StepTask) -> list[np.ndarray]:
        """[p, θ…] of ``task`` with θ at the design's guess (θ_step = task.step): the
        inputs after (y, v, a) of a chart's state map, for numeric evaluation."""
        theta = [v.vector(v.guess) for v in self.static_variables]
        if self.design.step is not None:
            theta[-1] = np.array([task.step])
        return [self.nlp_parameters(task)] + theta

    def symbol_values(self, task: StepTask) -> np.ndarray:
        """The model's parameter symbols at the design's guess and the task's NLP
        parameters, in :attr:`BipedModel.parameter_symbols` order (empty when numeric)."""
        given = dict(task.robot)
        return np.array([given.get(n, float(getattr(self.design.base, n)))
                         for n in self.model.params.symbol_names()])

    # -------------------------------------------------------------- pieces
    def chart(self, spec: PhaseSpec) -> Chart:
        """The chart of a phase's contact set (built once per contact set)."""
        cs = spec.contacts
        if cs not in self._charts:
            self._charts[cs] = make_chart(self.m, cs, [self.prm, *self.theta], self.step, self.gait.ground)
        return self._charts[cs]

    def coordinate_maps(self, step: float) -> dict[str, tuple[tuple[int, ...], ca.Function]]:
        """Per phase name: (indices in X of its coordinates y, (y, ẏ, ÿ) → (X, Ẋ, Ẍ)) at step
        length ``step`` [m] (the configuration does not depend on the speed)."""
        inputs = self.numeric_inputs(StepTask(1.0, step, self.cost))
        out = {}
        for spec in self.gait.phases:
            ch = self.chart(spec)
            fn = ca.Function(f"state_map_{function_name(spec.name)}", [ch.y, ch.v, ch.a],
                             ch.state_map(ch.y, ch.v, ch.a, *inputs), ["y", "v", "a"], ["X", "dX", "ddX"])
            out[spec.name] = (ch.coords, fn)
        return out

    def fit_controls(self, guess: Guess, task: StepTask) -> Guess:
        """The guess with controls of this NLP's width: torques only (cut), or torques and
        the power split of the energy criterion, P± = max(±Γi·φ̇i, 0) (computed)."""
        inputs, pv, phases = self.numeric_inputs(task), self.symbol_values(task), []
        for spec, pg in zip(self.gait.phases, guess.phases):
            u = pg.values["u"]
            if u.shape[1] != self.nu:
                G = u[:, :NU]
                if self.nu > NU:
                    state_map, power = self.chart(spec).state_map, np.empty_like(G)
                    for k in range(len(pg.s)):
                        X, dX, _ = state_map(pg.values["y"][k], pg.values["v"][k], pg.values["a"][k], *inputs)
                        B = self.model.B(X, pv) if pv.size else self.model.B(X)
                        power[k] = G[k] * np.array(B.T @ dX).ravel()
                    G = np.hstack([G, np.maximum(power, 0), np.maximum(-power, 0)])
                pg = PhaseGuess(pg.s, dict(pg.values, u=G), pg.duration)
            phases.append(pg)
        return Guess(phases, guess.lambdas, guess.label, static=guess.static, multipliers=guess.multipliers)

    def nlp_parameters(self, task: StepTask) -> np.ndarray:
        """p = (v, d, w1 … w6, the NLP-parameter fields' values) of a task."""
        given = dict(task.robot)
        unknown = [n for n in given if n not in self.design.parameters]
        if unknown:
            raise GaitError(f"params: {unknown[0]} is not an NLP parameter of this builder")
        values = [given.get(n, float(getattr(self.design.base, n))) for n in self.design.parameters]
        return np.concatenate([[task.speed, task.step], self.cost_weights(task.cost), values])

    def _wrench_constraints(self, name: str, F: ca.SX, args: list) -> list[Constraint]:
        """Unilateral, friction and CoP constraints on a flat-foot wrench F = (Fx, Fz, M);
        unilateral and friction only on a heel or toe force F = (Fx, Fz)."""
        c, p = self.gait.constraints, self.model.params
        Fx, Fz = self.gait.ground.frame(F)  # along and across the ground
        out = []
        if c.unilateral:
            out.append(Constraint(f"{name}_normal", ca.Function(f"{name}_normal", args, [Fz]), 0.0))
        if c.friction:
            out.append(Constraint(f"{name}_friction", ca.Function(
                f"{name}_friction", args, [ca.vertcat(c.mu * Fz - Fx, c.mu * Fz + Fx)]), 0.0))
        if c.cop and F.numel() == 3:  # −lp + m ≤ ξ ≤ Lp − lp − m, times Fz ≥ 0
            moment, m = F[2] - p.hp * Fx, c.cop_margin  # moment = ξ·Fz
            out.append(Constraint(f"{name}_cop", ca.Function(
                f"{name}_cop", args, [ca.vertcat(moment + (p.lp - m) * Fz, (p.Lp - p.lp - m) * Fz - moment)]), 0.0))
        return out

    def cost_weights(self, cost: str | None = None) -> np.ndarray:
        """Joint weights w of a criterion (the last six NLP parameters).

        torque and energy: w = 1.  joint-torque: w_knee = (r1/(r1+r2))² for RK, so that
        w·Γ² = τ² with τ the torque about the knee's relative rotation θ (CK: w = 1).
        """
        cost = cost or self.cost
        if family(cost) != family(self.cost):
            raise GaitError(f"cost: {cost!r} needs another NLP than {self.cost!r}")
        w = np.ones(NU)
        if self._knee_ratio() is not None:  # the ratio is in the expressions
            if cost != self.cost:
                raise GaitError(f"cost: with symbolic radii the NLP serves {self.cost!r} only")
        elif cost == "joint-torque" and self.model.knee == "RK":
            w[[1, 4]] = knee_ratio(self.model.params) ** 2
        return w

    def _knee_ratio(self) -> ca.SX | None:
        """(r1/(r1+r2))², the RK knee's joint-over-motor torque ratio squared, as an SX
        expression when a radius is symbolic (None otherwise)."""
        p = self.model.params
        if self.model.knee != "RK" or not any(isinstance(r, ca.SX) for r in (p.r1, p.r2)):
            return None
        return knee_ratio(p) ** 2

    def running_cost(self, chart: Chart) -> tuple[ca.SX, ca.SX]:
        """(L, per-joint terms) of the criterion, with joint weights w from the parameters.

        torque, joint-torque:  L = (1/d)·Σ wi·Γi²      [N²·m², per metre of step]
        energy:  L = 1/(M·g·d)·Σ wi·(P⁺i + P⁻i + ρ·Γi²), with P⁺, P⁻ ≥ 0 controls and
                 Γi·φ̇i = P⁺i − P⁻i at every point (φ̇ = Bᵀ·Ẋ the motor rates): at the
                 optimum one of the two vanishes, so P⁺ + P⁻ = |Γi·φ̇i|, the absolute
                 mechanical power per unit weight and distance [-], without the kink of
                 |·|; the small torque regularization ρ makes the optimum unique where a
                 joint does not move
        """
        d, u, w = self.step, self.torque, self.weights
        ratio = self._knee_ratio()
        if ratio is not None and self.cost == "joint-torque":
            w = ca.vertcat(w[0], w[1] * ratio, w[2], w[3], w[4] * ratio, w[5])
        if family(self.cost) == "quadratic":
            terms = w * u**2 / d
        else:
            pos, neg = self.u[NU:2 * NU], self.u[2 * NU:]
            terms = w * (pos + neg + ENERGY_REGULARIZATION * u**2) / (self.weight * d)
        return ca.sum1(terms), terms

    def _vertical_rates(self, points: tuple[str, ...]) -> ca.Function:
        """X → the rows n·∂p/∂X of the named points, so that rows·Ẋ are their velocities
        [m/s] along the ground's normal n (vertical on level ground and stairs)."""
        Xs = ca.SX.sym("Xs", self.model.nq)
        rows = [ca.jacobian(self.gait.ground.across(self.m.point(n)(Xs)), Xs) for n in points]
        return ca.Function("vertical_rates", [Xs, self.prm, *self.theta], [ca.vertcat(*rows)])

    def _swing_clearance(self, spec: PhaseSpec, side: str, args: list, heights: ca.SX) -> Constraint:
        """heights − h_min(σ) ≥ 0 (:meth:`Constraints.required_clearance`), a timed
        constraint: σ is the point's fraction of the swing of foot ``side``,
        (Σ τ_j of the swing's earlier phases + s·τ_k) / Σ τ_j of its phases, the phases
        of a swing that crosses the step's end (:meth:`Gait.carried_swing`) included."""
        k = [ph.name for ph in self.gait.phases].index(spec.name)
        swing, (carried_in, carried_out) = self.gait.swing_phases(k, side), self.gait.carried_swing(k, side)
        s, tau = ca.SX.sym("s"), ca.SX.sym("tau", len(self.gait.phases))
        before = sum((tau[j] for j in carried_in + tuple(j for j in swing if j < k)), ca.SX(0))
        sigma = (before + s * tau[k]) / sum((tau[j] for j in carried_in + swing + carried_out), ca.SX(0))
        need = self.gait.constraints.required_clearance(sigma)
        fn = ca.Function(f"swing_clearance_{side}", args[:POINT_INPUTS] + [s, tau] + args[POINT_INPUTS:], [heights - need])
        return Constraint(f"swing_clearance_{side}", fn, 0.0, timed=True)

    # -------------------------------------------------------------- phases
    def _contact_constraints(self, spec: PhaseSpec, X: ca.SX, f: ca.SX, args: list) -> tuple:
        """Σ Acᵀ·F of the feet on the ground, and their constraints: wrenches admissible,
        the points of each foot off the ground above it (clearance for a swinging foot),
        and a closed double support within reach."""
        m, c, p, cs = self.m, self.gait.constraints, self.model.params, spec.contacts
        generalized, cons = ca.SX.zeros(self.model.nq), []
        for side, F in zip(SIDES, cs.split_forces(f)):
            mode = cs.mode(side)
            if F.numel():
                generalized += m.contact_jacobian(side, mode)(X).T @ F
                cons += self._wrench_constraints(f"F_{side}", F, args)
            heights = self.gait.ground.heights(self.model.params, self.step, m.point(f"heel_{side}")(X),
                                               m.point(f"toe_{side}")(X), cs.off_ground(side))
            if c.ground and heights.numel():
                cons.append(Constraint(f"ground_{side}", ca.Function(f"ground_{side}", args, [heights]), 0.0))
            if mode == "none" and c.clearance is not None:  # h ≥ h_min(σ) over the whole swing
                cons.append(self._swing_clearance(spec, side, args, heights))
        if cs.double:
            gap = knee_gap(p, m.point("ankle_L")(X), m.point("ankle_R")(X), X[1], X[4])
            cons.append(Constraint("reach", ca.Function("reach", args, [ca.sumsqr(gap)]),
                                   -np.inf, (REACH * 2 * p.l2) ** 2))
        return generalized, cons

    def _joint_constraints(self, X: ca.SX, args: list) -> list[Constraint]:
        c, theta = self.gait.constraints, joint_angles(X)
        cons = []
        if c.knee_limit:
            cons.append(Constraint("knee_limit", ca.Function("knee", args, [theta[list(PAIRED_JOINTS["knee"])]]), 0.0))
        if c.ankle_range is not None:
            cons.append(Constraint("ankle_range", ca.Function("ankles", args, [theta[list(PAIRED_JOINTS["ankle"])]]),
                                   -c.ankle_range, c.ankle_range))
        if c.joint_range is not None:
            cons.append(Constraint("joint_range", ca.Function("range", args, [theta]),
                                   -c.joint_range, c.joint_range))
        if c.hip_range is not None:
            cons.append(Constraint("hip_range", ca.Function("hips", args, [theta[list(PAIRED_JOINTS["hip"])]]),
                                   -c.hip_range, c.hip_range))
        return cons

    def _design_rules(self, spec: PhaseSpec, args: list) -> list[Constraint]:
        """The design's geometric rules and total mass (:meth:`Design.rules`), and a free
        step's room on the ground's treads (:meth:`Ground.step_rules`), at the first phase's
        start node only (they hold over the whole step)."""
        if spec is not self.gait.phases[0]:
            return []
        rules = self.design.rules(self.model.params)
        if self.design.step is not None:
            rules += self.gait.ground.step_rules(self.model.params, self.step)
        return [Constraint(name, ca.Function(f"design_{k}", args, [expr]), lo, hi, where="start")
                for k, (name, expr, lo, hi) in enumerate(rules)]

    def _takeoff(self, spec: PhaseSpec, f: ca.SX, args: list) -> list[Constraint]:
        """Fz = 0 at the end of a phase for each foot that leaves the ground continuously
        into a flight phase (a take-off): the contact releases when its normal force has
        come down to zero (with friction and the CoP held, the whole wrench is then zero)."""
        k = self.gait.phases.index(spec)
        after = self.gait.phases[(k + 1) % len(self.gait.phases)].contacts
        if self.gait.impact(k) is not None or not after.flight:
            return []
        forces = dict(zip(SIDES, spec.contacts.split_forces(f)))
        return [Constraint(f"takeoff_normal_{side}", ca.Function(f"takeoff_{side}", args, [forces[side][1]]),
                           0.0, 0.0, where="end") for side in spec.contacts.grounded]

    def phase(self, spec: PhaseSpec, intervals: int,
              widths: tuple[float, ...] | None = None) -> tuple[Phase, ca.Function]:
        """The ocp Phase of ``spec`` and its per-joint cost-terms Function.

        The mesh is graded by the spec's ``start_grading`` and ``end_grading``, unless
        ``widths`` gives the ``intervals`` relative widths explicitly (any positive scale,
        as a refined mesh does).
        """
        m, c = self.m, self.gait.constraints
        ch = self.chart(spec)
        X, dX, ddX, u = ch.X, ch.dX, ch.ddX, self.torque
        f = ca.SX.sym("f", sum(spec.contacts.force_sizes))
        args = [ch.y, ch.v, ch.a, self.u, f, self.prm, *self.theta]
        generalized, cons = self._contact_constraints(spec, X, f, args)
        res = m.D(X) @ ddX + m.H(X, dX) + m.Q(X) - m.B(X) @ u - generalized
        cons += self._joint_constraints(X, args) + self._design_rules(spec, args) + self._takeoff(spec, f, args)
        L, terms = self.running_cost(ch)
        ident = function_name(spec.name)
        dyn = ca.Function(f"dyn_{ident}", args, [res])
        cost = ca.Function(f"L_{ident}", args, [L])
        duration = spec.time_share if spec.duration is None else spec.duration
        bounds = {}
        tau = np.inf if c.torque_bound is None else c.torque_bound
        if self.nu > NU:  # the power split of the energy criterion
            split = u * (m.B(X).T @ dX) - self.u[NU:2 * NU] + self.u[2 * NU:]
            cons.append(Constraint("power_split", ca.Function("power_split", args, [split]), 0.0, 0.0))
            bounds["u"] = (np.r_[np.full(NU, -tau), np.zeros(2 * NU)],
                           np.r_[np.full(NU, tau), np.full(2 * NU, np.inf)])
        elif c.torque_bound is not None:
            bounds["u"] = (-tau, tau)
        mesh = graded_mesh(spec, intervals) if widths is None else tuple(float(w) for w in widths)
        phase = Phase(spec.name, ch.ny, self.nu, f.numel(), dyn, cost, intervals, duration, tuple(cons),
                      bounds, mesh, self.static_names)
        return phase, ca.Function(f"terms_{ident}", args, [terms])

    # --------------------------------------------------------- transitions
    def transition(self, name: str, before: PhaseSpec, after: PhaseSpec) -> Transition:
        """The transition ``name`` from phase ``before`` to phase ``after``.

        continuous:  y⁺ = X(y⁻)[coords⁺], ẏ⁺ = Ẋ(y⁻, ẏ⁻)[coords⁺] (identity within a chart).
        impact (see :meth:`_impact`).
        """
        i = [self.gait.transition_name(k) for k in range(len(self.gait.phases))].index(name)
        imp = self.gait.impact(i)
        ca_, cb = self.chart(before), self.chart(after)
        if imp is not None:
            return self._impact(name, imp, ca_, cb, before.contacts.flight)
        if ca_ is cb:
            return Transition.continuous(name, cb.ny, self.n_params)
        ym, vm = ca.SX.sym("ym", ca_.ny), ca.SX.sym("vm", ca_.ny)
        yp, vp = ca.SX.sym("yp", cb.ny), ca.SX.sym("vp", cb.ny)
        Xm, dXm, _ = ca_.state_map(ym, vm, ca.DM.zeros(ca_.ny), self.prm, *self.theta)
        idx = list(cb.coords)
        res = ca.vertcat(yp - Xm[idx], vp - dXm[idx])
        args = [ym, vm, yp, vp, ca.SX.sym("lam", 0), self.prm, *self.theta]
        return Transition(name, ca.Function(function_name(name), args, [res]), static=self.static_names)

    def _touchdown(self, imp: Impact, Xm: ca.SX) -> ca.SX:
        """What becomes fixed at the impact, at X⁻: a new contact at its anchor (the right
        foot's at the front footprint, +d, with its angle 0 if flat), or the foot angle of a
        heel or toe stance that comes down flat; on a slope, angle 0 is the ground's α."""
        ground = self.gait.ground
        tilt = Xm[FOOT[imp.side]] - ground.angle
        if not imp.new_contact:
            return tilt
        m, p = self.m, self.model.params
        target = ca.vertcat(*ground.anchor(p, imp.side, imp.mode, 1 if imp.closing else 0, self.step))
        res = m.contact_point(imp.side, imp.mode)(Xm) - target
        return ca.vertcat(res, tilt) if imp.mode == "flat" else res

    def _landing_speed(self, imp: Impact, Xm: ca.SX, dXm: ca.SX, args: list, bound: float) -> Constraint:
        """|ṗ|² ≤ s_max² for each point p of foot ``imp.side`` that touches down, ṗ = ∂p/∂X·Ẋ⁻
        just before the impact [m²/s²]: the landing's speed bound (:meth:`Constraints.landing_bound`)."""
        Xs = ca.SX.sym("Xs", self.model.nq)
        rates = ca.Function("landing_rates", [Xs, self.prm, *self.theta],
                            [ca.vertcat(*[ca.jacobian(self.m.point(f"{n}_{imp.side}")(Xs), Xs) for n in imp.landing])])
        velocity = ca.reshape(rates(Xm, self.prm, *self.theta) @ dXm, 2, len(imp.landing))
        squared = ca.sum1(velocity**2).T
        return Constraint("landing_speed", ca.Function("landing_speed", args, [squared]), -np.inf, bound**2)

    def _impact(self, name: str, imp: Impact, ca_: Chart, cb: Chart, from_flight: bool = False) -> Transition:
        """D(X⁻)·(Ẋ⁺ − Ẋ⁻) = Σ_{contacts after} Acᵀ·Λ, with Ẋ⁺ = [P·]Ẋ_b(y⁺, ẏ⁺) (P, the
        relabeling, at the closing impact) and y⁺ = ([P·]X⁻)[coords_b]; the contacts after
        hold at Ẋ⁺ by construction of the next chart, so they are not imposed.  Λ is
        admissible for each contact, the landing points arrive from above (and no faster
        than :meth:`Constraints.landing_bound`) and the points that leave move up."""
        m, c = self.m, self.gait.constraints
        ym, vm = ca.SX.sym("ym", ca_.ny), ca.SX.sym("vm", ca_.ny)
        yp, vp = ca.SX.sym("yp", cb.ny), ca.SX.sym("vp", cb.ny)
        Xm, dXm, _ = ca_.state_map(ym, vm, ca.DM.zeros(ca_.ny), self.prm, *self.theta)
        _, dXp, _ = cb.state_map(yp, vp, ca.DM.zeros(cb.ny), self.prm, *self.theta)
        relabel = self.P if imp.closing else np.eye(self.model.nq)
        dXp, Xp = relabel @ dXp, relabel @ Xm  # post-impact velocity in the pre-impact labels
        after = imp.after
        lam = ca.SX.sym("lam", sum(after.force_sizes))
        args = [ym, vm, yp, vp, lam, self.prm, *self.theta]
        momentum, cons = m.D(Xm) @ (dXp - dXm), []
        for side, impulse in zip(SIDES, after.split_forces(lam)):
            if impulse.numel():
                momentum -= m.contact_jacobian(side, after.mode(side))(Xm).T @ impulse
                cons += self._wrench_constraints(f"impulse_{side}", impulse, args)
        if imp.leaving and c.liftoff_up:
            rates = self._vertical_rates(tuple(f"{n}_{other(imp.side)}" for n in imp.leaving))
            cons.append(Constraint("liftoff_up", ca.Function("liftoff", args, [rates(Xm, self.prm, *self.theta) @ dXp]), 0.0))
        if c.landing_down:
            rates = self._vertical_rates(tuple(f"{n}_{imp.side}" for n in imp.landing))
            cons.append(Constraint("landing_down", ca.Function("landing", args, [rates(Xm, self.prm, *self.theta) @ dXm]),
                                   -np.inf, c.landing_rate_bound))
        speed = c.landing_bound(from_flight)
        if speed is not None:
            cons.append(self._landing_speed(imp, Xm, dXm, args, speed))
        eqs = [self._touchdown(imp, Xm), yp - Xp[list(cb.coords)], momentum]
        return Transition(name, ca.Function(function_name(name), args, [ca.vertcat(*eqs)]), lam.numel(), tuple(cons),
                          self.static_names)
