"""The closed loop's Poincaré return map in MuJoCo, linearized: its Floquet multipliers.

**Section.**  σ(x) = (xH − x_ankle − xH_plan(0)) / d, the hip's progress over the *current*
stance ankle per step length (the replay's phase with the footprint replaced by the ankle, so
that it is a function of the state alone), at σ = σ* (:func:`section_phase`: the middle of the
plan's longest single support on a flat stance foot; 0.5 for ss).  The crossing is linearly
interpolated between MuJoCo's time steps (0.2 ms), in the plan frame (legs relabeled when the
right foot is in stance, ``Terms.to_plan``), so every step's crossing is comparable and one
step is one return.

**Coordinates kept.**  y = (q1 … q6, q̇1 … q̇6, δ): the six segment angles other than the
stance foot's, their rates, and δ = x_ankle − x_footprint, how far the stance ankle is from
the footprint the controller measures its phase from (set at the touchdown: the replay's
memory, a state of the closed loop).  The stance foot is flat on the ground at the section,
so the contact-constrained directions, (q0, x_ankle, z_ankle) and their rates, are not
coordinates: a state is rebuilt from y (:func:`rebuild`) with the stance foot where the
template has it (q0 and the ankle's position held, (q̇0, ẋH, żH) solving Ac·Ẋ = Ac·Ẋ_template
with Ac the flat foot's contact Jacobian) and the footprint δ behind the ankle.

**Phase direction.**  Among the 13 directions of y, one moves the state along the flow, off
the section; the section keeps the 12 orthogonal to ∇σ(y) (E, orthonormal in the scaled
coordinates).  Each is perturbed, the state is walked to the *next step's* crossing, and
DP = Eᵀ·(∂y⁺/∂z)·E is the 12 × 12 linearization of the return map; y⁺ lies on the section,
so Eᵀ takes its coordinates.  The loop is orbitally stable when all 12 multipliers eig(DP)
lie inside the unit circle.

**Finite differences, fitted.**  Central differences at several amplitudes, y* ± a·ε·D·e_j
for a in :data:`AMPLITUDES` (D = diag(:data:`ANGLE_STEP` on angles, :data:`RATE_STEP` on rates,
:data:`OFFSET_STEP` on δ)), and each column the least-squares slope through them,

    ∂z⁺/∂z_j ≈ Σ_a a·(z⁺(a) − z⁺(−a))/2 / Σ_a a²,

the odd part of the response (the ± pairs cancel its even part, a constant and a²) fitted by
a line.  Why a fit: the closed loop in MuJoCo is not a smooth map at the scale of ε.  The
touchdown is detected on the 0.2 ms time grid and the controller switches there, so every
return carries a jitter of about 0.05–0.2 ε in y⁺ (consecutive crossings of the converged
walk differ by as much); one pair at ±ε then put an error of about ±0.05 on the leading
multiplier (CK ss, 12 intervals: 0.386 from ±ε, 0.64 from ±2ε alone, 0.40 from ±3ε alone,
while a perturbation along its eigenvector decayed like 0.42–0.45 per step).  The fit over
three pairs has 1/√14 of one pair's jitter per column (√2/√(Σ a²)) and stays in the linear
range: along the leading eigenvector the one-step response is a line within the jitter out
to ±4ε.  ``step_check`` is the largest change of a multiplier's modulus when the fit leaves
out one pair (a jackknife over the amplitudes: how far the jitter moves them).

**Fixed point.**  :data:`CONVERGE_STEPS` steps of the replay from the plan's start; the last
crossing is the template y*.  ``fixed_point_residual`` is |y⁺(y*) − y*| in the scaled
coordinates (how far the orbit is from period one).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from biped.replay.walk import Plan, Run, advance, start
from biped.robustness.perturb import Case
from models import COORDINATES

ANGLE_STEP = 1e-2  # ε on angles [rad]
RATE_STEP = 1e-1  # ε on angular rates [rad/s]
CONVERGE_STEPS = 12  # steps walked from the plan's start to reach the orbit [1]
OFFSET_STEP = 2e-3  # ε on the footprint offset [m]
AMPLITUDES = (1.0, 2.0, 3.0)  # the ± a·ε pairs each column of DP is fitted through [1]
#: [ε units] the largest |y⁺(y*) − y*| of a period-one walk: the converged walks' crossings
#: differ by 0.02–0.4 ε (the touchdown jitter); heel-toe under PD limps, its steps alternating
#: 0.467 / 0.529 m, at 19–28 ε, and ss at 1.0 m/s wanders at 1–2.6 ε
PERIOD_ONE_TOL = 1.0
KEPT = [COORDINATES.index(f"q{i}") for i in range(1, 7)]  # y's angles in Xe
#: the layout of y: the kept angles [rad], their rates [rad/s], the footprint offset [m]
Y_ANGLES = np.arange(len(KEPT))
Y_RATES = len(KEPT) + Y_ANGLES
Y_OFFSET = 2 * len(KEPT)
BASE = [COORDINATES.index(c) for c in ("q0", "xH", "zH")]  # held by the stance foot
XH = COORDINATES.index("xH")


def section_phase(plan: Plan) -> float:
    """σ*: the middle of the plan's longest run of rows with the stance (left) foot flat and
    the swing foot in the air."""
    ok = [c["L"] == "flat" and c["R"] == "none" for c in plan.contacts]
    best, run_start, best_span = None, None, -1.0
    for i, flag in enumerate(ok + [False]):
        if flag and run_start is None:
            run_start = i
        if not flag and run_start is not None:
            span = plan.s[i - 1] - plan.s[run_start]
            if span > best_span:
                best, best_span = (plan.s[run_start], plan.s[i - 1]), span
            run_start = None
    if best is None:
        raise ValueError("section: the plan has no single support on a flat foot")
    return float(0.5 * (best[0] + best[1]))


def section_value(run: Run) -> float:
    """σ at the current state (the module's docstring)."""
    X = run.sim.state()[0]
    ankle = run.sim.site(f"ankle_{run.walk.stance}")[0]
    return float((X[XH] - ankle - run.plan.hip_x0) / run.plan.step)


@dataclass
class Crossing:
    """One crossing of the section: y, the plan-frame (X, Ẋ), the time [s] and the time since
    the step's touchdown [s]."""

    y: np.ndarray
    X: np.ndarray
    dX: np.ndarray
    t: float
    since: float


@dataclass
class SectionRecorder:
    """A replay hook: records the crossings of σ = ``phase`` upward in steps after the
    ``after_touchdowns``-th touchdown, and stops the replay after ``stop_after`` of them."""

    phase: float
    after_touchdowns: int = 0
    stop_after: int | None = None
    crossings: list[Crossing] = field(default_factory=list)
    _prev: tuple | None = None

    def before(self, run: Run) -> None:
        pass

    def _now(self, run: Run) -> tuple:
        X, dX = run.terms.to_plan(*run.sim.state(), run.walk.stance, run.walk.footprint)
        offset = run.sim.site(f"ankle_{run.walk.stance}")[0] - run.walk.footprint
        return (len(run.walk.touchdowns), section_value(run), X, dX, float(run.sim.data.time), offset)

    def after(self, run: Run) -> bool:
        now, prev = self._now(run), self._prev
        self._prev = now
        if prev is None or prev[0] != now[0] or now[0] <= self.after_touchdowns:
            return False
        if not prev[1] < self.phase <= now[1]:
            return False
        w = (self.phase - prev[1]) / (now[1] - prev[1])
        X, dX, t, offset = ((1 - w) * a + w * b for a, b in zip(prev[2:], now[2:]))
        y = np.concatenate([X[KEPT], dX[KEPT], [offset]])
        self.crossings.append(Crossing(y, X, dX, float(t), float(t - run.walk.t_step)))
        return self.stop_after is not None and len(self.crossings) >= self.stop_after


def converge(case: Case, steps: int = CONVERGE_STEPS) -> list[Crossing]:
    """The crossings of a replay from the plan's start (one per step while it walks)."""
    plan = case.plan()
    rec = SectionRecorder(section_phase(plan))
    advance(start(plan, case.ctrl), steps, hooks=(rec,))
    return rec.crossings


def rebuild(run: Run, template: Crossing, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The plan-frame (X, Ẋ) with y's angles and rates and the stance foot as in
    ``template`` (the module's docstring)."""
    X, dX = template.X.copy(), template.dX.copy()
    X[KEPT], dX[KEPT] = y[Y_ANGLES], y[Y_RATES]
    # the ankle is (xH, zH) + g(angles): one shift of (xH, zH) puts it back exactly
    X[[XH, XH + 1]] += run.terms.dynamics(template.X, template.dX)["ankle_L"] - \
        run.terms.dynamics(X, dX)["ankle_L"]
    Ac = run.terms.dynamics(X, dX)[("L", "flat")][0]
    target = run.terms.dynamics(template.X, template.dX)[("L", "flat")][0] @ template.dX
    free = [i for i in range(9) if i not in BASE]
    dX[BASE] = np.linalg.solve(Ac[:, BASE], target - Ac[:, free] @ dX[free])
    return X, dX


def from_section(case: Case, template: Crossing, y: np.ndarray) -> Run:
    """A replay started on the section at y (left foot in stance, its footprint at x = 0):
    the walk's clock as in the template (``since`` after a touchdown at t = 0)."""
    plan = case.plan()
    run = start(plan, case.ctrl)
    X, dX = rebuild(run, template, y)
    run.sim.set_state(X, dX)
    run.sim.data.time = template.since
    run.walk.touchdowns, run.walk.hip_x_at_touchdown = [0.0], [float(X[XH] - plan.hip_x0)]
    run.walk.t_step, run.contacts = 0.0, run.sim.floor_contacts()
    # the ankle sits at the template's offset from x = 0: move the footprint for y's offset
    run.walk.footprint = float(template.y[Y_OFFSET] - y[Y_OFFSET])
    return run


def returns(case: Case, template: Crossing, y: np.ndarray, n: int = 1) -> list[np.ndarray]:
    """y at the next ``n`` crossings from a start on the section at y (fewer if it fell)."""
    run = from_section(case, template, y)
    rec = SectionRecorder(template_phase(case), after_touchdowns=1, stop_after=n)
    advance(run, 1 + n + 1, hooks=(rec,))
    return [c.y for c in rec.crossings]


def template_phase(case: Case) -> float:
    return section_phase(case.plan())


def scales() -> np.ndarray:
    """D: the finite-difference step of each coordinate of y [rad, rad/s]."""
    n = len(KEPT)
    return np.concatenate([np.full(n, ANGLE_STEP), np.full(n, RATE_STEP), [OFFSET_STEP]])


def section_basis(case: Case, template: Crossing) -> np.ndarray:
    """E (13 × 12): an orthonormal basis, in the scaled coordinates z = D⁻¹·(y − y*), of the
    directions that keep σ (∇σ by central differences of :func:`rebuild`)."""
    run, D = start(case.plan(), case.ctrl), scales()
    plan = case.plan()
    grad = np.zeros(len(D))
    for j in range(len(D)):
        dy = np.zeros(len(D))
        dy[j] = 1e-3 * D[j]
        hp, hm = (rebuild(run, template, template.y + sgn * dy)[0][XH] for sgn in (1, -1))
        grad[j] = (hp - hm) / (2e-3 * plan.step)
    u, _, _ = np.linalg.svd(grad[:, None], full_matrices=True)
    return u[:, 1:]


def return_job(job: tuple[Case, Crossing, np.ndarray, int]) -> list[np.ndarray]:
    """:func:`returns` as one executor job."""
    return returns(*job)


def linearize(case: Case, template: Crossing, E: np.ndarray, pmap, scale: float = 1.0,
              amplitudes: tuple[float, ...] = AMPLITUDES) -> np.ndarray:
    """DP = Eᵀ·(∂y⁺/∂z)·E, each column fitted through the central differences at the steps
    ±a·``scale``·D, a in ``amplitudes`` (the module's docstring); ``pmap`` runs the returns
    (the batches' executor, ``biped.batch.executor``).  Raises RuntimeError when a perturbed
    replay does not reach the next crossing."""
    return fit_columns(run_pairs(case, template, E, pmap, scale, amplitudes), E, amplitudes)


def run_pairs(case: Case, template: Crossing, E: np.ndarray, pmap, scale: float,
              amplitudes: tuple[float, ...]) -> dict[tuple[int, float], np.ndarray]:
    """y⁺ after one return from y* + a·``scale``·D·E[:, j], for every column j and a = ±amplitude."""
    D = scales() * scale
    keys = [(j, sgn * a) for j in range(E.shape[1]) for a in amplitudes for sgn in (1.0, -1.0)]
    out = pmap(return_job, [(case, template, template.y + a * D * E[:, j], 1) for j, a in keys])
    if any(len(o) < 1 for o in out):
        raise RuntimeError("a perturbed replay fell before the next crossing")
    return {key: o[0] / D for key, o in zip(keys, out)}


def fit_columns(scaled: dict[tuple[int, float], np.ndarray], E: np.ndarray,
                amplitudes: tuple[float, ...]) -> np.ndarray:
    """Eᵀ·(the least-squares slope of each column): Σ_a a·(z⁺(a) − z⁺(−a))/2 / Σ_a a², with
    ``scaled`` the returns y⁺/(scale·D) of :func:`run_pairs`."""
    norm = sum(a * a for a in amplitudes)
    cols = [sum(a * (scaled[j, a] - scaled[j, -a]) / 2.0 for a in amplitudes) / norm
            for j in range(E.shape[1])]
    return E.T @ np.column_stack(cols)


def jackknife(scaled: dict[tuple[int, float], np.ndarray], E: np.ndarray,
              amplitudes: tuple[float, ...], lam: np.ndarray) -> float:
    """The largest change of a multiplier's modulus (sorted) when one pair is left out of the fit."""
    worst = 0.0
    for left_out in amplitudes:
        kept = tuple(a for a in amplitudes if a != left_out)
        other = multipliers(fit_columns(scaled, E, kept))
        worst = max(worst, float(np.abs(np.abs(lam) - np.abs(other)).max()))
    return worst


def period_one(residual: float | None) -> bool:
    """Whether a walk whose section returns miss their start by ``residual`` [ε units]
    (``fixed_point_residual``) is on a period-one orbit (:data:`PERIOD_ONE_TOL`): only there
    do the multipliers of the one-step return map say whether the loop is stable."""
    return residual is not None and residual <= PERIOD_ONE_TOL


def multipliers(DP: np.ndarray) -> np.ndarray:
    """eig(DP), largest modulus first."""
    lam = np.linalg.eigvals(DP)
    return lam[np.argsort(-np.abs(lam), kind="stable")]


def floquet(case: Case, pmap, check: bool = True, steps: int = CONVERGE_STEPS) -> dict:
    """The multipliers of the closed loop's return map and how far to trust them (JSON-ready).

    Keys: ``section_phase`` σ*, ``multipliers`` ([re, im], largest modulus first),
    ``max_modulus``, ``period_one`` (:func:`period_one` of the fixed-point residual),
    ``stable`` (period one and every kept multiplier inside the unit circle), ``amplitudes``
    (the ±a·ε pairs fitted; without ``check`` only ±ε), ``step_check`` (the largest change of a
    multiplier's modulus when one pair is left out of the fit; None without ``check``),
    ``fixed_point_residual`` and
    ``convergence`` (|y_k − y_(k−1)| scaled, per step of the approach), the steps ε;
    ``steps`` walked from the plan's start to reach the orbit.
    """
    if case.library:
        raise RuntimeError("not computed for --control library (its section state would hold the gait chosen)")
    history = converge(case, steps)
    if len(history) < 3:
        raise RuntimeError(f"the replay crossed the section {len(history)} times in "
                           f"{steps} steps (it fell)")
    template, D = history[-1], scales()
    E = section_basis(case, template)
    amplitudes = AMPLITUDES if check else AMPLITUDES[:1]
    scaled = run_pairs(case, template, E, pmap, 1.0, amplitudes)
    DP = fit_columns(scaled, E, amplitudes)
    lam = multipliers(DP)
    spread = jackknife(scaled, E, amplitudes, lam) if check else None
    nxt = returns(case, template, template.y, 1)
    steps = [float(np.linalg.norm((b.y - a.y) / D)) for a, b in zip(history, history[1:])]
    residual = float(np.linalg.norm((nxt[0] - template.y) / D)) if nxt else None
    return {"section_phase": template_phase(case), "coordinates": [f"q{i}" for i in range(1, 7)]
            + [f"dq{i}" for i in range(1, 7)] + ["footprint_offset"], "angle_step": ANGLE_STEP,
            "rate_step": RATE_STEP, "offset_step": OFFSET_STEP,
            "multipliers": [[float(z.real), float(z.imag)] for z in lam],
            "max_modulus": float(np.abs(lam).max()), "period_one": period_one(residual),
            "stable": bool(np.abs(lam).max() < 1.0 and period_one(residual)),
            "amplitudes": list(amplitudes), "step_check": spread, "fixed_point_residual": residual,
            "convergence": steps, "matrix": DP.tolist(), "basis": E.tolist(),
            "template": {"y": template.y.tolist(), "X": template.X.tolist(), "dX": template.dX.tolist(),
                         "t": template.t, "since": template.since}}
