"""Independent checks of a solved gait: re-simulation, off-point residuals, margins.

A gait is only worth publishing if it holds between the collocation points and under a
real integrator.  Every check here uses the model's forward constrained dynamics
(:meth:`models.BipedModel.forward_dynamics`, the KKT system below), never the
transcription's own equations:

    [ D    −Acᵀ ] [ Ẍ ]   [ B·Γ − H − Q ]
    [ Ac    0   ] [ F ] = [ −Ȧc·Ẋ       ]

1. local re-simulation: each interval from its own collocated start state, with the
   torques interpolated as the transcription assumes, by CVODES; error at its end;
2. open-loop drift of a whole phase (information only: walking is unstable);
3. closed-loop re-simulation of the whole step, phase after phase, with feedforward
   torques plus joint PD feedback on the collocated reference, then through the model's
   impact map (the post-impact velocity error is reported);
4. the dynamics residual between the collocation points, on the transcription's
   interpolant;
5. contact drift, every impact recomputed by the model's impact map, and the margin of
   every constraint the gait imposes, from the model's own points (:mod:`gaits.margins`),
   at the rows and, for the geometric ones, between them on the interpolant.
"""
from __future__ import annotations

import weakref
from dataclasses import dataclass, field
from typing import Protocol

import casadi as ca
import numpy as np

from gaits.builder import GaitBuilder, StepTask
from gaits.contacts import FOOT, FOOTPRINT
from gaits.definitions import Gait
from gaits.flight import FLIGHT_THRESHOLDS, flight_figures
from gaits.landing import landing_checks
from gaits.margins import impact_checks, point_margins, row_margins
from gaits.trajectory import Trajectory, distinct_instants  # the rows type, here since before gaits/trajectory.py
from models import BipedModel
from models.kinematics import joint_angles
from ocp.assembly import compiled_function
from ocp.transcription import lagrange_basis, lagrange_weights, make_transcription

#: Documented default thresholds of ``biped verify``: re-simulation errors [rad or m],
#: contact drift [m, m/s], the impact's post-impact velocity against the model's impact
#: map [m/s, rad/s], and the least margin of every constraint, at the collocation points
#: (``margin``, in each constraint's unit) and on the interpolant between them
#: (``between_margin``: the constraints are imposed at the points only, and between them
#: the interpolant may cross a bound by its interpolation error, measured at most 5e-4 on
#: the default gaits; beyond 1 mm or 1 mrad the mesh does not resolve the constraint).
THRESHOLDS = {"local_error": 1e-4, "closed_loop_error": 1e-2, "contact_drift": 1e-6,
              "impact_velocity_error": 1e-6, "margin": -1e-6, "between_margin": -1e-3}
#: Layout of a simulated state x = (X, Ẋ) and of the closed loop's reference (X, Ẋ, Γ).
NQ, NU = BipedModel.nq, BipedModel.nu
POSITION, VELOCITY, TORQUE = slice(0, NQ), slice(NQ, 2 * NQ), slice(2 * NQ, 2 * NQ + NU)
PD_GAINS = (2000.0, 100.0)  # Kp [N·m/rad], Kd [N·m·s/rad] of the closed-loop check
#: CVODES in Adams mode with functional iteration: the re-simulated dynamics are not stiff,
#: and no Jacobian of the KKT solve is ever formed (measured: same figures to 4 digits as
#: BDF/Newton on the default gaits, in 0.55 s instead of 1.4 s).
NONSTIFF = {"linear_multistep_method": "adams", "nonlinear_solver_iteration": "functional"}
#: CVODES' relative and absolute tolerance of the interval re-simulations: six orders below
#: the ``local_error`` threshold (1e-4) and two below the smallest local errors a study
#: measures (1e-8).  Against 1e-11 (before): every local error of the built-in gaits within
#: 3e-10, the verdicts the same, the interval checks about 10 % faster (docs/performance.md).
INTERVAL_TOL = 1e-10
#: ... of the closed-loop re-simulation: five orders below the ``closed_loop_error`` threshold
#: (1e-2).  Against 1e-9 (before): the figure within 4e-5 of itself on every built-in gait,
#: 6 278 CVODES steps instead of 8 989 on the default CK gait (the PD's stiffness, not the
#: tolerance, bounds the step below that: 4 823 at 1e-6).
CLOSED_LOOP_TOL = 1e-7


