"""Turn a :class:`~gaits.definitions.Gait` and a biped model into ``ocp`` phases.

Coordinates in which the contacts hold by construction
------------------------------------------------------
Each contact set has its own chart, independent coordinates y whose configuration
X(y) satisfies the contacts exactly, so that they hold in position, velocity and
acceleration at every point of every transcription, midpoints included:
Ẋ = J(y)·ẏ and Ẍ = J(y)·ÿ + J̇(y, ẏ)·ẏ with J = ∂X/∂y.

* single support, y = (q1 … q6): the left foot is flat at the origin, its ankle at
  a_L = (0, hp) and q0 = 0, and the hip is a_L minus the stance leg,
  X(y) = [0, y, a_L − r(y)];
* double support, y = (q1, q4, q6), the shins and the trunk: the right (rear) foot is
  flat too, q5 = 0, its ankle at a_R = (−d, hp), and the thighs q2, q3 close the chain
  (:func:`models.kinematics.closed_chain_thighs`);
* single support on the left heel or toe, y = (q0 … q6): the foot turns about that point,
  fixed where it is when the foot is flat at the origin (heel (−lp, 0), toe (Lp − lp, 0)),
  X(y) = [y, c − r_c(y)].

Both phases are then unconstrained in y: no closure constraint is imposed anywhere,
so none is imposed twice.  The dynamics residual at every collocation point is the
model's implicit equation

    D(X)·Ẍ + H(X, Ẋ) + Q(X) − B(X)·Γ − Ac_Lᵀ·F_L − [Ac_Rᵀ·F_R] = 0.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from gaits.definitions import COSTS, Gait, GaitError, PhaseSpec, TransitionSpec
from models import BipedModel
from models.kinematics import (REACH, closed_chain_thighs, joint_angles, knee_gap, leg_offset,
                               relabel_matrix)
from ocp.phase import Constraint, Phase, Transition
from ocp.problem import Guess, PhaseGuess

NY, NU = 6, 6  # single-support coordinates y = (q1 … q6), motor torques
SINGLE = (1, 2, 3, 4, 5, 6)  # indices in X of the single-support coordinates (q1 … q6)
DOUBLE = (1, 4, 6)  # indices in X of the double-support ones: the shins q1, q4, the trunk q6
POINT = (0, 1, 2, 3, 4, 5, 6)  # indices in X on a heel or toe: the foot angle q0 too


def coordinates(spec: PhaseSpec) -> tuple[int, ...]:
    """Indices in X of a phase's coordinates y (see :class:`Chart`)."""
    if spec.contact_L != "flat":
        return POINT
    return DOUBLE if spec.contact_R == "flat" else SINGLE


def force_sizes(spec: PhaseSpec) -> tuple[int, int]:
    """Sizes of the left and right contact forces: 3 for a flat foot (Fx, Fz, M), 2 for a
    heel or toe (Fx, Fz), 0 for a foot in the air."""
    size = {"none": 0, "flat": 3, "heel": 2, "toe": 2}
    return size[spec.contact_L], size[spec.contact_R]
N_PARAMS = 8  # p = (v [m/s], d [m], w1 … w6 joint weights of the cost)


def family(cost: str) -> str:
    """Criteria that share one NLP: the quadratic torque ones, or the energy one."""
    return "energy" if cost == "energy" else "quadratic"


ENERGY_REGULARIZATION = 1e-3  # [1/(N·m)·s], weight of Σ Γi² that makes the energy optimum unique


@dataclass(frozen=True)
class StepTask:
    """What is asked of one step: speed v [m/s], step length d [m], cost, mesh."""

    speed: float
    step: float
    cost: str = "torque"
    intervals: int = 40

    @property
    def period(self) -> float:
        return self.step / self.speed


@dataclass(frozen=True, eq=False)
class Chart:
    """Independent coordinates of one contact set.

    coords : indices in X = [q0 … q6, xH, zH] of the coordinates y (so ẏ and ÿ are the
        same components of Ẋ and Ẍ)
    y, v, a : the SX symbols of y, ẏ, ÿ
    X, dX, ddX : X(y), Ẋ and Ẍ as SX expressions of (y, v, a) and the NLP parameters p
    state_map : Function (y, v, a, p) → (X, dX, ddX)
    """

    name: str
    coords: tuple[int, ...]
    y: ca.SX
    v: ca.SX
    a: ca.SX
    X: ca.SX
    dX: ca.SX
    ddX: ca.SX
    state_map: ca.Function

    @property
    def ny(self) -> int:
        return len(self.coords)


