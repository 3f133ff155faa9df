"""Figures of solved gaits, shared by ``biped plot`` (one gait) and ``biped compare`` (several).

Every figure function takes :class:`gaits.trajectory.Trajectory` rows (one, or *series*:
a list of ``(trajectory, style)`` pairs, ``style`` the keyword arguments of ``Axes.plot``,
its ``label`` in the legend) and returns a matplotlib ``Figure``; :func:`save_figure`
writes one atomically.  Nothing here picks a matplotlib backend: the command line does
(``biped.cli``), a library user's own choice stands.
"""
from __future__ import annotations

import io
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image

from biped_fileio import atomic_write_bytes
from gaits.contacts import ON_GROUND
from gaits.trajectory import Trajectory
from models import COORDINATES, BipedModel
from models import kinematics
from models.kinematics import HIP, bar_angle
from models.terrain import Terrain

#: The GIFs' 16-colour quantizer: maximum coverage keeps the white background exact and
#: took 0.9 s for a 121-frame GIF where median cut (Pillow's ADAPTIVE) took 1.4 s, 90 % of
#: it quantizing (measured on the 0.8 m/s CK walk; fast octree: 0.6 s, a 254-grey background)
QUANTIZE = Image.Quantize.MAXCOVERAGE

JOINT_LABELS = ["ankle L (stance)", "knee L (stance)", "hip L (stance)", "hip R (swing)",
                "knee R (swing)", "ankle R (swing)"]
LEG_COLORS = {"trunk": "k", "L": "tab:blue", "R": "tab:red"}
#: Names of the figures of one gait (:func:`plot_gait`), the GIF last.
GAIT_FIGURES = ("torques", "joint_angles", "ground_reaction", "foot_heights", "chronophotography", "walking")
Series = list[tuple[Trajectory, dict]]


def save_figure(fig: Figure, path: Path) -> Path:
    """Write ``fig`` as PNG to ``path`` atomically (a temporary file, then rename); close it."""
    path = Path(path)
    fig.tight_layout()
    png = io.BytesIO()
    fig.savefig(png, format="png", dpi=110)
    plt.close(fig)
    atomic_write_bytes(path, png.getvalue())
    return path


def step_fraction(tr: Trajectory) -> np.ndarray:
    """(t − t₀)/T of every row [-]."""
    return (tr.t - tr.t[0]) / (tr.t[-1] - tr.t[0])


def joint_angles(tr: Trajectory) -> np.ndarray:
    """θ of every row, (n, 6) [rad]."""
    return kinematics.joint_angles(tr.X)


def _grid(series: Series, title: str, ylabel: str, values) -> Figure:
    fig, axes = plt.subplots(2, 3, figsize=(11, 6), sharex=True)
    for tr, style in series:
        s, v = step_fraction(tr), values(tr)
        for j, ax in enumerate(axes.flat):
            ax.plot(s, v[:, j], **style)
    for j, ax in enumerate(axes.flat):
        ax.set_title(JOINT_LABELS[j], fontsize=10)
        ax.grid(alpha=0.3)
        if j >= 3:
            ax.set_xlabel("fraction of the step [-]")
        if j % 3 == 0:
            ax.set_ylabel(ylabel)
    if any("label" in st for _, st in series):
        axes.flat[0].legend(fontsize=8)
    fig.suptitle(title)
    return fig


def torques_figure(series: Series, title: str = "Motor torques over one step") -> Figure:
    """The six motor torques Γ [N·m] over the step."""
    return _grid(series, title, "Γ [N·m]", lambda tr: tr.G)


def joint_angles_figure(series: Series, title: str = "Joint angles θ over one step") -> Figure:
    """The six joint angles θ [rad] over the step."""
    return _grid(series, title, "θ [rad]", joint_angles)


def _in_contact(tr: Trajectory, side: str, values: np.ndarray, flat_only: bool = False) -> np.ndarray:
    modes = tr.contact_L if side == "L" else tr.contact_R
    keep = modes == "flat" if flat_only else modes != "none"
    return np.where(keep, values, np.nan)


