"""Turn a :class:`~gaits.definitions.Gait` and a biped model into ``ocp`` phases.

Coordinates rooted at the stance contact
----------------------------------------
The left foot is flat at the origin, so its ankle is at a_L = (0, hp) and q0 = 0.  With
y = (q1 … q6) the configuration is

    X(y) = [0, y, a_L − r(y)],   r(y) = ankle_L(X) − hip,

so the stance contact holds exactly, in position, velocity and acceleration, at every
point of every transcription:  Ẋ = J(y)·ẏ and Ẍ = J(y)·ÿ + J̇(y, ẏ)·ẏ with J = ∂X/∂y.
A single-support phase is then unconstrained in y.  In double support the right foot's
closure c(y) = (ankle_R − a_R, q5) is imposed in position and velocity, c = 0 and
ċ = J_c·ẏ = 0, at every mesh node after the first, and in acceleration,
c̈ = J_c·ÿ + J̇_c·ẏ = 0, at the first; the impact that starts the phase already fixes the
first node's position and velocity, so nothing is imposed twice.

The dynamics residual at every collocation point is the model's implicit equation

    D(X)·Ẍ + H(X, Ẋ) + Q(X) − B(X)·Γ − Ac_Lᵀ·F_L − [Ac_Rᵀ·F_R] = 0.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from gaits.definitions import COSTS, Gait, GaitError, PhaseSpec, TransitionSpec
from models import BipedModel
from models.kinematics import joint_angles, relabel_matrix
from ocp.phase import Constraint, Phase, Transition

NY, NU = 6, 6
N_PARAMS = 8  # p = (v [m/s], d [m], w1 … w6 joint weights of the cost)


def family(cost: str) -> str:
    """Criteria that share one NLP: the quadratic torque ones, or the energy one."""
    return "energy" if cost == "energy" else "quadratic"


ENERGY_SMOOTHING = 1.0  # [W], smoothing ε of |power| in the energy criterion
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
        y, v, a = ca.SX.sym("y", NY), ca.SX.sym("v", NY), ca.SX.sym("a", NY)
        self.y, self.v, self.a = y, v, a
        X0 = ca.vertcat(0, y, 0, 0)
        hip = ca.vertcat(0, p.hp) - model.contact_point("L", "flat")(X0)
        X = ca.vertcat(0, y, hip)
        J = ca.jacobian(X, y)
        dX = J @ v
        ddX = J @ a + ca.jtimes(dX, y, v)
        self.X, self.dX, self.ddX = X, dX, ddX
        self.state_map = ca.Function("state_map", [y, v, a], [X, dX, ddX], ["y", "v", "a"],
                                     ["X", "dX", "ddX"])
        self.P = np.array(relabel_matrix())
        self.u = ca.SX.sym("u", NU)

    # -------------------------------------------------------------- pieces
    def _contact(self, side: str) -> tuple[ca.SX, ca.SX]:
        """(Ac, closure coordinates c) of a flat foot at the current X."""
        Ac = self.model.contact_jacobian(side, "flat")(self.X)
        c = ca.vertcat(self.model.contact_point(side, "flat")(self.X), self.X[0 if side == "L" else 5])
        return Ac, c

    def _wrench_constraints(self, name: str, F: ca.SX, args: list) -> list[Constraint]:
        """Unilateral, friction and CoP constraints on a flat-foot wrench F = (Fx, Fz, M)."""
        c, p = self.gait.constraints, self.model.params
        Fx, Fz, M = F[0], F[1], F[2]
        out = []
        if c.unilateral:
            out.append(Constraint(f"{name}_normal", ca.Function(f"{name}_normal", args, [Fz]), 0.0))
        if c.friction:
            out.append(Constraint(f"{name}_friction", ca.Function(
                f"{name}_friction", args, [ca.vertcat(c.mu * Fz - Fx, c.mu * Fz + Fx)]), 0.0))
        if c.cop:
            moment = M - p.hp * Fx  # = ξ·Fz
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

    def running_cost(self) -> tuple[ca.SX, ca.SX]:
        """(L, per-joint terms) of the criterion, with joint weights w from the parameters.

        torque, joint-torque:  L = (1/d)·Σ wi·Γi²      [N²·m², per metre of step]
        energy:  L = 1/(M·g·d)·Σ wi·(√((Γi·φ̇i)² + ε²) − ε + ρ·Γi²),  φ̇ = Bᵀ·Ẋ the motor
                 rates: the smoothed absolute mechanical power per unit weight and distance
                 [-], with a small torque regularization ρ (without it the optimum is not
                 unique where a joint does not move, and Ipopt wanders)
        """
        d, u, w = self.step, self.u, self.weights
        if family(self.cost) == "quadratic":
            terms = w * u**2 / d
        else:
            power = u * (self.model.B(self.X).T @ self.dX)
            eps = ENERGY_SMOOTHING
            terms = w * (ca.sqrt(power**2 + eps**2) - eps + ENERGY_REGULARIZATION * u**2) / (self.weight * d)
        return ca.sum1(terms), terms

    # -------------------------------------------------------------- phases
    def phase(self, spec: PhaseSpec, intervals: int) -> tuple[Phase, ca.Function]:
        """The ocp Phase of ``spec`` and its per-joint cost-terms Function."""
        m, c, p = self.model, self.gait.constraints, self.model.params
        X, dX, ddX, u = self.X, self.dX, self.ddX, self.u
        double = spec.contact_R == "flat"
        nf = 6 if double else 3
        f = ca.SX.sym("f", nf)
        args = [self.y, self.v, self.a, u, f, self.prm]
        AcL, _ = self._contact("L")
        res = m.D(X) @ ddX + m.H(X, dX) + m.Q(X) - m.B(X) @ u - AcL.T @ f[:3]
        cons = self._wrench_constraints("F_L", f[:3], args)
        if double:
            AcR, cR = self._contact("R")
            res -= AcR.T @ f[3:]
            dcR = ca.jtimes(cR, self.y, self.v)
            ddcR = ca.jtimes(cR, self.y, self.a) + ca.jtimes(dcR, self.y, self.v)
            closure = ca.vertcat(cR - ca.vertcat(-self.step, p.hp, 0.0), dcR)
            cons.append(Constraint("closure_R", ca.Function("closure_R", args, [closure]),
                                   0.0, 0.0, where="after_start"))
            cons.append(Constraint("closure_R_acc", ca.Function("closure_R_acc", args, [ddcR]),
                                   0.0, 0.0, where="start"))
            cons += self._wrench_constraints("F_R", f[3:], args)
        else:
            heel_z, toe_z = m.point("heel_R")(X)[1], m.point("toe_R")(X)[1]
            feet = ca.Function("swing_sole", args, [ca.vertcat(heel_z, toe_z)])
            if c.ground:
                cons.append(Constraint("swing_ground", feet, 0.0))
            if c.clearance is not None:
                cons.append(Constraint("swing_clearance", feet, c.clearance, where="middle"))
        theta = joint_angles(X)
        if c.knee_limit:
            cons.append(Constraint("knee_limit", ca.Function("knee", args, [theta[[1, 4]]]), 0.0))
        if c.ankle_range is not None:
            cons.append(Constraint("ankle_range", ca.Function("ankles", args, [theta[[0, 5]]]),
                                   -c.ankle_range, c.ankle_range))
        if c.joint_range is not None:
            cons.append(Constraint("joint_range", ca.Function("range", args, [theta]),
                                   -c.joint_range, c.joint_range))
        L, terms = self.running_cost()
        dyn = ca.Function(f"dyn_{spec.name}", args, [res])
        cost = ca.Function(f"L_{spec.name}", args, [L])
        duration = spec.time_share if spec.duration is None else spec.duration
        bounds = {}
        if c.torque_bound is not None:
            bounds["u"] = (-c.torque_bound, c.torque_bound)
        fine = max(1, intervals // 4)
        mesh = (1.0,) * (intervals - fine) + (spec.end_grading,) * fine
        phase = Phase(spec.name, NY, NU, nf, dyn, cost, intervals, duration, tuple(cons), bounds, mesh)
        return phase, ca.Function(f"terms_{spec.name}", args, [terms])

    # --------------------------------------------------------- transitions
    def transition(self, spec: TransitionSpec, name: str) -> Transition:
        if spec.kind == "continuous":
            return Transition.continuous(name, NY, N_PARAMS)
        m, c, p, d = self.model, self.gait.constraints, self.model.params, self.step
        ym, vm, yp, vp = (ca.SX.sym(s, NY) for s in ("ym", "vm", "yp", "vp"))
        stays = spec.other is not None
        lam = ca.SX.sym("lam", 6 if stays else 3)
        Xm, dXm, _ = self.state_map(ym, vm, ca.DM.zeros(NY))
        _, dXp_rel, _ = self.state_map(yp, vp, ca.DM.zeros(NY))
        dXp = self.P @ dXp_rel  # post-impact velocity in the pre-impact labels
        relabeled = self.P @ Xm
        touchdown = ca.vertcat(m.contact_point("R", "flat")(Xm) - ca.vertcat(d, p.hp), Xm[5])
        AcR, AcL = m.contact_jacobian("R", "flat")(Xm), m.contact_jacobian("L", "flat")(Xm)
        momentum = m.D(Xm) @ (dXp - dXm) - AcR.T @ lam[:3]
        eqs = [touchdown, yp - relabeled[1:7], momentum]
        if stays:
            eqs[-1] = momentum - AcL.T @ lam[3:]
            eqs.append(AcL @ dXp)
        args = [ym, vm, yp, vp, lam, self.prm]
        cons = self._wrench_constraints("impulse_R", lam[:3], args)
        if stays:
            cons += self._wrench_constraints("impulse_L", lam[3:], args)
        elif c.liftoff_up:
            Xs = ca.SX.sym("Xs", 9)
            Jh = ca.Function("Jh", [Xs], [ca.vertcat(ca.jacobian(m.point("heel_L")(Xs)[1], Xs),
                                                   ca.jacobian(m.point("toe_L")(Xs)[1], Xs))])
            cons.append(Constraint("liftoff_up", ca.Function("liftoff", args, [Jh(Xm) @ dXp]), 0.0))
        return Transition(name, ca.Function(name, args, [ca.vertcat(*eqs)]), lam.numel(), tuple(cons))
