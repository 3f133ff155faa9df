"""Walkable gaits: no foot touches the ground where no contact is planned, landings come
from above, and the verification sees both (issue "Walkable gaits").

Everything is measured from the CSV rows with the model's own points, never with the
builder's constraint expressions: the swing's time fraction comes from the rows' times,
heights from ``model.points`` and vertical velocities from finite differences of them.
"""
from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest

from biped.cli import exitcodes
from biped.cli import main
from conftest import check_recorded_and_rebuilt
from gaits.results import csv_text, read_trajectory
from gaits.definitions import Constraints, get_gait, with_constraints
from gaits.solve import GaitSolver, default_intervals
from gaits.verify import verify_solution

SPEED, STEP = 0.75, 0.5


def swing_heights(model, rows: dict) -> tuple[np.ndarray, np.ndarray]:
    """(σ, lowest of heel and toe [m]) of the swinging right foot at each row of the swing,
    σ = (t − t_lift-off)/(t_touchdown − t_lift-off) from the rows' times."""
    air = rows["contact_R"] == "none"
    t = rows["t"][air]
    sigma = (t - t[0]) / (t[-1] - t[0])
    names = [f"q{i}" for i in range(7)] + ["xH", "zH"]
    X = np.column_stack([rows[n] for n in names])[air]
    low = []
    for x in X:
        pts = model.points.call({"X": x})
        low.append(min(float(pts["heel_R"][1]), float(pts["toe_R"][1])))
    return sigma, np.array(low)


def rows_of(sol) -> dict:
    """The CSV's columns, as a reader of the file sees them."""
    path = io.StringIO(csv_text(sol))
    reader = list(csv.reader(path))
    header, body = reader[0], reader[1:]
    out = {}
    for j, name in enumerate(header):
        col = [r[j] for r in body]
        out[name] = np.array(col) if name in ("phase", "contact_L", "contact_R") else np.array(col, float)
    return out


@pytest.fixture(scope="module")
def default_gaits(models):
    """Default-settings solves (mesh as `biped solve`) of ss for both knees and ds-ss for CK."""
    out = {}
    for knee, gait in (("CK", "ss"), ("RK", "ss"), ("CK", "ds-ss")):
        solver = GaitSolver(models[knee], get_gait(gait), intervals=default_intervals(SPEED, STEP))
        sol = solver.solve(SPEED, STEP)
        assert sol.success
        out[knee, gait] = sol
    return out


@pytest.mark.slow
@pytest.mark.parametrize("case", [("CK", "ss"), ("RK", "ss"), ("CK", "ds-ss")])
def test_swing_foot_clears_the_ground_over_the_middle_of_the_swing(default_gaits, case):
    """Heel and toe ≥ 9 mm over the middle 80 % of the swing's duration (the issue's bound;
    the 1 cm profile is held at every row), and never below the ground."""
    sol = default_gaits[case]
    sigma, low = swing_heights(sol.model, rows_of(sol))
    middle = (sigma >= 0.1) & (sigma <= 0.9)
    assert low[middle].min() >= 0.009
    assert low[middle].min() >= Constraints.clearance - 1e-8  # c over [r, 1 − r], r = 0.1
    assert low.min() >= -1e-9


@pytest.mark.slow
@pytest.mark.parametrize("case", [("CK", "ss"), ("RK", "ss"), ("CK", "ds-ss")])
def test_landing_foot_arrives_from_above(default_gaits, case):
    """Heel and toe of the landing foot move down (or not at all) just before the impact:
    ż = (z(X + ε·Ẋ) − z(X − ε·Ẋ))/(2ε) of the model's points at the last row."""
    sol = default_gaits[case]
    rows = rows_of(sol)
    names = [f"q{i}" for i in range(7)] + ["xH", "zH"]
    X = np.array([rows[n][-1] for n in names])
    dX = np.array([rows[f"d{n}"][-1] for n in names])
    eps = 1e-6
    for point in ("heel_R", "toe_R"):
        z = [float(sol.model.points.call({"X": X + s * eps * dX})[point][1]) for s in (1, -1)]
        assert (z[0] - z[1]) / (2 * eps) <= 1e-7, point


