"""Figures of ``biped codesign``: the optimal design against speed, and the cost landscape
over the knee radii with the co-design optimum marked.

Importing this module picks no matplotlib backend (``biped.cli`` does, for the command line).
"""
from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from biped.figures.gait import save_figure

CRITERION_STYLE = {"torque": dict(color="tab:red", marker="o", label="motor torque"),
                   "joint-torque": dict(color="tab:orange", marker="s", ls="--", label="joint torque")}


def _ok(r: dict) -> bool:
    return str(r["success"]) == "True"


def design_vs_speed(rows: list[dict], free: tuple[str, ...], bounds: dict, path: Path) -> Path:
    """Per criterion: each free field's optimum [m or SI] against speed (bounds dashed), and
    the design's cost over CK's at the same speed."""
    fig, axes = plt.subplots(len(free) + 1, 1, figsize=(7, 2.4 * (len(free) + 1)), sharex=True)
    for ax, name in zip(axes, free):
        for cost, style in CRITERION_STYLE.items():
            pts = sorted((float(r["speed"]), float(r[name])) for r in rows if r["criterion"] == cost and _ok(r))
            if pts:
                ax.plot(*np.array(pts).T, **style)
        for b in bounds[name]:
            ax.axhline(b, color="k", lw=0.8, ls=":")
        ax.set_ylabel(f"optimal {name}")
        ax.grid(alpha=0.3)
    axes[0].legend(title="criterion")
    axes[0].set_title("Co-design: the best knee per speed (dotted: the bounds)")
    ax = axes[-1]
    for cost, style in CRITERION_STYLE.items():
        pts = sorted((float(r["speed"]), float(r["ratio"])) for r in rows
                     if r["criterion"] == cost and r["ratio"] not in ("", None))
        if pts:
            ax.plot(*np.array(pts).T, **style)
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_ylabel("best design / CK")
    ax.set_xlabel("speed v [m/s]")
    ax.grid(alpha=0.3)
    return save_figure(fig, path)


def cost_landscape(grid: list[dict], rows: list[dict], axes_names: tuple[str, str], path: Path) -> Path:
    """Per criterion, the cost of fixed radii over CK's at the landscape speed, filled
    contours with the level 1 (RK = CK) drawn; the co-design optimum at that speed marked
    (star) and the points that did not solve crossed."""
    costs = [c for c in CRITERION_STYLE if any(g["criterion"] == c for g in grid)]
    fig, panels = plt.subplots(1, len(costs), figsize=(5.6 * len(costs), 4.6), squeeze=False)
    a, b = axes_names
    for ax, cost in zip(panels[0], costs):
        pts = [g for g in grid if g["criterion"] == cost]
        speed = float(pts[0]["speed"])
        best = next(r for r in rows if r["criterion"] == cost and abs(float(r["speed"]) - speed) < 1e-9)
        ck = float(best["ck_cost"])
        xs, ys = sorted({float(g[a]) for g in pts}), sorted({float(g[b]) for g in pts})
        Z = np.full((len(ys), len(xs)), np.nan)
        for g in pts:
            if _ok(g):
                Z[ys.index(float(g[b])), xs.index(float(g[a]))] = float(g["cost"]) / ck
        filled = ax.contourf(xs, ys, Z, levels=14, cmap="viridis")
        fig.colorbar(filled, ax=ax, label=f"{cost} cost / CK ({ck:.4g})")
        if np.nanmin(Z) < 1 < np.nanmax(Z):
            ax.contour(xs, ys, Z, levels=[1.0], colors="w", linewidths=1.5)
        bad = [(float(g[a]), float(g[b])) for g in pts if not _ok(g)]
        if bad:
            ax.plot(*np.array(bad).T, "rx", ms=9, label="no optimum")
        ax.plot(*np.array([(float(g[a]), float(g[b])) for g in pts]).T, ".", color="0.3", ms=4)
        if _ok(best):
            ax.plot(float(best[a]), float(best[b]), "*", color="tab:red", ms=16, mec="w",
                    label=f"co-design optimum: {float(best['cost']) / ck:.3f} × CK")
        pad = 0.03 * (xs[-1] - xs[0]), 0.03 * (ys[-1] - ys[0])  # the optimum sits on a bound
        ax.set_xlim(xs[0] - pad[0], xs[-1] + pad[0])
        ax.set_ylim(ys[0] - pad[1], ys[-1] + pad[1])
        ax.set_xlabel(f"{a} [m]")
        ax.set_ylabel(f"{b} [m]")
        ax.set_title(f"{CRITERION_STYLE[cost]['label']}, v = {speed:g} m/s")
        ax.legend(loc="upper right", fontsize=8)
    return save_figure(fig, path)
