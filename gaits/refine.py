"""Every solve verified: mesh refinement driven by the verification's own estimates.

``auto`` (the default of ``biped solve`` and of every ``compare`` and ``sweep`` row) acts
only when a solve reaches an optimum that fails its verification.  The verification gives,
per mesh interval, the local re-simulation error [rad or m] and the least geometric margin
between the collocation points [m or rad] (:class:`gaits.verify.Report`); the intervals
that miss the thresholds of :data:`gaits.verify.THRESHOLDS`, and only those, are split
(the h-part of the refinement of GPOPS-II and ICLOCS2), the new mesh is warm-started from
the previous optimum (interpolated onto it) and solved, with a small barrier parameter
(:data:`gaits.solve.NEAR_START`; again with Ipopt's defaults if that fails), and the
result verified again.

Limits: at most :data:`MAX_ROUNDS` refinements, and no mesh of more than
:data:`~gaits.solve.MAX_INTERVALS` intervals; refinement stops earlier when a refined
solve does not reach an optimum (the previous optimum is kept) or when the failures are
not of the mesh (nothing to split: a contact or impact figure alone).  A closed-loop
error alone splits the intervals with the largest local errors (:data:`CLOSED_LOOP_SPLIT`).

``uniform`` is the older doubling of the whole mesh until the cost changes by less than a
relative tolerance (:func:`double_mesh`); ``none`` solves once.

This module is also callable, ``gaits.refine(solver, sol)``, as the function
``gaits.refine`` of earlier releases was (deprecated: call :func:`double_mesh`).
"""
from __future__ import annotations

import dataclasses
import sys
import time
import types
import warnings
from dataclasses import dataclass, field

import numpy as np

from gaits.solution import GaitSolution
from gaits.solve import MAX_INTERVALS, NEAR_START, GaitSolver
from ocp.mesh import mesh_size, result_mesh, split_mesh
from gaits.verify import THRESHOLDS, Report, verify_solution
from ocp.problem import Guess
from ocp.transcription import TRANSCRIPTIONS

MODES = ("auto", "uniform", "none")
MAX_ROUNDS = 4
#: The local error of an interval of width h shrinks as h**ORDER, the method's order plus
#: one (Hermite–Simpson: a fourth-order method, local error O(h⁵); trapezoidal O(h³);
#: Radau with s points O(h^2s)); an interval is split into the fewest pieces that bring its
#: error below the threshold by that estimate, at least 2 and at most MAX_PIECES.
ORDER = {name: cls().order + 1 for name, cls in TRANSCRIPTIONS.items()}
MAX_PIECES = 4
#: When the closed-loop re-simulation alone fails, every interval within its thresholds, the
#: intervals whose local error is above this fraction of its threshold are split (by the same
#: ORDER estimate, against the fraction): the closed loop carries the local errors through
#: the step, and theirs are the largest.  (Seen: heel-toe, RK motor torque, up the 0.1 m
#: stairs: local error 9.9e-5 against 1e-4, closed loop 0.0108 against 0.01.)
CLOSED_LOOP_SPLIT = 0.25


@dataclass
class Verified:
    """A solve after its verification (and refinement): the solution kept, its report,
    one history entry per mesh solved, and why refinement stopped."""

    solution: GaitSolution
    report: Report | None
    history: list[dict] = field(default_factory=list)
    stopped: str = ""

    @property
    def verified(self) -> bool:
        return self.report is not None and self.report.passed

    def json(self) -> dict:
        """The JSON fields of ``biped solve``: ``verified``, ``verification``, ``refinement``."""
        out: dict = {"verified": self.verified}
        if self.report is not None:
            r = self.report
            out["verification"] = dict(r.figures, passed=r.passed, failures=r.failures)
        out["refinement"] = {"history": self.history, "stopped": self.stopped}
        return out


def pieces(report: Report, method: str, thresholds: dict | None = None) -> list[np.ndarray]:
    """Per phase, into how many pieces to split each interval (1: kept as it is).

    An interval is split when its local error exceeds ``local_error`` (into
    ⌈(error/threshold)^(1/ORDER)⌉ pieces, 2 to MAX_PIECES) or its least margin between the
    collocation points is below ``between_margin`` (into 2).
    """
    lim = dict(THRESHOLDS, **(thresholds or {}))
    order, out = ORDER.get(method, 3), []
    for err, margin in zip(report.local_errors, report.between_margins):
        ratio = np.maximum(np.asarray(err, float) / lim["local_error"], 1.0)
        k = np.clip(np.ceil(ratio ** (1.0 / order) - 1e-12), 2, MAX_PIECES).astype(int)
        split = (np.asarray(err) > lim["local_error"]) | (np.asarray(margin) < lim["between_margin"])
        out.append(np.where(split, k, 1))
    return out


