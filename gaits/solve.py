"""Solve a gait: build the NLP, try several starts on a coarse mesh, refine the best.

The strategy (continuation + multi-start) exists because the periodic gait problem has
several local optima some 10 % apart: every kinematic start is solved on a coarse mesh,
the best optimal one is interpolated onto the requested mesh and solved again.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import casadi as ca
import numpy as np

from gaits.builder import N_PARAMS, GaitBuilder, StepTask, force_sizes
from gaits.definitions import Gait
from gaits.guess import STARTS, GuessShape, kinematic_guess
from models import BipedModel
from ocp.problem import Guess, MultiPhaseProblem, Result
from ocp.transcription import make_transcription

DEFAULT_METHOD = "hermite-simpson"
DEFAULT_INTERVALS = 40  # ss cost 0.23 % below the 80-interval value (benchmarks/mesh_study.py)
#: [s] mean interval of the default mesh at the reference step (0.5 m at 0.75 m/s)
REFERENCE_INTERVAL = 0.5 / 0.75 / DEFAULT_INTERVALS
MIN_INTERVALS = 4
MAX_INTERVALS = 400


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

    @property
    def success(self) -> bool:
        return self.result.success

    @cached_property
    def rows(self) -> dict[str, np.ndarray]:
        """See :func:`trajectory`."""
        return _trajectory(self)

    @cached_property
    def trajectory(self):
        """The rows as a :class:`gaits.trajectory.Trajectory`, with the knee, parameters,
        speed, step, method and gait (in memory: ``sol.trajectory.to_csv(path)`` writes it)."""
        from gaits.trajectory import Trajectory
        return Trajectory.from_solution(self)

    def verify(self, **kw):
        """:func:`gaits.verify.verify_solution` of this solution: a ``Report`` with
        ``passed``, ``failures`` and ``figures``; keyword arguments go to ``verify``."""
        from gaits.verify import verify_solution
        return verify_solution(self, **kw)


def default_intervals(speed: float, step: float) -> int:
    """Mesh of a solve when none is asked for: DEFAULT_INTERVALS, or more for a longer
    step time, so that the mean interval stays at most REFERENCE_INTERVAL (16.7 ms).

    Measured (CK, ss, 0.3 m/s, a 1.67 s step): 40 intervals re-simulate to 1.2e-3 and fail
    the verification, 80 to 6.2e-5 and 100 to 2.0e-5.
    """
    n = int(np.ceil(step / speed / REFERENCE_INTERVAL - 1e-9))
    return int(min(MAX_INTERVALS, max(DEFAULT_INTERVALS, n)))


def build_problem(builder: GaitBuilder, intervals: int, method: str) -> MultiPhaseProblem:
    """The multi-phase NLP of the builder's gait on a mesh of ``intervals`` in all."""
    gait = builder.gait
    phases, terms = [], []
    for spec in gait.phases:
        n = max(2, int(round(spec.share * intervals))) if len(gait.phases) > 1 else intervals
        ph, term = builder.phase(spec, n)
        phases.append(ph)
        terms.append(term)
    names = [p.name for p in gait.phases]
    n = len(gait.phases)
    transitions = [builder.transition(t, f"{names[i]}_to_{names[(i + 1) % n]}", gait.phases[i],
                                      gait.phases[(i + 1) % n]) for i, t in enumerate(gait.transitions)]
    return MultiPhaseProblem(phases, transitions, make_transcription(method), period=builder.period,
                             n_params=N_PARAMS, cyclic=True, cost_terms=terms)


def _attempt(label: str, mesh: int, res: Result) -> dict:
    return dict(start=label, intervals=mesh, status=res.status, success=res.success,
                cost=res.cost, iterations=res.iterations, solve_time=res.solve_time)


