"""What a seeded gait on a slope or stairs tries when its solve fails (issue 20).

A gait seeded from another gait's optimum (heel-toe from ss, :attr:`gaits.definitions.Gait.seed`)
starts from that gait's rows on the same ground.  Away from level ground those rows can be a
poor start: they are another gait's answer to the terrain.  When the seeded solve (and, for RK,
its sibling criterion) finds no optimum, :class:`TerrainFallbacks` tries, in the order of
:data:`ORDER` for the ground's kind, until one reaches an optimum:

``finer_mesh``
    the whole seeded solve again on :data:`FINER_MESH` times the intervals: a terrain's short
    phases that the requested mesh resolves too coarsely;
``nearer_ground``
    a homotopy in the terrain: the gait solved (seeded, on the requested mesh) on the ground
    scaled toward level by :data:`NEARER_GROUND` (slope α → 2α/3, stair rise H → 2H/3), then
    solved on the requested ground from that optimum.

Each fallback runs once: the solver it builds has no fallbacks of its own.  Every attempt is
kept in the solution's ``attempts`` and each fallback leaves an event (``finer_mesh``,
``nearer_ground``) in its ``events``.  The fallbacks act only on a failure, so a solve that
converged without them is unchanged by them.
"""
from __future__ import annotations

import dataclasses

from gaits.definitions import with_ground
from gaits.solution import GaitSolution

#: The mesh of the ``finer_mesh`` fallback, as a multiple of the requested intervals.
#: Measured (heel-toe, CK, +10°, 0.75 m/s): on 40 intervals 3000 iterations without an
#: optimum (the ss seed at 4385.7, the iterate at 3335 with its local error at 1e-2); on 80,
#: an optimum after 1167 iterations, 3951.8, with its double support at its 15 % bound: the
#: rear toe's push-off up the slope, 4 intervals on 40, 8 on 80.  A homotopy in the slope
#: from level (rungs of 0.1-2.5°) did not reach it: its optimum's branch, with the double
#: support at 1-5 % of the step, ends near +6°.
FINER_MESH = 2

#: The ``nearer_ground`` fallback's rung: the requested slope or stair rise times this.
#: Measured (heel-toe, RK joint torque, 0.75 m/s, 40 intervals): down the 0.15 m stairs the
#: ss-seeded solve ends after 3000 iterations without an optimum (its primal infeasibility up
#: from 4.4e2 to 7.7e6 by iteration 39); from the −0.10 m optimum it is optimal in 26.
NEARER_GROUND = 2 / 3

#: [s] The CPU time of one seeded attempt (Ipopt's ``max_cpu_time``) on a slope or stairs,
#: where a fallback takes over when it fails.  Measured: every seeded 40-interval attempt that
#: reached an optimum in ``make terrain`` and ``make walk-run`` took at most 146 s of wall time
#: under load (heel-toe RK motor torque at 1.5 m/s; 1548 iterations in 129 s, RK joint torque
#: on +5°), while the one that ground on (RK joint torque down the 0.15 m stairs) spent over
#: 50 CPU-min in 3000 iterations before its fallbacks could start.
SEEDED_CPU_LIMIT = 600.0

#: The fallbacks in the order tried, per kind of ground (:attr:`gaits.ground.Ground.kind`).
#: Stairs: the nearer stair first; ss's optimum down 0.15 m is another gait (the stance hip
#: holds the trunk while the body drops), so heel-toe's own optimum one rung up is the closer
#: start.  Slopes: the finer mesh first, as measured on +10° above (the slope's homotopy
#: leaves the branch near +6°).
ORDER = {"stair": ("nearer_ground", "finer_mesh"), "slope": ("finer_mesh", "nearer_ground")}


