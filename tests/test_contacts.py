"""The contact grammar against the model: every chart holds its contacts exactly (the
model's own contact points and Jacobians), continuous transitions keep the configuration,
impact transitions vanish on the model's impact map, and impossible sequences are refused.
"""
from __future__ import annotations

import itertools

import numpy as np
import pytest

from gaits.builder import GaitBuilder, StepTask
from gaits.contacts import MODES, ContactError, ContactSet, anchor, classify, footprint
from gaits.definitions import Gait, PhaseSpec, TransitionSpec
from gaits.files import gait_from_dict, load_gait

STEP = 0.5
SETS = [ContactSet(a, b) for a, b in itertools.product(MODES, MODES) if (a, b) != ("none", "none")]


def _builder(model) -> GaitBuilder:
    from gaits.definitions import SS
    return GaitBuilder(model, SS)


def _sample(cs: ContactSet, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A configuration near standing in the chart's coordinates, and random rates."""
    base = np.array([0.0, 0.25, 0.45, -0.35, -0.5, 0.0, 0.05])  # q0 … q6 [rad]
    if not cs.double:
        base = np.array([0.0, -0.1, 0.2, 0.3, 0.0, 0.1, 0.05])
    q = base + rng.uniform(-0.05, 0.05, 7)
    y = q[list(cs.coordinates)]
    return y, rng.uniform(-1, 1, y.size), rng.uniform(-3, 3, y.size)


@pytest.mark.parametrize("cs", SETS, ids=str)
def test_every_chart_holds_its_contacts_exactly(models, cs):
    """Position, velocity and acceleration of every contact, from the model's points and
    Jacobians: p_c(X(y)) = anchor, Ac·Ẋ = 0 and d/dt(Ac·Ẋ) = 0 (by a central difference
    along y(t) = y + ẏ·t + ÿ·t²/2), and J = ∂X/∂y has full column rank."""
    rng = np.random.default_rng(7)
    for knee in ("CK", "RK"):
        m = models[knee]
        b = _builder(m)
        chart = b.chart(PhaseSpec("p", cs.L, cs.R))
        prm = b.nlp_parameters(StepTask(1.0, STEP))
        y, v, a = _sample(cs, rng)

        def state(t):
            yt, vt = y + v * t + a * t**2 / 2, v + a * t
            return (np.array(x).ravel() for x in chart.state_map(yt, vt, a, prm))
        X, dX, _ = state(0.0)
        for side in cs.grounded:
            mode = cs.mode(side)
            target = anchor(m.params, side, mode, footprint(side, STEP))
            np.testing.assert_allclose(np.array(m.contact_point(side, mode)(X)).ravel(), target, atol=1e-9)
            Ac = lambda Xt: np.array(m.contact_jacobian(side, mode)(Xt))  # noqa: E731
            np.testing.assert_allclose(Ac(X) @ dX, 0, atol=1e-9)
            h = 1e-5
            (Xp, dXp, _), (Xm, dXm, _) = state(h), state(-h)
            np.testing.assert_allclose((Ac(Xp) @ dXp - Ac(Xm) @ dXm) / (2 * h), 0, atol=1e-5)
            if mode == "flat":
                assert abs(X[{"L": 0, "R": 5}[side]]) < 1e-12
        J = np.array([np.array(chart.state_map(y + e, v, a, prm)[0]).ravel()
                      - np.array(chart.state_map(y - e, v, a, prm)[0]).ravel()
                      for e in 1e-6 * np.eye(y.size)]).T / 2e-6
        assert np.linalg.matrix_rank(J, tol=1e-6) == y.size


@pytest.mark.parametrize("cs", SETS, ids=str)
def test_every_charts_rates_are_the_time_derivatives_of_its_configuration(models, cs):
    """Ẋ = d/dt X(y(t)) and Ẍ = d/dt Ẋ(y(t), ẏ(t)) for every coordinate, by central
    differences along y(t) = y + ẏ·t + ÿ·t²/2: the rolling knee's double support closes its
    chain by Newton steps but takes ∂φ/∂y (φ the thighs) from the implicit-function theorem, and this is
    what checks that the two agree (to the difference's own error, h² ≈ 1e-10)."""
    rng = np.random.default_rng(11)
    for knee in ("CK", "RK"):
        b = _builder(models[knee])
        chart = b.chart(PhaseSpec("p", cs.L, cs.R))
        prm = b.nlp_parameters(StepTask(1.0, STEP))
        y, v, a = _sample(cs, rng)

        def state(t):
            yt, vt = y + v * t + a * t**2 / 2, v + a * t
            return [np.array(x).ravel() for x in chart.state_map(yt, vt, a, prm)]
        h = 1e-5
        (X, dX, ddX), (Xp, dXp, _), (Xm, dXm, _) = state(0.0), state(h), state(-h)
        np.testing.assert_allclose(dX, (Xp - Xm) / (2 * h), atol=1e-8, err_msg=f"{knee} {cs}: Ẋ")
        np.testing.assert_allclose(ddX, (dXp - dXm) / (2 * h), atol=1e-7, err_msg=f"{knee} {cs}: Ẍ")


@pytest.mark.parametrize("before,after", [(ContactSet("flat", "flat"), ContactSet("flat", "none")),
                                          (ContactSet("heel", "toe"), ContactSet("heel", "none")),
                                          (ContactSet("flat", "none"), ContactSet("toe", "none")),
                                          (ContactSet("flat", "toe"), ContactSet("toe", "toe"))], ids=str)
def test_a_lift_off_keeps_the_configuration(models, before, after):
    """y⁺ = X(y⁻)[coords⁺], ẏ⁺ likewise: the new chart reproduces the same X and Ẋ, because
    the contacts that remain are anchored where they were."""
    m = models["RK"]
    b = _builder(m)
    ca_, cb = (b.chart(PhaseSpec("p", c.L, c.R)) for c in (before, after))
    prm = b.nlp_parameters(StepTask(1.0, STEP))
    y, v, a = _sample(before, np.random.default_rng(3))
    X, dX, _ = (np.array(x).ravel() for x in ca_.state_map(y, v, a, prm))
    idx = list(cb.coords)
    Xb, dXb, _ = (np.array(x).ravel() for x in cb.state_map(X[idx], dX[idx], np.zeros(len(idx)), prm))
    np.testing.assert_allclose(Xb, X, atol=1e-9)
    np.testing.assert_allclose(dXb, dX, atol=1e-9)


HEEL_TOE = Gait("ht", "heel strike to heel strike", (
    PhaseSpec("ds", "heel", "toe", share=0.1, duration=(0.01, 0.5)),
    PhaseSpec("heel", "heel", "none", share=0.1, duration=(0.01, 0.5)),
    PhaseSpec("flat", "flat", "none", share=0.6, duration=(0.01, 0.95)),
    PhaseSpec("toe", "toe", "none", share=0.2, duration=(0.01, 0.5))),
    (TransitionSpec("continuous"), TransitionSpec("impact"), TransitionSpec("continuous"),
     TransitionSpec("impact")))


@pytest.mark.parametrize("index", [1, 3], ids=["sole-slap", "heel-strike"])
def test_impact_transitions_vanish_on_the_models_impact_map(models, index):
    """The heel stance coming down flat (rear foot in the air), and the right heel striking
    at +d while the rear toe stays: the builder's transition residual is zero at the
    model's impact map of a touchdown state, for both knees."""
    for knee in ("CK", "RK"):
        m = models[knee]
        b = GaitBuilder(m, HEEL_TOE)
        imp = HEEL_TOE.impact(index)
        before = HEEL_TOE.phases[index]
        after = HEEL_TOE.phases[(index + 1) % 4]
        prm = b.nlp_parameters(StepTask(1.0, STEP))
        ca_, cb = b.chart(before), b.chart(after)
        X, dX = _touchdown_state(m, b, ca_, imp, prm)
        dXp, lam_side, lam_other = (np.array(x).ravel() for x in m.impact_map(imp.side, imp.mode, imp.other_mode)(X, dX))
        P = np.array(m.relabel()) if imp.closing else np.eye(9)
        lam = np.r_[lam_other, lam_side] if imp.side == "R" else np.r_[lam_side, lam_other]
        tr = b.transition(HEEL_TOE.transition_name(index), before, after)
        cm, cp = list(ca_.coords), list(cb.coords)
        res = np.array(tr.residual(X[cm], dX[cm], (P @ X)[cp], (P @ dXp)[cp], lam, prm)).ravel()
        np.testing.assert_allclose(res, 0, atol=1e-9)
        assert np.abs(lam).max() > 1e-3  # a real impact, not a trivial zero


def _touchdown_state(m, b, chart, imp, prm):
    """A state of ``chart`` at the impact's touchdown: solve for the chart coordinates that
    put the landing contact at its anchor (Newton on the touchdown residual), moving down."""
    import casadi as ca
    y = ca.SX.sym("y", chart.ny)
    X = chart.state_map(y, ca.DM.zeros(chart.ny), ca.DM.zeros(chart.ny), prm)[0]
    Xs = ca.SX.sym("X", 9)
    res = ca.Function("td", [Xs, b.prm], [b._touchdown(imp, Xs)])(X, prm)
    y_ref = _sample(chart.contacts, np.random.default_rng(0))[0]
    sol = ca.nlpsol("s", "ipopt", {"x": y, "f": ca.sumsqr(y - y_ref), "g": res},
                    {"ipopt.print_level": 0, "print_time": False, "ipopt.tol": 1e-12})
    y0 = np.array(sol(x0=y_ref, lbg=0, ubg=0)["x"]).ravel()
    v0 = np.random.default_rng(1).uniform(-0.5, 0.5, chart.ny)
    Xn, dXn, _ = (np.array(x).ravel() for x in chart.state_map(y0, v0, np.zeros(chart.ny), prm))
    assert np.abs(np.array(ca.Function("r", [y], [res])(y0)).ravel()).max() < 1e-12
    return Xn, dXn


def test_classify_names_what_touches_down_and_what_leaves():
    imp = classify("t", ContactSet("toe", "none"), ContactSet("toe", "heel"), "impact", closing=True)
    assert (imp.side, imp.mode, imp.other_mode, imp.landing, imp.leaving) == ("R", "heel", "toe", ("heel",), ())
    imp = classify("t", ContactSet("flat", "none"), ContactSet("none", "flat"), "impact", closing=True)
    assert imp.leaving == ("heel", "toe") and imp.landing == ("heel", "toe") and imp.other_mode is None
    imp = classify("t", ContactSet("heel", "none"), ContactSet("flat", "none"), "impact", closing=False)
    assert imp.side == "L" and imp.landing == ("toe",) and not imp.new_contact
    assert classify("t", ContactSet("flat", "toe"), ContactSet("toe", "none"), "continuous", False) is None
    with pytest.raises(ContactError, match="t: foot R goes none → flat, which needs an impact"):
        classify("t", ContactSet("flat", "none"), ContactSet("flat", "flat"), "continuous", False)
    # flight: both feet in the air; a take-off is continuous, a landing from flight an impact
    # of the landing foot alone (nothing else leaves)
    assert ContactSet("none", "none").flight and ContactSet("none", "none").coordinates == tuple(range(9))
    assert classify("t", ContactSet("toe", "none"), ContactSet("none", "none"), "continuous", False) is None
    imp = classify("t", ContactSet("none", "none"), ContactSet("none", "heel"), "impact", closing=True)
    assert (imp.side, imp.mode, imp.other_mode, imp.landing, imp.leaving) == ("R", "heel", None, ("heel",), ())
    with pytest.raises(ContactError, match="t: foot R goes none → flat, which needs an impact"):
        classify("t", ContactSet("none", "none"), ContactSet("none", "flat"), "continuous", True)


def test_gait_files_round_trip_and_bad_keys_are_named(tmp_path):
    """A gait file gives the same gait as its data; the solve JSON's definition rebuilds it;
    unknown or missing keys and impossible sequences are named."""
    path = tmp_path / "g.toml"
    path.write_text('name = "x"\n[[phases]]\nname = "ss"\ncontact_L = "flat"\ncontact_R = "none"\n'
                    'duration = [0.3, 0.9]\n[[phases]]\nname = "toe"\ncontact_L = "toe"\ncontact_R = "none"\n'
                    'duration = [0.05, 0.5]\n[[transitions]]\nkind = "continuous"\n[[transitions]]\n'
                    'kind = "impact"\n[constraints]\nclearance = 0.02\n')
    g = load_gait(path)
    assert [p.contacts for p in g.phases] == [ContactSet("flat", "none"), ContactSet("toe", "none")]
    assert g.constraints.clearance == 0.02 and g.impact(1).leaving == ("toe",)
    assert gait_from_dict(g.as_dict()) == g
    for text, needle in [('name="x"\ncolour=1\n', "unknown key 'colour'"),
                         ('name="x"\n[[phases]]\nname="a"\ncontact_L="flat"\n[[transitions]]\nkind="impact"\n',
                          "missing key 'contact_R'"),
                         ('name="x"\n[[phases]]\nname="a"\ncontact_L="flat"\ncontact_R="none"\n'
                          '[[transitions]]\nkind="continuous"\n', "must end with an impact"),
                         ('name="x"\n[[phases]]\nname="a"\ncontact_L="flat"\ncontact_R="none"\nduration="long"\n'
                          '[[transitions]]\nkind="impact"\n', "phases\\[0\\].duration")]:
        path.write_text(text)
        with pytest.raises(ValueError, match=needle):
            load_gait(path)


@pytest.mark.parametrize("side", ["L", "R"])
def test_anchors_are_where_a_flat_foot_on_its_footprint_has_them(models, side):
    """The heel and toe anchors are the model's heel and toe of the foot standing flat with
    its ankle over its footprint (x₀, hp): an independent check of the anchor table."""
    m = models["CK"]
    x0 = footprint(side, STEP)
    leg = np.zeros(9)
    leg[7:9] = (x0, m.params.hp + m.params.l1 + m.params.l2)  # straight legs under the hip
    for mode in ("flat", "heel", "toe"):
        np.testing.assert_allclose(np.array(m.contact_point(side, mode)(leg)).ravel(),
                                   anchor(m.params, side, mode, x0), atol=1e-12)


# heel-toe's contact order along a solved step: tests/test_verify.py (CONTACT_ORDER), on the
# default solve it verifies anyway