class GaitSolver:
    """Solves one gait of one model at any speed and step, reusing its NLP solvers.

    Strategy (continuation + multi-start): the periodic problem has several local optima
    some 10 % apart, so without a warm start every kinematic start is solved on a coarse
    mesh, and the best optimum is interpolated onto the requested mesh and solved again.

    Parameters
    ----------
    intervals : mesh intervals of the step
    coarse : intervals of the coarse mesh (default: a quarter of the requested mesh, at
        least 10; on the ss gait, at 0.3, 0.75 and 1.2 m/s and for both knees, the best
        start on 10 intervals refined to an optimum as low as or lower than the best on 20,
        in half the time;
        with no coarser mesh than that, every start is solved on the requested mesh)
    starts : the kinematic starts
    """

    def __init__(self, model: BipedModel, gait: Gait, cost: str = "torque",
                 method: str = DEFAULT_METHOD, intervals: int = DEFAULT_INTERVALS,
                 coarse: int | None = None, starts: tuple[GuessShape, ...] = STARTS,
                 ipopt: dict | None = None) -> None:
        self.model, self.gait, self.cost, self.method = model, gait, cost, method
        self.intervals, self.starts, self.ipopt = intervals, starts, ipopt
        self.coarse = coarse or max(10, intervals // 4)
        self.builder = GaitBuilder(model, gait, cost)
        self._cache: dict[int, tuple[MultiPhaseProblem, ca.Function]] = {}

    def problem(self, intervals: int) -> tuple[MultiPhaseProblem, ca.Function]:
        if intervals not in self._cache:
            pr = build_problem(self.builder, intervals, self.method)
            self._cache[intervals] = (pr, pr.solver(self.ipopt))
        return self._cache[intervals]

    def solve(self, speed: float, step: float, warm_start: Guess | None = None,
              cost: str | None = None) -> GaitSolution:
        """Minimum-cost periodic gait at mean speed ``speed`` [m/s] and step ``step`` [m].

        ``cost`` may name another criterion of the same family (torque, joint-torque),
        solved with the same NLP and other joint weights.
        """
        cost = cost or self.cost
        task = StepTask(speed, step, cost, self.intervals)
        b, attempts = self.builder, []
        p = b.nlp_parameters(task)
        fine, fine_solver = self.problem(self.intervals)
        if warm_start is not None:
            res = fine.solve(b.fit_controls(warm_start, task), p, solver=fine_solver)
            attempts.append(_attempt(warm_start.label, self.intervals, res))
            return GaitSolution(self.model, self.gait, task, self.method, res, b, attempts)
        candidates: list[Result] = []
        if self.coarse < self.intervals:
            problem, solver = self.problem(self.coarse)
            for shape in self.starts:
                res = problem.solve(kinematic_guess(b, task, shape), p, solver=solver)
                attempts.append(_attempt(shape.label, self.coarse, res))
                if res.success:
                    candidates.append(res)
            candidates.sort(key=lambda r: r.cost)
        guesses = [c.as_guess() for c in candidates] or [kinematic_guess(b, task, s) for s in self.starts]
        best = None
        for guess in guesses:
            res = fine.solve(guess, p, solver=fine_solver)
            attempts.append(_attempt(guess.label, self.intervals, res))
            if res.success and (best is None or res.cost < best.cost):
                best = res
            if best is not None and candidates:
                break  # refined the best coarse optimum
        return GaitSolution(self.model, self.gait, task, self.method, best or res, b, attempts)


def refine(solver: GaitSolver, first: GaitSolution, rel_tol: float = 0.005,
           max_intervals: int = MAX_INTERVALS) -> list[GaitSolution]:
    """Double the mesh, warm-started from the previous optimum, until the cost changes by
    less than ``rel_tol`` (relative) or a solve fails; returns every mesh's solution."""
    sols, n = [first], solver.intervals
    while sols[-1].success and 2 * n <= max_intervals:
        n *= 2
        finer = GaitSolver(solver.model, solver.gait, solver.cost, solver.method, n, ipopt=solver.ipopt)
        sols.append(finer.solve(first.task.speed, first.task.step, sols[-1].result.as_guess()))
        prev, last = sols[-2].result.cost, sols[-1].result.cost
        if sols[-1].success and abs(last - prev) < rel_tol * abs(last):
            break
    return sols


def solve_gait(model: BipedModel, gait: Gait, task: StepTask | None = None, method: str = DEFAULT_METHOD,
               warm_start: Guess | None = None, starts: tuple[GuessShape, ...] = STARTS,
               coarse: int | None = None, ipopt: dict | None = None, *, speed: float | None = None,
               step: float | None = None, cost: str = "torque", intervals: int | None = None) -> GaitSolution:
    """One-off :class:`GaitSolver` solve; failures are returned, not raised.

    Give either ``task`` or ``speed`` [m/s] and ``step`` [m] (with ``cost`` and ``intervals``,
    by default :func:`default_intervals`, as ``biped solve``)::

        sol = solve_gait(BipedModel("RK"), GAITS["ss"], speed=0.9, step=0.5)
    """
    if task is None:
        if speed is None or step is None:
            raise ValueError("solve_gait: give a StepTask or both speed= and step=")
        task = StepTask(speed, step, cost, intervals or default_intervals(speed, step))
    elif speed is not None or step is not None or intervals is not None:
        raise ValueError("solve_gait: give a StepTask or speed=/step=/intervals=, not both")
    solver = GaitSolver(model, gait, task.cost, method, task.intervals, coarse, starts, ipopt)
    return solver.solve(task.speed, task.step, warm_start)


def trajectory(sol: GaitSolution) -> dict[str, np.ndarray]:
    """Rows at every collocation point, in time order, with the full-model quantities.

    Keys: t, phase, contact_L, contact_R, X (n,9), dX, ddX, G (n,6), FL (n,3), FR (n,3).
    Computed once per solution (the CSV, the summary rows and the verification share it);
    treat the arrays as read-only.
    """
    return sol.rows


def _trajectory(sol: GaitSolution) -> dict[str, np.ndarray]:
    b, rows = sol.builder, {k: [] for k in ("t", "phase", "contact_L", "contact_R", "X", "dX",
                                            "ddX", "G", "FL", "FR")}
    p = b.nlp_parameters(sol.task)
    for spec, ph in zip(sol.gait.phases, sol.result.phases):
        vals, state_map = ph.values, b.chart(spec).state_map
        nL, nR = force_sizes(spec)
        for k in range(len(ph.t)):
            X, dX, ddX = (np.array(v).ravel() for v in state_map(vals["y"][k], vals["v"][k], vals["a"][k], p))
            f = vals["f"][k]
            rows["t"].append(ph.t[k])
            rows["phase"].append(spec.name)
            rows["contact_L"].append(spec.contact_L)
            rows["contact_R"].append(spec.contact_R)
            rows["X"].append(X)
            rows["dX"].append(dX)
            rows["ddX"].append(ddX)
            rows["G"].append(vals["u"][k][:6])
            rows["FL"].append(np.r_[f[:nL], np.zeros(3 - nL)])  # a heel or toe has no moment
            rows["FR"].append(np.r_[f[nL:nL + nR], np.zeros(3 - nR)])
    return {k: np.array(v) for k, v in rows.items()}


def impacts(sol: GaitSolution) -> list[dict]:
    """Each impact: which foot touches down and how, the impulses [N·s, N·m·s] of the
    contacts after it by foot, and the post-impact velocity (pre-impact labels)."""
    out, res, b = [], sol.result, sol.builder
    for i in range(len(sol.gait.phases)):
        imp = sol.gait.impact(i)
        if imp is None:
            continue
        j = (i + 1) % len(res.phases)
        nxt, chart = res.phases[j], b.chart(sol.gait.phases[j])
        _, dXp, _ = chart.state_map(nxt.values["y"][0], nxt.values["v"][0], np.zeros(chart.ny),
                                    b.nlp_parameters(sol.task))
        dXp = np.array(dXp).ravel()
        lam, k, impulse = res.lambdas[i], 0, {}
        for side, size in zip("LR", imp.after.force_sizes):
            impulse[f"impulse_{side}"] = lam[k:k + size].tolist()
            k += size
        out.append(dict(after_phase=sol.gait.phases[i].name, landing_foot=imp.side, landing=imp.mode,
                        other=imp.other_mode or "leaves", **impulse,
                        dX_plus=(b.P @ dXp if imp.closing else dXp).tolist()))
    return out


def estimate_impulses(model: BipedModel, gait: Gait, X_minus: np.ndarray, dX_minus: np.ndarray,
                      dX_plus: np.ndarray, transition_index: int) -> np.ndarray:
    """Least-squares impulses from the momentum jump D·(dX⁺ − dX⁻) = Acᵀ·Λ (for warm starts)."""
    after = gait.impact(transition_index).after
    rows = [np.array(model.contact_jacobian(side, after.mode(side))(X_minus)) for side in after.grounded]
    A = np.vstack(rows)
    jump = np.array(model.D(X_minus)) @ (dX_plus - dX_minus)
    return np.linalg.lstsq(A.T, jump, rcond=None)[0]


def cost_shares(sol: GaitSolution) -> list[float]:
    """Each joint's share of the cost (sums to 1)."""
    terms = np.asarray(sol.result.cost_terms, float)
    total = terms.sum()
    return (terms / total).tolist() if total > 0 else [0.0] * len(terms)
