"""The plan's centre-of-pressure margin (``Constraints.cop_margin``, ``--cop-margin``): the
solved rows, the verification's margin and the command line, each against the CoP's
definition written here."""
from __future__ import annotations

import numpy as np
import pytest

from biped.cli import main
from conftest import check_recorded_and_rebuilt
from gaits.builder import StepTask
from gaits.definitions import Constraints, GaitError, get_gait, with_constraints
from gaits.guess import STARTS
from gaits.margins import wrench_margins

N_TEST = 12
#: a margin that binds: the default ss gait's CoP comes within 3.5-3.7 cm of an end (its
#: verified 40-interval cost is unchanged up to 3 cm and 1 % higher at 5 cm)
MARGIN = 0.06


def _cop_band(m, X, F, side, margin):
    """(c·Fz − (heel_x + margin)·Fz, (toe_x − margin)·Fz − c·Fz) [N·m] of a flat foot's wrench
    (Fx, Fz, M) at the ankle a on level ground, c the point of the sole line z = z_sole about
    which the force has no moment: M + (a_x − c_x)·Fz − (a_z − z_sole)·Fx = 0."""
    a, heel, toe = (np.array(m.point(f"{n}_{side}")(X)).ravel() for n in ("ankle", "heel", "toe"))
    Fx, Fz, M = F
    cFz = a[0] * Fz + M - (a[1] - heel[1]) * Fx
    return cFz - (heel[0] + margin) * Fz, (toe[0] - margin) * Fz - cFz


def _flat_rows(tr):
    for k in range(len(tr.t)):
        for side, F, mode in (("L", tr.FL[k], tr.contact_L[k]), ("R", tr.FR[k], tr.contact_R[k])):
            if mode == "flat":
                yield k, side, F


@pytest.fixture(scope="module")
def solved(models):
    from gaits.solve import solve_gait
    gait = get_gait("ss")
    return {m: solve_gait(models["CK"], with_constraints(gait, cop_margin=m), StepTask(0.75, 0.5, intervals=N_TEST),
                          starts=STARTS[:2]) for m in (0.0, MARGIN)}


def test_the_margin_holds_the_centre_of_pressure_inside_the_sole_by_its_width(solved, models):
    """With the margin, every flat foot's CoP on every row lies at least MARGIN inside its heel
    and toe; without it, some row's does not (so the constraint acts), and the margin costs
    torque."""
    m = models["CK"]
    plain, held = solved[0.0], solved[MARGIN]
    assert plain.success and held.success
    tol = 1e-6 * float(m.params.total_mass) * 9.81
    worst = min(min(_cop_band(m, held.trajectory.X[k], F, side, MARGIN)) for k, side, F in _flat_rows(held.trajectory))
    assert worst >= -tol
    assert min(min(_cop_band(m, plain.trajectory.X[k], F, side, MARGIN))
               for k, side, F in _flat_rows(plain.trajectory)) < -1.0  # [N·m]: well outside
    assert held.result.cost > plain.result.cost


def test_the_verification_margin_is_the_distance_to_the_shrunk_sole(models):
    """``wrench_margins``' cop margin with a margin m equals the least of the two band
    distances of the definition, at random wrenches and stances on level ground."""
    m = models["CK"]
    rng = np.random.default_rng(3)
    for margin in (0.0, 0.02, 0.05):
        c = Constraints(cop_margin=margin)
        for _ in range(50):
            X = np.r_[0.0, rng.uniform(-0.4, 0.4, 6), rng.uniform(-0.5, 0.5), 0.9]  # the left foot level
            X[8] -= float(m.point("heel_L")(X)[1])  # and on the ground z = 0
            F = np.array([rng.uniform(-200, 200), rng.uniform(1, 900), rng.uniform(-80, 80)])
            got = wrench_margins(m, c, "L", "flat", X, F)["cop"]
            assert got == pytest.approx(min(_cop_band(m, X, F, "L", margin)), abs=1e-9)


def test_a_margin_the_sole_cannot_hold_is_refused(models):
    """2·m ≥ Lp leaves no room for the CoP: refused naming the field; negative: refused."""
    Lp = float(models["CK"].params.Lp)
    with pytest.raises(GaitError, match="cop_margin"):
        Constraints(cop_margin=Lp / 2).check_cop_margin(Lp)
    Constraints(cop_margin=0.49 * Lp).check_cop_margin(Lp)
    with pytest.raises(GaitError, match="cop_margin"):
        Constraints(cop_margin=-0.01)


@pytest.mark.parametrize("argv", [["solve", "--cop-margin", "0.2"], ["solve", "--cop-margin", "-1"],
                                  ["compare", "--cop-margin", "0.14"], ["library", "--cop-margin", "0.2"]])
def test_bad_cop_margin_exits_2_naming_the_option(capsys, argv, tmp_path):
    assert main(argv + ["--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "--cop-margin" in err and len(err.splitlines()) == 1


def test_the_margin_is_recorded_and_rebuilt_by_verify(capsys, tmp_path):
    """``biped solve --cop-margin`` records the margin in the JSON's constraints, and ``biped
    verify`` rebuilds it: the same rows judged with a wider margin fail, naming the CoP margin."""
    # as if solved with 8 cm: its rows do not hold it
    check_recorded_and_rebuilt(tmp_path, ["--cop-margin", "0.05"], "cop_margin", 0.05, 0.08, "margin_cop", capsys)