@pytest.mark.slow
def test_the_optimum_leans_on_the_constraints_the_verification_checks(default_gaits):
    """The checks see the constraints where they bind: in the default CK ss gait the swing
    ankle sits at its −0.8 rad range, the swing foot on its clearance profile, and the
    landing foot arrives at zero vertical velocity at its heel or toe (margins ≈ 0, ≥ 0)."""
    rep = verify_solution(default_gaits["CK", "ss"])
    assert rep.passed, rep.failures
    for name in ("margin_ankle_range", "margin_clearance", "margin_touchdown"):
        assert -1e-6 <= rep.figures[name] <= 1e-6, name
    for name in ("margin_normal", "margin_friction", "margin_impulse_normal", "margin_liftoff"):
        assert rep.figures[name] > 1e-3, name  # slack: a broken check would read ≈ 0 or < 0


def _lowest_point(model, x: np.ndarray) -> float:
    pts = model.points.call({"X": x})
    return min(float(pts["heel_R"][1]), float(pts["toe_R"][1]))


@pytest.mark.slow
def test_verify_fails_a_swing_foot_lowered_into_the_skim_zone(default_gaits, tmp_path, capsys):
    """Turn the swing foot about its ankle in the CSV, late in the swing (σ ∈ [0.7, 0.9],
    where it comes down towards the landing), so that its lowest point sits 3 mm above the
    ground: `biped verify` must exit 3 and name the clearance."""
    from gaits.results import write_outputs
    sol = default_gaits["CK", "ss"]
    paths = write_outputs(sol, tmp_path, "g", extra={})
    assert main(["verify", str(paths["csv"])]) == exitcodes.OK
    capsys.readouterr()
    rows = rows_of(sol)
    sigma, _ = swing_heights(sol.model, rows)
    air = np.flatnonzero(rows["contact_R"] == "none")
    late = (sigma >= 0.7) & (sigma <= 0.9)
    names = [f"q{i}" for i in range(7)] + ["xH", "zH"]
    text = paths["csv"].read_text().splitlines()
    q5 = text[0].split(",").index("q5")
    turns = np.linspace(-0.3, 0.3, 601)
    for k in air[late]:
        x = np.array([rows[n][k] for n in names])
        lows = [_lowest_point(sol.model, np.r_[x[:5], x[5] + d, x[6:]]) for d in turns]
        d = turns[np.argmin(np.abs(np.array(lows) - 0.003))]
        cells = text[k + 1].split(",")
        cells[q5] = repr(float(cells[q5]) + float(d))
        text[k + 1] = ",".join(cells)
    paths["csv"].write_text("\n".join(text) + "\n")
    _, low_after = swing_heights(sol.model, read_trajectory(paths["csv"]))
    assert np.all((low_after[late] > 0.002) & (low_after[late] < 0.005))  # skimming, not through the floor
    assert main(["verify", str(paths["csv"])]) == exitcodes.UNVERIFIED
    assert "margin_clearance" in capsys.readouterr().err


def test_switched_off_constraints_are_not_judged(models):
    """A gait built without CoP or clearance is not failed for them (12 intervals)."""
    gait = with_constraints(get_gait("ss"), cop=False, clearance=None)
    sol = GaitSolver(models["CK"], gait, intervals=12).solve(SPEED, STEP)
    assert sol.success
    rep = verify_solution(sol, closed_loop=False)
    assert "margin_cop" not in rep.figures and "margin_clearance" not in rep.figures
    assert "margin_between_clearance" not in rep.figures
    assert "margin_ground" in rep.figures and "margin_friction" in rep.figures


def test_the_clearance_profile():
    """h_min(σ) = c over [r, 1 − r], 0 at lift-off and touchdown, rising monotonically, and
    twice continuously differentiable (finite differences of its slope and curvature stay
    bounded across σ = r, where a kink would show as a jump)."""
    c = Constraints()
    s = np.linspace(0, 1, 2001)
    h = np.array([float(c.required_clearance(x)) for x in s])
    assert h[0] == 0 and h[-1] == 0
    assert np.allclose(h[(s >= 0.1) & (s <= 0.9)], c.clearance)
    assert np.all(np.diff(h[s <= 0.5]) >= -1e-15) and np.all(np.diff(h[s >= 0.5]) <= 1e-15)
    ds = s[1] - s[0]
    slope = np.diff(h) / ds
    assert np.abs(np.diff(slope)).max() / ds < 60 * c.clearance / c.clearance_ramp**2  # S'' ≤ 5.8
    with pytest.raises(ValueError, match="clearance_ramp"):
        Constraints(clearance_ramp=0.6)


