"""Solve a gait: build the NLP, try several starts on a coarse mesh, refine the best.

The strategy (continuation + multi-start) exists because the periodic gait problem has
several local optima some 10 % apart: every kinematic start is solved on a coarse mesh,
the best optimal one is interpolated onto the requested mesh and solved again.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Callable
from functools import cached_property

import casadi as ca
import numpy as np

from gaits.builder import GaitBuilder, StepTask, family
from gaits.cache import ensure_cache_configured
from gaits.definitions import COSTS, GAITS, Gait, GaitError, with_ground
from gaits.design import Design, DesignSolver, concretize
from gaits.discovery import automatic_seed
from gaits.fallback import TerrainFallbacks
from gaits.guess import STARTS, GuessShape, guess_from_rows, kinematic_guess, seed_durations
from gaits.meshsplit import duration_mesh, phase_counts
from gaits.solution import GaitSolution
from models import BipedModel
from ocp.ipopt import solve_polished
from ocp.mesh import Mesh, mesh_key, mesh_size
from ocp.problem import Guess, MultiPhaseProblem, Result
from ocp.transcription import make_transcription

# Names that lived here before solve.py was split by concern (gaits.cache, gaits.solution,
# gaits.postprocess, ocp.mesh, ocp.ipopt), still importable from here.
from gaits.cache import CACHE_ENV, COMPILE_ENV, cache_directory, compile_enabled  # noqa: F401
from gaits.postprocess import cost_shares, estimate_impulses, impacts  # noqa: F401
from gaits.solution import trajectory  # noqa: F401
from ocp.ipopt import ACCEPTABLE  # noqa: F401
from gaits.fallback import FINER_MESH  # noqa: F401
from ocp.mesh import result_mesh  # noqa: F401

DEFAULT_METHOD = "hermite-simpson"
DEFAULT_INTERVALS = 40  # ss cost 0.23 % below the 80-interval value (benchmarks/mesh_study.py)
#: [s] mean interval of the default mesh at the reference step (0.5 m at 0.75 m/s)
REFERENCE_INTERVAL = 0.5 / 0.75 / DEFAULT_INTERVALS
MIN_INTERVALS = 4
MAX_INTERVALS = 400


def default_intervals(speed: float, step: float) -> int:
    """Mesh of a solve when none is asked for: DEFAULT_INTERVALS, or more for a longer
    step time, so that the mean interval stays at most REFERENCE_INTERVAL (16.7 ms).

    Measured (CK, ss, 0.3 m/s, a 1.67 s step): 40 intervals re-simulate to 1.2e-3 and fail
    the verification, 80 to 6.2e-5 and 100 to 2.0e-5.
    """
    n = int(np.ceil(step / speed / REFERENCE_INTERVAL - 1e-9))
    return int(min(MAX_INTERVALS, max(DEFAULT_INTERVALS, n)))


def build_problem(builder: GaitBuilder, mesh: Mesh, method: str) -> MultiPhaseProblem:
    """The multi-phase NLP of the builder's gait on ``mesh`` (:data:`Mesh`)."""
    gait = builder.gait
    phases, terms = [], []
    counts = phase_counts(gait, int(mesh)) if isinstance(mesh, (int, np.integer)) else None
    for i, spec in enumerate(gait.phases):
        if counts is not None:
            ph, term = builder.phase(spec, counts[i])
        else:
            ph, term = builder.phase(spec, len(mesh[i]), mesh[i])
        phases.append(ph)
        terms.append(term)
    names = [p.name for p in gait.phases]
    n = len(gait.phases)
    transitions = [builder.transition(f"{names[i]}_to_{names[(i + 1) % n]}", gait.phases[i],
                                      gait.phases[(i + 1) % n]) for i in range(len(gait.transitions))]
    return MultiPhaseProblem(phases, transitions, make_transcription(method), period=builder.period,
                             n_params=builder.n_params, cyclic=True, cost_terms=terms,
                             static=builder.static_variables, period_static=builder.period_static)


