"""Flight phases from the physics of free fall (issue 21, items 1 and 4).

The centre of mass and the angular momentum about it are written here from the segment
table (CK legs), not taken from the model: with both feet in the air the only external
force is gravity through G, so G follows a parabola (ẍ_G = 0, z̈_G = −g) and H_G is
constant; the contact forces are zero.
"""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from conftest import random_state

from gaits.builder import GaitBuilder, StepTask
from gaits.definitions import GAITS, Constraints, GaitError, with_constraints
from gaits.flight import FLIGHT_THRESHOLDS, flight_figures
from gaits.landing import impact_loss
from gaits.guess import STARTS
from gaits.solve import solve_gait
from gaits.trajectory import Trajectory
from gaits.verify import verify_solution
from models import BipedModel


#: (foot, shin, thigh) indices in X of each leg.
LEGS = {"L": (0, 1, 2), "R": (5, 4, 3)}


def _down(q: float) -> np.ndarray:
    return np.array([np.sin(q), -np.cos(q)])


def leg_here(p, X, side: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Hip, knee and ankle [m] of leg ``side`` of a CK robot at X: the thigh and the shin hang
    from the hip at their angles from the vertical."""
    _, shin, thigh = LEGS[side]
    hip = np.array(X[7:9], float)
    knee = hip + p.l2 * _down(X[thigh])
    return hip, knee, knee + p.l1 * _down(X[shin])


def sole_here(p, X, side: str) -> dict[str, np.ndarray]:
    """Heel and toe [m] of foot ``side``: flat on level ground the ankle is hp above the
    sole, the heel lp behind it and the toe Lp − lp ahead, turned by the foot's angle."""
    c, s = np.cos(X[LEGS[side][0]]), np.sin(X[LEGS[side][0]])
    turn = np.array([[c, -s], [s, c]])
    ankle = leg_here(p, X, side)[2]
    return {"heel": ankle + turn @ [-p.lp, -p.hp], "toe": ankle + turn @ [p.Lp - p.lp, -p.hp]}


def kinetic_energy_here(p, X, dX, h=1e-6) -> float:
    """T = Σ ½·m_b·|ċ_b|² + ½·I_b·q̇_b² [J], the velocities by central differences along Ẋ."""
    plus, minus = bodies_here(p, X + h * dX), bodies_here(p, X - h * dX)
    return sum(0.5 * m * np.sum(((cp - cm) / (2 * h))**2) + 0.5 * inertia * ((qp - qm) / (2 * h))**2
               for (m, cp, inertia, qp), (_, cm, _, qm) in zip(plus, minus))


def bodies_here(p, X) -> list[tuple[float, np.ndarray, float, float]]:
    """(mass, COM, inertia, angle) of the seven bodies of a CK robot at X = [q0…q6, xH, zH]:
    segment angles from the vertical, counterclockwise; legs hang from the hip."""
    out = [(p.m3, np.array(X[7:9]) + p.s3 * np.array([-np.sin(X[6]), np.cos(X[6])]), p.I3, X[6])]
    for side, (foot, shin, thigh) in LEGS.items():
        hip, knee, ankle = leg_here(p, X, side)
        c, s = np.cos(X[foot]), np.sin(X[foot])
        out += [(p.m2, hip + p.s2 * _down(X[thigh]), p.I2, X[thigh]),
                (p.m1, knee + p.s1 * _down(X[shin]), p.I1, X[shin]),
                (p.m0, ankle + np.array([c * p.sx + s * p.sz, s * p.sx - c * p.sz]), p.I0, X[foot])]
    return out


def com_here(p, X) -> np.ndarray:
    """G = Σ m_b·c_b / Σ m_b [m]."""
    b = bodies_here(p, X)
    return sum(m * c for m, c, _, _ in b) / sum(m for m, _, _, _ in b)


def com_acceleration_here(p, X, dX, ddX, h=1e-4) -> np.ndarray:
    """G̈ [m/s²] along the path X(t) = X + t·Ẋ + t²/2·Ẍ, by the five-point central second
    difference (error O(h⁴): the swinging legs turn at tens of rad/s)."""
    at = lambda t: com_here(p, X + t * dX + t * t / 2 * ddX)  # noqa: E731
    return (-at(2 * h) + 16 * at(h) - 30 * at(0.0) + 16 * at(-h) - at(-2 * h)) / (12 * h**2)


def angular_momentum_here(p, X, dX, h=1e-6) -> float:
    """H_G = Σ m_b·(c_b − G) × (ċ_b − Ġ) + I_b·q̇_b [kg·m²/s], the velocities by central
    differences along Ẋ."""
    plus, minus, now = bodies_here(p, X + h * dX), bodies_here(p, X - h * dX), bodies_here(p, X)
    G, dG = com_here(p, X), (com_here(p, X + h * dX) - com_here(p, X - h * dX)) / (2 * h)
    H = 0.0
    for (m, c, inertia, _), (_, cp, _, qp), (_, cm, _, qm) in zip(now, plus, minus):
        r, v = c - G, (cp - cm) / (2 * h) - dG
        H += m * (r[0] * v[1] - r[1] * v[0]) + inertia * (qp - qm) / (2 * h)
    return H


@pytest.fixture(scope="module")
def ck():
    return BipedModel("CK")


@pytest.mark.parametrize("seed", range(3))
def test_model_centroidal_matches_the_definition_here(ck, seed):
    rng = np.random.default_rng(seed)
    X, dX = random_state(rng)
    ddX = rng.normal(size=9)
    G, dG, ddG, H = (np.array(v).ravel() for v in ck.centroidal(X, dX, ddX))
    np.testing.assert_allclose(G, com_here(ck.params, X), atol=1e-12)
    np.testing.assert_allclose(ddG, com_acceleration_here(ck.params, X, dX, ddX), atol=1e-5)
    assert abs(H[0] - angular_momentum_here(ck.params, X, dX)) < 1e-7


def test_free_fall_with_torques_is_a_parabola_with_constant_angular_momentum(ck):
    """The model's dynamics with no contact, integrated with any motor torques: the COM
    written here falls on a parabola and H_G written here stays constant."""
    X0, dX0 = random_state(np.random.default_rng(3))
    fwd, x, t = ck.forward_dynamics(()), ca.MX.sym("x", 18), ca.MX.sym("t")
    torque = ca.vertcat(30 * ca.sin(7 * t), -20, 15 * ca.cos(5 * t), 10, -25 * t, 5)
    ode = {"x": x, "t": t, "ode": ca.vertcat(x[9:], fwd(x[:9], x[9:], torque)[0])}
    times = np.linspace(0, 0.3, 7)
    sim = ca.integrator("fall", "cvodes", ode, 0.0, times[1:], {"abstol": 1e-12, "reltol": 1e-12})
    xs = np.c_[np.r_[X0, dX0], np.array(sim(x0=np.r_[X0, dX0])["xf"])]
    G0, v0 = com_here(ck.params, X0), (com_here(ck.params, X0 + 1e-6 * dX0) - com_here(ck.params, X0 - 1e-6 * dX0)) / 2e-6
    g = ck.params.g
    for k, tk in enumerate(times):
        np.testing.assert_allclose(com_here(ck.params, xs[:9, k]), G0 + v0 * tk + [0, -g * tk**2 / 2], atol=1e-7)
        assert abs(angular_momentum_here(ck.params, xs[:9, k], xs[9:, k])
                   - angular_momentum_here(ck.params, X0, dX0)) < 1e-6


def _run(model, intervals=16):
    """run at 2.5 m/s on a small mesh and without the landing-speed bound: enough for an
    optimum of the broken-physics tests (they break the flight, not the landing), not for a
    verified gait."""
    gait = with_constraints(GAITS["run"], flight_landing_speed=None)
    return solve_gait(model, gait, StepTask(2.5, 0.5, intervals=intervals), starts=STARTS[:1], coarse=intervals)


@pytest.fixture(scope="module")
def run_cli(tmp_path_factory):
    """``biped solve --gait run --speed 2.5`` (CK, 0.5 m, default mesh and bounds), once for
    the module: (exit code, its JSON, its rows)."""
    from conftest import solve_cli

    out = tmp_path_factory.mktemp("run")
    code, data, _ = solve_cli(out, "run", "--gait", "run", "--speed", "2.5")
    return code, data, Trajectory.from_csv(out / data["csv"])


def _free_fall_errors(p, tr: Trajectory) -> tuple[float, float, float]:
    """Largest |F|, |G̈ − (0, −g)| and spread of H_G over the flight rows, all written here."""
    air = (np.asarray(tr.contact_L) == "none") & (np.asarray(tr.contact_R) == "none")
    rows = np.flatnonzero(air)
    acc = max(np.abs(com_acceleration_here(p, tr.X[k], tr.dX[k], tr.ddX[k]) - [0, -p.g]).max() for k in rows)
    H = [angular_momentum_here(p, tr.X[k], tr.dX[k]) for k in rows]
    return float(np.abs(np.c_[tr.FL[rows], tr.FR[rows]]).max()), float(acc), float(np.ptp(H))


@pytest.mark.slow
def test_run_solves_verifies_and_its_flight_is_free_fall(ck, run_cli):
    code, data, tr = run_cli
    assert code == 0 and data["verified"] and data["ipopt_status"] == "Solve_Succeeded"
    force, acc, spread = _free_fall_errors(ck.params, tr)
    assert force == 0.0 and acc < 1e-5 and spread < FLIGHT_THRESHOLDS["flight_angular_momentum"]
    stance = np.flatnonzero(np.asarray(tr.phase) == "stance")
    assert abs(tr.FL[stance[-1], 1]) < 1e-6  # the take-off releases at zero normal force
    flight = np.flatnonzero(np.asarray(tr.phase) == "flight")
    mid = flight[len(flight) // 2]
    for side in "LR":  # both feet clear of the ground in mid-flight (the clearance of each foot)
        for point in ("heel", "toe"):
            assert float(ck.point(f"{point}_{side}")(tr.X[mid])[1]) >= 0.01 - 1e-6
    assert _rear_foot_height_at_landing(ck.params, tr) >= _rear_foot_need_at_landing(tr) - 1e-6


def _rear_foot_need_at_landing(tr: Trajectory, c: float = 0.01, r: float = 0.1) -> float:
    """The clearance [m] the rear (left) foot needs at the landing that ends a run's flight,
    written here: its swing lasts the flight τ_f and then, relabeled, the next step's whole
    right swing T, so at the landing σ = τ_f / (τ_f + T), and h_min = c·S(min(σ, 1 − σ) / r),
    S(x) = 10x³ − 15x⁴ + 6x⁵ on [0, 1] (c = 10 mm, r = 0.1 by default)."""
    flight = np.flatnonzero(np.asarray(tr.phase) == "flight")
    tau_f, period = tr.t[flight[-1]] - tr.t[flight[0]], tr.t[-1] - tr.t[0]
    x = min(1.0, min(sigma := tau_f / (tau_f + period), 1 - sigma) / r)
    return c * (10 * x**3 - 15 * x**4 + 6 * x**5)


def _rear_foot_height_at_landing(p, tr: Trajectory) -> float:
    """The lowest of the rear foot's heel and toe (written here) at the landing row [m]."""
    return float(min(pt[1] for pt in sole_here(p, tr.X[-1], "L").values()))


def _broken(monkeypatch, extra) -> None:
    """The builder with ``extra(builder, X)`` added to the generalized contact forces of a
    flight phase: a break of the physics on purpose."""
    original = GaitBuilder._contact_constraints

    def patched(self, spec, X, f, args):
        generalized, cons = original(self, spec, X, f, args)
        return (generalized + extra(self, X) if spec.contacts.flight else generalized), cons

    monkeypatch.setattr(GaitBuilder, "_contact_constraints", patched)


@pytest.mark.slow
@pytest.mark.parametrize("break_", ["no gravity in flight", "a contact force in flight"])
def test_flight_checks_catch_broken_physics(ck, monkeypatch, break_):
    """Solved with broken flight dynamics, the optimum is found but the flight checks (of
    ``biped verify`` and written here) refuse it."""
    if break_ == "no gravity in flight":
        _broken(monkeypatch, lambda b, X: b.m.Q(X))  # cancels Q in D·Ẍ + H + Q = B·Γ + …
    else:  # the left foot pushed up by half the weight while in the air
        _broken(monkeypatch, lambda b, X: b.m.contact_jacobian("L", "heel")(X).T @ ca.vertcat(0, b.weight / 2))
    sol = _run(ck)
    assert sol.success, "the broken problem should still solve (so that verification is what catches it)"
    tr = Trajectory.from_solution(sol.trajectory)
    figures = flight_figures(ck, tr)
    assert figures["flight_com_acceleration"] > 1.0
    assert any(f.startswith("flight_com_acceleration") for f in verify_solution(sol).failures)
    _, acc, _ = _free_fall_errors(ck.params, tr)
    assert acc > 1.0


def test_biped_gaits_lists_run(capsys):
    from biped.cli import main
    assert main(["gaits"]) == 0
    out = capsys.readouterr().out
    assert "run: " in out and "flight  L none  R none" in out and "impact: R lands flat\n" in out


@pytest.mark.slow
def test_biped_solve_run_csv_satisfies_the_report_dynamics(run_cli):
    """``biped solve --gait run``: exit 0, verified, flight rows with zero contact force, and
    every row satisfies the report's equations of motion (tests/test_report_oracles.py, not
    the model's code) with the CSV's own torques and contact forces:
    D·Ẍ + H + Q − B·Γ − Σ Acᵀ·F = 0."""
    from test_report_oracles import report_Ac, report_B, report_D_CK, report_H_CK, report_Q_CK

    code, data, tr = run_cli
    assert code == 0 and data["verified"]
    p = BipedModel("CK").params
    flight = (np.asarray(tr.contact_L) == "none") & (np.asarray(tr.contact_R) == "none")
    assert flight.sum() > 10 and np.all(tr.FL[flight] == 0) and np.all(tr.FR[flight] == 0)
    worst = 0.0
    for k in range(len(tr.t)):
        X, dX = tr.X[k], tr.dX[k]
        r = report_D_CK(X, p) @ tr.ddX[k] + report_H_CK(X, dX, p) + report_Q_CK(X, p) - report_B("CK", p) @ tr.G[k]
        for side, F in (("L", tr.FL[k]), ("R", tr.FR[k])):
            mode = str(tr.contact_L[k] if side == "L" else tr.contact_R[k])
            if mode != "none":
                Ac = report_Ac("CK", side, mode, X, p)
                r = r - Ac.T @ F[:Ac.shape[0]]
        worst = max(worst, float(np.abs(r).max()))
    assert worst < 1e-5  # N, N·m: against contact forces of about 2000 N


def test_landing_bound_applies_to_flight_landings_by_default():
    c = Constraints()
    assert c.landing_bound(from_flight=True) == c.flight_landing_speed == 1.0
    assert c.landing_bound(from_flight=False) is None  # walking landings: landing_down only
    both = Constraints(landing_speed=0.4, flight_landing_speed=0.7)
    assert both.landing_bound(True) == 0.4 and both.landing_bound(False) == 0.4
    assert Constraints(flight_landing_speed=None).landing_bound(True) is None
    with pytest.raises(GaitError, match="flight_landing_speed"):
        Constraints(flight_landing_speed=0.0)


@pytest.mark.parametrize("seed", range(2))
def test_impact_loss_is_the_kinetic_energy_the_impact_takes(ck, seed):
    """½·ΔẊᵀ·D·ΔẊ of the landing module against T(Ẋ⁻) − T(Ẋ⁺), T written here from the
    bodies, Ẋ⁺ from the model's impact map of a right flat-foot landing after a flight."""
    X, dXm = random_state(np.random.default_rng(10 + seed))
    dXp = np.array(ck.impact_map("R", "flat")(X, dXm)[0]).ravel()
    lost = kinetic_energy_here(ck.params, X, dXm) - kinetic_energy_here(ck.params, X, dXp)
    assert lost > 0
    assert abs(impact_loss(ck, X, dXm, dXp) - lost) < 1e-6 * max(1.0, lost)


@pytest.mark.slow
def test_run_lands_within_the_flight_landing_bound(ck, run_cli):
    """The heel and toe of the landing foot (written here) arrive at no more than the default
    flight landing speed, 1 m/s (unbounded, the torque criterion lands them at 11 m/s), from
    above; the impact's loss is the kinetic energy lost between the rows (written here), and
    the verification reports both, with an admissible impulse."""
    code, data, tr = run_cli
    assert code == 0 and data["verified"]
    p, bound = ck.params, 1.0  # m/s, the documented default of flight_landing_speed
    last, first = tr.phase_rows()[-1][-1], 0  # the rows before and after the closing impact
    X, dX, h = tr.X[last], tr.dX[last], 1e-6
    plus, minus = sole_here(p, X + h * dX, "R"), sole_here(p, X - h * dX, "R")
    velocity = {n: (plus[n] - minus[n]) / (2 * h) for n in plus}
    speeds = [float(np.hypot(*v)) for v in velocity.values()]
    assert max(speeds) <= bound + 1e-6 and all(v[1] <= 1e-9 for v in velocity.values())
    figures = data["verification"]
    assert abs(figures["landing_speed"] - max(speeds)) < 1e-6
    lost = kinetic_energy_here(p, X, dX) - kinetic_energy_here(p, tr.X[first], tr.dX[first])  # CK legs alike
    assert lost > 0 and abs(figures["impact_loss"] - lost) < 1e-4 * lost
    assert min(figures[f"margin_impulse_{k}"] for k in ("normal", "friction", "cop")) >= -1e-6


def test_a_swing_across_the_step_end_is_carried_over():
    """The rear foot in flight at the landing is the next step's right foot in the air from
    its start: run's left swing (the flight, phase 1) goes on over the right one (phases 0
    and 1), and that began over the left one; a swing that ends at its own landing is not."""
    run, ss, ds_ss = GAITS["run"], GAITS["ss"], GAITS["ds-ss"]
    assert run.carried_swing(1, "L") == ((), (0, 1))
    assert run.carried_swing(0, "R") == run.carried_swing(1, "R") == ((1,), ())
    assert ss.carried_swing(0, "R") == ds_ss.carried_swing(1, "R") == ((), ())


@pytest.mark.parametrize("tau", [(0.7, 0.3), (0.4, 0.6)])
def test_the_rear_foot_needs_its_clearance_at_the_landing(ck, tau):
    """The transcription's clearance of run's left foot in flight, at the landing (s = 1), a
    swing of the flight τ_f and then the next step's whole right swing (written here,
    :func:`_rear_foot_need_at_landing`'s profile): h − h_min(σ = τ_f / (τ_f + 1)), h the
    heel and toe heights written here (level ground), τ as fractions of the period."""
    phase, _ = GaitBuilder(ck, GAITS["run"]).phase(GAITS["run"].phases[1], 4)
    fn = next(c for c in phase.constraints if c.name == "swing_clearance_L").fn
    X = random_state(np.random.default_rng(3))[0]
    inputs = [ca.DM.zeros(fn.size_in(i)) for i in range(fn.n_in())]
    inputs[0], inputs[6], inputs[7] = X, 1.0, ca.DM(tau)
    value = np.array(fn(*inputs)).ravel()
    heights = sorted(float(pt[1]) for pt in sole_here(ck.params, X, "L").values())
    sigma = tau[1] / (tau[1] + 1.0)
    x = min(1.0, min(sigma, 1 - sigma) / 0.1)
    need = 0.01 * (10 * x**3 - 15 * x**4 + 6 * x**5)
    assert np.allclose(sorted(value + need), heights, atol=1e-12)


def test_the_verification_measures_the_rear_foot_over_both_steps():
    """The verification's swing windows (gaits.margins) on rows of a run: stance to 0.3 s,
    flight to 0.4 s.  Written here: the rear foot's swing is its flight (0.1 s) and then the
    next step's whole right swing (0.4 s), so at the landing σ_L = 0.1 / 0.5, and the right
    foot at the step's start has been in the air for the previous flight: σ_R = 0.1 / 0.5."""
    from types import SimpleNamespace

    from gaits.margins import step_swing_windows, swing_fraction
    tr = SimpleNamespace(t=np.array([0.0, 0.1, 0.2, 0.3, 0.3, 0.4]),
                         contact_L=["flat"] * 4 + ["none"] * 2, contact_R=["none"] * 6)
    windows = step_swing_windows(GAITS["run"], tr)
    assert swing_fraction(windows, 0.4)["L"] == pytest.approx(0.2)
    assert swing_fraction(windows, 0.0)["R"] == pytest.approx(0.2)
    assert swing_fraction(windows, 0.4)["R"] == pytest.approx(1.0)