class Solved(Protocol):
    """What the verification reads of a solved gait (a :class:`gaits.solve.GaitSolution`):
    verification sits below the solver and does not import it."""

    model: BipedModel
    gait: Gait
    method: str
    task: StepTask
    builder: GaitBuilder

    @property
    def trajectory(self) -> Trajectory: ...


@dataclass
class Report:
    """The verdict of :func:`verify`: figures, failures, and where on the mesh it fails.

    ``local_errors`` holds per phase (in the rows' order) the local re-simulation error of
    each mesh interval [rad or m], and ``between_margins`` the least geometric margin on
    the interpolant inside each interval [m or rad]; mesh refinement splits the intervals
    where either misses its threshold.
    """

    figures: dict = field(default_factory=dict)
    passed: bool = True
    failures: list = field(default_factory=list)
    #: the names of the failed checks (a figure's name, or ``"re-simulation"``), as data
    failed: list = field(default_factory=list)
    local_errors: list = field(default_factory=list)
    between_margins: list = field(default_factory=list)

    def check(self, name: str, value: float, limit: float, below: bool = True) -> None:
        self.figures[name] = float(value)
        ok = value <= limit if below else value >= limit
        if not ok:
            self.passed = False
            self.failed.append(name)
            self.failures.append(f"{name} = {value:.3g} ({'>' if below else '<'} {limit:g})")


class Verifier:
    """Forward dynamics and simulators of one model, for contact sets ((side, mode), …)."""

    def __init__(self, model: BipedModel) -> None:
        self.model = model
        self._odes: dict = {}
        self._forward: dict = {}

    def accelerations(self, contacts: tuple[tuple[str, str], ...]) -> ca.Function:
        """(X, dX, Γ) → (Ẍ, F): the model's constrained forward dynamics with the given
        contacts (:meth:`models.BipedModel.forward_dynamics`), its KKT system compiled to C
        once per machine (:func:`ocp.assembly.compiled_function`): the CVODES runs of a
        verification spend most of their time in it."""
        contacts = tuple(contacts)
        if contacts not in self._forward:
            kkt = self.model.kkt_system(contacts)
            fast = compiled_function(kkt)  # kkt itself until its library exists
            self._forward[contacts] = (self.model.forward_dynamics(contacts) if fast is kkt else
                                       self.model.solved_kkt(fast, f"forward_{kkt.name()}"))
        return self._forward[contacts]

    def interval_simulator(self, contacts: tuple[tuple[str, str], ...],
                           taus: tuple[float, ...]) -> ca.Function:
        """Integrator over one interval in normalized time s ∈ [0, 1]; the torque is the
        Lagrange polynomial through the values at ``taus``; parameters (Γ at taus, h)."""
        key = ("interval", contacts, taus)
        if key not in self._odes:
            fwd = self.accelerations(contacts)
            x, s = ca.MX.sym("x", 2 * NQ), ca.MX.sym("s")
            U, h = ca.MX.sym("U", NU, len(taus)), ca.MX.sym("h")
            G = sum(U[:, j] * lagrange_basis(taus, j, s) for j in range(len(taus)))
            ddX, _ = fwd(x[POSITION], x[VELOCITY], G)
            dae = {"x": x, "t": s, "p": ca.vertcat(ca.vec(U), h), "ode": h * ca.vertcat(x[VELOCITY], ddX)}
            self._odes[key] = ca.integrator("interval", "cvodes", dae, 0.0, 1.0,
                                            dict(NONSTIFF, abstol=INTERVAL_TOL, reltol=INTERVAL_TOL,
                                                 max_num_steps=100000))
        return self._odes[key]


_VERIFIERS: "weakref.WeakKeyDictionary[BipedModel, Verifier]" = weakref.WeakKeyDictionary()


