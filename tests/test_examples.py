"""The examples/ scripts: each main() on a small mesh, and each runnable as a script (--help-less import)."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest
from conftest import require

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def load(name: str):
    spec = importlib.util.spec_from_file_location(f"example_{name}", EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_example_has_a_main():
    names = sorted(p.stem for p in EXAMPLES.glob("*.py"))
    assert names == ["custom_gait", "parameter_study", "replay"]
    for name in names:
        assert callable(load(name).main), name


def test_custom_gait_solves_its_own_gait(capsys):
    sol = load("custom_gait").main(intervals=10)
    assert sol.success and [p.name for p in sol.gait.phases] == ["flat", "toe"]
    assert set(sol.trajectory.contact_L) == {"flat", "toe"}
    assert "heel-off" in capsys.readouterr().out


def test_parameter_study_gives_a_cost_per_r1(capsys):
    rows = load("parameter_study").main(values=(0.04, 0.08), intervals=10)
    assert [r[0] for r in rows] == [0.04, 0.08] and all(ok and cost > 0 for _, cost, ok in rows)
    assert rows[0][1] != rows[1][1]  # r1 changes the transmission, so the cost
    assert "0.040" in capsys.readouterr().out


@pytest.mark.slow
def test_replay_example_walks_in_mujoco():
    require("mujoco")
    rep = load("replay").main(steps=2, intervals=20)
    assert rep["steps_requested"] == 2 and "completed" in rep
