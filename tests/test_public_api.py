"""The public library API after the split of gaits/solve.py: old names still work (the
renamed ones with a DeprecationWarning), and building a solver leaves the disk cache's
configuration alone."""
from __future__ import annotations

import warnings

import pytest

import ocp.assembly as A
from gaits import GAITS, GaitSolver


def test_gaits_refine_is_the_module_and_calling_it_is_deprecated(monkeypatch):
    import gaits
    import gaits.refine as R
    assert gaits.refine is R and hasattr(R, "verify_and_refine")
    seen = []
    monkeypatch.setattr(R, "double_mesh", lambda *a: seen.append(a) or ["sols"])
    with pytest.warns(DeprecationWarning, match="double_mesh"):
        assert gaits.refine("solver", "first") == ["sols"]
    assert seen == [("solver", "first", 0.005, R.MAX_INTERVALS)]


def test_names_of_the_old_solve_module_still_import():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        from gaits.solve import (ACCEPTABLE, CACHE_ENV, GaitSolution, cache_directory,  # noqa: F401
                                 cost_shares, impacts, result_mesh, trajectory)
        from gaits import (DEFAULT_INTERVALS, GaitSolution as Sol, StepTask, Trajectory,  # noqa: F401
                           default_intervals, solve_gait, verify_solution)
    assert GaitSolution is Sol


def test_building_a_solver_leaves_the_cache_configuration_alone(models, monkeypatch, tmp_path):
    """A solver's construction changes nothing; its first NLP configures the cache from the
    environment only when nobody configured it."""
    monkeypatch.setitem(A._DISK, "configured", True)
    monkeypatch.setitem(A._DISK, "dir", tmp_path)
    monkeypatch.setitem(A._DISK, "salt", "mine")
    before = dict(A._DISK)
    solver = GaitSolver(models["CK"], GAITS["ss"], intervals=6)
    assert A._DISK == before
    solver.problem(6)
    assert A._DISK == before  # configured already: not overridden
    monkeypatch.setitem(A._DISK, "configured", False)
    GaitSolver(models["CK"], GAITS["ss"], intervals=6).problem(6)
    assert A._DISK["configured"] and A._DISK["salt"].startswith("biped-gaits ")
