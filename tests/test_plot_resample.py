"""biped plot (every figure of each built-in gait), biped resample (the transcription's
interpolant, the relabeled steps) and the library in memory (no files, no backend)."""
from __future__ import annotations

import csv
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import solve_cli

from biped.cli import main
from biped.figures.gait import GAIT_FIGURES, chronophotography_figure, knee_circles, plot_gait
from gaits import GAITS, StepTask, Trajectory, solve_gait
from gaits.resample import REFERENCE_COLUMNS, Interpolant, resample
from models import BipedModel
from ocp.transcription import make_transcription

ROOT = Path(__file__).resolve().parents[1]


#: RK gaits that ``make gaits`` / ``make running`` committed: the figures and the interpolant
#: need rows of the gait, not a fresh solve (heel-toe's seeded solve alone takes ~25 s; the
#: solve itself is tested in test_verify).  ss is solved here, on a small mesh, so that the
#: pipeline from a solve to its figures is exercised on the code as it is.
COMMITTED = {"ds-ss": ROOT / "results/gaits/ds-ss/trajectories/RK_torque_ds-ss_v0.75.csv",
             "heel-toe": ROOT / "results/gaits/heel-toe/trajectories/RK_torque_heel-toe_v0.75.csv",
             "run": ROOT / "results/gaits/run/RK_run_v2.5_tau200.csv"}


class _Solved(dict):
    """RK CSV and JSON of a built-in gait (rows, not verified gaits) as ``rk_GAIT.csv``, each
    made when first asked for: ss solved on a small mesh, the others copied from results/."""

    def __init__(self, folder: Path) -> None:
        super().__init__()
        self.folder = folder

    def __missing__(self, gait: str) -> Path:
        if gait in COMMITTED:
            for suffix in (".csv", ".json"):
                shutil.copyfile(COMMITTED[gait].with_suffix(suffix), self.folder / f"rk_{gait}{suffix}")
        else:
            solve_cli(self.folder, f"rk_{gait}", "--knee", "RK", "--gait", gait, "--intervals", "10",
                      "--refine", "none")
        self[gait] = self.folder / f"rk_{gait}.csv"
        return self[gait]


@pytest.fixture(scope="module")
def solved(tmp_path_factory) -> dict[str, Path]:
    return _Solved(tmp_path_factory.mktemp("plot"))


@pytest.mark.parametrize("gait", [g if g == "ss" else pytest.param(g, marks=pytest.mark.slow) for g in GAITS])
def test_plot_draws_every_figure_of_each_gait(solved, gait, tmp_path, capsys):
    solved[gait]
    capsys.readouterr()  # the solve's own output
    assert main(["plot", str(solved[gait]), "--out", str(tmp_path)]) == 0
    for fig in GAIT_FIGURES:
        path = tmp_path / f"rk_{gait}_{fig}.{'gif' if fig == 'walking' else 'png'}"
        assert path.stat().st_size > 10_000, path
    assert not list(tmp_path.glob(".*"))  # no temporary file left
    assert capsys.readouterr().out.count("wrote") == len(GAIT_FIGURES)


def test_plot_bad_input_exits_2(solved, tmp_path, capsys):
    assert main(["plot", str(tmp_path / "none.csv")]) == 2
    assert "trajectory file not found" in capsys.readouterr().err
    assert main(["resample", str(solved["ss"]), "--rate", "0"]) == 2
    assert "--rate" in capsys.readouterr().err


def test_chronophotography_marks_contacts_circles_and_fits(solved):
    tr = Trajectory.from_csv(solved["heel-toe"])
    model = tr.model()
    for X in tr.X[::7]:  # the circles roll on each other at the knee's contact point
        pts = {n: np.array(v).ravel() for n, v in zip(model.points.name_out(), model.points(X))}
        (c2L, r2), (c1L, r1), (c2R, _), (c1R, _) = knee_circles(model, X)
        for c, r, knee in ((c2L, r2, "knee_L"), (c1L, r1, "knee_L"), (c1R, r1, "knee_R")):
            assert np.linalg.norm(pts[knee] - c) == pytest.approx(r, abs=1e-12)
    fig = chronophotography_figure(model, tr)
    ax = fig.axes[0]
    assert len(ax.patches) == 4 * 12  # two circles per leg, twelve instants
    labels = ax.get_legend_handles_labels()[1]
    assert labels == [f"{p.name}: L {p.contact_L}, R {p.contact_R}" for p in tr.gait.phases]
    hip = tr.X[:, 7]
    assert ax.get_xlim()[1] - ax.get_xlim()[0] < np.ptp(hip) + 1.5  # fitted, not a fixed frame
    assert ax.get_ylim()[0] > -0.2 and ax.get_ylim()[1] < 1.6
    assert not knee_circles(BipedModel("CK"), tr.X[0])


@pytest.mark.parametrize("gait", ["ss", "ds-ss"])
def test_resample_reproduces_the_collocation_points(solved, gait):
    """At the rows' own times: every node exactly; at a Hermite–Simpson midpoint the rates
    and torques exactly, the chart's coordinates at the interpolant's known offset from the
    row, h²·(a₀ − 2a_m + a₁)/96."""
    tr = Trajectory.from_csv(solved[gait])
    interp = Interpolant(tr)
    for i, rows in enumerate(tr.phase_rows()):
        coords = list(interp.maps[str(tr.phase[rows[0]])][0])
        X, dX, G = interp.at(tr.t[rows], phase=i)
        assert np.abs(G - tr.G[rows]).max() < 1e-9
        nodes, mids = rows[::2] - rows[0], rows[1::2] - rows[0]
        assert np.abs(X[nodes] - tr.X[rows][nodes]).max() < 1e-9
        assert np.abs(dX[nodes] - tr.dX[rows][nodes]).max() < 1e-9
        assert np.abs(dX[mids][:, coords] - tr.dX[rows][mids][:, coords]).max() < 1e-9
        a, m, b = rows[:-1:2], rows[1::2], rows[2::2]
        h = (tr.t[b] - tr.t[a])[:, None]
        offset = h**2 * (tr.ddX[a] - 2 * tr.ddX[m] + tr.ddX[b])[:, coords] / 96
        assert np.abs(X[mids][:, coords] - tr.X[m][:, coords] - offset).max() < 1e-9


