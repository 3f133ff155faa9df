"""Independent verification: an integrator, not the transcription, judges the gait."""
from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from biped.cli import main
from gaits.definitions import get_gait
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
    rep = _verify(*solved[24])
    assert rep.figures["closed_loop_error"] < 0.05


def test_a_wrong_torque_is_caught(solved):
    sol, tr = solved[24]
    bad = dataclasses.replace(tr, G=tr.G * 1.25)  # a 25 % torque error, e.g. a wrong B
    good = _verify(sol, tr, closed_loop=False).figures["local_error"]
    rep = _verify(sol, bad, closed_loop=False, thresholds={"local_error": 10 * good})
    assert not rep.passed and rep.figures["local_error"] > 10 * good


def test_verify_cli(tmp_path, capsys):
    assert main(["solve", "--nodes", "12", "--out", str(tmp_path), "--name", "g"]) == 0
    data = json.loads((tmp_path / "g.json").read_text())
    v = data["verification"]
    assert {"local_error", "closed_loop_error", "contact_drift", "midpoint_residual",
            "closed_loop_impact_velocity_error", "open_loop_phase_drift", "passed"} <= set(v)
    assert v["open_loop_phase_drift"] >= v["local_error"]  # errors accumulate without feedback
    capsys.readouterr()
    assert main(["verify", str(tmp_path / "g.csv"), "--max-local-error", "1",
                 "--max-closed-loop-error", "1", "--between-tolerance", "1"]) == 0
    assert main(["verify", str(tmp_path / "g.csv"), "--max-local-error", "1e-12"]) == 1
    assert "local_error" in capsys.readouterr().err
    (tmp_path / "g.json").unlink()
    assert main(["verify", str(tmp_path / "g.csv")]) == 2
    assert "summary JSON not found" in capsys.readouterr().err


def test_toe_stance_is_verified_with_its_own_contact(models):
    """On a toe the re-simulation uses the toe's constraint, the drift is measured at the
    toe, and the heel's height enters the clearance margin (no CoP on a point)."""
    from gaits.definitions import SS_TOE
    sol = GaitSolver(models["CK"], SS_TOE, intervals=40, starts=STARTS[:1]).solve(0.75, 0.5)
    assert sol.success
    rep = _verify(sol, Trajectory.from_solution(trajectory(sol)))
    assert rep.figures["contact_drift"] < 1e-12
    assert rep.figures["local_error"] < 1e-3  # measured 5.4e-4; with a flat-foot model 9.3e-3
    assert rep.figures["margin_clearance"] > -1e-6


def test_an_integrator_that_gives_up_is_a_failed_verification(solved, monkeypatch):
    import gaits.verify as V

    def gives_up(*args, **kw):
        raise RuntimeError("cvodes: too much work\nmore detail")
    monkeypatch.setattr(V, "verify", gives_up)
    rep = V.verify_solution(solved[12][0])
    assert not rep.passed and rep.figures == {}
    assert rep.failures == ["re-simulation: the integrator gave up (cvodes: too much work)"]
