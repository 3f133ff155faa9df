"""Solved gaits checked against the model: every CSV row satisfies the equation of motion,
the stance foot neither drifts nor slides, forces stay in the cone and the sole, the step
is periodic, and both gaits converge for both knees."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from gaits.results import COLUMNS, csv_text, read_trajectory
from gaits.builder import StepTask
from gaits.definitions import SS_TOE, get_gait
from gaits.guess import STARTS
from gaits.solve import impacts, solve_gait, trajectory

N_TEST = 12


@pytest.fixture(scope="module")
def solutions(models):
    """CK and RK solutions of both gaits on a small mesh (each solved once)."""
    out = {}
    for knee in ("CK", "RK"):
        for gait in ("ss", "ds-ss", "ss-toe"):
            g = SS_TOE if gait == "ss-toe" else get_gait(gait)
            out[knee, gait] = solve_gait(models[knee], g, StepTask(0.75, 0.5, intervals=N_TEST),
                                         starts=STARTS[:2])
    return out


GAITS = ["ss", "ds-ss", "ss-toe"]


@pytest.mark.parametrize("knee", ["CK", "RK"])
@pytest.mark.parametrize("gait", GAITS)
def test_converges_optimally(solutions, knee, gait):
    sol = solutions[knee, gait]
    assert sol.success and sol.result.status == "Solve_Succeeded"
    assert sol.result.max_violation < 1e-6
    assert sum(p.duration for p in sol.result.phases) == pytest.approx(0.5 / 0.75, rel=1e-9)


@pytest.mark.parametrize("knee", ["CK", "RK"])
@pytest.mark.parametrize("gait", GAITS)
def test_every_row_satisfies_the_equation_of_motion(solutions, knee, gait):
    sol = solutions[knee, gait]
    m, tr = sol.model, trajectory(sol)
    worst = 0.0
    for k in range(len(tr["t"])):
        X, dX, ddX = tr["X"][k], tr["dX"][k], tr["ddX"][k]
        lhs = np.array(m.D(X) @ ddX + m.H(X, dX) + m.Q(X)).ravel()
        rhs = np.array(m.B(X) @ tr["G"][k]).ravel()
        mode = tr["contact_L"][k]
        nL = 3 if mode == "flat" else 2
        rhs += np.array(m.contact_jacobian("L", mode)(X)).T @ tr["FL"][k][:nL]
        assert np.all(tr["FL"][k][nL:] == 0)  # no moment column on a heel or toe
        if tr["contact_R"][k] == "flat":
            rhs += np.array(m.contact_jacobian("R", "flat")(X)).T @ tr["FR"][k]
        else:
            assert np.all(tr["FR"][k] == 0)
        worst = max(worst, np.abs(lhs - rhs).max() / (1 + np.abs(lhs).max()))
    assert worst < 1e-8


@pytest.mark.parametrize("knee", ["CK", "RK"])
@pytest.mark.parametrize("gait", GAITS)
def test_contacts_hold_and_forces_are_admissible(solutions, knee, gait):
    sol = solutions[knee, gait]
    m, p, tr = sol.model, sol.model.params, trajectory(sol)
    for k in range(len(tr["t"])):
        X, dX = tr["X"][k], tr["dX"][k]
        mode = tr["contact_L"][k]
        feet = [(mode, tr["FL"][k])] + ([("flat", tr["FR"][k])] if tr["contact_R"][k] == "flat" else [])
        # the stance root is exact by construction, at every collocation point
        root = {"flat": [0.0, p.hp], "heel": [-p.lp, 0.0], "toe": [p.Lp - p.lp, 0.0]}[mode]
        np.testing.assert_allclose(np.array(m.contact_point("L", mode)(X)).ravel(), root, atol=1e-12)
        np.testing.assert_allclose(np.array(m.contact_jacobian("L", mode)(X)) @ dX, 0, atol=1e-12)
        if mode == "flat":
            assert X[0] == 0.0
        else:  # turning about the toe: the heel stays above the ground
            rest = "toe_L" if mode == "heel" else "heel_L"
            assert float(m.point(rest)(X)[1]) >= -1e-7
        for _, F in feet:  # the centre of pressure: test_centre_of_pressure_lies_under_the_sole
            Fx, Fz, _ = F
            assert Fz >= -1e-7
            assert abs(Fx) <= 0.7 * Fz + 1e-7  # |Fx| ≤ μ·Fz, μ = 0.7 (README)
        if tr["contact_R"][k] == "none":
            for pt in ("heel_R", "toe_R"):
                assert float(m.point(pt)(X)[1]) >= -1e-7
        theta = np.array([X[2] - X[1], X[3] - X[4]])
        assert np.all(theta >= -1e-7), "knee hyperextension"


@pytest.mark.parametrize("knee", ["CK", "RK"])
def test_double_support_closure_at_every_point(solutions, knee):
    """The rear foot stays flat at (−d, hp) at every collocation point, midpoints included:
    position, velocity and acceleration (the double-support chart closes the chain)."""
    sol = solutions[knee, "ds-ss"]
    m, tr = sol.model, trajectory(sol)
    ds = tr["contact_R"] == "flat"
    assert ds.sum() >= 3 and not np.all(np.concatenate([ph.is_node for ph in sol.result.phases])[ds])
    X, dX, ddX = (ca.SX.sym(s, 9) for s in ("X", "dX", "ddX"))
    vel = ca.Function("v", [X, dX], [m.contact_jacobian("R", "flat")(X) @ dX])
    acc = ca.Function("a", [X, dX, ddX], [ca.jtimes(vel(X, dX), X, dX) + vel(X, ddX)])
    for k in np.flatnonzero(ds):
        np.testing.assert_allclose(np.array(m.contact_point("R", "flat")(tr["X"][k])).ravel(),
                                   [-sol.task.step, m.params.hp], atol=1e-9)
        assert tr["X"][k][5] == pytest.approx(0, abs=1e-12)
        np.testing.assert_allclose(np.array(vel(tr["X"][k], tr["dX"][k])).ravel(), 0, atol=1e-9)
        np.testing.assert_allclose(np.array(acc(tr["X"][k], tr["dX"][k], tr["ddX"][k])).ravel(), 0, atol=1e-8)


@pytest.mark.parametrize("gait", GAITS)
def test_step_is_periodic_with_relabeling(solutions, gait):
    sol = solutions["CK", gait]
    tr, m = trajectory(sol), sol.model
    P = np.array(m.relabel())
    X_end, X_start = tr["X"][-1], tr["X"][0]
    shifted = P @ X_end - np.r_[np.zeros(7), sol.task.step, 0]
    np.testing.assert_allclose(shifted, X_start, atol=1e-8)
    imp = impacts(sol)[0]
    # post-impact velocity, relabeled, is the start velocity of the next step
    np.testing.assert_allclose(P @ np.array(imp["dX_plus"]), tr["dX"][0], atol=1e-8)
    # the landing foot stops dead; the impulse pushes up
    landing = np.array(m.contact_jacobian("R", "flat")(X_end)) @ np.array(imp["dX_plus"])
    np.testing.assert_allclose(landing, 0, atol=1e-8)
    assert imp["impulse_R"][1] >= -1e-7  # Ipopt's feasibility tolerance, as for the forces


def test_csv_round_trip(solutions, tmp_path):
    sol = solutions["CK", "ds-ss"]
    path = tmp_path / "gait.csv"
    path.write_text(csv_text(sol))
    data = read_trajectory(path)
    tr = trajectory(sol)
    assert list(data) == COLUMNS
    assert len(data["t"]) == len(tr["t"]) == sum(2 * n + 1 for n in sol.result.intervals)
    assert np.all(np.diff(data["t"]) >= 0)
    np.testing.assert_array_equal(data["q3"], tr["X"][:, 3])
    np.testing.assert_array_equal(data["phase"], tr["phase"])
    assert set(data["contact_R"]) == {"flat", "none"}
    arr = np.genfromtxt(path, delimiter=",", names=True, dtype=None, encoding="utf-8")
    assert arr["G1"].shape == data["t"].shape  # numpy loads it with no options


@pytest.mark.parametrize("gait", GAITS)
def test_warm_start_from_csv_returns_the_same_optimum(solutions, tmp_path, gait):
    from gaits.results import guess_from_csv
    sol = solutions["CK", gait]
    path = tmp_path / "ws.csv"
    path.write_text(csv_text(sol))
    again = solve_gait(sol.model, sol.gait, sol.task, warm_start=guess_from_csv(path, sol.gait, sol.model))
    assert again.success
    assert again.result.cost == pytest.approx(sol.result.cost, rel=1e-6)


def test_mesh_refinement_moves_cost_little(solutions):
    """With the contact exact, doubling the mesh (warm-started) moves the ss cost by a few per
    cent; a formulation that exploits its own error moves it by 10-20 %."""
    sol = solutions["CK", "ss"]
    fine = solve_gait(sol.model, sol.gait, StepTask(0.75, 0.5, intervals=2 * N_TEST),
                      warm_start=sol.result.as_guess())
    assert fine.success
    assert abs(fine.result.cost - sol.result.cost) / fine.result.cost < 0.05  # exploit: 10-20 %


def test_energy_criterion_converges_and_prices_absolute_work(models):
    """The energy NLP converges from the kinematic starts, its power split is exact
    (P⁺ − P⁻ = Γ·φ̇ with one of the two zero), and its cost is the absolute motor work
    per unit weight and step length, plus the small torque regularization."""
    from gaits.builder import ENERGY_REGULARIZATION
    m = models["CK"]
    sol = solve_gait(m, get_gait("ss"), StepTask(0.75, 0.5, "energy", intervals=10))
    assert sol.success, sol.result.status
    tr, u = trajectory(sol), np.vstack([ph.values["u"] for ph in sol.result.phases])
    pos, neg = u[:, 6:12], u[:, 12:]
    power = np.array([tr["G"][k] * (np.array(m.B(tr["X"][k])).T @ tr["dX"][k]).ravel()
                      for k in range(len(tr["t"]))])
    np.testing.assert_allclose(pos - neg, power, atol=1e-6 * np.abs(power).max())
    assert np.minimum(pos, neg).max() < 1e-5 * np.abs(power).max()
    weight, d = float(m.params.total_mass) * m.params.g, 0.5
    # the same integrand, |power| + rho*Gamma^2, by Simpson on every interval
    integrand = (np.abs(power) + ENERGY_REGULARIZATION * tr["G"] ** 2).sum(axis=1) / (weight * d)
    t = tr["t"]
    simpson = sum((t[k + 2] - t[k]) / 6 * (integrand[k] + 4 * integrand[k + 1] + integrand[k + 2])
                  for k in range(0, len(t) - 2, 2))
    assert sol.result.cost == pytest.approx(simpson, rel=1e-6)


def test_default_mesh_keeps_the_mean_interval_for_long_steps():
    from gaits.solve import DEFAULT_INTERVALS, MAX_INTERVALS, REFERENCE_INTERVAL, default_intervals
    assert default_intervals(0.75, 0.5) == DEFAULT_INTERVALS
    assert default_intervals(1.2, 0.5) == DEFAULT_INTERVALS
    n = default_intervals(0.3, 0.5)
    assert n == 100 and (0.5 / 0.3) / n <= REFERENCE_INTERVAL * (1 + 1e-12)
    assert default_intervals(0.01, 0.5) == MAX_INTERVALS


@pytest.mark.parametrize("knee", ["CK", "RK"])
def test_why_ds_ss_lands_softly(solutions, knee):
    """With the rear foot flat and staying flat, an inelastic landing would have to pull the
    rear foot down: applied to the ss optimum's touchdown, the double-support impact map
    needs a negative normal impulse under the rear foot.  The unilateral impulse forbids
    it, so the ds-ss optimum lands with zero velocity and zero impulses."""
    m = solutions[knee, "ss"].model
    tr = trajectory(solutions[knee, "ss"])
    _, landing, rear = (np.array(v).ravel() for v in m.impact_map("R", "flat", "flat")(tr["X"][-1], tr["dX"][-1]))
    assert landing[1] > 0 and rear[1] < -1.0  # [N·s]
    ds = solutions[knee, "ds-ss"]
    (imp,) = impacts(ds)
    assert np.abs(imp["impulse_R"]).max() < 1e-6 and np.abs(imp["impulse_L"]).max() < 1e-6
    X, dX = trajectory(ds)["X"][-1], trajectory(ds)["dX"][-1]
    np.testing.assert_allclose(np.array(m.contact_jacobian("R", "flat")(X)) @ dX, 0, atol=1e-6)


@pytest.mark.parametrize("phases,transitions,needle", [
    # two feet touching down at once: the toe comes down flat as the right foot lands
    ((("ds", "flat", "flat"), ("ss", "flat", "none"), ("toe", "toe", "none")),
     ("continuous", "continuous", "impact"), "exactly one foot touching down"),
    # a foot touching down needs an impact
    ((("ss1", "flat", "none"), ("ds", "flat", "flat"), ("ss2", "flat", "none")),
     ("continuous", "continuous", "impact"), "needs an impact"),
    # an impact that adds no contact point
    ((("ss", "flat", "none"), ("toe", "toe", "none")), ("impact", "impact"), "exactly one foot"),
    # a heel stance cannot turn into a toe stance without coming down flat
    ((("heel", "heel", "none"), ("toe", "toe", "none")), ("continuous", "impact"), "not a contact change"),
    # at an impact the other foot keeps its contact or leaves
    ((("ds", "heel", "flat"), ("ss", "flat", "toe")), ("impact", "impact"), "can only keep its contact"),
    # a foot that left does not come back within the step
    ((("ds", "flat", "toe"), ("ss", "toe", "none"), ("ds2", "toe", "toe")),
     ("continuous", "impact", "impact"), "touches down again|landing from the air"),  # R on its toe at the end
    # a step starts on the left foot, not in flight
    ((("fly", "none", "none"),), ("impact",), "stance foot of the first phase"),
    # a foot that takes off and lands again within the step
    ((("st", "flat", "none"), ("fly", "none", "none"), ("st2", "flat", "none")),
     ("continuous", "impact", "impact"), "fly_to_st2: the step must end|touches down again"),
    # two feet landing at once after a flight
    ((("ds", "flat", "flat"), ("fly", "none", "none")), ("continuous", "impact"), "exactly one foot"),
    # the step ends with an impact
    ((("ds", "flat", "flat"), ("ss", "flat", "none")), ("continuous", "continuous"), "must end with an impact"),
    ((("a", "flat", "none"), ("a", "toe", "none")), ("continuous", "impact"), "unique"),
])
def test_inconsistent_gaits_are_refused(phases, transitions, needle):
    """Impossible sequences are refused when the gait is defined, naming the phase or
    transition."""
    from gaits.definitions import Gait, GaitError, PhaseSpec, TransitionSpec
    with pytest.raises(GaitError, match=needle):
        specs = tuple(PhaseSpec(n, cl, cr, share=0.3, duration=(0.1, 0.8)) for n, cl, cr in phases)
        Gait("odd", "a gait that must be refused", specs, tuple(TransitionSpec(k) for k in transitions))


def test_a_torque_solution_warm_starts_the_energy_nlp_with_its_power_split(solutions):
    from gaits.builder import GaitBuilder
    sol = solutions["CK", "ss"]
    m, tr = sol.model, trajectory(sol)
    energy = GaitBuilder(m, sol.gait, "energy")
    u = energy.fit_controls(sol.result.as_guess(), StepTask(0.75, 0.5, "energy", N_TEST)).phases[0].values["u"]
    power = np.array([tr["G"][k] * (np.array(m.B(tr["X"][k])).T @ tr["dX"][k]).ravel()
                      for k in range(len(tr["t"]))])
    assert u.shape == (len(tr["t"]), 18)
    np.testing.assert_array_equal(u[:, :6], tr["G"])
    np.testing.assert_allclose(u[:, 6:12] - u[:, 12:], power, atol=1e-9 * np.abs(power).max())
    assert np.all(u[:, 6:] >= 0) and np.all(np.minimum(u[:, 6:12], u[:, 12:]) == 0)


# ------------------------------------------------- impacts against the impact map
def _pre_impact(sol):
    """(X⁻, Ẋ⁻): the last row of the last phase, the state just before touchdown."""
    tr = trajectory(sol)
    return tr["X"][-1], tr["dX"][-1]


@pytest.mark.parametrize("knee", ["CK", "RK"])
@pytest.mark.parametrize("gait", GAITS)
def test_solved_impact_is_the_models_impact_map(solutions, knee, gait):
    """The NLP's impact equals ``model.impact_map`` applied to the pre-impact state:

        D(X⁻)·(Ẋ⁺ − Ẋ⁻) = Ac_Rᵀ·Λ_R [+ Ac_Lᵀ·Λ_L],   Ac·Ẋ⁺ = 0,

    solved by the model independently of the transcription; Ẋ⁺ of the solution is the next
    step's first row relabeled back (P), Λ the transition's multipliers [N·s, N·m·s]."""
    sol = solutions[knee, gait]
    rear = sol.gait.phases[0].contact_R  # the rear foot stays if the step starts with it down
    X, dX = _pre_impact(sol)
    other = None if rear == "none" else "flat" if gait != "ss-toe" else None
    dXp, lam_R, lam_L = (np.array(v).ravel() for v in sol.model.impact_map("R", "flat", other)(X, dX))
    (imp,) = impacts(sol)
    P = np.array(sol.model.relabel())
    np.testing.assert_allclose(P @ trajectory(sol)["dX"][0], dXp, rtol=0, atol=1e-8)
    np.testing.assert_allclose(imp["dX_plus"], dXp, rtol=0, atol=1e-8)
    np.testing.assert_allclose(imp["impulse_R"], lam_R, rtol=0, atol=1e-8)
    np.testing.assert_allclose(imp["impulse_L"], lam_L, rtol=0, atol=1e-8)


@pytest.mark.parametrize("knee", ["CK", "RK"])
@pytest.mark.parametrize("other", [None, "flat"])
def test_impact_transition_vanishes_on_the_impact_map(solutions, knee, other):
    """The builder's impact transition is zero at the impact map's post-impact state.

    The ds-ss optimum lands with zero impulses, so its own impact cannot tell whether the
    momentum equation holds both feet's impulses; this evaluates the transition residual at
    the ss optimum's touchdown, where the inelastic map with the rear foot staying flat gives
    nonzero impulses under both feet (see :func:`test_why_ds_ss_lands_softly`)."""
    X, dX = _pre_impact(solutions[knee, "ss"])
    sol = solutions[knee, "ss" if other is None else "ds-ss"]
    b, gait = sol.builder, sol.gait
    i = next(k for k, t in enumerate(gait.transitions) if t.kind == "impact")
    before, after = gait.phases[i], gait.phases[(i + 1) % len(gait.phases)]
    tr = b.transition(gait.transition_name(i), before, after)
    dXp, lam_R, lam_L = (np.array(v).ravel() for v in sol.model.impact_map("R", "flat", other)(X, dX))
    assert np.abs(lam_R).max() > 1.0 and (other is None or np.abs(lam_L).max() > 1.0)
    P = np.array(sol.model.relabel())
    cm, cp = list(b.chart(before).coords), list(b.chart(after).coords)
    lam = np.r_[lam_L, lam_R]  # the builder's order: the contacts after the impact, left first
    res = np.array(tr.residual(X[cm], dX[cm], (P @ X)[cp], (P @ dXp)[cp], lam,
                         b.nlp_parameters(sol.task))).ravel()
    np.testing.assert_allclose(res, 0, atol=1e-10)


# ------------------------------------------------- wrenches, from their definitions
def _centre_of_pressure_times_Fz(m, X, F, side):
    """c·Fz [N·m] with c the point of the ground line z = z_sole [m] about which the contact
    force has no moment: from the wrench (Fx, Fz, M) at the ankle a (M the moment about a),
    M + (a − c) × F = M + (a_x − c_x)·Fz − (a_z − z_sole)·Fx = 0; also heel_x, toe_x [m]."""
    a, heel, toe = (np.array(m.point(f"{n}_{side}")(X)).ravel() for n in ("ankle", "heel", "toe"))
    z_sole = heel[1]
    assert toe[1] == pytest.approx(z_sole, abs=1e-12), "a flat foot's sole is level"
    Fx, Fz, M = F
    return a[0] * Fz + M - (a[1] - z_sole) * Fx, heel[0], toe[0]


@pytest.mark.parametrize("knee", ["CK", "RK"])
@pytest.mark.parametrize("gait", GAITS)
def test_centre_of_pressure_lies_under_the_sole(solutions, knee, gait):
    """On every row, under every flat foot: heel_x·Fz ≤ c·Fz ≤ toe_x·Fz (Fz ≥ 0), the sole on
    the ground z = 0, with heel and toe from the model's points."""
    sol = solutions[knee, gait]
    m, tr = sol.model, trajectory(sol)
    for k in range(len(tr["t"])):
        for side, F, mode in (("L", tr["FL"][k], tr["contact_L"][k]), ("R", tr["FR"][k], tr["contact_R"][k])):
            if mode != "flat":
                continue
            assert float(m.point(f"heel_{side}")(tr["X"][k])[1]) == pytest.approx(0, abs=1e-12)
            cFz, heel_x, toe_x = _centre_of_pressure_times_Fz(m, tr["X"][k], F, side)
            assert heel_x * F[1] - 1e-7 <= cFz <= toe_x * F[1] + 1e-7, (k, side)


