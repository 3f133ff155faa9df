"""A seed gait's rows fitted to another phase's contacts (issues 20 and 22).

A homotopy seed (:func:`gaits.guess.guess_from_rows`) cuts another gait's optimum into this
gait's phases and hands each phase the coordinates y = X[coords] of its chart.  Where the
phase holds a contact the seed gait does not (heel-toe's double support keeps the rear toe
on the ground while the ss optimum's rear foot already swings), the chart places that foot
at its anchor and closes the chain through the thighs and the hip: the body is no longer
where the seed had it, the velocities and accelerations no longer belong to the
configuration, and the phase's dynamics rows start far from feasible (measured: 1.27e3 on
the built-in heel-toe, almost all in the double support).

Here each such row is projected instead: the chart's coordinates y that put the body
closest to the seed's configuration X̂,

    y* = argmin_y ½ ‖W·(X(y) − X̂)‖²,

with X(y) the chart's configuration (the model's own contact points at the terrain's
anchors) and W weighing 1 the thigh, shin and foot angles of the legs whose ankle the
chart moves and :data:`KEEP` everything else (the other leg, the trunk and the hip), solved
by Gauss–Newton from y = X̂[coords].  The rates follow from the projected path itself,
ẏ = dy/dt and ÿ = dẏ/dt (second-order differences on the phase's nodes), so that the
start is consistent with the collocation's ẏ = v.

Then, in every phase, the contact forces f are fitted to the phase's own dynamics residual
(the NLP's, r = D·Ẍ + H + Q − B·Γ − Σ Acᵀ·F, affine in f) with the seed's torques Γ, by
least squares node by node: where the contacts agree with the seed's this gives back the
seed's own forces, which the fixed weight shares (Fz = M·g per foot, Fx = M = 0) do not.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from gaits.charts import Chart
from gaits.contacts import SIDES
from models import BipedModel
from models.kinematics import LEG_INDICES, NQ

#: Weight of the coordinates a projection keeps (hip, trunk, the legs the chart leaves in place),
#: against 1 for the angles of a leg whose ankle the chart moves.
KEEP = 1e4
#: [m] an ankle the chart moves by more than this marks a contact the seed does not hold (the
#: linear interpolation of the rows between their nodes moves a held one by up to 2e-4 from
#: a 12-interval ss optimum, tests/test_seedfit.py; as dt², some 16 times less on 40, not measured).
MOVED = 1e-3
#: Gauss–Newton iterations at most, and the step size [rad, m] below which it stops.
GN_ITERATIONS, GN_TOL = 30, 1e-12
#: [rad, m] the largest Gauss–Newton step (its largest component): a projection moves a leg by
#: a fraction of this, and a longer step is along a direction the chart barely sees.
GN_MAX_STEP = 0.5
#: halvings of a step that does not lower the distance, before the projection stops there.
GN_HALVINGS = 30
#: a step that raises the distance by no more than this fraction is taken as it is: at the fit
#: the distance moves by rounding only, and a converging projection keeps its full steps.
GN_ROUNDING = 1e-9


def configuration_jacobian(chart: Chart, inputs: list[np.ndarray]) -> ca.Function:
    """y → (X(y), ∂X/∂y) of ``chart`` at the numeric state-map inputs ``inputs`` [p, θ…]."""
    zero = ca.SX.zeros(chart.ny)
    X = chart.state_map(chart.y, zero, zero, *[ca.DM(i) for i in inputs])[0]
    return ca.Function(f"projection_{chart.name}", [chart.y], [X, ca.jacobian(X, chart.y)])


def moved_sides(model: BipedModel, X_chart: np.ndarray, X_seed: np.ndarray) -> tuple[str, ...]:
    """The sides whose ankle [m] the chart puts elsewhere than the seed has it, at any row
    of ``X_chart`` and ``X_seed`` (n, 9): the feet holding a contact the seed does not."""
    out = []
    for side in SIDES:
        ankle = model.point(f"ankle_{side}")
        gap = max(float(np.max(np.abs(np.array(ankle(xc)).ravel() - np.array(ankle(xs)).ravel())))
                  for xc, xs in zip(X_chart, X_seed))
        if gap > MOVED:
            out.append(side)
    return tuple(out)


def weights(sides: tuple[str, ...]) -> np.ndarray:
    """W (9,): 1 on the thigh, shin and foot angles of ``sides``, :data:`KEEP` elsewhere."""
    w = np.full(NQ, KEEP)
    for side in sides:
        w[list(LEG_INDICES[side])] = 1.0
    return w


def project(fn: ca.Function, X_seed: np.ndarray, y0: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Gauss–Newton on min ½‖w·(X(y) − X̂)‖² from ``y0`` (``fn``: y → (X, ∂X/∂y)); the y [rad, m].

    Safeguarded: a step is at most :data:`GN_MAX_STEP` in every component and is halved until
    the distance goes down (to :data:`GN_ROUNDING`); where no halving lowers it, the projection
    stops.  So the result is never farther from X̂ than ``y0`` is, but for rounding.
    (Undamped, the steps diverged where the chart can barely close its chain: on the double
    support of benchmarks/gaits/heel-ds.toml, seeded from ds-ss, shins at 40–145 rad and
    forces of 1e10 N.)"""
    y = np.array(y0, dtype=float)
    X, J = (np.array(o) for o in fn(y))
    dist = float(np.sum((w * (X.ravel() - X_seed)) ** 2))
    for _ in range(GN_ITERATIONS):
        step = np.linalg.lstsq(w[:, None] * J, -w * (X.ravel() - X_seed), rcond=None)[0]
        step *= min(1.0, GN_MAX_STEP / max(float(np.max(np.abs(step))), 1e-300))
        for _ in range(GN_HALVINGS):
            X_new, J_new = (np.array(o) for o in fn(y + step))
            d_new = float(np.sum((w * (X_new.ravel() - X_seed)) ** 2))
            if d_new <= dist * (1 + GN_ROUNDING):
                break
            step /= 2
        else:
            return y  # no step lowers the distance: y is the fit
        y, X, J, dist = y + step, X_new, J_new, d_new
        if np.max(np.abs(step)) < GN_TOL:
            break
    return y


