"""Figures of the CK-vs-RK comparison (matplotlib, Agg backend, PNG and GIF)."""
from __future__ import annotations

import csv
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image  # noqa: E402

from biped.io import read_trajectory  # noqa: E402
from models import COORDINATES, JOINTS, BipedModel  # noqa: E402

STYLE = {("CK", "torque"): dict(color="tab:blue", label="CK"),
         ("RK", "torque"): dict(color="tab:red", label="RK, motor torque"),
         ("RK", "joint-torque"): dict(color="tab:orange", ls="--", label="RK, joint torque")}
JOINT_LABELS = ["ankle L (stance)", "knee L (stance)", "hip L (stance)", "hip R (swing)",
                "knee R (swing)", "ankle R (swing)"]


def read_summary(path: Path) -> list[dict]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(path)
    return path


def cost_vs_speed(rows: list[dict], path: Path) -> Path:
    """Cost vs speed per knee and criterion, and RK's relative difference to CK [%]."""
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True, height_ratios=[2, 1])
    curves = {}
    for key, style in STYLE.items():
        pts = [(float(r["speed"]), float(r["cost"])) for r in rows
               if (r["knee"], r["criterion"]) == key and r["success"] == "True"]
        failed = [float(r["speed"]) for r in rows if (r["knee"], r["criterion"]) == key and r["success"] != "True"]
        if pts:
            v, c = np.array(sorted(pts)).T
            curves[key] = dict(zip(v, c))
            ax.plot(v, c, marker="o", **style)
        if failed:
            ax.plot(failed, np.zeros(len(failed)), "x", color=style["color"], label=f"{style['label']}: failed")
    ax.set_ylabel("cost C = (1/d)∫ΓᵀΓ dt  [N²·m·s]")
    ax.set_title("Minimum-torque walking: cost per step length")
    ax.legend()
    ax.grid(alpha=0.3)
    ck = curves.get(("CK", "torque"), {})
    for key in (("RK", "torque"), ("RK", "joint-torque")):
        common = sorted(set(ck) & set(curves.get(key, {})))
        if common:
            rel = [100 * (curves[key][v] - ck[v]) / ck[v] for v in common]
            ax2.plot(common, rel, marker="o", **STYLE[key])
    ax2.axhline(0, color="k", lw=0.8)
    ax2.set_xlabel("speed v [m/s]")
    ax2.set_ylabel("(RK − CK)/CK [%]")
    ax2.grid(alpha=0.3)
    return _save(fig, path)


def _load(out: Path, rows: list[dict], knee: str, criterion: str, speed: float) -> dict | None:
    cands = [r for r in rows if r["knee"] == knee and r["criterion"] == criterion and r["success"] == "True"]
    if not cands:
        return None
    r = min(cands, key=lambda r: abs(float(r["speed"]) - speed))
    return read_trajectory(out / r["csv"]) | {"speed": float(r["speed"])}


def _over_step(rows, out, speed, path, title, ylabel, series_fn, labels):
    fig, axes = plt.subplots(2, 3, figsize=(11, 6), sharex=True)
    for key in STYLE:
        data = _load(out, rows, *key, speed)
        if data is None:
            continue
        s = data["t"] / data["t"][-1]
        for j, ax in enumerate(axes.flat):
            ax.plot(s, series_fn(data, j), **STYLE[key])
    for j, ax in enumerate(axes.flat):
        ax.set_title(labels[j], fontsize=10)
        ax.grid(alpha=0.3)
        if j >= 3:
            ax.set_xlabel("fraction of the step [-]")
        if j % 3 == 0:
            ax.set_ylabel(ylabel)
    axes.flat[0].legend(fontsize=8)
    fig.suptitle(f"{title} at v = {speed:g} m/s")
    return _save(fig, path)


def torques(rows, out: Path, speed: float, path: Path) -> Path:
    return _over_step(rows, out, speed, path, "Motor torques over one step", "Γ [N·m]",
                      lambda d, j: d[f"G{j + 1}"], JOINT_LABELS)


def joint_angles(rows, out: Path, speed: float, path: Path) -> Path:
    pairs = [(1, 0), (2, 1), (6, 2), (6, 3), (3, 4), (4, 5)]
    return _over_step(rows, out, speed, path, "Joint angles θ over one step", "θ [rad]",
                      lambda d, j: d[f"q{pairs[j][0]}"] - d[f"q{pairs[j][1]}"], JOINT_LABELS)


def ground_reaction(rows, out: Path, speed: float, path: Path, hp: float) -> Path:
    """Stance-foot forces and the centre of pressure ξ = (M − hp·Fx)/Fz."""
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
    for key in STYLE:
        data = _load(out, rows, *key, speed)
        if data is None:
            continue
        s = data["t"] / data["t"][-1]
        st = STYLE[key]
        a1.plot(s, data["FLz"], **st)
        a1.plot(s, data["FLx"], color=st["color"], ls=":")
        a2.plot(s, (data["FLm"] - hp * data["FLx"]) / data["FLz"], **st)
    a1.set_title("stance foot force: Fz (solid), Fx (dotted)")
    a1.set_ylabel("F [N]")
    a2.set_title("centre of pressure ξ ahead of the ankle")
    a2.set_ylabel("ξ [m]")
    for a in (a1, a2):
        a.set_xlabel("fraction of the step [-]")
        a.grid(alpha=0.3)
    a1.legend(fontsize=8)
    fig.suptitle(f"Ground reaction at v = {speed:g} m/s")
    return _save(fig, path)