def verifier(model: BipedModel) -> Verifier:
    """The model's :class:`Verifier`, built once per model: its forward dynamics and
    interval integrators are reused by every verification of the model's gaits (building a
    CVODES integrator took about 50 ms; ``biped compare`` verifies 10 rows per model)."""
    if model not in _VERIFIERS:
        _VERIFIERS[model] = Verifier(model)
    return _VERIFIERS[model]


def _contacts(tr: Trajectory, k: int) -> tuple[tuple[str, str], ...]:
    """The contacts ((side, mode), …) that hold at row k."""
    modes = (("L", str(tr.contact_L[k])), ("R", str(tr.contact_R[k])))
    return tuple((side, mode) for side, mode in modes if mode != "none")


def _interval_checks(model: BipedModel, ver: Verifier, scheme, tr: Trajectory, rows: np.ndarray,
                     coordinate_map: tuple, figures: dict) -> tuple[list[tuple], np.ndarray]:
    """Local and open-loop re-simulation of each interval of a phase, and the dynamics
    residual between its points; returns the configurations between the points
    (X, contacts, t) on the transcription's interpolant, two per interval, and the local
    error of each interval [rad or m]."""
    ni, taus, cols = scheme.n_inner, scheme.control_tau, list(scheme.control_points)  # Γ's, ÿ's points
    contacts = _contacts(tr, rows[0])
    sim, fwd = ver.interval_simulator(contacts, taus), ver.accelerations(contacts)
    coords, state_map = list(coordinate_map[0]), coordinate_map[1]
    contact = {"L": str(tr.contact_L[rows[0]]), "R": str(tr.contact_R[rows[0]])}
    nodes, between, errors = rows[::ni + 1], [], []
    x_open = np.r_[tr.X[nodes[0]], tr.dX[nodes[0]]]  # whole phase, open loop, from its start
    for a, b in zip(nodes[:-1], nodes[1:]):
        h, U = tr.t[b] - tr.t[a], tr.G[a:b + 1].T
        pu = np.r_[U[:, cols].ravel(order="F"), h]
        xf = np.array(sim(x0=np.r_[tr.X[a], tr.dX[a]], p=pu)["xf"]).ravel()
        errors.append(np.abs(xf[POSITION] - tr.X[b]).max())
        figures["local_error"] = max(figures["local_error"], errors[-1])
        if np.all(np.isfinite(x_open)):
            try:
                x_open = np.array(sim(x0=x_open, p=pu)["xf"]).ravel()
            except RuntimeError:  # the unstable open loop may leave the feasible region
                x_open = np.full(2 * NQ, np.nan)
            figures["open_loop_phase_drift"] = max(figures["open_loop_phase_drift"],
                                                   np.abs(x_open[POSITION] - tr.X[b]).max())
        y, v, A = tr.X[a:b + 1, coords], tr.dX[a:b + 1, coords], tr.ddX[a:b + 1, coords]
        for s in (0.25, 0.75):  # the model's accelerations vs the interpolant's
            w = lagrange_weights(taus, s)
            ys, vs, _ = scheme.interpolate(np.array([s]), h, y[0], v[0], A[0], y[-1], v[-1], A[-1],
                                           list(A[1:-1]), U[:, 0], list(U[:, 1:-1].T), U[:, -1])
            Xs, dXs, ddX_interp = (np.array(val).ravel() for val in state_map(ys[0], vs[0], A[cols].T @ w))
            ddX_model = np.array(fwd(Xs, dXs, U[:, cols] @ w)[0]).ravel()
            residual = np.abs(np.array(model.D(Xs)) @ (ddX_interp - ddX_model)).max()
            figures["midpoint_residual"] = max(figures["midpoint_residual"], residual)
            between.append((Xs, contact, tr.t[a] + s * h))
    return between, np.array(errors)


def _worst_by_interval(margins: list[dict[str, float]]) -> np.ndarray:
    """The least geometric margin [m or rad] of each interval, from its two points between rows."""
    return np.array([min(m.values(), default=np.inf) for m in margins]).reshape(-1, 2).min(axis=1)


