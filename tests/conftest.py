"""Shared fixtures: models are built once per session (CasADi derivation takes ~0.1 s)."""
from __future__ import annotations

import importlib
import json
import os
import statistics
import tempfile
from pathlib import Path

import numpy as np
import pytest

from models import BipedModel, RobotParams

# the cache of built derivatives (gaits.solve.CACHE_ENV) in a folder of this session, for the
# processes the tests start too:
# never the user's ~/.cache.  Under pytest-xdist (`make test` runs `-n auto`) the workers of one
# run share one folder, named by the run's id: the cache is content-keyed and safe for
# concurrent readers and writers (tests/test_cache_cap.py), so a derivative is built once.
_RUN = os.environ.get("PYTEST_XDIST_TESTRUNUID")
if _RUN:
    os.environ["BIPED_CACHE_DIR"] = os.path.join(tempfile.gettempdir(), f"biped-test-cache-{_RUN}")
    os.makedirs(os.environ["BIPED_CACHE_DIR"], exist_ok=True)
else:
    os.environ["BIPED_CACHE_DIR"] = tempfile.mkdtemp(prefix="biped-test-cache-")
# no background compiles of the many robots the tests build (tests/test_compiled.py turns
# them on where it tests them)
os.environ["BIPED_COMPILE"] = "off"


# ------------------------------------------------------------------ the files' order
#: seconds per test file in a full run (``make test-durations`` rewrites it)
DURATIONS = Path(__file__).with_name("durations.json")
_RECORD = os.environ.get("BIPED_TEST_DURATIONS")  # a path: record this run's durations there
_SPENT: dict[str, float] = {}


def pytest_collection_modifyitems(config, items) -> None:
    """The files in decreasing order of their last measured duration (:data:`DURATIONS`; a
    file not listed counts as the median one), each file's tests in their own order.  ``make
    test`` hands whole files to its workers in this order (``--dist loadfile
    --no-loadscope-reorder``), so the longest start first and no worker is left with a long
    file once the other is done: longest-processing-time-first scheduling.  (xdist's own order,
    by the number of tests, started tests/test_codesign.py's 230 s last: 860 s against 713 s
    on the two workers.)"""
    try:
        seconds = json.loads(DURATIONS.read_text())
    except (OSError, ValueError):
        return
    typical = statistics.median(seconds.values()) if seconds else 0.0
    first = {}
    for item in items:
        first.setdefault(item.path.name, len(first))
    items.sort(key=lambda item: (-seconds.get(item.path.name, typical), first[item.path.name]))


def pytest_runtest_logreport(report) -> None:
    """With ``BIPED_TEST_DURATIONS`` set, add up each file's setup, call and teardown time."""
    if _RECORD:
        name = report.nodeid.split("::")[0].rsplit("/", 1)[-1]
        _SPENT[name] = _SPENT.get(name, 0.0) + report.duration


def pytest_sessionfinish(session) -> None:
    """... and write them, longest first, to that path (by the controller under xdist)."""
    if _RECORD and _SPENT and not hasattr(session.config, "workerinput"):
        ordered = dict(sorted(((k, round(v, 1)) for k, v in _SPENT.items()), key=lambda kv: -kv[1]))
        tmp = Path(_RECORD).with_suffix(".tmp")
        tmp.write_text(json.dumps(ordered, indent=1) + "\n")
        tmp.replace(_RECORD)


@pytest.fixture(scope="session")
def params() -> RobotParams:
    return RobotParams.default()


@pytest.fixture(scope="session", params=["CK", "RK"])
def model(request, params) -> BipedModel:
    return BipedModel(request.param, params)


@pytest.fixture(scope="session")
def models(params) -> dict[str, BipedModel]:
    return {k: BipedModel(k, params) for k in ("CK", "RK")}