def _segments(model: BipedModel, X: np.ndarray) -> list[np.ndarray]:
    pts = {n: np.array(v).ravel() for n, v in zip(model.points.name_out(), model.points(X))}
    chains = [["trunk_top", "hip"], ["hip", "knee_L", "ankle_L", "heel_L", "toe_L", "ankle_L"],
              ["hip", "knee_R", "ankle_R", "heel_R", "toe_R", "ankle_R"]]
    return [np.array([pts[n] for n in c]) for c in chains]


def _states(data: dict) -> np.ndarray:
    return np.column_stack([data[c] for c in COORDINATES])


def chronophotography(model: BipedModel, data: dict, path: Path, frames: int = 12) -> Path:
    """Stick figures of one step at evenly spaced instants, left leg blue, right leg red."""
    X = _states(data)
    fig, ax = plt.subplots(figsize=(9, 4))
    for k in np.linspace(0, len(X) - 1, frames).astype(int):
        alpha = 0.25 + 0.75 * k / (len(X) - 1)
        for seg, color in zip(_segments(model, X[k]), ("k", "tab:blue", "tab:red")):
            ax.plot(seg[:, 0], seg[:, 1], color=color, alpha=alpha, lw=1.5)
    ax.axhline(0, color="0.4", lw=1)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    ax.set_title(f"{model.knee}: one step at v = {data['speed']:g} m/s (later = darker)")
    return _save(fig, path)


