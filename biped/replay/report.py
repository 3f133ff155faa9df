"""The replay's report: JSON-ready figures and a short summary for the terminal."""
from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import numpy as np

from biped.replay.mj import MjBiped
from biped.replay.walk import Controller, Plan, Walk
from biped.replay.impacts import ImpactProbe
from models import COORDINATES
from biped_fileio import atomic_write_text

#: names of Γ1 … Γ6 in the plan frame: the stance leg is the plan's left leg
ROLES = ("stance_ankle", "stance_knee", "stance_hip", "swing_hip", "swing_knee", "swing_ankle")


def _progress(plan: Plan, walk: Walk) -> dict:
    """Hip progress per step against the plan's: hip x at the k-th touchdown, from the start,
    minus k·d [m] (horizontal: d·cos α on a slope; negative: behind the plan), and each step's length [m]."""
    x = np.array([plan.hip_x0, *walk.hip_x_at_touchdown])
    k = np.arange(1, len(x))
    return {"step_lengths": np.diff(x).tolist(),
            "progress_vs_plan": (x[1:] - plan.hip_x0 - k * plan.run).tolist()}


def _clipping(walk: Walk) -> dict:
    n = max(walk.control_steps, 1)
    return {"control_steps": walk.control_steps, "clipped_steps": walk.clipped_steps,
            "fraction": walk.clipped_steps / n,
            "per_motor": dict(zip(ROLES, walk.clipped.tolist())), "qp_fallbacks": walk.fallbacks}


def report(plan: Plan, walk: Walk, steps: int, ctrl: Controller, sim: MjBiped,
           probe: ImpactProbe) -> dict:
    """The replay's figures (JSON-ready): distances [m], speeds [m/s], times [s], errors
    [rad] and torques [N·m]; errors and torques per joint role (:data:`ROLES`), the largest
    of all steps; ``peak_demand`` is what the law asked before the clip."""
    x0 = float(plan.hip_x0)
    if walk.touchdowns:
        t_end, x_end = walk.touchdowns[-1], walk.hip_x_at_touchdown[-1]
    else:
        t_end, x_end = float(sim.data.time), float(sim.state()[0][COORDINATES.index("xH")])
    n = len(walk.touchdowns)
    mean_speed = (x_end - x0) / t_end if t_end > 0 else 0.0
    return {
        "knee": plan.knee, "gait": plan.gait, "control": ctrl.control, "index": ctrl.index,
        "velocity": ctrl.velocity, "impact_window": ctrl.impact_window,
        "gains": asdict(ctrl.gains), "timestep": float(sim.model.opt.timestep),
        "steps_requested": steps, "steps_completed": n, "completed": n >= steps,
        "fell": walk.fell_at is not None, "fell_at": walk.fell_at, "fall_reason": walk.fall_reason,
        "touchdown_times": walk.touchdowns, "hip_x_at_touchdown": walk.hip_x_at_touchdown,
        "terrain": plan.ground.as_dict(), "stance_sole_z": walk.footprint_z,
        **_progress(plan, walk),
        "distance": x_end - x0, "planned_distance": plan.run * n,
        "mean_speed": mean_speed, "planned_speed": plan.speed * plan.run / plan.step,  # horizontal
        "speed_ratio": mean_speed * plan.step / (plan.speed * plan.run),
        "worst_tracking_error": float(walk.worst_error.max()),
        "step_tracking_error": walk.step_error,
        "tracking_error": dict(zip(ROLES, walk.worst_error.tolist())),
        "peak_torque": dict(zip(ROLES, walk.peak_torque.tolist())),
        "peak_demand": dict(zip(ROLES, walk.peak_demand.tolist())),
        "planned_peak_torque": dict(zip(ROLES, np.abs(plan.columns["G"]).max(axis=0).tolist())),
        "torque_bound": ctrl.torque_bound, "within_bound": walk.clipped_steps == 0,
        "clipping": _clipping(walk),
        "touchdowns": probe.log,
    }


def write_report(rep: dict, path: Path) -> None:
    """The report as JSON, written atomically."""
    atomic_write_text(path, json.dumps(rep, indent=2, allow_nan=False) + "\n")


def summary_lines(rep: dict) -> list[str]:
    """A short human-readable summary of :func:`report`'s dict."""
    clip = rep["clipping"]
    lines = [f"{rep['knee']} {rep['gait']} replay ({rep['control']}, {rep['index']}-indexed, "
             f"{rep['velocity']} velocity): {rep['steps_completed']}/{rep['steps_requested']} steps, "
             f"hip {rep['distance']:.3f} m (planned {rep['planned_distance']:.3f} m)",
             f"  mean speed {rep['mean_speed']:.3f} m/s (planned {rep['planned_speed']:.3f})"
             f"  worst tracking error {rep['worst_tracking_error']:.3f} rad",
             f"  torque bound {rep['torque_bound']:g} N·m hit in {clip['clipped_steps']} of "
             f"{clip['control_steps']} control steps"
             + (f" (QP without a solution in {clip['qp_fallbacks']})" if rep["control"] != "pd" else "")]
    peaks = "  ".join(f"{j} {rep['peak_torque'][j]:.0f}/{rep['planned_peak_torque'][j]:.0f}"
                      for j in ROLES)
    lines.append(f"  peak |torque| replay/plan [N·m]: {peaks}")
    if rep["fell"]:
        lines.append(f"  FELL at t = {rep['fell_at']:.3f} s: {rep['fall_reason']}")
    return lines
