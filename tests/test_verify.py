"""Independent verification: an integrator, not the transcription, judges the gait."""
from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from biped.cli import exitcodes
from biped.cli import main
from gaits.definitions import GAITS, get_gait
from gaits.guess import STARTS
from gaits.solve import GaitSolver, trajectory
from gaits.verify import THRESHOLDS, Trajectory, verify_solution


@pytest.fixture(scope="module")
def solved(models):
    out = {}
    for n in (12, 24):
        s = GaitSolver(models["CK"], get_gait("ss"), intervals=n)
        sol = s.solve(0.75, 0.5)
        assert sol.success
        out[n] = (sol, Trajectory.from_solution(trajectory(sol)))
    return out


def _verify(sol, tr, **kw):
    return verify_solution(sol, tr, **kw)


def test_contact_and_margins_hold(solved):
    sol, tr = solved[24]
    rep = _verify(sol, tr, closed_loop=False)
    assert rep.figures["contact_drift"] < 1e-9
    for k, v in rep.figures.items():  # at the rows; between them 24 intervals are too coarse
        if k.startswith("margin_") and not k.startswith("margin_between_"):
            assert v >= THRESHOLDS["margin"], k


def test_local_error_converges_at_the_transcription_order(solved):
    """Halving h must shrink the re-simulation error of Hermite-Simpson by far more than 2x."""
    e12 = _verify(*solved[12], closed_loop=False).figures["local_error"]
    e24 = _verify(*solved[24], closed_loop=False).figures["local_error"]
    assert e24 < e12 / 4


def test_closed_loop_tracks_the_reference(solved):
    """Within the default threshold already on 24 intervals (measured 6.9e-3 < 1e-2); the
    local error there, 2.2e-4, is above its 1e-4: 24 intervals do not pass as a whole."""
    rep = _verify(*solved[24])
    assert rep.figures["closed_loop_error"] <= THRESHOLDS["closed_loop_error"]
    assert f"local_error = {rep.figures['local_error']:.3g} (> {THRESHOLDS['local_error']:g})" in rep.failures
    assert not any(f.startswith("closed_loop_error") for f in rep.failures)


def test_the_re_simulations_are_converged_at_their_tolerances(solved, monkeypatch):
    """The verification's figures at CVODES' tolerances (gaits.verify.INTERVAL_TOL,
    CLOSED_LOOP_TOL) are those of the same checks integrated 100× tighter, to within 1e-4 of
    each threshold: the integrator's own error judges nothing.  Measured on 24 intervals:
    every local error within 1.9e-10 (threshold 1e-4), the closed loop within 3.2e-8 (1e-2)."""
    import weakref

    import gaits.verify as V
    sol, tr = solved[24]

    def figures():
        monkeypatch.setattr(V, "_VERIFIERS", weakref.WeakKeyDictionary())  # integrators rebuilt
        rep = _verify(sol, tr)
        return rep, np.concatenate(rep.local_errors)

    rep, local = figures()
    monkeypatch.setattr(V, "INTERVAL_TOL", V.INTERVAL_TOL / 100)
    monkeypatch.setattr(V, "CLOSED_LOOP_TOL", V.CLOSED_LOOP_TOL / 100)
    tight, tight_local = figures()
    assert rep.failed == tight.failed
    np.testing.assert_allclose(local, tight_local, rtol=0, atol=1e-4 * THRESHOLDS["local_error"])
    for k in ("local_error", "closed_loop_error"):
        assert rep.figures[k] == pytest.approx(tight.figures[k], rel=0, abs=1e-4 * THRESHOLDS[k]), k


def test_the_default_mesh_passes_at_the_default_thresholds(default_solve):
    """Small meshes cannot pass (above); the default one, 40 intervals, does, every figure
    within its documented threshold."""
    code, data, _, _ = default_solve
    v = data["verification"]
    assert v["passed"] and v["failures"] == [] and code == exitcodes.OK
    for k, limit in THRESHOLDS.items():
        if not k.endswith("margin"):
            assert v[k] <= limit, k
    for k in (k for k in v if k.startswith("margin_")):
        between = k.startswith("margin_between_")
        assert v[k] >= THRESHOLDS["between_margin" if between else "margin"], k


def test_a_wrong_torque_is_caught(solved):
    sol, tr = solved[24]
    bad = dataclasses.replace(tr, G=tr.G * 1.25)  # a 25 % torque error, e.g. a wrong B
    good = _verify(sol, tr, closed_loop=False).figures["local_error"]
    rep = _verify(sol, bad, closed_loop=False, thresholds={"local_error": 10 * good})
    assert not rep.passed and rep.figures["local_error"] > 10 * good


def _printed_figures(out: str) -> dict[str, float]:
    return {k: float(v) for k, v in (line.split() for line in out.splitlines() if line.startswith("  "))}


