"""Gait files as users write them: any phase name, and durations that cannot fill a step
refused when the gait is defined (issue 21, item 7)."""
from __future__ import annotations

import casadi as ca
import pytest
from conftest import solve_cli

from biped.cli import main
from gaits.definitions import GaitError
from gaits.files import load_gait
from ocp.names import function_name

TWO_PHASES = """name = "{gait}"
seed = "ss"
[[phases]]
name = "{first}"
contact_L = "flat"
contact_R = "none"
duration = {d1}
share = 0.75
[[phases]]
name = "{second}"
contact_L = "toe"
contact_R = "none"
duration = {d2}
share = 0.25
end_grading = 0.5
[[transitions]]
kind = "continuous"
[[transitions]]
kind = "impact"
"""


def gait_file(tmp_path, first="flat stance", second="heel-off", d1="[0.5, 0.95]", d2="[0.05, 0.5]",
              gait="heel-off walk"):
    path = tmp_path / "g.toml"
    path.write_text(TWO_PHASES.format(first=first, second=second, d1=d1, d2=d2, gait=gait), encoding="utf-8")
    return path


@pytest.mark.parametrize("label", ["heel-off", "toe off", "Flüg", "1st", "--", "日本", "a..b", "x y\tz"])
def test_derived_names_are_casadi_names(label):
    """CasADi itself (not our rule) accepts the derived name, alone and inside the names
    the builder composes from it."""
    x = ca.SX.sym("x")
    name = function_name(label)
    for full in (name, f"dyn_{name}", f"{name}_to_{name}", f"intervals_{name}"):
        ca.Function(full, [x], [x])


def test_valid_names_are_unchanged_and_distinct_labels_stay_apart():
    for label in ("ss", "ds", "heel", "flat", "toe", "ds_to_ss", "Lflat_Rnone"):
        assert function_name(label) == label  # the built-in gaits' Functions (and cache keys) keep their names
    assert len({function_name(s) for s in ("Flüg", "Flug", "Fl_g", "日本", "日")}) == 5


def test_clashing_names_exit_2_naming_both(tmp_path, capsys):
    path = gait_file(tmp_path, first="heel off", second="heel-off")
    assert main(["solve", "--gait", str(path), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "'heel off'" in err and "'heel-off'" in err and "heel_off" in err


@pytest.mark.parametrize("d1,d2,needle", [
    ("[0.3, 0.95]", "[0.01, 0.012]", "upper bounds flat stance 0.95 + heel-off 0.012 = 0.962 < 1"),
    ("[0.7, 0.95]", "[0.4, 0.5]", "lower bounds flat stance 0.7 + heel-off 0.4 = 1.1 > 1"),
])
def test_durations_that_cannot_fill_the_step_exit_2(tmp_path, capsys, d1, d2, needle):
    path = gait_file(tmp_path, d1=d1, d2=d2)
    with pytest.raises(GaitError, match="cannot fill the step time"):
        load_gait(path)  # refused when the gait is defined: no problem is built, no solve runs
    assert main(["solve", "--gait", str(path), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err


def test_fixed_shares_count_in_the_sums(tmp_path):
    """A fixed share s and a free phase [lo, hi]: lo + s ≤ 1 ≤ hi + s, else refused."""
    text = gait_file(tmp_path).read_text().replace("duration = [0.5, 0.95]", "time_share = 0.6")
    (tmp_path / "f.toml").write_text(text.replace("duration = [0.05, 0.5]", "duration = [0.05, 0.3]"))
    with pytest.raises(GaitError, match=r"upper bounds heel-off 0.3 \+ fixed shares 0.6 = 0.9 < 1"):
        load_gait(tmp_path / "f.toml")
    (tmp_path / "g.toml").write_text(text.replace("duration = [0.05, 0.5]", "duration = [0.05, 0.4]"))
    assert load_gait(tmp_path / "g.toml").phases[1].name == "heel-off"


@pytest.mark.slow
def test_a_phase_named_heel_off_solves_and_verifies(tmp_path):
    path = gait_file(tmp_path)
    code, data, rows = solve_cli(tmp_path, "heel_off", "--gait", str(path), "--speed", "1.0")
    assert code == 0
    assert data["ipopt_status"] == "Solve_Succeeded" and data["verified"] is True
    assert set(rows["phase"]) == {"flat stance", "heel-off"}