def _contact_drift(model: BipedModel, tr: Trajectory, rows: np.ndarray, step: float, gait: Gait) -> float:
    """Largest |p_c − anchor| [m] (and a flat foot's angle against the ground's [rad]) and
    |Ac·Ẋ| [m/s, rad/s] of the contacts that hold, over rows (anchors on the gait's ground:
    :meth:`gaits.ground.Ground.anchor`); the rows of a phase share their contacts, so each
    contact's point and Jacobian are evaluated over them in one mapped call."""
    p, drift, ground = model.params, 0.0, gait.ground
    by_contacts: dict[tuple, list[int]] = {}
    for k in rows:
        by_contacts.setdefault(_contacts(tr, k), []).append(k)
    for contacts, ks in by_contacts.items():
        X, dX = tr.X[ks].T, tr.dX[ks]
        for side, mode in contacts:
            pos = np.array(model.contact_point(side, mode).map(len(ks))(X)).T \
                - ground.anchor(p, side, mode, FOOTPRINT[side], step)
            tilt = tr.X[ks][:, [FOOT[side]]] - ground.angle if mode == "flat" else np.zeros((len(ks), 0))
            Ac = np.array(model.contact_jacobian(side, mode).map(len(ks))(X))  # (rows of Ac, 9·len(ks))
            vel = np.einsum("rkq,kq->kr", Ac.reshape(Ac.shape[0], len(ks), -1), dX)
            drift = max(drift, np.abs(np.c_[pos, tilt]).max(), np.abs(vel).max())
    return drift


def verify(model: BipedModel, tr: Trajectory, method: str, step: float,
           coordinate_maps: dict[str, tuple[tuple[int, ...], ca.Function]],
           thresholds: dict | None = None, closed_loop: bool = True, *, gait: Gait) -> Report:
    """Run every check on ``tr``; ``report.passed`` is False when a threshold is exceeded.

    ``gait`` is the gait the rows claim to be: its transitions say where the impacts are,
    and its :class:`Constraints` which margins are checked (a switched-off constraint is not
    judged), with their values (μ, clearance, ranges, torque bound).
    ``coordinate_maps`` gives per phase name the indices in X of the phase's coordinates y
    and its map (y, ẏ, ÿ) → (X, Ẋ, Ẍ) (:meth:`gaits.builder.GaitBuilder.coordinate_maps`),
    through which the transcription's own interpolant of y gives the states between the
    points (for Hermite–Simpson: ÿ quadratic through the node and midpoint values, integrated).
    """
    lim = dict(THRESHOLDS, **FLIGHT_THRESHOLDS, **(thresholds or {}))  # flight's: gaits/flight.py
    scheme, ver, rep = make_transcription(method), verifier(model), Report()
    figures = dict(local_error=0.0, open_loop_phase_drift=0.0, midpoint_residual=0.0)
    drift, worst_cl, between, x_end = 0.0, 0.0, [], None
    phase_rows = tr.phase_rows()
    for i, rows in enumerate(phase_rows):
        inside, errors = _interval_checks(model, ver, scheme, tr, rows, coordinate_maps[tr.phase[rows[0]]],
                                          figures)
        inside_margins = point_margins(model, gait, tr, inside, step)
        between += inside_margins
        rep.local_errors.append(errors)
        rep.between_margins.append(_worst_by_interval(inside_margins))
        drift = max(drift, _contact_drift(model, tr, rows, step, gait))
        if closed_loop:  # phases chained: each starts where the simulated previous one ended
            fwd = ver.accelerations(_contacts(tr, rows[0]))
            err, x_end = _closed_loop(ver, fwd, tr, rows, x_end if rows[0] else None)
            worst_cl = max(worst_cl, err)
            imp = gait.impact(i)
            if imp is not None and not imp.closing:  # an impact within the step: the model's map
                dXp = model.impact_map(imp.side, imp.mode, imp.other_mode)(x_end[POSITION], x_end[VELOCITY])[0]
                x_end = np.r_[x_end[POSITION], np.array(dXp).ravel()]
    margins = row_margins(model, gait, tr, between, step)
    impact_margins, impact_errors = impact_checks(model, gait, step, tr, phase_rows)
    landing_figures, landing_margins = landing_checks(model, gait, tr, step, phase_rows)  # information, and
    rep.figures.update(landing_figures)  # the margin of the landing-speed bound (gaits/landing.py)
    rep.check("local_error", figures["local_error"], lim["local_error"])
    rep.check("contact_drift", max([drift, impact_errors.get("touchdown_position", 0.0)]),
              lim["contact_drift"])
    rep.check("impact_velocity_error", impact_errors.get("impact_velocity", 0.0), lim["impact_velocity_error"])
    rep.figures["midpoint_residual"] = float(figures["midpoint_residual"])
    # information only: walking is unstable
    rep.figures["open_loop_phase_drift"] = float(figures["open_loop_phase_drift"])
    if closed_loop:
        rep.check("closed_loop_error", worst_cl, lim["closed_loop_error"])
        last = gait.impact(len(gait.phases) - 1)  # the simulated pre-impact state, impact map
        dXp = np.array(model.impact_map(last.side, last.mode, last.other_mode)(x_end[POSITION], x_end[VELOCITY])[0]).ravel()
        P = np.array(model.relabel())
        rep.figures["closed_loop_impact_velocity_error"] = float(np.abs(P @ dXp - tr.dX[0]).max())
    for name, value in flight_figures(model, tr).items():  # free fall: no force, a parabola, H_G constant
        rep.check(name, value, lim[name])
    for k, v in sorted({**margins, **impact_margins, **landing_margins}.items()):
        rep.check(f"margin_{k}", v, lim["between_margin" if k.startswith("between_") else "margin"],
                  below=False)
    return rep