def test_verify_cli(default_solve, tmp_path, capsys):
    """`biped verify` at its default thresholds passes the default gait with the figures of
    the solve's own verification, and exits 3 at a threshold the gait cannot meet."""
    _, data, _, folder = default_solve
    v = data["verification"]
    assert {"local_error", "closed_loop_error", "contact_drift", "midpoint_residual",
            "closed_loop_impact_velocity_error", "open_loop_phase_drift", "passed"} <= set(v)
    assert v["open_loop_phase_drift"] >= v["local_error"]  # errors accumulate without feedback
    capsys.readouterr()
    assert main(["verify", str(folder / "g.csv")]) == exitcodes.OK
    out = capsys.readouterr().out
    assert "verification passed" in out
    for k, value in _printed_figures(out).items():
        assert value == pytest.approx(v[k], rel=2e-3, abs=1e-15), k  # printed to 4 digits
    assert main(["verify", str(folder / "g.csv"), "--max-local-error", "1e-12"]) == exitcodes.UNVERIFIED
    assert "local_error" in capsys.readouterr().err


def test_verify_cli_with_an_explicit_json(default_solve, tmp_path, capsys):
    """The CSV alone cannot be verified (its summary holds the knee, gait, method, step and
    parameters); with --json PATH the same figures come out, and another gait's summary gives others."""
    _, data, _, folder = default_solve
    csv = tmp_path / "alone.csv"
    csv.write_bytes((folder / "g.csv").read_bytes())
    assert main(["verify", str(csv)]) == exitcodes.BAD_INPUT
    assert "summary JSON not found" in capsys.readouterr().err
    elsewhere = tmp_path / "meta" / "summary.json"
    elsewhere.parent.mkdir()
    elsewhere.write_bytes((folder / "g.json").read_bytes())
    assert main(["verify", str(csv), "--json", str(elsewhere)]) == exitcodes.OK
    assert _printed_figures(capsys.readouterr().out)["local_error"] == pytest.approx(
        data["verification"]["local_error"], rel=2e-3)
    wrong = dict(data, knee="RK")  # a summary of another knee: its stance ankle drifts off (0, hp)
    elsewhere.write_text(json.dumps(wrong))
    assert main(["verify", str(csv), "--json", str(elsewhere)]) == exitcodes.UNVERIFIED
    assert "contact_drift" in capsys.readouterr().err
    assert main(["verify", str(csv), "--json", str(tmp_path / "none.json")]) == exitcodes.BAD_INPUT


def test_toe_stance_is_verified_with_its_own_contact(models):
    """On a toe the re-simulation uses the toe's constraint, the drift is measured at the
    toe, and the heel's height enters the clearance margin (no CoP on a point)."""
    from gaits.definitions import SS_TOE
    sol = GaitSolver(models["CK"], SS_TOE, intervals=40, starts=STARTS[:1]).solve(0.75, 0.5)
    assert sol.success
    rep = _verify(sol, Trajectory.from_solution(trajectory(sol)))
    assert rep.figures["contact_drift"] < 1e-12
    assert rep.figures["margin_clearance"] > -1e-6 and rep.figures["margin_ground"] > -1e-6
    # the experimental toe gait does not pass on 40 intervals (local error 1.9e-3 > 1e-4; its
    # optima change with the mesh), but re-simulated as if the toe phase were flat-footed
    # the rows are far off: the verifier integrates the toe's own constraint
    from gaits.verify import Verifier, _interval_checks
    from ocp.transcription import make_transcription
    tr = Trajectory.from_solution(trajectory(sol))
    rows = np.flatnonzero(tr.contact_L == "toe")
    maps = sol.builder.coordinate_maps(0.5)

    def toe_phase_error(rows_tr):
        figures = dict(local_error=0.0, open_loop_phase_drift=0.0, midpoint_residual=0.0)
        _interval_checks(sol.model, Verifier(sol.model), make_transcription(sol.method), rows_tr, rows,
                         maps["toe"], figures)
        return figures["local_error"]
    flat = dataclasses.replace(tr, contact_L=np.where(tr.contact_L == "toe", "flat", tr.contact_L))
    assert toe_phase_error(flat) > 3 * toe_phase_error(tr)


def test_an_integrator_that_gives_up_is_a_failed_verification(solved, monkeypatch):
    import gaits.verify as V

    def gives_up(*args, **kw):
        raise RuntimeError("cvodes: too much work\nmore detail")
    monkeypatch.setattr(V, "verify", gives_up)
    rep = V.verify_solution(solved[12][0])
    assert not rep.passed and rep.figures == {}
    assert rep.failures == ["re-simulation: the integrator gave up (cvodes: too much work)"]


