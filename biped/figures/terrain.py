"""``make terrain``'s figure: the cost and RK/CK against the slope and against the stair
height, per gait, knee and criterion (:mod:`biped.studies.terrain`'s rows)."""
from __future__ import annotations

import math
from pathlib import Path

import matplotlib.pyplot as plt

from biped.figures.comparison import STYLE
from biped.figures.gait import save_figure

GAIT_LINES = {"ss": "-", "heel-toe": ":"}
AXES = (("slope", "slope [deg], uphill positive"), ("stair", "stair rise per footprint H [m]"))


def _curve(rows: list[dict], gait: str, key: tuple, axis: str, field: str) -> tuple[list, list]:
    """(terrain values, ``field``) of the verified rows of one gait, knee and criterion on
    the level ground and the grounds of ``axis`` (the other one zero), in order."""
    other = "stair" if axis == "slope" else "slope"
    pts = sorted((r[axis], r[field]) for r in rows
                 if r["gait"] == gait and (r["knee"], r["criterion"]) == key and r[other] == 0
                 and r["verified"] and not math.isnan(r[field]))
    return [p[0] for p in pts], [p[1] for p in pts]


def terrain_figure(rows: list[dict], path: Path) -> Path:
    """Top: the cost [N²·m] (log scale) against the slope (left) and the stair (right);
    bottom: each row's cost over CK's on the same gait and ground.  Unverified rows are
    left out of the curves and marked with an x on the bottom axis."""
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex="col", height_ratios=[2, 1])
    for col, (axis, label) in enumerate(AXES):
        top, bottom = axes[0][col], axes[1][col]
        for gait, ls in GAIT_LINES.items():
            for key, style in STYLE.items():
                x, c = _curve(rows, gait, key, axis, "cost")
                if x:
                    top.plot(x, c, marker="o", **{**style, "ls": ls, "label": f"{gait}, {style['label']}"})
                x, q = _curve(rows, gait, key, axis, "ratio_to_ck")
                if x and key != ("CK", "torque"):
                    bottom.plot(x, q, marker="o", **{**style, "ls": ls, "label": f"{gait}, {style['label']}"})
        bad = [r[axis] for r in rows if not r["verified"] and r["stair" if axis == "slope" else "slope"] == 0]
        if bad:
            bottom.plot(bad, [1.0] * len(bad), "kx", label="not verified (summary.csv)")
            bottom.legend(fontsize=7)
        top.set_yscale("log")
        top.set_ylabel("cost C = (1/d)∫ΓᵀΓ dt [N²·m]")
        top.grid(alpha=0.3, which="both")
        bottom.set_ylabel("RK / CK")
        bottom.set_xlabel(label)
        bottom.grid(alpha=0.3)
    axes[0][0].legend(fontsize=7)
    fig.suptitle("Minimum-torque walking at 0.75 m/s, d = 0.5 m, on slopes and stairs")
    return save_figure(fig, path)
