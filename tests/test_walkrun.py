"""Walking against running (biped/studies/walkrun.py): the crossover of known cost curves,
unverified rows kept but never cheapest, and ``biped compare --step free``'s series."""
from __future__ import annotations

import math

import numpy as np
import pytest

from biped.batch.compare import comparison_series
from biped.studies.walkrun import cheapest, crossover
from models import RobotParams

SPEEDS = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0)


def rows_of(walk, run, knee="CK", criterion="torque", unverified=()) -> list[dict]:
    """Rows of ss (cost walk(v)), heel-toe (walk(v) + 100) and run (run(v)), verified but at
    the speeds of ``unverified`` for run, whose cost is then 1 (cheaper than anything)."""
    out = []
    for v in SPEEDS:
        for gait, cost in (("ss", walk(v)), ("heel-toe", walk(v) + 100), ("run", run(v))):
            bad = gait == "run" and v in unverified
            out.append(dict(gait=gait, knee=knee, criterion=criterion, speed=v, cost=1.0 if bad else cost,
                            step=0.5, verified=not bad))
    return out


def test_crossover_of_straight_cost_lines_is_where_they_cross():
    """C_run − C_walk = 1000·(1.8 − v): the crossover is 1.8 m/s exactly (interpolation of a
    line), between 1.5 and 2.0; an unverified run row at 1.0 m/s changes nothing."""
    rows = rows_of(lambda v: 1000 + 2000 * v, lambda v: 2800 + 1000 * v, unverified=(1.0,))
    out = crossover(rows, "CK", "torque")
    assert out["crossover_speed"] == pytest.approx(1.8, abs=1e-12) and out["between"] == "1.5-2"
    best = {r["speed"]: r["gait"] for r in cheapest(rows) if r["knee"] == "CK" and r["criterion"] == "torque"}
    assert best == {0.5: "ss", 1.0: "ss", 1.5: "ss", 2.0: "run", 2.5: "run", 3.0: "run"}


def test_no_crossover_when_one_regime_is_always_cheaper():
    walk_only = crossover(rows_of(lambda v: 100 * v, lambda v: 1e4 + v), "CK", "torque")
    assert walk_only["cheaper"] == "walk" and math.isnan(walk_only["crossover_speed"])
    assert crossover(rows_of(lambda v: 1e4, lambda v: 10 * v), "CK", "torque")["cheaper"] == "run"
    assert crossover([], "RK", "torque")["speeds_compared"] == ""


def test_none_verified_is_kept_as_a_row():
    rows = [dict(gait="run", knee="RK", criterion="torque", speed=3.0, cost=float("nan"), step=0.5, verified=False)]
    (row,) = [r for r in cheapest(rows) if r["knee"] == "RK" and r["criterion"] == "torque"]
    assert row["status"] == "none verified" and row["gait"] == ""


def test_compare_free_step_series_carry_the_bounds(tmp_path):
    series = comparison_series("run", [2.0], 0.6, RobotParams.default(), None, tmp_path, step_bounds=(0.2, 1.0))
    assert [s.step_bounds for s in series] == [(0.2, 1.0)] * 3 and all(s.step == 0.6 for s in series)


def test_compare_step_must_be_a_length_or_free(capsys):
    from biped.cli import main
    assert main(["compare", "--step", "fre"]) == 2
    assert "--step" in capsys.readouterr().err


class _Rows:
    """The few columns of a Trajectory that biped/studies/walkrun.py reads for the running table."""

    def __init__(self, t, phase, G, contact_L, contact_R):
        self.t, self.phase, self.G = np.asarray(t, float), np.asarray(phase), np.asarray(G, float)
        self.contact_L, self.contact_R = np.asarray(contact_L), np.asarray(contact_R)

    def phase_rows(self):
        cut = np.flatnonzero(self.phase[1:] != self.phase[:-1]) + 1
        return np.split(np.arange(len(self.t)), cut)


def test_running_table_names_the_motor_phase_and_share_at_the_bound():
    """Four stance rows, the left knee at 200 N·m on one of them (25 %) and the right hip at
    −200 on the two flight rows (100 %); stance 0.3 s, flight 0.1 s."""
    from biped.studies.walkrun import binding, durations

    G = np.zeros((6, 6))
    G[1, 1] = 200.0 - 1e-4  # knee_L, within the tolerance
    G[2, 1] = 199.0  # not at the bound
    G[4:, 3] = -200.0  # hip_R
    tr = _Rows([0, 0.1, 0.2, 0.3, 0.3, 0.4], ["stance"] * 4 + ["flight"] * 2, G,
               ["flat"] * 4 + ["none"] * 2, ["none"] * 6)
    assert binding(tr, 200.0) == "knee_L stance 25%, hip_R flight 100%"
    assert binding(tr, None) == ""
    assert durations(tr) == pytest.approx({"stance": 0.3, "flight": 0.1})
