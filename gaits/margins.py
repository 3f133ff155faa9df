"""The gait's constraints re-checked on its rows, from the model's own points and maps.

Each margin is ≥ 0 where its constraint holds (negative: violated), in the constraint's
own unit, and only the constraints that the gait imposes (its :class:`Constraints`
switches) are checked.  Nothing here reuses the builder's expressions: the points come
from :class:`models.BipedModel`, the centre of pressure from its definition, and the
impulses from the model's impact map applied to the pre-impact row.

Margins [unit]
--------------
normal [N]        F_n of every foot on the ground, F_n = n·F across the ground (n the
                  terrain's normal, :class:`models.terrain.Terrain`; Fz on level ground)
friction [N]      μ·F_n − |F_t|, F_t = t·F along the ground
cop [N·m]         the contact wrench's moment about the heel, and minus it about the toe:
                  (ξ_c − ξ_heel − m)·F_n and (ξ_toe − m − ξ_c)·F_n, ξ_c the point of the sole
                  where the moment vanishes, m the gait's ``cop_margin``
ground [m]        height of every heel and toe not on the ground above the terrain under it,
                  along the normal, (z − z(x))·cos α, at the rows and between
clearance [m]     h − h_min(σ) of the swing heel and toe, σ the fraction of the swing's
                  duration (:meth:`Constraints.required_clearance`), and of the swing sole
                  above each stair nosing it spans (the sole's height at the nosing's x
                  minus the nosing's)
between_*         the geometric margins on the transcription's interpolant between rows
knee [rad]        knee flexion θ2, θ5
ankle_range [rad] range − |θ1|, range − |θ6|
joint_range [rad] range − |θi|
hip_range [rad]   range − |θ3|, range − |θ4|
torque [N·m]      bound − |Γi|
reach [m²]        (REACH·2·l2)² − |w|², w the knee-to-knee vector of a closed double support
touchdown [m/s]   −n·ṗ of each landing point just before an impact (−ż on level ground)
liftoff [m/s]     n·ṗ of each point of a foot that leaves at an impact, just after it
impulse_*         normal, friction and CoP of the impact impulses [N·s, N·m·s]
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from gaits.contacts import FOOT, SIDES, ContactSet, other
from gaits.definitions import Constraints, Gait
from models import BipedModel
from models.kinematics import PAIRED_JOINTS, REACH, joint_angles, knee_gap
from models.terrain import Terrain

if TYPE_CHECKING:
    from gaits.trajectory import Trajectory


def vertical_rate(model: BipedModel, side: str, point: str, X: np.ndarray, dX: np.ndarray,
                  normal: tuple[float, float] = (0.0, 1.0)) -> float:
    """Velocity [m/s] of the heel or toe of foot ``side`` at (X, Ẋ) along ``normal`` (the
    ground's; vertical by default): n·(Jc·Ẋ), Jc its contact Jacobian."""
    return float(np.dot(normal, (np.array(model.contact_jacobian(side, point)(X)) @ dX)[:2]))


def points(model: BipedModel, X: np.ndarray) -> dict[str, np.ndarray]:
    """The model's named points [m] at configuration X, each as (x, z)."""
    return {k: np.array(v).ravel() for k, v in model.points.call({"X": X}).items()}


def points_along(model: BipedModel, Xs: np.ndarray) -> list[dict[str, np.ndarray]]:
    """:func:`points` at each row of ``Xs`` (n, 9), in one call of the model's points
    mapped over the rows (a verification asks for thousands)."""
    Xs = np.atleast_2d(np.asarray(Xs, float))
    if not len(Xs):
        return []
    mapped = {k: np.array(v) for k, v in model.points.map(len(Xs)).call({"X": Xs.T}).items()}
    return [{k: v[:, i] for k, v in mapped.items()} for i in range(len(Xs))]


def wrench_margins(model: BipedModel, c: Constraints, side: str, mode: str, X: np.ndarray,
                   F: np.ndarray, terrain: Terrain = Terrain(),
                   pts: dict[str, np.ndarray] | None = None) -> dict[str, float]:
    """Normal, friction and (flat foot) CoP margins of a contact force or impulse F, in the
    frame of ``terrain`` under the foot's contact point: n its normal, t = (n_z, −n_x).

    For a flat foot F = (Fx, Fz, M) acts at the ankle a, M about it; its moment about a
    point r is M_r = M + (a − r) × F, (u × F = u_x·Fz − u_z·Fx).  Along the ground's line
    under the ankle, r = g + s·t with g = (a_x, z(a_x)), M_r = M_g − s·F_n, so the CoP is at
    s_c = M_g/F_n and the margins are (s_c − s_heel − m)·F_n and (s_toe − m − s_c)·F_n,
    s_p = t·(p − g), m = ``c.cop_margin`` (on level ground with m = 0, (x_c − x_heel)·Fz and
    (x_toe − x_c)·Fz).  ``pts``: :func:`points` at X when known already.
    """
    pts = points(model, X) if pts is None else pts
    where = pts[f"ankle_{side}"] if mode == "flat" else pts[f"{mode}_{side}"]
    n = np.array(terrain.normal(float(where[0])))
    Ft, Fn = float(np.dot((n[1], -n[0]), F[:2])), float(np.dot(n, F[:2]))
    out = {}
    if c.unilateral:
        out["normal"] = Fn
    if c.friction:
        out["friction"] = c.mu * Fn - abs(Ft)
    if c.cop and mode == "flat":
        a = pts[f"ankle_{side}"]
        g, t = np.array([a[0], terrain.height(float(a[0]))]), np.array((n[1], -n[0]))
        u = a - g
        moment = float(F[2]) + u[0] * float(F[1]) - u[1] * float(F[0])  # M_g
        s_heel, s_toe = (float(t @ (pts[f"{p}_{side}"] - g)) for p in ("heel", "toe"))
        m = c.cop_margin  # the CoP at least m inside the heel and the toe
        out["cop"] = min(moment - (s_heel + m) * Fn, (s_toe - m) * Fn - moment)
    return out


def terrain_height(terrain: Terrain, point: np.ndarray) -> float:
    """Distance [m] of a point above the terrain under it, along the tread's normal:
    (z − z(x))·cos α."""
    return (float(point[1]) - terrain.height(float(point[0]))) * np.cos(terrain.slope)


def nosing_heights(terrain: Terrain, heel: np.ndarray, toe: np.ndarray) -> list[float]:
    """Height [m] of a sole above each stair nosing (x_i, z_i) that it spans: the segment
    heel–toe's height at x_i, z_heel + (z_toe − z_heel)·(x_i − x_heel)/(x_toe − x_heel),
    minus z_i (none when no nosing lies between the heel's and the toe's x)."""
    lo, hi = sorted((float(heel[0]), float(toe[0])))
    out = []
    for x, z in terrain.nosings():
        if lo <= x <= hi and hi > lo:
            out.append(float(heel[1] + (toe[1] - heel[1]) * (x - heel[0]) / (toe[0] - heel[0])) - z)
    return out


def geometric_margins(model: BipedModel, c: Constraints, X: np.ndarray, contact: dict[str, str],
                      swing_fraction: dict[str, float], terrain: Terrain = Terrain(),
                      pts: dict[str, np.ndarray] | None = None) -> dict[str, float]:
    """Margins of the constraints on one configuration X with contacts {side: mode}; a foot
    in the air is at ``swing_fraction[side]`` of its swing; heights are above ``terrain``;
    ``pts``: :func:`points` at X when known already."""
    out: dict[str, float] = {}
    pts = points(model, X) if pts is None else pts
    cs = ContactSet(contact["L"], contact["R"])
    for side in SIDES:
        mode = contact[side]
        heights = [terrain_height(terrain, pts[f"{n}_{side}"]) for n in cs.off_ground(side)]
        if mode == "none":  # a swinging sole over a nosing
            heights += nosing_heights(terrain, pts[f"heel_{side}"], pts[f"toe_{side}"])
        if c.ground and heights:
            out["ground"] = min(heights)
        if mode == "none" and c.clearance is not None:
            need = float(c.required_clearance(swing_fraction[side]))
            out["clearance"] = min(heights) - need
    theta = np.array(joint_angles(X)).ravel()
    if c.knee_limit:
        out["knee"] = min(theta[j] for j in PAIRED_JOINTS["knee"])
    if c.ankle_range is not None:
        out["ankle_range"] = c.ankle_range - max(abs(theta[j]) for j in PAIRED_JOINTS["ankle"])
    if c.joint_range is not None:
        out["joint_range"] = c.joint_range - np.abs(theta).max()
    if c.hip_range is not None:
        out["hip_range"] = c.hip_range - max(abs(theta[j]) for j in PAIRED_JOINTS["hip"])
    if cs.double:  # a closed double support within reach, on any pair of contacts
        p = model.params
        w = np.array(knee_gap(p, ca.DM(pts["ankle_L"]), ca.DM(pts["ankle_R"]), X[1], X[4])).ravel()
        out["reach"] = (REACH * 2 * p.l2) ** 2 - float(w @ w)
    return out


def _merge(into: dict[str, float], new: dict[str, float], prefix: str = "") -> None:
    for k, v in new.items():
        into[prefix + k] = min(into.get(prefix + k, np.inf), v)


def swing_windows(tr: Trajectory, side: str) -> list[tuple[float, float]]:
    """(lift-off, touchdown) times [s] of each run of rows with foot ``side`` in the air."""
    air = np.asarray(tr.__dict__[f"contact_{side}"]) == "none"
    out, k = [], 0
    while k < len(air):
        if air[k]:
            j = k
            while j + 1 < len(air) and air[j + 1]:
                j += 1
            out.append((float(tr.t[k]), float(tr.t[j])))
            k = j
        k += 1
    return out


def step_swing_windows(gait: Gait, tr: Trajectory) -> dict[str, list[tuple[float, float]]]:
    """The swing windows of both feet (:func:`swing_windows`), a swing that crosses the
    step's end (:meth:`Gait.carried_swing`) stretched over its part in the neighbouring
    step: the rear foot's window in flight at the step's end by the right foot's first
    window, and that window back by the rear foot's, as in the transcription."""
    windows = {side: swing_windows(tr, side) for side in SIDES}
    last = len(gait.phases) - 1
    if gait.phases[last].contact_L == "none" and gait.carried_swing(last, "L")[1] \
            and windows["L"] and windows["R"]:
        (a, b), (c, d) = windows["L"][-1], windows["R"][0]
        windows["L"][-1], windows["R"][0] = (a, b + (d - c)), (c - (b - a), d)
    return windows


def swing_fraction(windows: dict[str, list], t: float) -> dict[str, float]:
    out = {}
    for side, spans in windows.items():
        for t0, t1 in spans:
            if t0 <= t <= t1 and t1 > t0:
                out[side] = (t - t0) / (t1 - t0)
    return out


def step_terrain(model: BipedModel, gait: Gait, step: float) -> Terrain:
    """The terrain of a step of length ``step`` [m] of ``gait`` (its :class:`Ground`'s)."""
    return gait.ground.terrain(model.params, step)


def point_margins(model: BipedModel, gait: Gait, tr: Trajectory,
                  between: list[tuple[np.ndarray, dict[str, str], float]],
                  step: float | None = None) -> list[dict[str, float]]:
    """The geometric margins at each configuration ``between`` the rows of ``tr`` ((X,
    contacts, t) triples on the interpolant), a swinging foot placed in its swing by t, on
    the terrain of a step of length ``step`` [m] (default the rows')."""
    terrain = step_terrain(model, gait, tr.step if step is None else step)
    windows = step_swing_windows(gait, tr)
    at = points_along(model, np.array([X for X, _, _ in between]))
    return [geometric_margins(model, gait.constraints, X, contact, swing_fraction(windows, t), terrain, pts)
            for (X, contact, t), pts in zip(between, at)]


def row_margins(model: BipedModel, gait: Gait, tr: Trajectory,
                between: list[dict[str, float]] = (), step: float | None = None) -> dict[str, float]:
    """Worst margin of each imposed path constraint over the rows of ``tr``, and of the
    geometric ones over the points between them (:func:`point_margins`), as ``between_*``."""
    c, out, terrain = gait.constraints, {}, step_terrain(model, gait, tr.step if step is None else step)
    windows = step_swing_windows(gait, tr)
    for k, pts in enumerate(points_along(model, tr.X)):
        contact = {"L": str(tr.contact_L[k]), "R": str(tr.contact_R[k])}
        sigma = swing_fraction(windows, tr.t[k])
        _merge(out, geometric_margins(model, c, tr.X[k], contact, sigma, terrain, pts))
        for side, F in (("L", tr.FL[k]), ("R", tr.FR[k])):
            if contact[side] != "none":
                _merge(out, wrench_margins(model, c, side, contact[side], tr.X[k], F, terrain, pts))
        if c.torque_bound is not None:
            _merge(out, {"torque": c.torque_bound - np.abs(tr.G[k]).max()})
    for margins in between:
        _merge(out, margins, "between_")
    return out


def impact_checks(model: BipedModel, gait: Gait, step: float, tr: Trajectory,
                  phase_rows: list[np.ndarray]) -> tuple[dict[str, float], dict[str, float]]:
    """Every impact recomputed with ``model.impact_map`` from the pre-impact row.

    Returns (margins, errors): the touchdown, lift-off and impulse margins, and the errors
    ``impact_velocity`` [m/s, rad/s] (|[P·]Ẋ⁺ − Ẋ of the next row|, P the relabeling after
    the step's closing impact) and ``touchdown_position`` [m, rad] (a new contact against
    its anchor, the right foot's at the front footprint +d; or the angle of a heel or toe
    stance that comes down flat).
    """
    c, p, margins, errors = gait.constraints, model.params, {}, {}
    P, terrain = np.array(model.relabel()), step_terrain(model, gait, step)
    normal = terrain.normal(0.0)
    for i, rows in enumerate(phase_rows):
        imp = gait.impact(i)
        if imp is None:
            continue
        a, b = rows[-1], phase_rows[(i + 1) % len(phase_rows)][0]
        Xm, dXm = tr.X[a], tr.dX[a]
        dXp, lam_side, lam_other = (np.array(v).ravel() for v in
                                    model.impact_map(imp.side, imp.mode, imp.other_mode)(Xm, dXm))
        _merge(errors, {"impact_velocity": float(np.abs((P @ dXp if imp.closing else dXp) - tr.dX[b]).max())})
        foot_angle = Xm[FOOT[imp.side]] - terrain.slope
        if imp.new_contact:
            target = gait.ground.anchor(p, imp.side, imp.mode, 1 if imp.closing else 0, step)
            pos = np.array(model.contact_point(imp.side, imp.mode)(Xm)).ravel() - target
            miss = np.r_[pos, [foot_angle] if imp.mode == "flat" else []]
        else:
            miss = np.array([foot_angle])
        _merge(errors, {"touchdown_position": float(np.abs(miss).max())})
        _merge(margins, wrench_margins(model, c, imp.side, imp.mode, Xm, lam_side, terrain), "impulse_")
        if imp.other_mode is not None:
            _merge(margins, wrench_margins(model, c, other(imp.side), imp.other_mode, Xm, lam_other, terrain),
                   "impulse_")
        if imp.leaving and c.liftoff_up:
            rates = [vertical_rate(model, other(imp.side), n, Xm, dXp, normal) for n in imp.leaving]
            _merge(margins, {"liftoff": min(rates)})
        if c.landing_down:
            _merge(margins, {"touchdown": min(c.landing_rate_bound - vertical_rate(model, imp.side, n, Xm, dXm, normal)
                                               for n in imp.landing)})
    return margins, errors