def ground_reaction_figure(series: Series, hp: float, title: str = "Ground reaction") -> Figure:
    """Each foot's normal and tangential force [N] while it is on the ground (left solid,
    right dashed), and the centre of pressure ξ = (M − hp·Fx)/Fz [m] of a flat foot."""
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    for tr, style in series:
        s = step_fraction(tr)
        for side, F, ls in (("L", tr.FL, "-"), ("R", tr.FR, "--")):
            st = dict(style, ls=ls, label=f"{style.get('label', '')} {side}".strip())
            axes[0].plot(s, _in_contact(tr, side, F[:, 1]), **st)
            axes[1].plot(s, _in_contact(tr, side, F[:, 0]), **st)
            with np.errstate(divide="ignore", invalid="ignore"):
                xi = np.where(F[:, 1] > 1.0, (F[:, 2] - hp * F[:, 0]) / F[:, 1], np.nan)
            axes[2].plot(s, _in_contact(tr, side, xi, flat_only=True), **st)
    for ax, t, y in zip(axes, ("normal force Fz", "tangential force Fx", "centre of pressure (flat foot)"),
                        ("Fz [N]", "Fx [N]", "ξ ahead of the ankle [m]")):
        ax.set_title(t, fontsize=10)
        ax.set_ylabel(y)
        ax.set_xlabel("fraction of the step [-]")
        ax.grid(alpha=0.3)
    if axes[0].get_legend_handles_labels()[0]:
        axes[0].legend(fontsize=8)
    fig.suptitle(title)
    return fig


def point_tracks(model: BipedModel, tr: Trajectory) -> dict[str, np.ndarray]:
    """Every named point of the model at every row, (n, 2) each [m]."""
    rows = [model.points.call({"X": x}) for x in tr.X]
    return {n: np.array([np.array(r[n]).ravel() for r in rows]) for n in model.points.name_out()}


def step_terrain(model: BipedModel, tr: Trajectory) -> Terrain:
    """The ground the rows were solved on (level when the rows do not say)."""
    if tr.gait is None or tr.step is None:
        return Terrain()
    return tr.gait.ground.terrain(model.params, tr.step)


def _phase_spans(ax, tr: Trajectory) -> None:
    s = step_fraction(tr)
    for i, rows in enumerate(tr.phase_rows()):
        a, b = s[rows[0]], s[rows[-1]]
        ax.axvspan(a, b, color=f"C{i % 10}", alpha=0.08, lw=0)
        ax.text((a + b) / 2, 1.0, str(tr.phase[rows[0]]), transform=ax.get_xaxis_transform(),
                ha="center", va="bottom", fontsize=8)