#: A coarse optimum whose refinement on the requested mesh costs more than this much
#: (relative, |C_fine − C_coarse| / C_fine) away from it was an artefact of the coarse mesh:
#: the next coarse candidate is refined too, and the cheapest refined optimum is kept.
#: (Seen: 727.6 on the coarse mesh refined to 1654, +127 %; a resolved optimum moves by
#: the 1-3 % of the mesh study.)  A candidate whose coarse cost is already above the
#: cheapest refined optimum is not refined: its coarse cost, the only estimate of its
#: refined one, gives no sign that it could beat an optimum in hand.  (Seen: RK ``run`` at
#: 0.75 m/s, 0.5 m: ``crouched``'s 2715.1 refined down to 2477.6, −8.7 %; ``straight``'s
#: 2773.9 took 834 iterations, 172 s, to reach the same 2477.618.)
ARTEFACT_TOL = 0.05
#: Two coarse starts whose costs agree to this relative tolerance reached the same optimum;
#: the remaining kinematic starts are then skipped (they would only find it again).
SAME_OPTIMUM_TOL = 1e-6


#: Ipopt options for a start that is already an optimum up to the mesh (a refined mesh
#: warm-started from the previous one): a small barrier parameter, and the start not pushed
#: away from its active bounds.  Measured (CK ds-ss, 1.57 m, 99.8 kg, 41 → 43 intervals):
#: 17 iterations instead of 643, to the same optimum (7213.6977).
NEAR_START = {"ipopt.mu_init": 1e-6, "ipopt.warm_start_bound_push": 1e-8,
              "ipopt.warm_start_mult_bound_push": 1e-8, "ipopt.warm_start_slack_bound_push": 1e-8}


#: Ipopt options of the solve from an automatic seed (:func:`gaits.discovery.automatic_seed`):
#: the monotone barrier strategy (Fiacco–McCormick, μ decreased only once a barrier problem is
#: solved) instead of the adaptive one.  From a seed cut into new phases (its contacts and
#: impulses far from feasible: the primal infeasibility starts at 1.2e3) the adaptive strategy
#: raises μ again and again (log10 μ back from −11 to +0.5, the cost up from 629 to 9319) and
#: wanders; measured (heel-toe-loose, CK, 0.75 m/s, 40 intervals): 1606 iterations adaptive,
#: 336 monotone, to the same optimum (899.8474, 1e-9 apart).
AUTO_SEEDED = {"ipopt.mu_strategy": "monotone"}


def _attempt(label: str, mesh: int, res: Result) -> dict:
    return dict(start=label, intervals=mesh, status=res.status, success=res.success,
                cost=res.cost, iterations=res.iterations, solve_time=res.solve_time)


def same_optimum(a: float, b: float, rel: float = SAME_OPTIMUM_TOL) -> bool:
    """Are two optimal costs the same optimum (relative difference at most ``rel``)?"""
    return abs(a - b) <= rel * max(abs(a), abs(b))


def is_artefact(coarse: float, fine: float, rel: float = ARTEFACT_TOL) -> bool:
    """Did a coarse optimum of cost ``coarse`` refine to a cost ``fine`` more than ``rel``
    (relative to ``fine``) away: an artefact of the coarse mesh?"""
    return abs(fine - coarse) > rel * abs(fine)


