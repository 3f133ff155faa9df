"""Figures of the CK-vs-RK comparison (PNG and GIF), drawn by the functions of one gait's
figures (:mod:`biped.figures.gait`) with a series per knee and criterion.

Importing this module picks no matplotlib backend (``biped.cli`` does, for the command line).
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from biped.batch.summary import read_summary
from biped.figures.gait import (chronophotography_figure, ground_reaction_figure, joint_angles_figure,
                                save_figure, step_terrain, torques_figure)
from biped.figures.gait import walking_gif as gait_gif
from gaits.results import read_trajectory
from gaits.definitions import Constraints
from gaits.ground import Ground
from gaits.trajectory import Trajectory
from models import COORDINATES, BipedModel
from models.terrain import Terrain

STYLE = {("CK", "torque"): dict(color="tab:blue", label="CK"),
         ("RK", "torque"): dict(color="tab:red", label="RK, motor torque"),
         ("RK", "joint-torque"): dict(color="tab:orange", ls="--", label="RK, joint torque")}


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
    return save_figure(fig, path)


def _load(out: Path, rows: list[dict], knee: str, criterion: str, speed: float) -> Trajectory | None:
    """The solved trajectory of the row nearest ``speed`` [m/s] (with its JSON, if beside it)."""
    cands = [r for r in rows if r["knee"] == knee and r["criterion"] == criterion and r["success"] == "True"]
    if not cands:
        return None
    r = min(cands, key=lambda r: abs(float(r["speed"]) - speed))
    return dataclasses.replace(Trajectory.from_csv(out / r["csv"]), speed=float(r["speed"]))


def _series(out: Path, rows: list[dict], speed: float) -> list[tuple[Trajectory, dict]]:
    return [(tr, style) for key, style in STYLE.items()
            if (tr := _load(out, rows, *key, speed)) is not None]


def torques(rows, out: Path, speed: float, path: Path) -> Path:
    """Motor torques over one step, every knee and criterion at ``speed`` [m/s]."""
    return save_figure(torques_figure(_series(out, rows, speed), f"Motor torques over one step at v = {speed:g} m/s"),
                 path)


def joint_angles(rows, out: Path, speed: float, path: Path) -> Path:
    """Joint angles over one step, every knee and criterion at ``speed`` [m/s]."""
    return save_figure(joint_angles_figure(_series(out, rows, speed), f"Joint angles θ over one step at v = {speed:g} m/s"),
                 path)


def ground_reaction(rows, out: Path, speed: float, path: Path, hp: float) -> Path:
    """Foot forces and the centre of pressure ξ = (M − hp·Fx)/Fz at ``speed`` [m/s]."""
    return save_figure(ground_reaction_figure(_series(out, rows, speed), hp, f"Ground reaction at v = {speed:g} m/s"),
                 path)


def chronophotography(model: BipedModel, data: Trajectory, path: Path, frames: int = 12) -> Path:
    """:func:`biped.figures.gait.chronophotography_figure`, written to ``path``."""
    return save_figure(chronophotography_figure(model, data, frames), path)


def walking_gif(model: BipedModel, data: Trajectory, step: float, path: Path, steps: int = 3) -> Path:
    """:func:`biped.figures.gait.walking_gif`."""
    return gait_gif(model, data, step, path, steps)


def _swing(model: BipedModel, data: dict, terrain: Terrain = Terrain()) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(σ, heel height, toe height) [-, m, m] of the right foot over its swing above the
    ``terrain`` under it, z − z(x), from the trajectory's rows and the model's points; σ is the
    fraction of the swing's duration."""
    air = data["contact_R"] == "none"
    t = data["t"][air]
    X = np.column_stack([data[c] for c in COORDINATES])[air]
    pts = [model.points.call({"X": x}) for x in X]
    heel, toe = ([float(p[n][1]) - terrain.height(float(p[n][0])) for p in pts] for n in ("heel_R", "toe_R"))
    return (t - t[0]) / (t[-1] - t[0]), np.array(heel), np.array(toe)


def _row_terrain(row: dict, params) -> Terrain:
    """The ground of a summary row (its slope and stair columns; level without them)."""
    ground = Ground(float(row.get("slope") or 0.0), float(row.get("stair") or 0.0))
    return ground.terrain(params, float(row["step"]))


def swing_heights(rows: list[dict], out: Path, model_params, speed: float, constraints,
                  path: Path) -> Path:
    """Swing heel and toe heights over the swing at ``speed``, with the clearance profile,
    and their least value over the middle 80 % of the swing at every speed."""
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4), width_ratios=[3, 2])
    for knee in ("CK", "RK"):
        model, style = BipedModel(knee, model_params), STYLE[(knee, "torque")]
        data = _load(out, rows, knee, "torque", speed)
        if data is not None:
            s, heel, toe = _swing(model, data, step_terrain(model, data))
            ax.plot(s, 1000 * heel, color=style["color"], label=f"{knee} heel")
            ax.plot(s, 1000 * toe, color=style["color"], ls=":", label=f"{knee} toe")
        least = []
        for r in rows:
            if (r["knee"], r["criterion"]) == (knee, "torque") and r["success"] == "True":
                s2, h2, t2 = _swing(model, read_trajectory(out / r["csv"]), _row_terrain(r, model_params))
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
    ax.set_ylabel("height above the ground under it [mm]")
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
    return save_figure(fig, path)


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
    return save_figure(fig, path)


def comparison_figures(out: Path, model_params, speed: float, step: float,
                       constraints=None) -> list[Path]:
    """Every figure of a comparison folder, from its summary.csv and trajectories;
    ``constraints`` are the gait's (for the clearance profile; default settings if None)."""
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


def replay_steps(reports: dict[str, dict], path: Path, law: str = "") -> Path:
    """Per step of MuJoCo replays (``biped replay`` reports, by label): the hip's progress
    against the plan's, x_hip(k) − x_hip(0) − k·d [m], and the step's worst joint tracking
    error [rad]; ``law`` (the controller, e.g. 'PD') enters the title."""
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
    fig.suptitle(f"MuJoCo replay{', ' + law if law else ''}, per step")
    return save_figure(fig, path)