def _wrench_admissible(m, X, F, mu):
    """(inside the friction cone |Fx| ≤ μ·Fz, centre of pressure between heel and toe) of a
    flat-foot wrench with Fz > 0, from the definitions."""
    cFz, heel_x, toe_x = _centre_of_pressure_times_Fz(m, X, F, "L")
    return abs(F[0]) <= mu * F[1], heel_x * F[1] <= cFz <= toe_x * F[1]


@pytest.mark.parametrize("knee", ["CK", "RK"])
def test_wrench_constraints_accept_exactly_the_admissible_wrenches(solutions, knee):
    """The phase's friction and CoP constraints on the stance wrench agree with the
    definitions at 400 random wrenches (Fz > 0; draws within 1e-6 of a boundary skipped),
    whether or not the constraints are active in the solved gaits."""
    sol = solutions[knee, "ss"]
    b, mu = sol.builder, sol.gait.constraints.mu
    phase, _ = b.phase(sol.gait.phases[0], 2)
    cons = {c.name: c for c in phase.constraints}
    X = trajectory(sol)["X"][0]
    rng = np.random.default_rng(0)
    zeros = [np.zeros(n) for n in (6, 6, 6, b.nu)]
    prm = b.nlp_parameters(sol.task)
    seen = {True: 0, False: 0}
    for _ in range(400):
        F = np.array([rng.uniform(-300, 300), rng.uniform(1, 500), rng.uniform(-120, 120)])
        expected = _wrench_admissible(sol.model, X, F, mu)
        for name, want in zip(("F_L_friction", "F_L_cop"), expected):
            lb, ub = cons[name].bounds()
            g = np.array(cons[name].fn(*zeros, F, prm)).ravel()
            if np.min(np.abs(np.r_[g - lb, ub - g])) < 1e-6:
                continue
            assert bool(np.all((lb <= g) & (g <= ub))) == want, (name, F)
            seen[want] += 1
    assert min(seen.values()) > 50, seen