def verify_solution(sol: Solved, tr: Trajectory | None = None, **kw) -> Report:
    """:func:`verify` of a solved gait (or of ``tr``, rows standing for it), with the gait's
    method, step, coordinates and μ; keyword arguments go to :func:`verify`.

    An integrator that gives up (the gait does not re-simulate) is a failed verification
    with no figures, not an error.
    """
    tr = Trajectory.from_solution(sol.trajectory) if tr is None else tr
    try:
        return verify(sol.model, tr, sol.method, sol.task.step, sol.builder.coordinate_maps(sol.task.step),
                      gait=sol.gait, **kw)
    except RuntimeError as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        return Report(passed=False, failures=[f"re-simulation: the integrator gave up ({first})"],
                      failed=["re-simulation"])


def _closed_loop(ver: Verifier, fwd: ca.Function, tr: Trajectory, rows: np.ndarray,
                 x_start: np.ndarray | None) -> tuple[float, np.ndarray]:
    """Largest |X − X_ref| over a phase simulated with feedforward + joint PD feedback, from
    ``x_start`` (default: the reference's first state), and the simulated final state."""
    t = tr.t[rows] - tr.t[rows[0]]
    keep = distinct_instants(t)
    t, idx = t[keep], rows[keep]
    x, tau = ca.MX.sym("x", 2 * NQ), ca.MX.sym("t")
    ref = ca.interpolant("ref", "linear", [t], np.c_[tr.X[idx], tr.dX[idx], tr.G[idx]].T.ravel(order="F"))
    r = ref(tau)
    Xr, dXr, Gff = r[POSITION], r[VELOCITY], r[TORQUE]
    Kp, Kd = PD_GAINS
    th, thr = joint_angles(x[POSITION]), joint_angles(Xr)
    dth, dthr = joint_angles(x[VELOCITY]), joint_angles(dXr)
    G = Gff + Kp * (thr - th) + Kd * (dthr - dth)
    ddX, _ = fwd(x[POSITION], x[VELOCITY], G)
    sim = ca.integrator("cl", "cvodes", {"x": x, "t": tau, "ode": ca.vertcat(x[VELOCITY], ddX)}, 0.0, t[1:],
                        dict(NONSTIFF, abstol=CLOSED_LOOP_TOL, reltol=CLOSED_LOOP_TOL, max_num_steps=100000))
    x0 = np.r_[tr.X[idx[0]], tr.dX[idx[0]]] if x_start is None else x_start
    xs = np.array(sim(x0=x0)["xf"])
    return float(np.abs(xs[POSITION].T - tr.X[idx[1:]]).max()), xs[:, -1]