def test_verify_cli_bad_csv_and_an_integrator_that_gives_up(default_solve, tmp_path, capsys, monkeypatch):
    import biped.cli.solving as V  # the command's verify (gaits.verify.verify)
    _, _, _, folder = default_solve
    assert main(["verify", str(tmp_path / "none.csv"), "--json", str(folder / "g.json")]) == exitcodes.BAD_INPUT
    err = capsys.readouterr().err
    assert "none.csv: trajectory file not found" in err and len(err.strip().splitlines()) == 1

    def gives_up(*args, **kw):
        raise RuntimeError("cvodes: too much work\nmore detail")
    monkeypatch.setattr(V, "verify", gives_up)
    assert main(["verify", str(folder / "g.csv")]) == exitcodes.UNVERIFIED
    err = capsys.readouterr().err
    assert err.strip() == "biped: verification failed: the integrator gave up (cvodes: too much work)"


@pytest.mark.slow
@pytest.mark.parametrize("knee", ["CK", "RK"])
@pytest.mark.parametrize("gait", sorted(GAITS))
def test_every_built_in_gait_verifies_at_its_defaults(tmp_path, gait, knee):
    """`biped solve --gait G --knee K` at its defaults (0.75 m/s, 0.5 m, the default mesh and
    its error-driven refinement) exits 0 and its JSON records a verification that passed at
    the default thresholds, every figure within its threshold."""
    code = main(["solve", "--gait", gait, "--knee", knee, "--out", str(tmp_path), "--name", "g"])
    v = json.loads((tmp_path / "g.json").read_text())["verification"]
    assert code == exitcodes.OK and v["passed"] and v["failures"] == []
    for k, limit in THRESHOLDS.items():
        if not k.endswith("margin"):
            assert v[k] <= limit, k
    for k in (k for k in v if k.startswith("margin_")):
        assert v[k] >= THRESHOLDS["between_margin" if k.startswith("margin_between_") else "margin"], k
    if gait in CONTACT_ORDER:  # the CSV's contact columns hold each mode of the step in order
        from gaits.results import read_trajectory
        rows = read_trajectory(tmp_path / "g.csv")
        assert list(dict.fromkeys(zip(rows["contact_L"], rows["contact_R"]))) == CONTACT_ORDER[gait]


# written from the heel-toe step's description (README, docs/gaits.md), not from gaits.definitions:
# the heel/toe double support, then the stance foot on its heel, flat and on its toe, the other
# foot in the air (was tests/test_contacts.py's own solve of the same task)
CONTACT_ORDER = {"heel-toe": [("heel", "toe"), ("heel", "none"), ("flat", "none"), ("toe", "none")]}


def test_points_along_rows_are_each_rows_points(models):
    """The mapped points of a verification (gaits.margins.points_along) are the model's
    points of each row, one call per row."""
    from gaits.margins import points, points_along
    rows = np.random.default_rng(3).uniform(-0.5, 0.5, (5, 9))
    for got, X in zip(points_along(models["CK"], rows), rows):
        want = points(models["CK"], X)
        assert got.keys() == want.keys()
        for name in want:
            np.testing.assert_allclose(got[name], want[name], rtol=1e-14, atol=1e-15)
    assert points_along(models["CK"], np.zeros((0, 9))) == []


def test_contact_drift_is_the_largest_miss_of_any_row(solved):
    """The drift of rows that miss their contact: the largest |p_c − anchor|, flat-foot
    tilt or |Ac·Ẋ| over the rows, each row's taken from the model's point and Jacobian
    one by one (a wrong row, axis or contact in the mapped evaluation changes it)."""
    from gaits.contacts import FOOT, FOOTPRINT
    from gaits.verify import _contact_drift, _contacts
    sol, tr = solved[24]
    model, gait, step = sol.model, sol.gait, sol.task.step
    rng = np.random.default_rng(5)
    bad = dataclasses.replace(tr, X=tr.X + rng.normal(0, 1e-3, tr.X.shape), dX=tr.dX + rng.normal(0, 1e-2, tr.dX.shape))
    for rows in bad.phase_rows():
        want = 0.0
        for k in rows:
            for side, mode in _contacts(bad, k):
                pos = np.array(model.contact_point(side, mode)(bad.X[k])).ravel() \
                    - gait.ground.anchor(model.params, side, mode, FOOTPRINT[side], step)
                tilt = [bad.X[k][FOOT[side]] - gait.ground.angle] if mode == "flat" else []
                vel = np.array(model.contact_jacobian(side, mode)(bad.X[k])) @ bad.dX[k]
                want = max(want, np.abs(np.r_[pos, tilt]).max(), np.abs(vel).max())
        assert want > 1e-3
        assert _contact_drift(model, bad, rows, step, gait) == pytest.approx(want, rel=1e-12)