def _chart(name: str, coords: tuple[int, ...], configuration, prm: ca.SX) -> Chart:
    """A chart from ``configuration(y) → X``, differentiated for Ẋ and Ẍ."""
    n = len(coords)
    y, v, a = ca.SX.sym("y", n), ca.SX.sym("v", n), ca.SX.sym("a", n)
    X = configuration(y)
    J = ca.jacobian(X, y)
    dX = J @ v
    ddX = J @ a + ca.jtimes(dX, y, v)
    fn = ca.Function(f"state_map_{name}", [y, v, a, prm], [X, dX, ddX], ["y", "v", "a", "p"],
                     ["X", "dX", "ddX"])
    return Chart(name, coords, y, v, a, X, dX, ddX, fn)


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
    """

    def __init__(self, model: BipedModel, gait: Gait, cost: str = "torque") -> None:
        if model.parameter_symbols.numel():
            raise GaitError("params: symbolic parameters are not supported by the gait builder yet")
        self.model, self.gait, self.cost, p = model, gait, cost, model.params
        if cost not in COSTS:
            raise GaitError(f"cost: must be one of {', '.join(COSTS)}, got {cost!r}")
        self.prm = ca.SX.sym("p", N_PARAMS)
        self.speed, self.step, self.weights = self.prm[0], self.prm[1], self.prm[2:8]
        self.period = ca.Function("period", [self.prm], [self.step / self.speed])
        self.weight = float(p.total_mass) * p.g
        a_L = ca.vertcat(0, p.hp)

        def single(y):
            hip = a_L - model.contact_point("L", "flat")(ca.vertcat(0, y, 0, 0))
            return ca.vertcat(0, y, hip)

        def double(y):
            q1, q4, q6 = y[0], y[1], y[2]
            a_R = ca.vertcat(-self.step, p.hp)
            q2, q3 = closed_chain_thighs(p, model.knee, a_L, a_R, q1, q4)
            return ca.vertcat(0, q1, q2, q3, q4, 0, q6, a_L - leg_offset(p, model.knee, q2, q1))

        def on_point(mode):
            c = {"heel": ca.vertcat(-p.lp, 0), "toe": ca.vertcat(p.Lp - p.lp, 0)}[mode]
            return lambda y: ca.vertcat(y, c - model.contact_point("L", mode)(ca.vertcat(y, 0, 0)))

        self.single = _chart("single", SINGLE, single, self.prm)
        self.double = _chart("double", DOUBLE, double, self.prm)
        self.point = {mode: _chart(mode, POINT, on_point(mode), self.prm) for mode in ("heel", "toe")}
        self.P = np.array(relabel_matrix())
        # controls: the motor torques Γ, and for the energy criterion the positive and
        # negative parts of each motor's power, P⁺, P⁻ ≥ 0 with Γi·φ̇i = P⁺i − P⁻i
        self.nu = NU if family(cost) == "quadratic" else 3 * NU
        self.u = ca.SX.sym("u", self.nu)
        self.torque = self.u[:NU]

    # -------------------------------------------------------------- pieces
    def chart(self, spec: PhaseSpec) -> Chart:
        """The coordinates of a phase: on a heel or toe, in double support, or on a flat foot."""
        if spec.contact_L != "flat":
            return self.point[spec.contact_L]
        return self.double if coordinates(spec) == DOUBLE else self.single

    def coordinate_maps(self, step: float) -> dict[str, tuple[tuple[int, ...], ca.Function]]:
        """Per phase name: (indices in X of its coordinates y, (y, ẏ, ÿ) → (X, Ẋ, Ẍ)) at step
        length ``step`` [m] (the configuration does not depend on the speed)."""
        p = np.concatenate([[1.0, step], np.ones(NU)])
        out = {}
        for spec in self.gait.phases:
            ch = self.chart(spec)
            fn = ca.Function(f"state_map_{spec.name}", [ch.y, ch.v, ch.a],
                             ch.state_map(ch.y, ch.v, ch.a, p), ["y", "v", "a"], ["X", "dX", "ddX"])
            out[spec.name] = (ch.coords, fn)
        return out

    def fit_controls(self, guess: Guess, task: StepTask) -> Guess:
        """The guess with controls of this NLP's width: torques only (cut), or torques and
        the power split of the energy criterion, P± = max(±Γi·φ̇i, 0) (computed)."""
        p, phases = self.nlp_parameters(task), []
        for spec, pg in zip(self.gait.phases, guess.phases):
            u = pg.values["u"]
            if u.shape[1] != self.nu:
                G = u[:, :NU]
                if self.nu > NU:
                    state_map, power = self.chart(spec).state_map, np.empty_like(G)
                    for k in range(len(pg.s)):
                        X, dX, _ = state_map(pg.values["y"][k], pg.values["v"][k], pg.values["a"][k], p)
                        power[k] = G[k] * np.array(self.model.B(X).T @ dX).ravel()
                    G = np.hstack([G, np.maximum(power, 0), np.maximum(-power, 0)])
                pg = PhaseGuess(pg.s, dict(pg.values, u=G), pg.duration)
            phases.append(pg)
        return Guess(phases, guess.lambdas, guess.label)

    def nlp_parameters(self, task: StepTask) -> np.ndarray:
        """p = (v, d, w1 … w6) of a task."""
        return np.concatenate([[task.speed, task.step], self.cost_weights(task.cost)])

    def _wrench_constraints(self, name: str, F: ca.SX, args: list) -> list[Constraint]:
        """Unilateral, friction and CoP constraints on a flat-foot wrench F = (Fx, Fz, M);
        unilateral and friction only on a heel or toe force F = (Fx, Fz)."""
        c, p = self.gait.constraints, self.model.params
        Fx, Fz = F[0], F[1]
        out = []
        if c.unilateral:
            out.append(Constraint(f"{name}_normal", ca.Function(f"{name}_normal", args, [Fz]), 0.0))
        if c.friction:
            out.append(Constraint(f"{name}_friction", ca.Function(
                f"{name}_friction", args, [ca.vertcat(c.mu * Fz - Fx, c.mu * Fz + Fx)]), 0.0))
        if c.cop and F.numel() == 3:
            moment = F[2] - p.hp * Fx  # = ξ·Fz
            out.append(Constraint(f"{name}_cop", ca.Function(
                f"{name}_cop", args, [ca.vertcat(moment + p.lp * Fz, (p.Lp - p.lp) * Fz - moment)]), 0.0))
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
        if cost == "joint-torque" and self.model.knee == "RK":
            p = self.model.params
            w[[1, 4]] = (p.r1 / (p.r1 + p.r2)) ** 2
        return w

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
        if family(self.cost) == "quadratic":
            terms = w * u**2 / d
        else:
            pos, neg = self.u[NU:2 * NU], self.u[2 * NU:]
            terms = w * (pos + neg + ENERGY_REGULARIZATION * u**2) / (self.weight * d)
        return ca.sum1(terms), terms

    def _vertical_rates(self, points: tuple[str, ...]) -> ca.Function:
        """X → the rows ∂z/∂X of the named points, so that rows·Ẋ are their vertical
        velocities [m/s]."""
        Xs = ca.SX.sym("Xs", 9)
        rows = [ca.jacobian(self.model.point(n)(Xs)[1], Xs) for n in points]
        return ca.Function("vertical_rates", [Xs], [ca.vertcat(*rows)])

    def _swing_clearance(self, spec: PhaseSpec, args: list, heights: ca.SX) -> Constraint:
        """heights − h_min(σ) ≥ 0 (:meth:`Constraints.required_clearance`), a timed constraint: σ is the point's fraction of
        the swing, (Σ τ_j of the swing's earlier phases + s·τ_k) / Σ τ_j of its phases."""
        k = self.gait.phases.index(spec)
        swing = self.gait.swing_phases(k, "R")
        s, tau = ca.SX.sym("s"), ca.SX.sym("tau", len(self.gait.phases))
        before = sum((tau[j] for j in swing if j < k), ca.SX(0))
        sigma = (before + s * tau[k]) / sum((tau[j] for j in swing), ca.SX(0))
        need = self.gait.constraints.required_clearance(sigma)
        fn = ca.Function("swing_clearance", args + [s, tau], [heights - need])
        return Constraint("swing_clearance", fn, 0.0, timed=True)

    # -------------------------------------------------------------- phases
    def phase(self, spec: PhaseSpec, intervals: int,
              widths: tuple[float, ...] | None = None) -> tuple[Phase, ca.Function]:
        """The ocp Phase of ``spec`` and its per-joint cost-terms Function.

        The mesh is graded by the spec's ``start_grading`` and ``end_grading``, unless
        ``widths`` gives the ``intervals`` relative widths explicitly (any positive scale,
        as a refined mesh does).
        """
        m, c, p = self.model, self.gait.constraints, self.model.params
        ch = self.chart(spec)
        X, dX, ddX, u = ch.X, ch.dX, ch.ddX, self.torque
        double = spec.contact_R == "flat"
        nL, nR = force_sizes(spec)
        f = ca.SX.sym("f", nL + nR)
        args = [ch.y, ch.v, ch.a, self.u, f, self.prm]
        res = m.D(X) @ ddX + m.H(X, dX) + m.Q(X) - m.B(X) @ u \
            - m.contact_jacobian("L", spec.contact_L)(X).T @ f[:nL]
        cons = self._wrench_constraints("F_L", f[:nL], args)
        if spec.contact_L != "flat" and c.ground:  # the rest of the stance sole stays up
            other = m.point("toe_L" if spec.contact_L == "heel" else "heel_L")(X)[1]
            cons.append(Constraint("stance_sole", ca.Function("stance_sole", args, [other]), 0.0))
        if double:  # the closure holds by construction (chart); only the rear foot's wrench
            res -= m.contact_jacobian("R", "flat")(X).T @ f[nL:]
            cons += self._wrench_constraints("F_R", f[nL:], args)
            gap = knee_gap(p, ca.vertcat(0, p.hp), ca.vertcat(-self.step, p.hp), X[1], X[4])
            cons.append(Constraint("reach", ca.Function("reach", args, [ca.sumsqr(gap)]),
                                   -np.inf, (REACH * 2 * p.l2) ** 2))
        else:
            heel_z, toe_z = m.point("heel_R")(X)[1], m.point("toe_R")(X)[1]
            feet = ca.Function("swing_sole", args, [ca.vertcat(heel_z, toe_z)])
            if c.ground:
                cons.append(Constraint("swing_ground", feet, 0.0))
            if c.clearance is not None:  # h ≥ h_min(σ) over the whole swing
                cons.append(self._swing_clearance(spec, args, ca.vertcat(heel_z, toe_z)))
        theta = joint_angles(X)
        if c.knee_limit:
            cons.append(Constraint("knee_limit", ca.Function("knee", args, [theta[[1, 4]]]), 0.0))
        if c.ankle_range is not None:
            cons.append(Constraint("ankle_range", ca.Function("ankles", args, [theta[[0, 5]]]),
                                   -c.ankle_range, c.ankle_range))
        if c.joint_range is not None:
            cons.append(Constraint("joint_range", ca.Function("range", args, [theta]),
                                   -c.joint_range, c.joint_range))
        L, terms = self.running_cost(ch)
        dyn = ca.Function(f"dyn_{spec.name}", args, [res])
        cost = ca.Function(f"L_{spec.name}", args, [L])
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
        phase = Phase(spec.name, ch.ny, self.nu, nL + nR, dyn, cost, intervals, duration, tuple(cons),
                      bounds, mesh)
        return phase, ca.Function(f"terms_{spec.name}", args, [terms])

    # --------------------------------------------------------- transitions
    def transition(self, spec: TransitionSpec, name: str, before: PhaseSpec,
                   after: PhaseSpec) -> Transition:
        """The transition from phase ``before`` to phase ``after``.

        continuous:  y⁺ = X(y⁻)[coords⁺], ẏ⁺ = Ẋ(y⁻, ẏ⁻)[coords⁺] (identity within a chart).
        impact of the right foot landing flat at (d, hp), then the legs relabeled (P):
            touchdown(X⁻) = 0,   y⁺ = (P·X⁻)[coords⁺],
            D(X⁻)·(P·Ẋ⁺(y⁺, ẏ⁺) − Ẋ⁻) = Ac_Rᵀ·Λ_R [+ Ac_Lᵀ·Λ_L if the rear foot stays];
        the post-impact velocity of the feet on the ground is zero by construction of the
        next phase's chart, so it is not imposed.
        """
        m, c, p, d = self.model, self.gait.constraints, self.model.params, self.step
        ca_, cb = self.chart(before), self.chart(after)
        ym, vm = ca.SX.sym("ym", ca_.ny), ca.SX.sym("vm", ca_.ny)
        yp, vp = ca.SX.sym("yp", cb.ny), ca.SX.sym("vp", cb.ny)
        Xm, dXm, _ = ca_.state_map(ym, vm, ca.DM.zeros(ca_.ny), self.prm)
        if spec.kind == "continuous":
            lifting = {(self.double, self.single), (self.single, self.point["heel"]),
                       (self.single, self.point["toe"])}
            if ca_ is not cb and (ca_, cb) not in lifting:
                raise GaitError(f"{name}: from {before.name!r} to {after.name!r} a foot or part of it "
                                "touches down, which needs an impact transition")
            if ca_ is cb:
                return Transition.continuous(name, cb.ny, N_PARAMS)
            idx = list(cb.coords)
            res = ca.vertcat(yp - Xm[idx], vp - dXm[idx])
            return Transition(name, ca.Function(name, [ym, vm, yp, vp, ca.SX.sym("lam", 0), self.prm], [res]))
        stays = spec.other is not None
        if spec.landing != "flat" or spec.other not in (None, "flat"):
            raise GaitError(f"{name}: only flat-foot landings with the rear foot leaving or staying "
                            "flat are supported")
        if stays != (cb is self.double):
            raise GaitError(f"{name}: the rear foot {'stays' if stays else 'leaves'} at the impact, "
                            f"but the next phase has contact_R={after.contact_R!r}")
        if stays and ca_ is not self.single:
            raise GaitError(f"{name}: the rear foot can stay on the ground through the impact only "
                            f"from a flat stance, not contact_L={before.contact_L!r}")
        lam = ca.SX.sym("lam", 6 if stays else 3)
        _, dXp_rel, _ = cb.state_map(yp, vp, ca.DM.zeros(cb.ny), self.prm)
        dXp = self.P @ dXp_rel  # post-impact velocity in the pre-impact labels
        relabeled = self.P @ Xm
        touchdown = ca.vertcat(m.contact_point("R", "flat")(Xm) - ca.vertcat(d, p.hp), Xm[5])
        momentum = m.D(Xm) @ (dXp - dXm) - m.contact_jacobian("R", "flat")(Xm).T @ lam[:3]
        if stays:
            momentum -= m.contact_jacobian("L", "flat")(Xm).T @ lam[3:]
        eqs = [touchdown, yp - relabeled[list(cb.coords)], momentum]
        args = [ym, vm, yp, vp, lam, self.prm]
        cons = self._wrench_constraints("impulse_R", lam[:3], args)
        if stays:
            cons += self._wrench_constraints("impulse_L", lam[3:], args)
        elif c.liftoff_up:  # heel and toe of the rear foot leave upwards
            rates = self._vertical_rates(("heel_L", "toe_L"))
            cons.append(Constraint("liftoff_up", ca.Function("liftoff", args, [rates(Xm) @ dXp]), 0.0))
        if c.landing_down:  # the landing foot's heel and toe arrive from above
            rates = self._vertical_rates(("heel_R", "toe_R"))
            cons.append(Constraint("landing_down", ca.Function("landing", args, [rates(Xm) @ dXm]),
                                   -np.inf, 0.0))
        return Transition(name, ca.Function(name, args, [ca.vertcat(*eqs)]), lam.numel(), tuple(cons))
