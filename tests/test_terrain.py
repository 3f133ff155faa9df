"""Slopes and stairs (issue 20): the ground of the task in every constraint.

The gaits' contacts, clearances and nosings are checked against the model's own points
(``BipedModel.points``) and the ground's one description (``models.terrain.Terrain``: its
height z(x), its normal, its nosings), never against the builder's expressions.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from biped.cli import exitcodes, main
from gaits.charts import make_chart
from gaits.contacts import FOOT, FOOTPRINT, ContactSet
from gaits.definitions import GAITS, with_ground
from gaits.files import gait_from_dict
from gaits.ground import NOSING_RAMP, Ground, GroundError
from gaits.solve import GaitSolver, trajectory
from gaits.trajectory import Trajectory
from models.terrain import Terrain
from conftest import require

TOL = 1e-6  # [m], Ipopt's constraint tolerance is far below
GROUNDS = {"slope+5": Ground(slope=5.0), "slope-5": Ground(slope=-5.0), "slope+10": Ground(slope=10.0),
           "slope-10": Ground(slope=-10.0), "stair+0.1": Ground(stair=0.1), "stair-0.1": Ground(stair=-0.1)}


def pts(model, X) -> dict[str, np.ndarray]:
    return {k: np.array(v).ravel() for k, v in model.points.call({"X": X}).items()}


def height(terrain: Terrain, p: np.ndarray) -> float:
    """Vertical height [m] of a point above the terrain under it (not along the normal)."""
    return float(p[1]) - terrain.height(float(p[0]))


def sole_over_nosings(terrain: Terrain, heel: np.ndarray, toe: np.ndarray) -> list[float]:
    """Height [m] of the sole (the segment heel–toe) above each nosing it spans."""
    out = []
    for x, z in terrain.nosings():
        if min(heel[0], toe[0]) <= x <= max(heel[0], toe[0]):
            s = (x - heel[0]) / (toe[0] - heel[0])
            out.append(heel[1] + s * (toe[1] - heel[1]) - z)
    return out


def swing_need(c, t: np.ndarray, air: np.ndarray) -> np.ndarray:
    """h_min(σ) [m] at each row of a swing (σ its fraction of the swing's time), 0 elsewhere."""
    need = np.zeros(len(t))
    rows = np.flatnonzero(air)
    if rows.size:
        t0, t1 = t[rows[0]], t[rows[-1]]
        need[rows] = [float(c.required_clearance((t[k] - t0) / (t1 - t0))) for k in rows]
    return need


def ground_checks(model, gait, tr: Trajectory, step: float) -> dict[str, float]:
    """From the model's points: the worst contact error [m, rad] (points on the ground on
    it, a flat foot at the ground's angle), the least height of the points off the ground
    above the terrain, the least clearance of a swinging heel or toe over its need, and
    the least height of a swinging sole above a nosing over its need."""
    terrain = gait.ground.terrain(model.params, step)
    c = gait.constraints
    out = dict(contact=0.0, off_ground=np.inf, clearance=np.inf, nosing=np.inf, nosings_spanned=0)
    need = {s: swing_need(c, tr.t, np.asarray(getattr(tr, f"contact_{s}")) == "none") for s in "LR"}
    for k in range(len(tr.t)):
        P = pts(model, tr.X[k])
        for side in "LR":
            mode = str(getattr(tr, f"contact_{side}")[k])
            on = {"flat": ("heel", "toe"), "heel": ("heel",), "toe": ("toe",), "none": ()}[mode]
            for n in on:
                out["contact"] = max(out["contact"], abs(height(terrain, P[f"{n}_{side}"])))
            if mode == "flat":
                out["contact"] = max(out["contact"], abs(tr.X[k][FOOT[side]] - terrain.slope))
            for n in {"heel", "toe"} - set(on):
                out["off_ground"] = min(out["off_ground"], height(terrain, P[f"{n}_{side}"]))
            if mode == "none":
                for n in ("heel", "toe"):
                    out["clearance"] = min(out["clearance"], height(terrain, P[f"{n}_{side}"]) - need[side][k])
                spans = sole_over_nosings(terrain, P[f"heel_{side}"], P[f"toe_{side}"])
                out["nosings_spanned"] += len(spans)
                out["nosing"] = min([out["nosing"], *[h - need[side][k] for h in spans]])
    return out


# ------------------------------------------------------------------ the description
def test_footprints_lie_on_the_terrain_a_step_apart_along_it(params):
    d = 0.55
    for g in GROUNDS.values():
        t = g.terrain(params, d)
        feet = [np.array(g.footprint(k, d)) for k in (-1, 0, 1)]
        for f in feet:
            assert abs(f[1] - t.height(f[0])) < 1e-12
        if g.slope:  # along the ground: the distance between footprints
            assert all(abs(np.linalg.norm(b - a) - d) < 1e-12 for a, b in zip(feet, feet[1:]))
        else:  # stairs: a run of d and a rise of H per footprint
            assert all(np.allclose(b - a, (d, g.stair)) for a, b in zip(feet, feet[1:]))


def test_risers_sit_midway_between_rear_toe_and_front_heel(params):
    d, g = 0.6, Ground(stair=0.12)
    (x0, h0), (x1, h1) = g.terrain(params, d).risers
    assert h0 == h1 == 0.12
    rear_toe, front_heel = -d + params.Lp - params.lp, -params.lp
    assert abs(x0 - 0.5 * (rear_toe + front_heel)) < 1e-12 and abs(x1 - x0 - d) < 1e-12
    assert g.terrain(params, d).height(0.0) == 0.0


@pytest.mark.parametrize("name", ["slope+10", "slope-5", "stair+0.1", "stair-0.1"])
def test_charts_put_the_contacts_on_the_terrain(models, name):
    """X(y) of every contact set, at random y: the model's contact points on Terrain's z(x),
    a flat foot at the slope's angle (its heel and toe both on the ground)."""
    g, rng, d = GROUNDS[name], np.random.default_rng(3), 0.5
    t = g.terrain(models["CK"].params, d)
    for knee, m in models.items():
        for L, R in (("flat", "none"), ("heel", "none"), ("toe", "none"), ("flat", "flat"), ("heel", "toe")):
            cs = ContactSet(L, R)
            ch = make_chart(m, cs, [ca.SX.sym("p", 0)], ca.SX(d), g)
            for _ in range(3):
                y = rng.uniform(-0.3, 0.3, ch.ny)
                X = np.array(ch.state_map(y, np.zeros(ch.ny), np.zeros(ch.ny), [])[0]).ravel()
                P = pts(m, X)
                for side in cs.grounded:
                    on = {"flat": ("heel", "toe"), "heel": ("heel",), "toe": ("toe",)}[cs.mode(side)]
                    for n in on:
                        assert abs(height(t, P[f"{n}_{side}"])) < 1e-9, (knee, cs, side, n)
                    k = FOOTPRINT[side]
                    heel_x = P[f"heel_{side}"][0] if "heel" in on else None
                    if heel_x is not None and g.stair:  # on footprint k's tread
                        assert abs(P[f"heel_{side}"][1] - k * g.stair) < 1e-9


def test_the_stair_profile_is_never_below_the_stairs_and_covers_a_spanned_nosing(params):
    """Φ (the builder's least height of a foot on stairs) ≥ z(x) of Terrain under heel and
    toe; a level foot at Φ + 1 mm that spans a nosing is above it (sampled densely)."""
    d = 0.5
    for H in (0.1, -0.15):
        g = Ground(stair=H)
        t = g.terrain(params, d)
        heel, toe = ca.SX.sym("h", 2), ca.SX.sym("t", 2)
        phi = ca.Function("phi", [heel, toe], [g.profile(params, d, heel, toe)])
        for xh in np.linspace(-d - 0.2, d + 0.2, 2001):
            xt = xh + float(params.Lp)
            floor = float(phi([xh, 0], [xt, 0]))
            assert floor >= t.height(xh) - 1e-12 and floor >= t.height(xt) - 1e-12
            spans = sole_over_nosings(t, np.array([xh, floor + 1e-3]), np.array([xt, floor + 1e-3]))
            assert all(h > 0 for h in spans), (H, xh)


def test_the_verification_sees_a_sole_cutting_a_nosing(params):
    """A level sole 5 cm above the lower tread and 1 cm below the upper one, spanning the
    riser: its heel is above the tread under it, its toe is not; raised 2 cm both are, and a
    sole tilted so that both ends clear their treads but its middle passes under the nosing
    still fails (``gaits.margins``' nosing heights)."""
    from gaits.margins import nosing_heights, terrain_height

    t = Ground(stair=0.06).terrain(params, 0.5)
    x, z = t.nosings()[1]  # z = 0.06 (rise) above tread 0
    heel, toe = np.array([x - 0.1, z - 0.01]), np.array([x + 0.1, z - 0.01])
    assert terrain_height(t, heel) > 0 > terrain_height(t, toe) and nosing_heights(t, heel, toe)[0] < 0
    assert min(nosing_heights(t, heel + (0, 0.02), toe + (0, 0.02))) > 0
    heel, toe = np.array([x - 0.01, z - 0.06 + 0.01]), np.array([x + 0.2, z + 0.01])  # a steep sole
    mid = heel[1] + (toe[1] - heel[1]) * (x - heel[0]) / (toe[0] - heel[0])
    assert terrain_height(t, heel) > 0 and terrain_height(t, toe) > 0 and mid < z
    assert nosing_heights(t, heel, toe)[0] == pytest.approx(mid - z) and mid - z < 0


def test_bad_ground_is_refused_naming_the_option(params):
    with pytest.raises(GroundError, match="--slope"):
        Ground(slope=45.0)
    with pytest.raises(GroundError, match="--slope and --stair"):
        Ground(slope=5.0, stair=0.1)
    with pytest.raises(GroundError, match="--stair"):
        Ground(stair=0.9).check_reach(params)
    with pytest.raises(GroundError, match="--stair"):
        Ground(stair=0.1).terrain(params, float(params.Lp))  # no room for a foot on a tread


@pytest.mark.parametrize("argv, option", [(["--slope", "45"], "--slope"), (["--slope", "-50"], "--slope"),
                                          (["--stair", "0.9"], "--stair"),
                                          (["--slope", "5", "--stair", "0.1"], "--slope and --stair"),
                                          (["--stair", "0.1", "--step", "0.2"], "--stair")])
def test_the_cli_exits_2_naming_the_option(tmp_path, capsys, argv, option):
    code = main(["solve", *argv, "--out", str(tmp_path)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == exitcodes.BAD_INPUT and len(err) == 1 and option in err[0]


def test_a_terrain_table_in_a_gait_file_round_trips():
    g = with_ground(GAITS["ss"], Ground(stair=-0.1))
    again = gait_from_dict(json.loads(json.dumps(g.as_dict())))
    assert again == g and again.ground.stair == -0.1
    with pytest.raises(ValueError, match="terrain"):
        gait_from_dict({**g.as_dict(), "terrain": {"slop": 3}})


# ------------------------------------------------------------------ solves, small mesh
@pytest.fixture(scope="module")
def small_solves(models):
    out = {}
    for name in ("slope+10", "stair+0.1", "stair-0.1"):
        gait = with_ground(GAITS["ss"], GROUNDS[name])
        sol = GaitSolver(models["CK"], gait, intervals=20).solve(0.75, 0.5)
        out[name] = (models["CK"], gait, sol)
    return out


@pytest.mark.parametrize("name", ["slope+10", "stair+0.1", "stair-0.1"])
def test_small_mesh_gaits_stand_on_and_clear_the_terrain(small_solves, name):
    m, gait, sol = small_solves[name]
    assert sol.success
    checks = ground_checks(m, gait, Trajectory.from_solution(trajectory(sol)), 0.5)
    assert checks["contact"] < 1e-9
    assert checks["off_ground"] > -TOL and checks["clearance"] > -TOL and checks["nosing"] > -TOL
    if GROUNDS[name].stair:  # the swinging sole does pass over the nosings
        assert checks["nosings_spanned"] > 0


#: loose re-simulation thresholds for ``biped verify`` of the 20-interval gait: only the
#: constraint margins are judged (the coarse mesh re-simulates to about 1e-3)
MARGINS_ONLY = ["--max-local-error", "1", "--max-closed-loop-error", "10", "--between-tolerance", "1"]


def _sole_through_the_nosing(m, X0: np.ndarray, x_nose: float, z_nose: float) -> np.ndarray:
    """X0 with the swing (right) thigh, shin and foot turned so that the sole rises at 20°
    with its toe 6 cm past the nosing and 1.5 cm above the upper tread: heel and toe each
    clear the tread under them, the sole passes 7 mm under the nosing's corner."""
    X, beta = X0.copy(), math.radians(20.0)
    X[5] = beta  # the foot's absolute angle: the sole's inclination
    target = np.array([x_nose + 0.06, z_nose + 0.015])
    for _ in range(30):  # Newton on (q3, q4) for the toe, finite-difference Jacobian
        r = pts(m, X)["toe_R"] - target
        J = np.column_stack([(pts(m, X + 1e-7 * np.eye(9)[i])["toe_R"] - pts(m, X)["toe_R"]) / 1e-7 for i in (3, 4)])
        X[[3, 4]] -= np.linalg.solve(J, r)
        if np.linalg.norm(r) < 1e-12:
            break
    return X


def test_a_sole_through_the_nosing_fails_verify_naming_clearance(small_solves, tmp_path, capsys):
    """The +0.1 m stair gait (20 intervals, verified by ``biped verify`` on its margins); its CSV
    with one swing row edited so that the heel and the toe each clear the tread under them by
    more than the clearance asks, but the sole between them cuts the upper nosing's corner: only
    the nosing height can see it, and ``biped verify`` exits 3 naming the clearance margin."""
    from gaits.results import write_outputs

    m, gait, sol = small_solves["stair+0.1"]
    write_outputs(sol, tmp_path, "up")
    assert main(["verify", str(tmp_path / "up.csv"), *MARGINS_ONLY]) == exitcodes.OK
    tr = Trajectory.from_csv(tmp_path / "up.csv")
    terrain = tr.gait.ground.terrain(m.params, tr.step)
    x_nose, z_nose = terrain.nosings()[1]
    k = next(k for k in range(len(tr.t)) if pts(m, tr.X[k])["toe_R"][0] > x_nose + 0.06)
    assert tr.contact_R[k] == "none"
    X = _sole_through_the_nosing(m, tr.X[k], x_nose, z_nose)
    P, need = pts(m, X), 0.01  # h_min ≤ the clearance, 1 cm
    assert height(terrain, P["toe_R"]) > need + 0.004 and height(terrain, P["heel_R"]) > need + 0.004
    (under,) = sole_over_nosings(terrain, P["heel_R"], P["toe_R"])
    assert under < -0.005
    lines = (tmp_path / "up.csv").read_text().splitlines()
    header, row = lines[0].split(","), lines[1 + k].split(",")
    for i in (3, 4, 5):
        row[header.index(f"q{i}")] = repr(float(X[i]))
    lines[1 + k] = ",".join(row)
    (tmp_path / "bad.csv").write_text("\n".join(lines) + "\n")
    (tmp_path / "bad.json").write_text((tmp_path / "up.json").read_text())
    capsys.readouterr()
    assert main(["verify", str(tmp_path / "bad.csv"), *MARGINS_ONLY]) == exitcodes.UNVERIFIED
    assert "margin_clearance" in capsys.readouterr().err


# ------------------------------------------------------------------ make terrain's gaits
RESULTS = Path(__file__).resolve().parents[1] / "results" / "terrain"


def terrain_results() -> list[tuple[str, str]]:
    """(csv, status) of every row of results/terrain/summary.csv (``make terrain``)."""
    import csv

    if not (RESULTS / "summary.csv").exists():
        return []
    with open(RESULTS / "summary.csv", newline="") as fh:
        return [(r["csv"], r["verified"]) for r in csv.DictReader(fh)]


@pytest.mark.parametrize("name, verified", terrain_results())
def test_make_terrains_gaits_stand_on_and_clear_their_ground(name, verified):
    """Every verified gait of results/terrain (all knees, criteria, gaits and grounds that
    ``make terrain`` solved) against the model's own points on its JSON's ground: the contacts
    on the terrain, heel and toe above it, the swing's clearance and the nosings cleared."""
    if verified != "True":
        pytest.skip(f"{name}: not verified (a row of summary.csv with its status)")
    tr = Trajectory.from_csv(RESULTS / name)
    assert not tr.gait.ground.is_level or "level" in name
    checks = ground_checks(tr.model(), tr.gait, tr, tr.step)
    assert checks["contact"] < 1e-9
    assert checks["off_ground"] > -TOL and checks["clearance"] > -TOL and checks["nosing"] > -TOL
    if tr.gait.ground.stair:
        assert checks["nosings_spanned"] > 0


# ------------------------------------------------------------------ one default solve (slow)
@pytest.fixture(scope="module")
def stair_solve(tmp_path_factory):
    """``biped solve --stair 0.1`` (CK, ss, 0.75 m/s, the default mesh): its exit code and folder."""
    out = tmp_path_factory.mktemp("stair")
    return main(["solve", "--stair", "0.1", "--out", str(out), "--name", "g"]), out


@pytest.mark.slow
def test_the_default_solve_on_stairs_verifies_and_clears_them(stair_solve):
    """`biped solve --stair 0.1` exits 0 (optimal and verified); the JSON records the ground
    and its rows stand on the stairs and clear them (the nosings too), by the model's points."""
    code, out = stair_solve
    assert code == exitcodes.OK
    data = json.loads((out / "g.json").read_text())
    assert data["verification"]["passed"] and data["gait_definition"]["terrain"] == {"slope": 0.0, "stair": 0.1}
    tr = Trajectory.from_csv(out / "g.csv")
    checks = ground_checks(tr.model(), tr.gait, tr, tr.step)
    assert checks["contact"] < 1e-9 and checks["nosings_spanned"] > 0
    assert checks["off_ground"] > -TOL and checks["clearance"] > -TOL and checks["nosing"] > -TOL


# ------------------------------------------------------------------ MuJoCo
@pytest.mark.parametrize("ground", [Ground(slope=10.0), Ground(slope=-5.0), Ground(stair=0.1), Ground(stair=-0.15)])
def test_mujoco_builds_the_same_ground(params, ground):
    """MuJoCo's floor of ``biped export``'s model, found by casting rays down onto it, is
    Terrain's z(x) (between the risers)."""
    mujoco = require("mujoco")
    from models.mjcf import mjcf_xml

    d = 0.5
    terrain = ground.terrain(params, d, count=5)
    model = mujoco.MjModel.from_xml_string(mjcf_xml(params, "CK", terrain=terrain))
    data = mujoco.MjData(model)
    data.qpos[model.joint("hip_x").qposadr[0]] = 100.0  # the robot out of the rays' way
    mujoco.mj_forward(model, data)
    risers = [x for x, _ in terrain.risers]
    for x in np.linspace(-0.6, 2.0, 53):
        if any(abs(x - r) < 1e-3 for r in risers):
            continue
        geom = np.zeros(1, np.int32)
        dist = mujoco.mj_ray(model, data, np.array([x, 0.0, 3.0]), np.array([0.0, 0.0, -1.0]), None, 1, -1, geom)
        assert abs((3.0 - dist) - terrain.height(x)) < 1e-9, x


@pytest.mark.slow
def test_the_default_ss_gait_walks_10_steps_in_mujoco_up_the_stairs(stair_solve):
    """The default CK ss gait on +0.1 m stairs replayed (PD) in MuJoCo on the same stairs:
    10 steps, no fall, the last stance sole on the tenth tread (1.0 m up).  (make terrain's
    replays cover RK and +10°, docs/terrain.md.)"""
    require("mujoco")
    code, out = stair_solve
    assert code == exitcodes.OK
    assert main(["replay", str(out / "g.csv"), "--out", str(out), "--steps", "10"]) == exitcodes.OK
    rep = json.loads((out / "g_replay.json").read_text())
    assert rep["completed"] and rep["steps_completed"] >= 10 and not rep["fell"]
    assert rep["stance_sole_z"] == pytest.approx(1.0, abs=0.01)


@pytest.mark.slow  # a coarse solve and its verification
def test_a_gait_file_terrain_table_is_solved_recorded_and_rebuilt(tmp_path):
    """``--gait FILE.toml`` with a [terrain] table: the JSON records it, verify and the rows
    read it back (a coarse solve: not verified, so exit 3 is fine; the ground is what counts)."""
    text = ('name = "ss-up"\n[[phases]]\nname = "ss"\ncontact_L = "flat"\ncontact_R = "none"\n'
            'end_grading = 0.5\n[[transitions]]\nkind = "impact"\n[terrain]\nslope = 3.0\n')
    (tmp_path / "up.toml").write_text(text)
    code = main(["solve", "--gait", str(tmp_path / "up.toml"), "--intervals", "16", "--refine", "none",
                 "--out", str(tmp_path), "--name", "g"])
    assert code in (exitcodes.OK, exitcodes.UNVERIFIED)
    assert json.loads((tmp_path / "g.json").read_text())["gait_definition"]["terrain"] == {"slope": 3.0, "stair": 0.0}
    tr = Trajectory.from_csv(tmp_path / "g.csv")
    assert tr.gait.ground == Ground(slope=3.0)
    checks = ground_checks(tr.model(), tr.gait, tr, tr.step)
    assert checks["contact"] < 1e-9 and checks["clearance"] > -TOL


# ------------------------------------------------------------------ the batches
def test_compare_sweep_and_codesign_take_the_terrain_options(tmp_path, monkeypatch):
    """``--slope``/``--stair`` on the batches reach every series' gait (the solver's, as the
    workers rebuild it) and the codesign task's; no option: the gait's own ground."""
    import biped.batch.codesign
    import biped.batch.executor
    import biped.figures.comparison
    from biped.batch.executor import series_solver
    from gaits.files import resolve_gait

    seen = {}
    monkeypatch.setattr(biped.batch.executor, "run_all", lambda series, *a, **kw: seen.setdefault("s", series) and [])
    monkeypatch.setattr(biped.figures.comparison, "comparison_figures", lambda *a, **kw: [])
    monkeypatch.setattr(biped.figures.comparison, "param_sweep", lambda *a, **kw: None)
    monkeypatch.setattr(biped.batch.codesign, "run_codesign", lambda task, *a, **kw: seen.setdefault("c", task) and 1 / 0)
    for argv, ground in ((["compare", "--speeds", "0.6", "--slope", "-5"], Ground(slope=-5.0)),
                         (["sweep", "--param", "m3", "--values", "50", "--stair", "0.1"], Ground(stair=0.1)),
                         (["compare", "--speeds", "0.6"], Ground())):
        seen.clear()
        main(argv + ["--out", str(tmp_path)])
        assert seen["s"] and all(series_solver(s, 0.6).gait.ground == ground for s in seen["s"]), argv
    with pytest.raises(ZeroDivisionError):
        main(["codesign", "--speeds", "0.6", "--stair", "-0.1", "--out", str(tmp_path)])
    assert resolve_gait(seen["c"].gait, **dict(seen["c"].constraints)).ground == Ground(stair=-0.1)


@pytest.mark.slow  # two coarse solves
def test_a_sweep_on_a_slope_records_it_and_its_rows_stand_on_it(tmp_path):
    """A coarse sweep row on +5° (8 intervals: not verified, exit 3 is fine): the summary's
    slope column and the JSON's terrain say +5°, the row's contacts are on that slope (the
    model's points against Terrain), and it costs more than the same row on level ground."""
    import csv

    costs = {}
    for slope in ("5", "0"):
        out = tmp_path / slope
        code = main(["sweep", "--param", "m3", "--values", "50", "--knee", "CK", "--slope", slope,
                     "--intervals", "8", "--refine", "none", "--workers", "1", "--out", str(out)])
        assert code in (exitcodes.OK, exitcodes.UNVERIFIED)
        with open(out / "summary.csv", newline="") as fh:
            (row,) = list(csv.DictReader(fh))
        assert float(row["slope"]) == float(slope) and float(row["stair"]) == 0.0
        costs[slope] = float(row["cost"])
        data = json.loads((out / row["csv"]).with_suffix(".json").read_text())
        assert data["gait_definition"]["terrain"] == {"slope": float(slope), "stair": 0.0}
        tr = Trajectory.from_csv(out / row["csv"])
        assert ground_checks(tr.model(), tr.gait, tr, tr.step)["contact"] < 1e-9
    assert costs["5"] > 1.5 * costs["0"]  # lifting the body 4.4 cm per step costs torque


# ------------------------------------------------------------------ the computed-torque replay
@pytest.mark.parametrize(("knee", "name"), [("CK", "slope+10"), ("CK", "slope-5"), ("CK", "stair+0.1"),
                                            ("RK", "level")])
def test_computed_torque_wrench_rows_are_the_margins_on_the_terrain(models, knee, name):
    """The replay QP's W·λ ≥ 0 rows on the plan's ground equal the verification's normal,
    friction and CoP margins on the same Terrain (margin 0), for random states and wrenches;
    and a force along the tread's normal has no tangential part: both friction rows are μ·|F|.
    (The level case, on RK, was tests/test_mujoco.py's test_wrench_rows_are_the_margins.)"""
    require("mujoco")
    from biped.replay.computed_torque import wrench_rows
    from biped.replay.control import Terms
    from conftest import random_state
    from gaits.definitions import Constraints
    from gaits.margins import wrench_margins

    model = models[knee]
    terrain = GROUNDS.get(name, Ground()).terrain(model.params, 0.5)
    terms, c, rng = Terms(model), Constraints(), np.random.default_rng(5)
    for _ in range(6):
        X, dX = random_state(rng)
        dyn = terms.dynamics(X, dX)
        for side in ("L", "R"):
            for mode in ("flat", "heel", "toe"):
                F = rng.uniform(-300, 300, 3 if mode == "flat" else 2)
                rows = wrench_rows(mode, c.mu, dyn, side, margin=0.0, terrain=terrain) @ F
                m = wrench_margins(model, c, side, mode, X, F, terrain)
                assert rows[0] == pytest.approx(m["normal"], abs=1e-9)
                assert rows[1:3].min() == pytest.approx(m["friction"], abs=1e-9)
                if mode == "flat":
                    assert rows[3:].min() == pytest.approx(m["cop"], abs=1e-9)
                push = 100.0 * np.array(terrain.normal(0.0))  # along the normal
                rows = wrench_rows(mode, c.mu, dyn, side, terrain=terrain)[:3, :2] @ push
                assert rows == pytest.approx([100.0, 100.0 * c.mu, 100.0 * c.mu], abs=1e-9)


def test_a_free_step_on_stairs_keeps_room_for_the_foot_on_its_tread(params):
    """With ``--step free`` on stairs the first phase holds d − Lp ≥ 2w + 1 mm at its start
    node (evaluated at two step lengths: d − Lp whatever the state), so the optimum's stairs
    can be built (Ground.terrain refuses d ≤ Lp + 2w); none on a slope or a fixed step."""
    from gaits.builder import GaitBuilder
    from gaits.design import Design
    from gaits.ground import TREAD_MARGIN
    from models import BipedModel

    free = Design.make(params, step=(0.2, 1.0))
    for ground, design, expect in ((Ground(stair=-0.1), free, True), (Ground(slope=5.0), free, False),
                                   (Ground(stair=0.1), None, False)):
        b = GaitBuilder(BipedModel("CK", params), with_ground(GAITS["ss"], ground), "torque", design)
        phase, _ = b.phase(b.gait.phases[0], 4)
        rules = [c for c in phase.constraints if c.name == "stair_tread_room"]
        assert bool(rules) == expect, ground
        if expect:
            (rule,) = rules
            assert rule.where == "start" and rule.lb == pytest.approx(2 * NOSING_RAMP + TREAD_MARGIN)
            n_in = rule.fn.n_in()
            for d in (0.3, 0.7):
                args = [np.zeros(rule.fn.size_in(i)) for i in range(n_in)]
                args[n_in - 1] = d  # the phase's last input: the static vector θ_step
                assert float(rule.fn(*args)) == pytest.approx(d - float(params.Lp))
    with pytest.raises(GroundError, match="--stair"):  # what the rule keeps away from
        Ground(stair=-0.1).terrain(params, float(params.Lp) + 2 * NOSING_RAMP)


def test_make_terrains_table_gathers_the_compare_rows(tmp_path):
    """results/terrain/summary.csv from the compare folders: the knees' share is the two knee
    shares' sum, RK/CK the cost over CK's (torque) on the same gait and ground, a peak on the
    200 N·m bound is said to bind, and an unconverged row stays a row without a ratio."""
    import matplotlib

    matplotlib.use("Agg")
    from biped.batch.summary import SUMMARY_COLUMNS, read_summary, write_summary
    from biped.studies.terrain import write_summary as write_terrain
    from models import JOINTS

    def row(knee, criterion, cost, peak, success=True, **ground):
        r = dict.fromkeys(SUMMARY_COLUMNS, "")
        r.update(knee=knee, criterion=criterion, gait="ss", speed=0.75, step=0.5, intervals=40,
                 slope=ground.get("slope", 0.0), stair=ground.get("stair", 0.0), success=success,
                 status="Solve_Succeeded" if success else "Maximum_Iterations_Exceeded",
                 verified=success, cost=cost, csv=f"trajectories/{knee}.csv")
        r.update({f"share_{j}": 0.1 for j in JOINTS}, share_knee_L=0.25, share_knee_R=0.05)
        r.update({f"peak_{j}": 50.0 for j in JOINTS}, peak_knee_L=peak)
        return r

    for folder, rows in (("level", [row("CK", "torque", 600.0, 120.0), row("RK", "torque", 690.0, 130.0)]),
                         ("stair0.1", [row("CK", "torque", 5000.0, 200.0, stair=0.1),
                                       row("RK", "joint-torque", 1.0, 1.0, False, stair=0.1)])):
        (tmp_path / "ss" / folder).mkdir(parents=True)
        write_summary(rows, tmp_path / "ss" / folder / "summary.csv")
    (tmp_path / "replay").mkdir()
    (tmp_path / "replay" / "CK_ss_stair0.1.json").write_text(json.dumps(dict(
        knee="CK", gait="ss", terrain={"slope": 0.0, "stair": 0.1}, control="pd", steps_requested=10,
        steps_completed=10, completed=True, fell_at=None, mean_speed=0.75)))
    got = read_summary(write_terrain(tmp_path))
    (walk,) = read_summary(tmp_path / "replay.csv")
    assert (walk["name"], walk["stair"], walk["steps_completed"], walk["completed"]) == ("CK_ss_stair0.1", "0.1", "10", "True")
    assert [(r["stair"], r["knee"], r["criterion"]) for r in got] == [
        ("0.0", "CK", "torque"), ("0.0", "RK", "torque"), ("0.1", "CK", "torque"), ("0.1", "RK", "joint-torque")]
    assert float(got[1]["ratio_to_ck"]) == pytest.approx(1.15) and float(got[0]["knee_share"]) == pytest.approx(0.3)
    assert [r["at_bound"] for r in got] == ["False", "False", "True", "False"]
    assert got[3]["status"] == "Maximum_Iterations_Exceeded" and got[3]["ratio_to_ck"] == "nan"
    assert got[2]["peak_joint"] == "knee_L" and (tmp_path / "cost_vs_terrain.png").stat().st_size > 10_000