def test_clearance_on_the_command_line(tmp_path, capsys):
    """--clearance sets the profile's height and is recorded, and `none` switches it off;
    a bad value exits 2 naming the option."""
    assert main(["solve", "--clearance", "abc"]) == exitcodes.BAD_INPUT
    assert "--clearance" in capsys.readouterr().err
    code = main(["solve", "--intervals", "12", "--clearance", "none", "--out", str(tmp_path), "--name", "g"])
    assert code in (exitcodes.OK, exitcodes.UNVERIFIED)
    data = json.loads((tmp_path / "g.json").read_text())
    assert data["constraints"]["clearance"] is None
    assert "margin_clearance" not in data["verification"]


def _landing_rates(sol) -> dict[str, float]:
    """ż [m/s] of the landing foot's heel and toe at the last row: central differences of
    the model's points along the row's Ẋ."""
    rows = rows_of(sol)
    names = [f"q{i}" for i in range(7)] + ["xH", "zH"]
    X = np.array([rows[n][-1] for n in names])
    dX = np.array([rows[f"d{n}"][-1] for n in names])
    eps = 1e-6
    out = {}
    for point in ("heel_R", "toe_R"):
        z = [float(sol.model.points.call({"X": X + s * eps * dX})[point][1]) for s in (1, -1)]
        out[point] = (z[0] - z[1]) / (2 * eps)
    return out


def test_a_least_landing_descent_holds_and_the_verification_checks_it(models):
    """``landing_descent`` v_min: the landing foot's heel and toe come down at least v_min just
    before the impact.  CK ss at 1.0 m/s lands grazing by default (its heel and toe slower than
    0.3 m/s, docs/robustness.md); with v_min = 0.3 m/s both come down at least that fast, and
    the verification of the default optimum under the bound reports its touchdown margin
    as the missing speed (negative) and fails."""
    import dataclasses
    speed, bound = 1.0, 0.3
    solved = {}
    for descent in (None, bound):
        gait = with_constraints(get_gait("ss"), landing_descent=descent)
        sol = GaitSolver(models["CK"], gait, intervals=default_intervals(speed, STEP)).solve(speed, STEP)
        assert sol.success
        solved[descent] = sol
    grazing, held = _landing_rates(solved[None]), _landing_rates(solved[bound])
    assert max(grazing.values()) > -bound  # the default lands slower than the bound
    assert max(held.values()) <= -bound + 1e-6, held
    strict = dataclasses.replace(solved[None], gait=with_constraints(solved[None].gait, landing_descent=bound))
    rep = verify_solution(strict)
    slowest = max(grazing.values())  # the margin is −v_min − ż of the slowest landing point
    assert rep.figures["margin_touchdown"] == pytest.approx(-bound - slowest, abs=1e-5)
    assert not rep.passed and any("touchdown" in f for f in rep.failures)
    assert verify_solution(solved[bound]).figures["margin_touchdown"] >= -1e-6


@pytest.mark.parametrize("settings, needle", [({"landing_descent": 0.0}, "landing_descent"),
                                              ({"landing_descent": -0.2}, "landing_descent"),
                                              ({"landing_descent": 0.3, "landing_down": False}, "landing_down")])
def test_a_landing_descent_must_be_positive_and_needs_landing_down(settings, needle):
    from gaits.definitions import GaitError
    with pytest.raises(GaitError, match=needle):
        Constraints(**settings)


@pytest.mark.parametrize("value", ["0", "-0.3", "fast"])
def test_bad_landing_descent_exits_2_naming_the_option(capsys, tmp_path, value):
    assert main(["solve", "--landing-descent", value, "--out", str(tmp_path)]) == exitcodes.BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert "--landing-descent" in err and len(err.splitlines()) == 1


def test_the_landing_descent_is_recorded_and_rebuilt_by_verify(capsys, tmp_path):
    """``biped solve --landing-descent`` records the bound in the JSON's constraints, and ``biped
    verify`` rebuilds it: the same rows judged with a faster bound fail, naming the touchdown."""
    # as if solved with 0.6 m/s: its rows land slower
    check_recorded_and_rebuilt(tmp_path, ["--speed", "1.0", "--landing-descent", "0.3"], "landing_descent", 0.3,
                               0.6, "touchdown", capsys)
