"""A mesh that follows the phases' durations, for a phase that its share of the intervals
under-resolves.

A gait's mesh gives each phase a fixed share of the intervals (:attr:`PhaseSpec.share`),
while a phase with free duration bounds may take a much larger share of the step's time.
Measured (docs/performance.md, an unseen CK ds-ss robot at 0.37 m/s, a 0.74 m step): its
double support has 10 % of the intervals and up to 40 % of the step; on the 30-interval coarse
mesh (3 intervals there) both kinematic starts reached 787.1, an artefact; the 120-interval
solve from it ran 1081 Ipopt iterations to 3340.1, which failed its verification in the double
support (local error 0.16), and its refinement 689 more to the verified 4569.1.

A phase whose time share τ_k exceeds :data:`RESPLIT` times its interval share σ_k = n_k/N
(n_k its intervals in the gait's own split of N, :func:`phase_counts`) has intervals that many
times the mean; then the mesh of the same size is split in proportion
to the phases' time shares (:func:`ocp.mesh.counts_by_share`, at least 2 a phase), each
phase graded as its spec says (:func:`gaits.builder.graded_mesh`).  The built-in gaits'
optima reach τ/σ = 1.66 at most (heel-toe's flat foot 1.62, the run's flight 1.66; every
committed gait measured), so their meshes are the shares'.
"""
from __future__ import annotations

from gaits.builder import graded_mesh
from gaits.definitions import Gait
from ocp.mesh import counts_by_share
from ocp.problem import Result

#: τ_k / σ_k above which a phase is re-split (the module's docstring)
RESPLIT = 2.0


def phase_counts(gait: Gait, intervals: int) -> list[int]:
    """n_k: the gait's own split of ``intervals`` between its phases, max(2, round(σ·N)) each
    (``PhaseSpec.share`` σ; one phase takes them all), as :func:`gaits.solve.build_problem`
    builds it."""
    if len(gait.phases) == 1:
        return [int(intervals)]
    return [max(2, int(round(spec.share * intervals))) for spec in gait.phases]


def time_shares(res: Result) -> list[float]:
    """τ_k: each phase's share of the step's time in a solve."""
    total = sum(ph.duration for ph in res.phases)
    return [ph.duration / total for ph in res.phases]


def duration_mesh(gait: Gait, intervals: int, res: Result) -> tuple[tuple[float, ...], ...] | None:
    """The mesh of ``intervals`` intervals split by the phases' time shares in ``res`` when one
    phase's τ_k/σ_k exceeds :data:`RESPLIT` in the gait's own split of them; None when none
    does (that split serves), or for one phase."""
    if len(gait.phases) < 2:
        return None
    tau, own = time_shares(res), phase_counts(gait, intervals)
    if max(t * sum(own) / n for t, n in zip(tau, own)) <= RESPLIT:
        return None
    counts = counts_by_share(intervals, tau, least=2)
    return tuple(graded_mesh(spec, n) for spec, n in zip(gait.phases, counts))
