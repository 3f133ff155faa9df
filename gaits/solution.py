"""The solution of a gait: the optimum (or failure) with what produced it, its rows and its
verification."""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

from gaits.builder import GaitBuilder, StepTask
from gaits.definitions import Gait
from gaits.rows import solution_rows
from gaits.trajectory import Trajectory
from gaits.verify import Report, verify_solution
from models import BipedModel
from ocp.solution import Result


@dataclass
class GaitSolution:
    """A solved (or failed) gait with everything needed to write and check it."""

    model: BipedModel
    gait: Gait
    task: StepTask
    method: str
    result: Result
    builder: GaitBuilder
    attempts: list[dict] = field(default_factory=list)
    #: what the multi-start did beyond its plan: ``same_optimum`` (starts skipped),
    #: ``artefact`` (a coarse optimum that its refinement moved by more than ARTEFACT_TOL)
    #: and ``verified_alternative`` (gaits.refine: the cheapest optimum failed its
    #: verification, a costlier refined one passed and was kept)
    events: list[dict] = field(default_factory=list)
    #: the other optima refined on the requested mesh (cheapest first), when the artefact
    #: rule refined more than one candidate: fallbacks if this one cannot be verified
    alternatives: list[Result] = field(default_factory=list)
    #: the costs of the coarse optima whose refinements were solved (:meth:`GaitSolver.solve_near`
    #: skips a start that reaches one of them again)
    coarse_optima: list[float] = field(default_factory=list)

    @property
    def success(self) -> bool:
        return self.result.success

    @cached_property
    def trajectory(self) -> Trajectory:
        """The solution's one record of its rows: a :class:`gaits.trajectory.Trajectory`
        (t, phase, contacts, X, Ẋ, Ẍ, Γ, F_L, F_R at every collocation point, in time order,
        :func:`gaits.rows.solution_rows`), with the knee, parameters, speed, step, method and
        gait; computed once (the CSV, the summary rows and the verification share it);
        ``sol.trajectory.to_csv(path)`` writes it."""
        return Trajectory(**solution_rows(self), knee=self.model.knee, params=self.model.params,
                          speed=self.task.speed, step=self.task.step, method=self.method,
                          gait=self.gait, cost=self.task.cost)

    @property
    def rows(self) -> Trajectory:
        """The same :attr:`trajectory` (its fields read by name as well: ``rows["X"]``)."""
        return self.trajectory

    def verify(self, **kw) -> Report:
        """:func:`gaits.verify.verify_solution` of this solution: a ``Report`` with
        ``passed``, ``failures`` and ``figures``; keyword arguments go to ``verify``."""
        return verify_solution(self, **kw)


def trajectory(sol: GaitSolution) -> Trajectory:
    """The solution's :attr:`GaitSolution.trajectory` (fields also read by name:
    ``trajectory(sol)["X"]``); treat the arrays as read-only."""
    return sol.trajectory