def test_resample_follows_the_interpolant_not_a_line(solved):
    tr = Trajectory.from_csv(solved["ss"])
    a, m, b = 4, 5, 6  # one interval of the single support: node, midpoint, node
    h, s = tr.t[b] - tr.t[a], np.array([0.2, 0.7])
    y, v, u = make_transcription(tr.method).interpolate(s, h, tr.X[a], tr.dX[a], tr.ddX[a], tr.X[b], tr.dX[b],
                                                        tr.ddX[b], [tr.ddX[m]], tr.G[a], [tr.G[m]], tr.G[b])
    X, dX, G = Interpolant(tr).at(tr.t[a] + s * h)
    angles = list(range(1, 7))  # every segment angle is a chart coordinate in single support
    assert np.abs(X[:, angles] - y[:, angles]).max() < 1e-12
    assert np.abs(G - u).max() < 1e-12
    linear = np.array([np.interp(tr.t[a] + x * h, tr.t[[a, m, b]], tr.G[[a, m, b], 1]) for x in s])
    assert np.abs(G[:, 1] - linear).max() > 1e-3


def test_resample_relabels_each_step(solved, tmp_path):
    tr = Trajectory.from_csv(solved["ds-ss"])
    T = tr.period
    rate = 3 / T * 40  # 120 samples per step, so step 1's samples fall on step 0's
    ref = resample(tr, rate, steps=3)
    n = len(ref["t"]) // 3
    assert len(ref["t"]) == 3 * n == 360 and list(ref) == REFERENCE_COLUMNS
    assert set(ref["step"][:n]) == {0} and set(ref["stance"][n:2 * n]) == {"R"}
    swap = {"L": "R", "R": "L"}
    joints = ["ankle_L", "knee_L", "hip_L", "hip_R", "knee_R", "ankle_R"]
    for i, joint in enumerate(joints):
        mirror = joints[5 - i]
        for col in ("theta", "dtheta", "G"):
            assert np.allclose(ref[f"{col}_{joint}"][n:2 * n], ref[f"{col}_{mirror}"][:n], atol=1e-9)
            assert np.allclose(ref[f"{col}_{joint}"][2 * n:], ref[f"{col}_{joint}"][:n], atol=1e-9)
    assert np.allclose(ref["xH"][n:2 * n] - ref["xH"][:n], tr.step)
    assert all(swap.get(a, a) == b for a, b in zip(ref["contact_L"][:n], ref["contact_R"][n:2 * n]))
    assert main(["resample", str(solved["ds-ss"]), "--rate", "500", "--steps", "2", "--out", str(tmp_path),
                 "--name", "ref"]) == 0
    with open(tmp_path / "ref.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == REFERENCE_COLUMNS and len(rows) - 1 == int(np.ceil(2 * T * 500 - 1e-9))
    assert float(rows[2][0]) == pytest.approx(1 / 500)


def test_the_library_in_memory(tmp_path, monkeypatch):
    """Solve, verify, write and plot in a few lines, nothing written but the CSV asked for."""
    monkeypatch.chdir(tmp_path)
    sol = solve_gait(BipedModel("RK"), GAITS["ss"], speed=0.9, step=0.5, intervals=10)
    report = sol.verify()
    assert sol.success and set(report.figures) >= {"local_error", "closed_loop_error"}
    figs = plot_gait(sol.trajectory)
    assert set(figs) == set(GAIT_FIGURES) - {"walking"} and list(tmp_path.iterdir()) == []
    sol.trajectory.to_csv("rk.csv")
    back = Trajectory.from_csv("rk.csv")
    assert np.array_equal(back.X, sol.trajectory.X) and np.array_equal(back.phase, sol.trajectory.phase)
    assert back.knee is None and sol.trajectory.knee == "RK"  # no JSON beside it
    old = solve_gait(BipedModel("RK"), GAITS["ss"], StepTask(0.9, 0.5, intervals=10))
    assert old.result.cost == pytest.approx(sol.result.cost, rel=1e-6)
    with pytest.raises(ValueError, match="not both"):
        solve_gait(BipedModel("RK"), GAITS["ss"], StepTask(0.9, 0.5), speed=0.9)
    import matplotlib.pyplot as plt
    plt.close("all")


def test_importing_the_library_picks_no_backend():
    code = ("import matplotlib\n"
            "def refuse(*a, **k): raise SystemExit('matplotlib.use called')\n"
            "matplotlib.use = refuse\n"
            "import models, ocp, gaits, gaits.resample, biped.figures.comparison, biped.figures.gait, gaits.results\n"
            "from gaits import *\nfrom ocp import *\n")
    run = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr


def test_nothing_below_biped_imports_matplotlib():
    from test_architecture import imported_packages
    for package in ("models", "ocp", "gaits"):
        for path in (ROOT / package).rglob("*.py"):
            assert "matplotlib" not in imported_packages(path), path