def foot_heights_figure(model: BipedModel, tr: Trajectory, title: str = "Foot heights") -> Figure:
    """Heel (solid) and toe (dotted) heights [mm] of both feet over the step, the phases
    shaded."""
    pts, s, ground = point_tracks(model, tr), step_fraction(tr), step_terrain(model, tr)

    def above(p: np.ndarray) -> np.ndarray:  # height above the terrain under each point [m]
        return p[:, 1] - np.array([ground.height(x) for x in p[:, 0]])
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    for ax, side in zip(axes, "LR"):
        ax.plot(s, 1000 * above(pts[f"heel_{side}"]), color=LEG_COLORS[side], label="heel")
        ax.plot(s, 1000 * above(pts[f"toe_{side}"]), color=LEG_COLORS[side], ls=":", label="toe")
        ax.axhline(0, color="0.4", lw=0.8)
        _phase_spans(ax, tr)
        ax.set_title(f"{'left' if side == 'L' else 'right'} foot", fontsize=10, pad=14)
        ax.set_xlabel("fraction of the step [-]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[0].set_ylabel("height above the ground [mm]")
    fig.suptitle(title)
    return fig


def segments(model: BipedModel, X: np.ndarray) -> list[np.ndarray]:
    """Polylines (k, 2) [m] of the stick figure at Xe: trunk, left leg, right leg."""
    pts = {n: np.array(v).ravel() for n, v in zip(model.points.name_out(), model.points(X))}
    chains = [["trunk_top", "hip"], ["hip", "knee_L", "ankle_L", "heel_L", "toe_L", "ankle_L"],
              ["hip", "knee_R", "ankle_R", "heel_R", "toe_R", "ankle_R"]]
    return [np.array([pts[n] for n in c]) for c in chains]


#: (xH, zH) in Xe, and per leg (thigh, shin) segment angles: (q2, q1) left, (q3, q4) right
LEGS = tuple((COORDINATES.index(thigh), COORDINATES.index(shin)) for thigh, shin in (("q2", "q1"), ("q3", "q4")))


def knee_circles(model: BipedModel, X: np.ndarray) -> list[tuple[np.ndarray, float]]:
    """The RK knee's rolling circles at Xe, ((centre [m], radius [m]), …): per leg the
    thigh's, C2 = hip + (l2 − r2)·e(q_thigh) of radius r2, and the shin's,
    C1 = C2 + (r1 + r2)·e(γ) of radius r1 (:func:`models.kinematics.leg_chain`); none for CK."""
    if model.knee != "RK":
        return []
    p, hip, out = model.params, np.asarray(X[HIP], float), []
    e = lambda q: np.array([np.sin(q), -np.cos(q)])  # noqa: E731
    for thigh, shin in LEGS:
        c2 = hip + (p.l2 - p.r2) * e(X[thigh])
        c1 = c2 + (p.r1 + p.r2) * e(bar_angle(p, X[thigh], X[shin]))
        out += [(c2, float(p.r2)), (c1, float(p.r1))]
    return out


def _contact_marks(ax, model: BipedModel, tr: Trajectory) -> list[np.ndarray]:
    """Marks on the ground of the foot points that hold in each phase; returns them."""
    marks = []
    for i, rows in enumerate(tr.phase_rows()):
        k = rows[len(rows) // 2]
        pts = {n: np.array(v).ravel() for n, v in zip(model.points.name_out(), model.points(tr.X[k]))}
        xs, zs = [], []
        for side, modes in (("L", tr.contact_L), ("R", tr.contact_R)):
            xs += [pts[f"{part}_{side}"][0] for part in ON_GROUND[str(modes[k])]]
            zs += [pts[f"{part}_{side}"][1] for part in ON_GROUND[str(modes[k])]]
        depth = np.array(zs) - 0.012 * (i + 1)  # under the contact points (on the ground)
        ax.plot(xs, depth, "^", color=f"C{i % 10}", ms=6,
                label=f"{tr.phase[k]}: L {tr.contact_L[k]}, R {tr.contact_R[k]}")
        marks.append(np.column_stack([xs, depth]))
    return marks


def chronophotography_figure(model: BipedModel, tr: Trajectory, frames: int = 12,
                             title: str | None = None) -> Figure:
    """Stick figures of one step at evenly spaced instants (later = darker), the RK knee's
    circles, and per phase the contact points that hold, marked under the ground; the axes
    are fitted to the drawing (equal scale, no empty margins)."""
    times = np.linspace(tr.t[0], tr.t[-1], frames)
    ks = [int(np.argmin(np.abs(tr.t - t))) for t in times]
    fig, ax = plt.subplots()
    drawn = []
    for i, k in enumerate(ks):
        alpha = 0.25 + 0.75 * i / max(1, frames - 1)
        for seg, color in zip(segments(model, tr.X[k]), LEG_COLORS.values()):
            ax.plot(seg[:, 0], seg[:, 1], color=color, alpha=alpha, lw=1.5)
            drawn.append(seg)
        for centre, r in knee_circles(model, tr.X[k]):
            ax.add_patch(plt.Circle(centre, r, fill=False, color="0.3", alpha=alpha, lw=0.8))
    drawn += _contact_marks(ax, model, tr)
    pts = np.vstack(drawn)
    pad = 0.03
    (x0, z0), (x1, z1) = pts.min(axis=0) - pad, pts.max(axis=0) + pad
    ground = step_terrain(model, tr)  # its profile, each riser drawn vertical
    xs = np.sort(np.r_[np.linspace(x0, x1, 200), [x + e for x, _ in ground.risers for e in (-1e-9, 0)]])
    ax.plot(xs, [ground.height(x) for x in xs], color="0.4", lw=1)
    ax.set_xlim(x0, x1)
    ax.set_ylim(z0, z1)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), title="contacts that hold",
              title_fontsize=7, frameon=False)
    speed = f" at v = {tr.speed:g} m/s" if tr.speed is not None else ""
    ax.set_title(title or f"{model.knee}: one step{speed} (later = darker)", fontsize=10)
    height = 5.0
    fig.set_size_inches(min(18.0, 3.2 + (height - 0.8) * (x1 - x0) / (z1 - z0)), height)  # + legend
    return fig