class GaitSolver(TerrainFallbacks):
    """Solves one gait of one model at any speed and step, reusing its NLP solvers.

    Strategy (continuation + multi-start): the periodic problem has several local optima
    some 10 % apart, so without a warm start every kinematic start is solved on a coarse
    mesh (stopping once two starts reach the same optimum, :data:`SAME_OPTIMUM_TOL`), and
    the best optimum is interpolated onto the requested mesh and solved again; when its
    cost moves by more than :data:`ARTEFACT_TOL` it was an artefact of the coarse mesh, and
    the next candidate is refined as well.  ``GaitSolution.events`` says which rule acted.

    Parameters
    ----------
    intervals : mesh intervals of the step
    coarse : intervals of the coarse mesh (default: a quarter of the requested mesh, at
        least 10; on the ss gait, at 0.3, 0.75 and 1.2 m/s and for both knees, the best
        start on 10 intervals refined to an optimum as low as or lower than the best on 20,
        in half the time;
        with no coarser mesh than that, every start is solved on the requested mesh)
    starts : the kinematic starts
    autoseed : seed a gait that names no ``seed`` from :func:`gaits.discovery.automatic_seed`'s
        built-in gait (False: only the gait's own seed; without one, the kinematic starts)
    """

    #: fit the seed's rows to the phases' contacts (:mod:`gaits.seedfit`); False gives the
    #: plain cut of the rows, for benchmarks/heel_toe_seed.py's before/after
    fit_seed = True

    def __init__(self, model: BipedModel, gait: Gait, cost: str = "torque",
                 method: str = DEFAULT_METHOD, intervals: int = DEFAULT_INTERVALS,
                 coarse: int | None = None, starts: tuple[GuessShape, ...] = STARTS,
                 ipopt: dict | None = None, design=None, autoseed: bool = True,
                 terrain_fallbacks: bool = True) -> None:
        self.model, self.gait, self.cost, self.method = model, gait, cost, method
        self._may_fall_back = terrain_fallbacks
        #: the built-in gait whose optimum seeds the solves, or None (the kinematic starts)
        self.seed = automatic_seed(gait) if autoseed else gait.seed
        self.autoseed = autoseed
        self.intervals, self.starts, self.ipopt = intervals, starts, ipopt
        self.coarse = coarse or max(10, intervals // 4)
        self.builder = GaitBuilder(model, gait, cost, design)  # design: gaits.design.Design
        self._problems: dict[Mesh, MultiPhaseProblem] = {}
        self._solvers: dict[tuple, ca.Function] = {}

    @property
    def _automatic(self) -> bool:
        """Whether the solves start from an automatic seed (:attr:`seed` chosen by
        :func:`gaits.discovery.automatic_seed`, not named by the gait)."""
        return self.seed is not None and self.gait.seed is None

    def concrete(self, sol: GaitSolution) -> GaitSolution:
        """``sol`` on a numeric robot and step: itself, since this solver's are numeric
        (:meth:`gaits.design.DesignSolver.concrete` is a design's)."""
        return sol

    def with_intervals(self, intervals: int, terrain_fallbacks: bool = True) -> "GaitSolver":
        """A solver like this one (model, gait, criterion, method, Ipopt options, design) on
        another mesh; ``terrain_fallbacks`` False: one without :mod:`gaits.fallback`'s."""
        return self._like(intervals, self.builder.design, terrain_fallbacks)

    def on_fixed_step(self) -> "GaitSolver":
        """A solver like this one (model, gait, criterion, method, mesh, Ipopt options) with
        no design: the step length a constant of each solve."""
        return self._like(self.intervals, None)

    def _like(self, intervals: int, design, terrain_fallbacks: bool = True,
              gait: Gait | None = None) -> "GaitSolver":
        """This solver's model, criterion, method, Ipopt options and seeding on ``intervals``
        with ``design``, for its gait or ``gait`` (the same gait on another ground, say)."""
        return GaitSolver(self.model, gait or self.gait, self.cost, self.method, intervals, ipopt=self.ipopt,
                          design=design, autoseed=self.autoseed, terrain_fallbacks=terrain_fallbacks)

    def problem(self, mesh: Mesh, ipopt: dict | None = None) -> tuple[MultiPhaseProblem, ca.Function]:
        """The NLP and an Ipopt solver on ``mesh`` (with ``ipopt`` options over the solver's
        own), each built once per distinct mesh and options.  The first one configures the
        derivatives' disk cache, unless it is already (:func:`gaits.cache.ensure_cache_configured`)."""
        key = mesh_key(mesh)
        if key not in self._problems:
            ensure_cache_configured()
            self._problems[key] = build_problem(self.builder, key, self.method)
        options = dict(self.ipopt or {}, **(ipopt or {}))
        skey = (key, tuple(sorted(options.items())))
        if skey not in self._solvers:
            self._solvers[skey] = self._problems[key].solver(options)
        return self._problems[key], self._solvers[skey]

    def owns(self, problem: MultiPhaseProblem) -> bool:
        """Whether ``problem`` is one of this solver's NLPs (not, say, its seed gait's)."""
        return any(problem is mine for mine in self._problems.values())

    def solve_on(self, mesh: Mesh, speed: float, step: float, guess: Guess,
                 cost: str | None = None, ipopt: dict | None = None, robot: tuple = ()) -> GaitSolution:
        """One solve on ``mesh`` from ``guess`` (interpolated onto it), e.g. a refined mesh
        warm-started from the previous optimum, with ``ipopt`` options (e.g. :data:`NEAR_START`)."""
        task = StepTask(speed, step, cost or self.cost, mesh_size(mesh), tuple(robot))
        problem, solver = self.problem(mesh, ipopt)
        res = problem.solve(self.builder.fit_controls(guess, task), self.builder.nlp_parameters(task),
                            solver=solver)
        return GaitSolution(self.model, self.gait, task, self.method, res, self.builder,
                            [_attempt(guess.label, task.intervals, res)])

    def solve(self, speed: float, step: float, warm_start: Guess | None = None,
              cost: str | None = None, robot: tuple = ()) -> GaitSolution:
        """Minimum-cost periodic gait at mean speed ``speed`` [m/s] and step ``step`` [m].

        ``cost`` may name another criterion of the same family (torque, joint-torque),
        solved with the same NLP and other joint weights; ``robot`` gives the values of
        the design's NLP-parameter fields, ((field, value), …).
        """
        cost = cost or self.cost
        task = StepTask(speed, step, cost, self.intervals, tuple(robot))
        if warm_start is not None:
            return self.solve_on(self.intervals, speed, step, warm_start, cost, robot=tuple(robot))
        attempts, events, candidates = [], [], []
        # homotopy from another gait's optimum; the kinematic starts without a seed, or after
        # an automatic seed that failed
        refined = [self._seeded(task, attempts, events)] if self.seed is not None else []
        fallback = bool(refined) and not refined[0].success and self._automatic
        if fallback:
            events.append(dict(kind="kinematic_fallback", seed=self.seed, status=refined[0].status))
        if not refined or fallback:
            candidates = self._coarse_candidates(task, attempts, events) if self.coarse < self.intervals else []
            refined += self._refine_candidates(task, candidates, attempts, events)
        best = min((r for r in refined if r.success), key=lambda r: r.cost, default=refined[-1])
        others = sorted((r for r in refined if r.success and r is not best), key=lambda r: r.cost)
        sol = GaitSolution(self.model, self.gait, task, self.method, best, self.builder, attempts, events,
                           others, [c.cost for c in candidates[:len(refined) - (self.seed is not None)]])
        return sol if sol.success or not self._terrain_fallback else self._after_failure(sol)

    def solve_near(self, speed: float, step: float, guess: Guess, cost: str | None = None,
                   known: tuple[float, ...] = (), robot: tuple = ()) -> GaitSolution | None:
        """A start from another optimum (say a neighbouring speed's), tested on the coarse
        mesh first: None when it reaches there one of the ``known`` coarse optima (costs
        whose refinements are already solved, :attr:`GaitSolution.coarse_optima`, equal to
        :data:`SAME_OPTIMUM_TOL`): it would only find one of them again.  A new coarse
        optimum below every known one is promising: the start itself is solved on the
        requested mesh, as ``solve(…, warm_start=guess)``; one above them is refined from
        the coarse mesh (a few tens of iterations where the start itself took up to 255 at
        0.3 m/s on 100 intervals).  Without a coarse mesh, or when the coarse solve fails,
        the start is solved on the requested mesh.

        Measured on the speed range of ``biped compare`` (30 rows): the same optima as
        solving every neighbour's start on the requested mesh.  (Refining every new coarse
        optimum found a costlier optimum once: RK joint torque at 0.7 m/s, 553.87 instead
        of 553.72, from a coarse optimum below the known one; skipping the coarse optima
        that the kinematic starts found but did not refine lost RK joint torque at 1.0 m/s,
        1264.05, to 1274.39.)
        """
        cost, robot = cost or self.cost, tuple(robot)
        start = guess
        coarse = self.solve_on(self.coarse, speed, step, guess, cost, robot=robot) \
            if self.coarse < self.intervals else None
        if coarse is not None and coarse.success:
            if any(same_optimum(coarse.result.cost, c) for c in known):
                return None
            if coarse.result.cost > min(known, default=np.inf):
                start = coarse.result.as_guess()
        fine = self.solve_on(self.intervals, speed, step, start, cost, robot=robot)
        if coarse is not None:
            fine.attempts = coarse.attempts + fine.attempts
            fine.coarse_optima = [coarse.result.cost] if coarse.success else []
        return fine

    def _seeded(self, task: StepTask, attempts: list, events: list) -> Result:
        """The gait solved from the optimum of its seed gait :attr:`seed` (same model, task,
        mesh and ground), cut into this gait's phases at :func:`seed_durations` (measured:
        heel-toe from the ss optimum converges where its kinematic starts stall for thousands
        of iterations); when that fails, through a sibling criterion (:meth:`_through_sibling`).
        The ``seeded`` event says whether the seed was the gait's own or automatic
        (:func:`gaits.discovery.automatic_seed`)."""
        seed_cost, guess = self._seed_guess(task, task.cost, attempts, events)
        res = self._polished(self._solve_as(task, task.cost), guess, attempts, events)
        if not res.success:
            res = self._through_sibling(task, res, attempts, events)
        events.append(dict(kind="seeded", seed=self.seed, automatic=self._automatic,
                           seed_cost=seed_cost, cost=res.cost))
        return res

    def _solve_as(self, task: StepTask, cost: str) -> Callable[[Guess], Result]:
        """guess → the task solved under criterion ``cost`` on the requested mesh, with
        :data:`AUTO_SEEDED`'s Ipopt options when the seed is automatic, and the CPU limit of an
        attempt that a terrain fallback would take over (:attr:`_seeded_limit`)."""
        options = dict(AUTO_SEEDED if self._automatic else {}, **self._seeded_limit) or None
        return lambda g: self.solve_on(self.intervals, task.speed, task.step, g, cost, ipopt=options,
                                       robot=task.robot).result

    def _seed_guess(self, task: StepTask, cost: str, attempts: list, events: list) -> tuple[float, Guess]:
        """(the seed's cost, the start): the seed gait solved under ``cost``, its rows cut
        into this gait's phases."""
        seed = self._seed_solver.solve(task.speed, task.step, cost=cost, robot=task.robot)
        attempts += [dict(a, start=f"seed {self.seed}: {a['start']}") for a in seed.attempts]
        if not seed.success:
            events.append(dict(kind="seed_failed", seed=self.seed, status=seed.result.status))
        design = self.builder.design
        if design.symbolic or design.step is not None:  # the seed's rows on its numeric robot
            rows_of = concretize(seed, design)
        else:
            rows_of = seed
        durations = [f * rows_of.task.period for f in seed_durations(self.gait)]
        label = f"from {self.seed}" + ("" if cost == task.cost else f" as {cost}")
        guess = guess_from_rows(self.builder, rows_of.trajectory, durations, label,
                                task=task if self.fit_seed else None, model=rows_of.model)
        guess.static = seed.result.as_guess().static  # its design, if any
        return seed.result.cost, guess

    def _sibling_criteria(self, cost: str) -> list[str]:
        """The other criteria of this NLP (:func:`gaits.builder.family`) with other joint
        weights w than ``cost``'s: RK's torque and joint-torque (CK's w are equal: none)."""
        own, out = self.builder.cost_weights(cost), []
        for other in COSTS:
            if other == cost or family(other) != family(cost):
                continue
            try:
                if not np.array_equal(self.builder.cost_weights(other), own):
                    out.append(other)
            except GaitError:  # symbolic radii: the NLP serves its own criterion only
                continue
        return out

    def _through_sibling(self, task: StepTask, failed: Result, attempts: list, events: list) -> Result:
        """A homotopy in the joint weights when the seeded solve failed: the gait seeded and
        solved under a sibling criterion (:meth:`_sibling_criteria`, its own seed solved under
        it), then this criterion solved from that optimum; the two NLPs differ only in the
        knees' weight, (r1/(r1+r2))² or 1.  The failed result when no sibling reaches it.

        Measured (heel-toe, RK, 0.75 m/s; docs/terrain.md): on the +0.1 m stairs motor torque
        from its ss seed ends in Restoration_Failed, joint torque from its own converges; on
        +5° the reverse.  The sibling criterion from the failed criterion's seed failed too
        (+0.1 m stairs: Restoration_Failed after 2686 iterations)."""
        for other in self._sibling_criteria(task.cost):
            _, guess = self._seed_guess(task, other, attempts, events)
            via = self._polished(self._solve_as(task, other), guess, attempts, events)
            res = self._polished(self._solve_as(task, task.cost), dataclasses.replace(
                via.as_guess(), label=f"from {self.gait.name} as {other}"), attempts, events) if via.success else failed
            events.append(dict(kind="criterion_homotopy", via=other, via_status=via.status, status=res.status))
            if res.success:
                return res
        return failed

    def _polished(self, solve: Callable[[Guess], Result], guess: Guess, attempts: list,
                  events: list) -> Result:
        """``solve(guess)`` on the requested mesh, solved once more from its point when Ipopt
        stopped there at its acceptable tolerances (:data:`ACCEPTABLE`), which is not an
        optimum (measured: a heel-toe CK solve at 1.3 m/s, acceptable after 798 iterations,
        optimal 65 later; an unseen CK ds-ss robot, acceptable at 6763.9 after 89, optimal at
        6751.1 after 19 more)."""
        first, again = solve_polished(solve, guess)
        attempts.append(_attempt(guess.label, self.intervals, first))
        if again is None:
            return first
        attempts.append(_attempt(f"{guess.label}, polished", self.intervals, again))
        events.append(dict(kind="polished", start=guess.label, status=again.status, cost=again.cost))
        return again

    @cached_property
    def _seed_solver(self) -> "GaitSolver":
        """The solver of the seed gait on the same model and mesh, built once (a speed sweep
        of a seeded gait reuses its NLPs), on this gait's ground."""
        seed = with_ground(GAITS[self.seed], self.gait.ground)
        return GaitSolver(self.model, seed, self.cost, self.method, self.intervals,
                          ipopt=self.ipopt, design=self.builder.design)

    def _coarse_candidates(self, task: StepTask, attempts: list, events: list) -> list[Result]:
        """The optimal coarse solves of the kinematic starts, cheapest first; the starts stop
        once two reach the same optimum."""
        problem, solver = self.problem(self.coarse)
        p, candidates = self.builder.nlp_parameters(task), []
        for k, shape in enumerate(self.starts):
            res = problem.solve(kinematic_guess(self.builder, task, shape), p, solver=solver)
            attempts.append(_attempt(shape.label, self.coarse, res))
            if res.success:
                res = self._resplit(res, self.coarse, p, attempts, events)
            twin = next((c for c in candidates if res.success and same_optimum(c.cost, res.cost)), None)
            if res.success and twin is None:  # a twin adds nothing to refine
                candidates.append(res)
            if twin is not None and k + 1 < len(self.starts):
                events.append(dict(kind="same_optimum", starts=[twin.label, res.label], cost=res.cost,
                                   skipped=[s.label for s in self.starts[k + 1:]]))
                break
        return sorted(candidates, key=lambda r: r.cost)

    def _resplit(self, res: Result, intervals: int, p, attempts: list, events: list) -> Result:
        """``res`` solved again, from itself, on ``intervals`` split by its own phases'
        durations when its mesh under-resolves one of them (:func:`gaits.meshsplit.duration_mesh`);
        ``res`` itself when none is, or when that solve fails."""
        mesh = duration_mesh(self.gait, intervals, res)
        if mesh is None:
            return res
        problem, solver = self.problem(mesh, NEAR_START)
        again = problem.solve(res.as_guess(), p, solver=solver)
        attempts.append(_attempt(f"{res.label}, re-split", intervals, again))
        events.append(dict(kind="resplit", start=res.label, intervals=[len(ph) for ph in mesh],
                           cost=res.cost, resplit_cost=again.cost, status=again.status))
        return again if again.success else res

    def _refine_candidates(self, task: StepTask, candidates: list[Result], attempts: list,
                           events: list) -> list[Result]:
        """The solves on the requested mesh: the best coarse candidate refined, and the next
        ones too while each refinement shows its start to be a mesh artefact, but only those
        whose coarse cost is below the cheapest refined optimum (:data:`ARTEFACT_TOL`'s rule;
        the rest are listed as ``not_refined``); without candidates, every kinematic start
        solved on the requested mesh."""
        b, p = self.builder, self.builder.nlp_parameters(task)
        fine, fine_solver = self.problem(self.intervals)
        guesses = [c.as_guess() for c in candidates] or [kinematic_guess(b, task, s) for s in self.starts]
        refined = []
        for k, guess in enumerate(guesses):
            mesh = duration_mesh(self.gait, self.intervals, candidates[k]) if candidates else None
            problem, solver = self.problem(mesh) if mesh is not None else (fine, fine_solver)
            res = self._polished(lambda g: problem.solve(g, p, solver=solver), guess, attempts, events)
            refined.append(res)
            if not candidates or not any(r.success for r in refined):
                continue
            coarse = candidates[k].cost
            if not (res.success and is_artefact(coarse, res.cost)):
                break  # refined a coarse optimum that the fine mesh confirms
            best = min(r.cost for r in refined if r.success)
            hopeless = [c for c in candidates[k + 1:] if c.cost > best]  # sorted: the rest of them
            events.append(dict(kind="artefact", start=guess.label, coarse_cost=coarse, fine_cost=res.cost,
                               next=guesses[k + 1].label if k + 1 < len(guesses) - len(hopeless) else None,
                               not_refined=[dict(start=c.label, coarse_cost=c.cost) for c in hopeless]))
            if k + 1 >= len(guesses) - len(hopeless):
                break
        return refined


def gait_solver(model: BipedModel, gait: Gait, cost: str = "torque", method: str = DEFAULT_METHOD,
                intervals: int = DEFAULT_INTERVALS, design: Design | None = None, **options) -> GaitSolver | DesignSolver:
    """The solver of ``gait`` on ``model``: a :class:`GaitSolver`, or, with a ``design`` (the
    model's symbolic fields), the :class:`gaits.design.DesignSolver` around one, whose
    solutions come back on the numeric optimal robot.  ``options``: GaitSolver's others
    (``coarse``, ``starts``, ``ipopt``)."""
    inner = GaitSolver(model, gait, cost, method, intervals, design=design, **options)
    return inner if design is None else DesignSolver(inner, design)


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


