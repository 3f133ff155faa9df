"""Figures of walking against running (:mod:`biped.studies.walkrun`): cost and step length
against speed, one panel per knee and criterion, a line per gait."""
from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt

from biped.figures.gait import save_figure

SERIES = (("CK", "torque"), ("RK", "torque"), ("RK", "joint-torque"))
GAIT_STYLE = {"ss": dict(color="tab:blue", marker="o"), "ss-soft": dict(color="tab:cyan", marker="o", ls="--"),
              "heel-toe": dict(color="tab:green", marker="s"),
              "run": dict(color="tab:red", marker="^")}


def _panels(rows: list[dict], path: Path, value: str, ylabel: str, title: str) -> Path:
    """One panel per knee and criterion: ``value`` of the verified rows against speed, a line
    per gait; the speeds of rows that failed or were not verified marked × at the bottom."""
    fig, axes = plt.subplots(1, len(SERIES), figsize=(13, 4), sharey=True)
    for ax, (knee, criterion) in zip(axes, SERIES):
        for gait, style in GAIT_STYLE.items():
            mine = sorted((r for r in rows if (r["knee"], r["criterion"], r["gait"]) == (knee, criterion, gait)),
                          key=lambda r: r["speed"])
            ok = [r for r in mine if r["verified"]]
            ax.plot([r["speed"] for r in ok], [r[value] for r in ok], label=gait, **style)
            bad = [r["speed"] for r in mine if not r["verified"]]
            if bad:
                ax.plot(bad, [0.0] * len(bad), "x", color=style["color"], label=f"{gait}: no verified optimum")
        ax.set_title(f"{knee}, {criterion}")
        ax.set_xlabel("speed v [m/s]")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel(ylabel)
    axes[0].legend(fontsize=8)
    fig.suptitle(title)
    return save_figure(fig, path)


def cost_vs_speed(rows: list[dict], path: Path) -> Path:
    """Cost per step length against speed, per gait (free step length)."""
    return _panels(rows, path, "cost", "cost (1/d)∫Σ wᵢΓᵢ² dt  [N²·m·s]",
                   "Walking against running, free step: cost per metre")


def step_vs_speed(rows: list[dict], path: Path) -> Path:
    """Optimal step length against speed, per gait."""
    return _panels(rows, path, "step", "step length d [m]", "Walking against running: optimal step length")