def random_state(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A random configuration X and velocity dX (angles in [-1, 1] rad, rates in [-3, 3] rad/s)."""
    X = np.concatenate([rng.uniform(-1, 1, 7), rng.uniform(-0.5, 0.5, 1), rng.uniform(0.7, 1.0, 1)])
    dX = rng.uniform(-3, 3, 9)
    return X, dX


def random_params(rng: np.random.Generator) -> RobotParams:
    """Default parameters with every field scaled by a random factor in [0.7, 1.3], kept valid."""
    base = RobotParams.default().as_dict()
    d = {k: v * rng.uniform(0.7, 1.3) for k, v in base.items() if k != "g"}
    d["s1"] = min(d["s1"], 0.9 * d["l1"])
    d["s2"] = min(d["s2"], 0.9 * d["l2"])
    d["lp"] = min(d["lp"], 0.9 * d["Lp"])
    return RobotParams(**d)


def require(module: str):
    """``pytest.importorskip``, except under CI (the environment variable CI set, as by
    .ci/run), where a missing optional dependency fails the test instead of skipping it."""
    if not os.environ.get("CI"):
        return pytest.importorskip(module)
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        pytest.fail(f"CI is set but {module} cannot be imported ({exc}); install the test extra")


# ------------------------------------------------------------------ oracles of the tests
# Written from the definitions (README, docs/model.md), not from gaits.builder.

def knee_transmission(model: BipedModel, seed: int = 0) -> float:
    """dφ/dθ of the knee motors: the motor's rate over the knee's relative rate θ̇ = q̇thigh − q̇shin,
    measured on the model's B = (∂φ/∂X)ᵀ at random states (asserted to be the same for both
    knees and every state).  By virtual work, Γ·φ̇ = τ·θ̇, the torque about the knee's
    relative rotation is τ = Γ·dφ/dθ, so the joint-torque weight of a knee is (dφ/dθ)²."""
    rng = np.random.default_rng(seed)
    ratios = []
    for _ in range(3):
        X, dX = random_state(rng)
        phi_dot = np.array(model.B(X)).T @ dX
        ratios += [phi_dot[1] / (dX[2] - dX[1]), phi_dot[4] / (dX[3] - dX[4])]  # θ2 = q2 − q1, θ5 = q3 − q4
    assert np.ptp(ratios) < 1e-12, ratios
    return float(ratios[0])


def step_integral(rows: dict, values: np.ndarray, method: str) -> float:
    """∫ values dt over a step's CSV rows by the transcription's rule, phase by phase:
    Simpson on (node, midpoint, node) for Hermite–Simpson, the trapezoid on node pairs."""
    total = 0.0
    phases = rows["phase"]
    starts = [0] + [k for k in range(1, len(phases)) if phases[k] != phases[k - 1]] + [len(phases)]
    for a, b in zip(starts[:-1], starts[1:]):
        t, f = rows["t"][a:b], values[a:b]
        if method == "hermite-simpson":
            assert (b - a) % 2 == 1, "a node, then a midpoint and a node per interval"
            h = t[2::2] - t[:-2:2]
            total += float(np.sum(h / 6 * (f[:-2:2] + 4 * f[1:-1:2] + f[2::2])))
        else:
            total += float(np.sum(np.diff(t) / 2 * (f[1:] + f[:-1])))
    return total


def torques(rows: dict) -> np.ndarray:
    return np.column_stack([rows[f"G{i}"] for i in range(1, 7)])


def states(rows: dict) -> tuple[np.ndarray, np.ndarray]:
    from models import COORDINATES
    return (np.column_stack([rows[c] for c in COORDINATES]),
            np.column_stack([rows[f"d{c}"] for c in COORDINATES]))


def solve_cli(out, name: str, *argv: str) -> tuple[int, dict, dict]:
    """``biped solve ARGV --out OUT --name NAME``: (exit code, its JSON, its CSV's columns)."""
    import json

    from biped.cli import main
    from gaits.results import read_trajectory
    code = main(["solve", *argv, "--out", str(out), "--name", name])
    data = json.loads((out / f"{name}.json").read_text())
    return code, data, read_trajectory(out / data["csv"])


def check_recorded_and_rebuilt(out, argv: list[str], key: str, value: float, stricter: float,
                               needle: str, capsys) -> None:
    """``biped solve ARGV`` records the constraint ``key`` = ``value`` in its JSON, ``biped
    verify`` passes its rows, and judges the same rows against ``stricter`` (written into the
    JSON's constraints and gait definition, as if solved with it) as failed, naming ``needle``."""
    import json

    from biped.cli import main
    assert main(["solve", *argv, "--out", str(out), "--name", "held"]) == 0
    capsys.readouterr()
    path = out / "held.json"
    record = json.loads(path.read_text())
    assert record["constraints"][key] == value
    assert main(["verify", str(out / "held.csv")]) == 0
    capsys.readouterr()
    for table in (record["constraints"], record["gait_definition"]["constraints"]):
        table[key] = stricter
    path.write_text(json.dumps(record))
    assert main(["verify", str(out / "held.csv")]) == 3
    assert needle in capsys.readouterr().err


@pytest.fixture(scope="session")
def default_solve(tmp_path_factory) -> tuple[int, dict, dict, object]:
    """`biped solve` at its defaults (CK, ss, 0.75 m/s, 0.5 m, 40 intervals), once per session:
    (exit code, JSON, CSV columns, folder of g.csv and g.json)."""
    out = tmp_path_factory.mktemp("default_solve")
    return (*solve_cli(out, "g"), out)