class TerrainFallbacks:
    """The fallbacks of :class:`gaits.solve.GaitSolver` on a slope or stairs (mixed in).

    It uses the solver's ``seed``, ``gait``, ``intervals``, ``_may_fall_back``,
    ``_like(intervals, design, fallbacks, gait)``, ``solve``, ``solve_on`` and ``_polished``.
    """

    @property
    def _terrain_fallback(self) -> bool:
        """Whether a failed solve goes through the fallbacks: a seeded gait on a slope or
        stairs, from a solver that is not itself a fallback's."""
        return self.seed is not None and not self.gait.ground.is_level and self._may_fall_back

    @property
    def _seeded_limit(self) -> dict:
        """Ipopt options of a seeded attempt: :data:`SEEDED_CPU_LIMIT` where a fallback takes
        over (:attr:`_terrain_fallback`), none elsewhere."""
        return {"ipopt.max_cpu_time": SEEDED_CPU_LIMIT} if self._terrain_fallback else {}

    def _after_failure(self, failed: GaitSolution) -> GaitSolution:
        """``failed`` (a solution without an optimum) through the fallbacks of :data:`ORDER`:
        the first optimum, or ``failed`` with every fallback's attempts and events."""
        for name in ORDER[self.gait.ground.kind]:
            sol = getattr(self, f"_on_{name}")(failed)
            if sol.success:
                return sol
        return failed

    def after_unverified(self, sol: GaitSolution) -> GaitSolution | None:
        """Another optimum for an optimum ``sol`` that failed its verification (called by
        :func:`gaits.refine.verify_and_refine`): the ``nearer_ground`` route's, when ``sol`` did
        not come that way and a fallback applies; None otherwise, or when the route finds no
        optimum.  Measured: heel-toe RK joint torque down the 0.15 m stairs, whose seeded solve
        stopped at its CPU limit, reached through its sibling criterion an optimum of 1745.6 on
        40 intervals whose local error stays at 0.25 (threshold 1e-4); from the −0.10 m optimum
        the same task verifies at 292.88."""
        if not self._terrain_fallback or any(e["kind"] == "nearer_ground" for e in sol.events):
            return None
        rescued = self._on_nearer_ground(_copy(sol))
        return rescued if rescued.success and rescued.result is not sol.result else None

    def _on_finer_mesh(self, failed: GaitSolution) -> GaitSolution:
        """``failed``'s task solved again, its seed too, on :data:`FINER_MESH` times the
        intervals; the ``finer_mesh`` event says so."""
        finer = self._like(FINER_MESH * self.intervals, self.builder.design, False)
        t = failed.task
        sol = finer.solve(t.speed, t.step, cost=t.cost, robot=t.robot)
        event = dict(kind="finer_mesh", intervals=finer.intervals, failed=failed.result.status,
                     status=sol.result.status, cost=sol.result.cost)
        return _merged(failed, sol, event)

    def _on_nearer_ground(self, failed: GaitSolution) -> GaitSolution:
        """``failed``'s task solved on the ground :data:`NEARER_GROUND` of the way from level
        (seeded, no fallbacks), then on this ground from that optimum; the ``nearer_ground``
        event says so, with the rung's ground, status and cost."""
        ground = self.gait.ground.toward_level(NEARER_GROUND)
        rung = self._like(self.intervals, self.builder.design, False, with_ground(self.gait, ground))
        t = failed.task
        near = rung.solve(t.speed, t.step, cost=t.cost, robot=t.robot)
        event = dict(kind="nearer_ground", ground=ground.as_dict(), failed=failed.result.status,
                     near_status=near.result.status, near_cost=near.result.cost)
        rung_attempts = [dict(a, start=f"on {ground.label}: {a['start']}") for a in near.attempts]
        if not near.success:
            return _merged(failed, dataclasses.replace(near, attempts=rung_attempts),
                           dict(event, status=near.result.status, cost=None))
        label = f"from {self.gait.name} on {ground.label}"
        guess = dataclasses.replace(near.result.as_guess(), label=label)
        attempts, events = [], []
        res = self._polished(lambda g: self.solve_on(self.intervals, t.speed, t.step, g, t.cost,
                                                     robot=t.robot).result, guess, attempts, events)
        sol = GaitSolution(self.model, self.gait, t, self.method, res, self.builder, attempts, events)
        return _merged(failed, dataclasses.replace(sol, attempts=rung_attempts + attempts),
                       dict(event, status=res.status, cost=res.cost))


def _copy(sol: GaitSolution) -> GaitSolution:
    return dataclasses.replace(sol, attempts=list(sol.attempts), events=list(sol.events))


def _merged(failed: GaitSolution, sol: GaitSolution, event: dict) -> GaitSolution:
    """``sol`` after ``failed``: ``sol`` with both's attempts and events and ``event`` between
    them when it is an optimum; else ``failed`` with them (the first failure stands)."""
    attempts, events = failed.attempts + sol.attempts, failed.events + [event] + sol.events
    if sol.success:
        sol.attempts, sol.events = attempts, events
        return sol
    failed.attempts, failed.events = attempts, failed.events + [event]
    return failed