def walking_gif(model: BipedModel, tr: Trajectory, step: float, path: Path, steps: int = 3) -> Path:
    """Animated GIF of a few steps [step: d, m], built from one step by relabeling and shifting."""
    P = np.array(model.relabel())
    frames = []
    stride = max(1, len(tr.X) // 30)  # ~30 frames per step keep the GIF small and quick
    for i in range(steps):
        Xi = tr.X if i % 2 == 0 else tr.X @ P.T
        frames.extend((Xi + np.r_[np.zeros(7), i * step, 0])[::stride])
    speed = f" at {tr.speed:g} m/s" if tr.speed is not None else ""
    return states_gif(model, frames, path, f"{model.knee} walking{speed}", xlim=(-0.8, steps * step + 0.5), fps=15)


def states_gif(model: BipedModel, states, path: Path, title: str,
               xlim: tuple[float, float] | None = None, fps: int = 25) -> Path:
    """Animated GIF of the stick figure at each state Xe of ``states`` (rows of 9), e.g. the
    states of a MuJoCo replay; ``xlim`` [m] defaults to the hip's range ± 0.8 m.  Drawn on
    its own Agg canvas (any backend, no display), written atomically."""
    frames = np.asarray(states, dtype=float)
    if xlim is None:
        x = frames[:, COORDINATES.index("xH")]
        xlim = (float(x.min()) - 0.8, float(x.max()) + 0.8)
    fig = Figure(figsize=(min(16.0, 2.0 + 1.6 * (xlim[1] - xlim[0])), 3.5), dpi=80)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    lines = [ax.plot([], [], color=c, lw=2, animated=True)[0] for c in LEG_COLORS.values()]
    ax.axhline(0, color="0.4")
    ax.set_xlim(*xlim)
    ax.set_ylim(-0.05, 1.9)
    ax.set_aspect("equal")
    ax.set_title(title)
    images = []
    canvas.draw()  # axes once; each frame then blits only the stick figure
    background = canvas.copy_from_bbox(fig.bbox)
    for X_k in frames:
        canvas.restore_region(background)
        for line, seg in zip(lines, segments(model, X_k)):
            line.set_data(seg[:, 0], seg[:, 1])
            ax.draw_artist(line)
        rgb = Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3].copy())
        images.append(rgb.quantize(colors=16, method=QUANTIZE))
    gif = io.BytesIO()
    images[0].save(gif, format="GIF", save_all=True, append_images=images[1:], duration=1000 // fps, loop=0)
    atomic_write_bytes(path, gif.getvalue())
    return Path(path)


def plot_gait(tr: Trajectory, out: str | Path | None = None, name: str = "gait",
              gif: bool = True, model: BipedModel | None = None) -> dict:
    """The figures of one solved gait (``GAIT_FIGURES``): torques, joint angles, ground
    reaction and centre of pressure, foot heights, chronophotography, and a walking GIF.

    Parameters
    ----------
    tr : the rows, with their knee and parameters (``sol.trajectory``, or
        ``Trajectory.from_csv`` with the JSON beside the CSV)
    out : a folder: the figures are written there as ``NAME_FIGURE.png`` and
        ``NAME_walking.gif`` (atomically) and closed.  None: nothing is written and the open
        figures are returned (no GIF), e.g. for ``plt.show()`` or a notebook.
    model : the model (default: built from ``tr.knee`` and ``tr.params``)

    Returns
    -------
    dict of figure name → written path (``out`` given) or ``Figure``
    """
    model = model or tr.model()
    what = f"{model.knee} {getattr(tr.gait, 'name', '')}".strip()
    what += f" at v = {tr.speed:g} m/s" if tr.speed is not None else ""
    one = [(tr, dict(color="tab:blue"))]
    figs = {"torques": torques_figure(one, f"Motor torques over one step, {what}"),
            "joint_angles": joint_angles_figure(one, f"Joint angles θ over one step, {what}"),
            "ground_reaction": ground_reaction_figure(one, float(model.params.hp), f"Ground reaction, {what}"),
            "foot_heights": foot_heights_figure(model, tr, f"Heel and toe heights, {what}"),
            "chronophotography": chronophotography_figure(model, tr)}
    if out is None:
        return figs
    out = Path(out)
    paths = {k: save_figure(f, out / f"{name}_{k}.png") for k, f in figs.items()}
    if gif:
        step = tr.step if tr.step is not None else float(tr.X[-1, 7] - tr.X[0, 7])
        paths["walking"] = walking_gif(model, tr, step, out / f"{name}_walking.gif")
    return paths