def split_counts(report: Report, method: str) -> list[np.ndarray]:
    """The refinement's :func:`pieces`; when the closed-loop error is the report's only
    failure and no interval misses its thresholds, :func:`pieces` against
    :data:`CLOSED_LOOP_SPLIT` × the local-error threshold."""
    counts = pieces(report, method)
    if not any((c > 1).any() for c in counts) and _closed_loop_only(report):
        counts = pieces(report, method, {"local_error": CLOSED_LOOP_SPLIT * THRESHOLDS["local_error"]})
    return counts


def _entry(round_: int, sol: GaitSolution, rep: Report | None, seconds: float, split: int = 0) -> dict:
    r = sol.result
    errors = np.concatenate(rep.local_errors) if rep is not None and rep.local_errors else np.zeros(0)
    return dict(round=round_, intervals=sol.task.intervals, intervals_per_phase=list(r.intervals),
                cost=r.cost, status=r.status, success=r.success,
                local_error=float(errors.max()) if errors.size else None,
                verified=None if rep is None else rep.passed, split=split, time=seconds)


def refine_auto(solver: GaitSolver, first: GaitSolution, report: Report, seconds: float = 0.0,
                max_rounds: int = MAX_ROUNDS, max_intervals: int = MAX_INTERVALS) -> Verified:
    """Split the intervals where ``first`` fails its verification ``report``, re-solve
    warm-started, verify; repeat until it passes or a limit is hit (module docstring)."""
    sol, rep = first, report
    out = Verified(sol, rep, [_entry(0, sol, rep, seconds)])
    for k in range(1, max_rounds + 1):
        if rep.passed:
            out.stopped = "verified"
            return out
        counts = split_counts(rep, solver.method)
        split = int(sum((c > 1).sum() for c in counts))
        if split == 0 or len(counts) != len(sol.result.phases):
            out.stopped = "nothing to split: the failures are not of the mesh"
            return out
        mesh = split_mesh(result_mesh(sol.result), counts)
        if mesh_size(mesh) > max_intervals:
            out.stopped = f"interval limit: the next mesh would have {mesh_size(mesh)} > {max_intervals}"
            return out
        out.history[-1]["split"] = split
        t0 = time.perf_counter()
        new = solver.solve_on(mesh, sol.task.speed, sol.task.step, _guess(sol, k), sol.task.cost, NEAR_START)
        if not new.success:  # as a cold start, with Ipopt's usual barrier
            new = solver.solve_on(mesh, sol.task.speed, sol.task.step, _guess(sol, k), sol.task.cost)
        new_rep = verify_solution(new) if new.success else None
        out.history.append(_entry(k, new, new_rep, time.perf_counter() - t0))
        if not new.success:
            out.stopped = f"the solve on {new.task.intervals} intervals failed ({new.result.status})"
            return out
        new.attempts = sol.attempts + new.attempts
        new.events = sol.events
        sol, rep = new, new_rep
        out.solution, out.report = sol, rep
    out.stopped = "verified" if rep.passed else f"round limit ({max_rounds} refinements)"
    return out


def _closed_loop_only(report: Report) -> bool:
    """Whether the closed-loop re-simulation's error is the report's only failure."""
    return report.failed == ["closed_loop_error"]


def _guess(sol: GaitSolution, round_: int) -> Guess:
    g = sol.result.as_guess()
    g.label = f"refined {round_}"
    return g


def double_mesh(solver: GaitSolver, first: GaitSolution, rel_tol: float = 0.005,
                max_intervals: int = MAX_INTERVALS) -> list[GaitSolution]:
    """Double the mesh, warm-started from the previous optimum, until the cost changes by
    less than ``rel_tol`` (relative, |C_2n − C_n| < rel_tol·|C_2n|) or a solve fails;
    returns every mesh's solution."""
    sols, n = [first], solver.intervals
    while sols[-1].success and 2 * n <= max_intervals:
        n *= 2
        finer = solver.with_intervals(n)
        sols.append(finer.solve(first.task.speed, first.task.step, sols[-1].result.as_guess(),
                                first.task.cost, robot=first.task.robot))
        prev, last = sols[-2].result.cost, sols[-1].result.cost
        if sols[-1].success and abs(last - prev) < rel_tol * abs(last):
            break
    return sols