def fitted_forces(dynamics: ca.Function, rows: dict[str, np.ndarray], inputs: list[np.ndarray]) -> np.ndarray:
    """The contact forces f (n, nf) [N, N·m] closest to balancing the phase's dynamics on
    ``rows`` (y, v, a, u, f as the phase's guess), node by node: the residual
    r = D·Ẍ + H + Q − B·Γ − Σ Acᵀ·F is affine in f, so f = f₀ − (∂r/∂f)⁺·r(f₀)."""
    f = ca.SX.sym("f", rows["f"].shape[1])
    syms = [ca.SX.sym(f"x{k}", rows[k].shape[1]) for k in ("y", "v", "a", "u")]
    r = dynamics(*syms, f, *[ca.DM(i) for i in inputs])
    fn = ca.Function("force_fit", [*syms, f], [r, ca.jacobian(r, f)])
    out = np.array(rows["f"], dtype=float)
    for k in range(len(out)):
        res, J = (np.array(o) for o in fn(*[rows[key][k] for key in ("y", "v", "a", "u")], out[k]))
        out[k] -= np.linalg.lstsq(J, res.ravel(), rcond=None)[0]
    return out


def fitted_rows(model: BipedModel, chart: Chart, inputs: list[np.ndarray], t: np.ndarray,
                X_seed: np.ndarray) -> dict[str, np.ndarray] | None:
    """The chart's (y, ẏ, ÿ) (n, ny) at the times ``t`` [s] of a phase whose seed rows
    ``X_seed`` (n, 9) hold contacts they do not (see the module), or None when the chart
    already reproduces them (every ankle where the seed has it: nothing to fit)."""
    fn = configuration_jacobian(chart, inputs)
    sel = list(chart.coords)
    X_chart = np.array([np.array(fn(x[sel])[0]).ravel() for x in X_seed])
    sides = moved_sides(model, X_chart, X_seed)
    if not sides:
        return None
    w = weights(sides)
    y = np.array([project(fn, x, x[sel], w) for x in X_seed])
    v = np.gradient(y, t, axis=0, edge_order=2)
    return dict(y=y, v=v, a=np.gradient(v, t, axis=0, edge_order=2))
