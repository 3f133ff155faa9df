"""Gait definitions, the solver and the verification of periodic walking gaits.

The curated API (``from gaits import …``)::

    from models import BipedModel, RobotParams
    from gaits import GAITS, solve_gait
    sol = solve_gait(BipedModel("RK", RobotParams.default()), GAITS["ss"], speed=0.9, step=0.5)
    report = sol.verify()            # re-simulation and margins: report.passed, report.figures
    sol.trajectory.to_csv("rk.csv")  # a Trajectory: the rows, with what produced them

Modules: gaits and contacts as data (``contacts``, ``definitions``, ``files``), the NLP
of a gait (``charts``, ``builder``, ``design``, ``guess``), the solver (``solve``, ``cache``,
``solution``, ``rows``, ``refine``), checks and results (``verify``, ``margins``,
``postprocess``, ``trajectory``, ``results``, ``resample``); a gait library over a grid of
speeds and steps, as data (``library``).  It imports ``models``,
``ocp`` and ``biped_fileio``, never ``biped``.

Importing it never imports matplotlib; the figures are :mod:`biped.figures`.
"""
from gaits.definitions import (COSTS, GAITS, Constraints, Gait, GaitError, PhaseSpec, TransitionSpec,
                               get_gait, with_constraints)
from gaits.files import gait_from_dict, load_gait, resolve_gait
from gaits import refine  # the module; calling it is the deprecated function (use double_mesh)
from gaits.cache import configure_cache
from gaits.refine import double_mesh
from gaits.results import write_outputs
from gaits.solution import GaitSolution
from gaits.solve import DEFAULT_INTERVALS, DEFAULT_METHOD, GaitSolver, StepTask, default_intervals, solve_gait
from gaits.trajectory import InputFileError, Trajectory
from gaits.verify import THRESHOLDS, Report, verify_solution  # not verify: it would hide gaits.verify

__all__ = ["COSTS", "GAITS", "Constraints", "Gait", "GaitError", "PhaseSpec", "TransitionSpec",
           "get_gait", "with_constraints", "gait_from_dict", "load_gait", "resolve_gait",
           "DEFAULT_INTERVALS", "DEFAULT_METHOD", "GaitSolution", "GaitSolver", "StepTask",
           "default_intervals", "double_mesh", "refine", "solve_gait", "configure_cache", "write_outputs", "InputFileError", "Trajectory",
           "THRESHOLDS", "Report", "verify_solution"]
