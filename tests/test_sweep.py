"""biped sweep through one parametric solver (biped/batch/sweep.py): each row's cost equals a cold
`biped solve --params` of the numeric robot at that value, on the same small mesh; the
warm start is what the sweep says it is; a swept mass changes the total mass; bad input."""
from __future__ import annotations

import csv
import json

import pytest

from biped.cli import main
from biped.batch.series import Series
from biped.batch.sweep import parametric_solver, solve_along
from models import RobotParams

N = 12  # mesh intervals: small; the cold solves use the same


def run(capsys, *argv) -> tuple[int, str]:
    code = main(list(argv))
    return code, capsys.readouterr().err


def cold_cost(capsys, tmp_path, knee: str, params: RobotParams, name: str) -> float:
    """`biped solve --params FILE` at the value: a new numeric model, kinematic starts."""
    path = tmp_path / f"{name}.toml"
    params.to_toml(path)
    code, err = run(capsys, "solve", "--knee", knee, "--params", str(path), "--intervals", str(N),
                    "--refine", "none", "--out", str(tmp_path), "--name", name)
    assert code in (0, 3), err  # a small mesh may fail the verification; the optimum is the point
    return json.loads((tmp_path / f"{name}.json").read_text())["cost"]


@pytest.mark.parametrize("knee,param,values", [("RK", "r1", "0.04,0.07"), ("CK", "m3", "36,44")])
def test_sweep_costs_equal_cold_solves_at_each_value(capsys, tmp_path, knee, param, values):
    out = tmp_path / "sweep"
    code, err = run(capsys, "sweep", "--param", param, "--values", values, "--knee", knee, "--intervals",
                    str(N), "--refine", "none", "--workers", "1", "--out", str(out))
    assert code in (0, 3), err
    with open(out / "summary.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["start"] for r in rows] == ["kinematic", "previous value"]  # the second warm-started
    base = RobotParams.default()
    for r in rows:
        v = float(r["value"])
        cold = cold_cost(capsys, tmp_path, knee, base.replace(**{param: v}), f"cold_{param}{v:g}")
        assert float(r["cost"]) == pytest.approx(cold, rel=1e-6), (param, v)
        # the row's trajectory is of the numeric robot at its value
        meta = json.loads((out / r["csv"]).with_suffix(".json").read_text())
        assert meta["params"][param] == pytest.approx(v) and meta["swept"] == {"param": param, "value": v}
    if param == "m3":  # a swept mass is not held: a heavier trunk costs more torque
        assert float(rows[1]["cost"]) > float(rows[0]["cost"])


def test_warm_start_carries_the_multipliers():
    """Along the sweep, the previous optimum's multipliers reach Ipopt (same NLP, same mesh):
    fewer iterations than from the primal point alone, to the same optimum."""
    s = Series(knee="RK", criteria=("torque",), gait="ss", speeds=(0.75,), step=0.5,
               params=RobotParams.default().as_dict(), intervals=N, out="", param="r1", values=(0.05, 0.06))
    solver = parametric_solver(s)
    (_, _, first), (start, at, warm) = solve_along(solver, [(("r1", v),) for v in s.values], 0.75, 0.5)
    assert start == "previous value" and warm.success
    primal = at.solve(0.75, 0.5, first.result.as_guess())
    assert primal.result.cost == pytest.approx(warm.result.cost, rel=1e-8)
    assert warm.result.iterations < primal.result.iterations


@pytest.mark.parametrize("argv,needle", [
    (["--param", "l3", "--values", "1,2"], "--param"),
    (["--param", "mass", "--values", "1,2"], "--param"),
    (["--param", "r1", "--values", "0.5"], "--values"),  # r1 < l1
    (["--param", "m3", "--values", "-1"], "--values"),
    (["--param", "r1", "--values", "0.1:0.05:0.01"], "--values"),
])
def test_bad_sweep_input_exits_2_naming_it(capsys, tmp_path, argv, needle):
    code, err = run(capsys, "sweep", *argv, "--out", str(tmp_path))
    assert code == 2 and needle in err, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