def walking_gif(model: BipedModel, data: dict, step: float, path: Path, steps: int = 3) -> Path:
    """Animated GIF of a few steps, built from one step by relabeling and shifting."""
    X = _states(data)
    P = np.array(model.relabel())
    frames = []
    stride = max(1, len(X) // 30)  # ~30 frames per step keep the GIF small and quick
    for i in range(steps):
        Xi = X if i % 2 == 0 else X @ P.T
        Xi = Xi + np.r_[np.zeros(7), i * step, 0]
        frames.extend(Xi[::stride])
    return states_gif(model, frames, path, f"{model.knee} walking at {data['speed']:g} m/s",
                      xlim=(-0.8, steps * step + 0.5), fps=15)


def states_gif(model: BipedModel, states, path: Path, title: str,
               xlim: tuple[float, float] | None = None, fps: int = 25) -> Path:
    """Animated GIF of the stick figure at each state Xe of ``states`` (rows of 9), e.g. the
    states of a MuJoCo replay; ``xlim`` [m] defaults to the hip's range ± 0.8 m."""
    frames = np.asarray(states, dtype=float)
    if xlim is None:
        x = frames[:, COORDINATES.index("xH")]
        xlim = (float(x.min()) - 0.8, float(x.max()) + 0.8)
    fig, ax = plt.subplots(figsize=(min(16.0, 2.0 + 1.6 * (xlim[1] - xlim[0])), 3.5), dpi=80)
    lines = [ax.plot([], [], color=c, lw=2, animated=True)[0] for c in ("k", "tab:blue", "tab:red")]
    ax.axhline(0, color="0.4")
    ax.set_xlim(*xlim)
    ax.set_ylim(-0.05, 1.9)
    ax.set_aspect("equal")
    ax.set_title(title)

    images = []
    fig.canvas.draw()  # axes once; each frame then blits only the stick figure
    background = fig.canvas.copy_from_bbox(fig.bbox)
    for X_k in frames:
        fig.canvas.restore_region(background)
        for line, seg in zip(lines, _segments(model, X_k)):
            line.set_data(seg[:, 0], seg[:, 1])
            ax.draw_artist(line)
        rgba = np.asarray(fig.canvas.buffer_rgba())
        images.append(Image.fromarray(rgba[..., :3].copy()).convert("P", palette=Image.Palette.ADAPTIVE, colors=16))
    plt.close(fig)
    tmp = path.with_name(f".{path.name}.tmp.gif")
    images[0].save(tmp, save_all=True, append_images=images[1:], duration=1000 // fps, loop=0)
    tmp.replace(path)
    return path


def _swing(model: BipedModel, data: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(σ, heel height, toe height) [-, m, m] of the right foot over its swing, from the
    trajectory's rows and the model's points; σ is the fraction of the swing's duration."""
    air = data["contact_R"] == "none"
    t = data["t"][air]
    X = np.column_stack([data[c] for c in COORDINATES])[air]
    pts = [model.points.call({"X": x}) for x in X]
    heel = np.array([float(p["heel_R"][1]) for p in pts])
    toe = np.array([float(p["toe_R"][1]) for p in pts])
    return (t - t[0]) / (t[-1] - t[0]), heel, toe


def swing_heights(rows: list[dict], out: Path, model_params, speed: float, constraints,
                  path: Path) -> Path:
    """Swing heel and toe heights over the swing at ``speed``, with the clearance profile,
    and their least value over the middle 80 % of the swing at every speed."""
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4), width_ratios=[3, 2])
    for knee in ("CK", "RK"):
        model, style = BipedModel(knee, model_params), STYLE[(knee, "torque")]
        data = _load(out, rows, knee, "torque", speed)
        if data is not None:
            s, heel, toe = _swing(model, data)
            ax.plot(s, 1000 * heel, color=style["color"], label=f"{knee} heel")
            ax.plot(s, 1000 * toe, color=style["color"], ls=":", label=f"{knee} toe")
        least = []
        for r in rows:
            if (r["knee"], r["criterion"]) == (knee, "torque") and r["success"] == "True":
                s2, h2, t2 = _swing(model, read_trajectory(out / r["csv"]))
                middle = (s2 >= 0.1) & (s2 <= 0.9)
                least.append((float(r["speed"]), 1000 * min(h2[middle].min(), t2[middle].min())))
        if least:
            v, h = np.array(sorted(least)).T
            ax2.plot(v, h, marker="o", **style)
    if constraints.clearance is not None:
        sig = np.linspace(0, 1, 201)
        need = [1000 * float(constraints.required_clearance(x)) for x in sig]
        ax.plot(sig, need, "k--", lw=1, label="required (profile)")
        ax2.axhline(1000 * constraints.clearance, color="k", ls="--", lw=1, label="clearance c")
    ax.set_xlabel("fraction of the swing σ [-]")
    ax.set_ylabel("height above the ground [mm]")
    ax.set_title(f"Swing foot at v = {speed:g} m/s")
    ax.set_ylim(bottom=-2)
    ax.legend(fontsize=8, ncol=2)
    ax.grid(alpha=0.3)
    ax2.set_ylim(0, 1000 * (constraints.clearance or 0.01) * 1.5)
    ax2.ticklabel_format(axis="y", useOffset=False)
    ax2.set_xlabel("speed v [m/s]")
    ax2.set_ylabel("least heel/toe height, σ ∈ [0.1, 0.9] [mm]")
    ax2.set_title("Clearance over the middle 80 % of the swing")
    ax2.legend(fontsize=8)
    ax2.grid(alpha=0.3)
    return _save(fig, path)


def param_sweep(rows: list[dict], path: Path, param: str) -> Path:
    fig, ax = plt.subplots(figsize=(7, 4))
    for knee in ("CK", "RK"):
        pts = sorted((float(r["value"]), float(r["cost"])) for r in rows if r["knee"] == knee and r["success"] == "True")
        if pts:
            v, c = np.array(pts).T
            ax.plot(v, c, marker="o", label=knee, color=STYLE[(knee, "torque")]["color"])
    ax.set_xlabel(param)
    ax.set_ylabel("cost [N²·m·s]")
    ax.set_title(f"Sensitivity of the cost to {param}")
    ax.grid(alpha=0.3)
    ax.legend()
    return _save(fig, path)


def comparison_figures(out: Path, model_params, speed: float, step: float,
                       constraints=None) -> list[Path]:
    """Every figure of a comparison folder, from its summary.csv and trajectories;
    ``constraints`` are the gait's (for the clearance profile; default settings if None)."""
    from gaits.definitions import Constraints
    rows = read_summary(out / "summary.csv")
    figs = [cost_vs_speed(rows, out / "cost_vs_speed.png"),
            swing_heights(rows, out, model_params, speed, constraints or Constraints(),
                          out / "swing_heights.png"),
            torques(rows, out, speed, out / "torques.png"),
            joint_angles(rows, out, speed, out / "joint_angles.png"),
            ground_reaction(rows, out, speed, out / "ground_reaction.png", model_params.hp)]
    for knee in ("CK", "RK"):
        data = _load(out, rows, knee, "torque", speed)
        if data is not None:
            model = BipedModel(knee, model_params)
            figs.append(chronophotography(model, data, out / f"chronophotography_{knee}.png"))
            figs.append(walking_gif(model, data, step, out / f"walking_{knee}.gif"))
    return figs


def replay_steps(reports: dict[str, dict], path: Path) -> Path:
    """Per step of MuJoCo replays (``biped replay`` reports, by label): the hip's progress
    against the plan's, x_hip(k) − x_hip(0) − k·d [m], and the step's worst joint tracking
    error [rad]."""
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.6))
    for label, rep in reports.items():
        k = np.arange(1, len(rep["progress_vs_plan"]) + 1)
        a1.plot(k, 100 * np.array(rep["progress_vs_plan"]), marker="o", label=label)
        a2.plot(k, rep["step_tracking_error"], marker="o", label=label)
    a1.set_ylabel("hip ahead of the plan [cm]")
    a2.set_ylabel("worst joint tracking error [rad]")
    for a in (a1, a2):
        a.set_xlabel("step")
        a.grid(alpha=0.3)
    a1.legend(fontsize=8)
    fig.suptitle("MuJoCo replay, per step")
    return _save(fig, path)