def refine_uniform(solver: GaitSolver, first: GaitSolution, rel_tol: float, seconds: float = 0.0) -> Verified:
    """Double the mesh until the cost changes by less than ``rel_tol``; verify the finest."""
    t0 = time.perf_counter()
    sols = double_mesh(solver, first, rel_tol)
    finest = sols[-1]
    finest.events = first.events
    rep = verify_solution(finest) if finest.success else None
    history = [_entry(k, s, rep if s is finest else None, seconds if k == 0 else 0.0)
               for k, s in enumerate(sols)]
    history[-1]["time"] += time.perf_counter() - t0
    return Verified(finest, rep, history, f"uniform: cost changed by < {rel_tol:g}" if finest.success
                    else f"uniform: the solve on {finest.task.intervals} intervals failed")


def verify_and_refine(solver: GaitSolver, sol: GaitSolution, mode: str = "auto", refine_tol: float = 0.005,
                      seconds: float = 0.0) -> Verified:
    """Verify a solution and refine its mesh by ``mode`` (:data:`MODES`); a failed solve is
    returned unverified.  ``seconds``: the time the first solve took, for the history."""
    if mode not in MODES:
        raise ValueError(f"refine: must be one of {', '.join(MODES)}, got {mode!r}")
    if not sol.success:
        return Verified(sol, None, [_entry(0, sol, None, seconds)], "the solve failed")
    if mode == "uniform":
        return refine_uniform(solver, sol, refine_tol, seconds)
    t0 = time.perf_counter()
    rep = verify_solution(sol)
    seconds += time.perf_counter() - t0
    if mode == "none":
        return Verified(sol, rep, [_entry(0, sol, rep, seconds)], "off (--refine none)")
    done = refine_auto(solver, sol, rep, seconds)
    return done if done.verified else _alternative(solver, sol, done)


def _alternative(solver: GaitSolver, sol: GaitSolution, done: Verified) -> Verified:
    """The cheapest of the solution's alternatives (other refined optima, see the artefact
    rule of :class:`GaitSolver`) that verifies, with refinement, if any; else ``done``."""
    for alt in sol.alternatives:
        other = dataclasses.replace(sol, result=alt, alternatives=[], events=list(sol.events))
        found = _verified_instead(solver, other, done, sol.events, dict(
            kind="verified_alternative", rejected_cost=sol.result.cost, kept_cost=alt.cost,
            reason=f"the cheapest optimum failed its verification ({done.stopped})"))
        if found is not None:
            return found
    return _after_unverified(solver, sol, done)


def _after_unverified(solver: GaitSolver, sol: GaitSolution, done: Verified) -> Verified:
    """The solver's other route for an optimum that failed its verification
    (:meth:`gaits.fallback.TerrainFallbacks.after_unverified`: a terrain's nearer ground),
    verified and refined; ``done`` when there is none or it does not verify either."""
    other = solver.after_unverified(sol)
    if other is None:
        return done
    found = _verified_instead(solver, other, done, None, dict(
        kind="verified_other_route", rejected_cost=sol.result.cost, kept_cost=other.result.cost,
        reason=f"the optimum failed its verification ({done.stopped})"))
    return done if found is None else found


def _verified_instead(solver: GaitSolver, other: GaitSolution, done: Verified, events: list | None,
                      event: dict) -> Verified | None:
    """``other`` verified and refined in place of ``done``'s rejected optimum: when it
    verifies, its events are ``events`` (None: its own) and ``event``, its history follows
    ``done``'s; else None."""
    t0 = time.perf_counter()
    found = refine_auto(solver, other, verify_solution(other), time.perf_counter() - t0)
    if not found.verified:
        return None
    found.solution.events = (found.solution.events if events is None else events) + [event]
    found.history = done.history + found.history
    return found


def solve_verified(solver: GaitSolver, speed: float, step: float, warm_start: Guess | None = None,
                   cost: str | None = None, mode: str = "auto", refine_tol: float = 0.005) -> Verified:
    """:meth:`GaitSolver.solve`, then :func:`verify_and_refine`."""
    t0 = time.perf_counter()
    sol = solver.solve(speed, step, warm_start, cost)
    return verify_and_refine(solver, sol, mode, refine_tol, time.perf_counter() - t0)



class _CallableModule(types.ModuleType):
    """This module, callable as the function ``gaits.refine`` it replaced (deprecated)."""

    def __call__(self, solver: GaitSolver, first: GaitSolution, rel_tol: float = 0.005,
                 max_intervals: int = MAX_INTERVALS) -> list[GaitSolution]:
        warnings.warn("gaits.refine(...) is deprecated; call gaits.double_mesh(...) (gaits.refine is "
                      "the module of mesh refinement)", DeprecationWarning, stacklevel=2)
        return double_mesh(solver, first, rel_tol, max_intervals)


sys.modules[__name__].__class__ = _CallableModule
