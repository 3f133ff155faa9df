"""``make robustness``'s comparison of the knees: per gait, against the speed, the smallest
push survived [N·s], the largest unexpected step down and up [cm] and the largest Floquet
multiplier's modulus, CK against RK under each law (the rows of ``results/robustness/summary.csv``,
:func:`biped.robustness.report.write_summary`)."""
from __future__ import annotations

import math
from pathlib import Path

import matplotlib.pyplot as plt

from biped.figures.gait import save_figure

KNEE_COLORS = {"CK": "tab:blue", "RK": "tab:red"}
#: (summary column, axis label, scale to the plotted unit)
PANELS = (("push_smallest", "smallest push survived [N·s]", 1.0),
          ("step_down", "step down survived [cm]", 100.0),
          ("step_up", "step up survived [cm]", 100.0),
          ("max_modulus", "largest Floquet |λ| (stable < 1)", 1.0))
LAW_LINES = ("-", "--", ":", "-.")


def law_name(control: str) -> str:
    """A short legend name of a law label (:func:`biped.robustness.report.law_label`)."""
    if control == "pd":
        return "PD"
    if control == "pd-time":
        return "PD, time-indexed"
    return "orbit-gated lean" if control.endswith("-orbit") else control


def _value(row: dict, field: str) -> float:
    try:
        return float(row[field])
    except (TypeError, ValueError):
        return math.nan


def full_rows(rows: list[dict]) -> list[dict]:
    """The rows of full reports (multipliers and terrain figures, not ``--pushes-only``)."""
    return [r for r in rows if not math.isnan(_value(r, "max_modulus")) and not math.isnan(_value(r, "step_down"))]


def knee_figure(rows: list[dict], path: Path) -> Path | None:
    """One row of panels per gait (:data:`PANELS` against the speed [m/s]), a line per knee
    and law, and a × at 0 on the push panel for a report whose undisturbed replay fails (it
    has no other figure); None (nothing written) when no row is a full report."""
    stalled = [r for r in rows if r.get("baseline_survived") == "False"]  # no figure but this
    rows = full_rows(rows)
    if not rows:
        return None
    gaits = sorted({r["gait"] for r in rows}, key=lambda g: (g != "ss", g))
    laws = sorted({r["control"] for r in rows}, key=lambda c: (c != "pd", c))
    fig, axes = plt.subplots(len(gaits), len(PANELS), figsize=(15, 3.4 * len(gaits)), squeeze=False)
    for i, gait in enumerate(gaits):
        for j, (field, label, scale) in enumerate(PANELS):
            ax = axes[i][j]
            for k, law in enumerate(laws):
                for knee, color in KNEE_COLORS.items():
                    mine = sorted((r for r in rows if (r["gait"], r["control"], r["knee"]) == (gait, law, knee)),
                                  key=lambda r: _value(r, "speed"))
                    if mine:
                        ax.plot([_value(r, "speed") for r in mine], [_value(r, field) * scale for r in mine],
                                color=color, ls=LAW_LINES[k % len(LAW_LINES)], label=f"{knee}, {law_name(law)}")
                        for r in mine:  # hollow: not a period-one walk (its multipliers judge nothing)
                            ax.plot(_value(r, "speed"), _value(r, field) * scale, "o", color=color,
                                    mfc=color if r.get("period_one") != "False" else "none")
            failed = [r for r in stalled if r["gait"] == gait]  # the undisturbed replay fails
            if field == "push_smallest" and failed:
                for r in failed:
                    ax.plot(_value(r, "speed"), 0.0, "x", color=KNEE_COLORS.get(r["knee"], "k"), ms=8)
                label += "; ×: fails unpushed"
            if field == "max_modulus":
                ax.axhline(1.0, color="k", lw=0.8)
                label += "; hollow: not period one"
            ax.set_title(f"{gait}: {label}", fontsize=9)
            ax.set_xlabel("speed [m/s]")
            ax.grid(alpha=0.3)
        axes[i][0].legend(fontsize=7)
    fig.suptitle("CK against RK: the closed loop's robustness per gait and speed (biped robustness)")
    return save_figure(fig, path)
