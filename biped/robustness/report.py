"""The robustness report: DIR/NAME.json and its figure (the envelope and the multipliers)."""
from __future__ import annotations

import json
import platform
import time
from dataclasses import asdict
from pathlib import Path
from typing import Callable

import numpy as np

from biped.replay import placement
from biped.robustness.envelope import (QUICK_STEPS_AFTER, baseline, bisection_job, noise, noise_specs,
                                      specs, summarize)
from biped.robustness.floquet import CONVERGE_STEPS, floquet, period_one

QUICK_CONVERGE_STEPS = 6  # --quick: steps walked to the orbit before the linearization [1]
from biped.robustness.perturb import (PUSH_DURATION, PUSH_STEP, RISER_STEP, STEPS_AFTER, Case,
                                      Disturbance)
from biped_fileio import atomic_write_text


def controller_fields(case: Case) -> dict:
    """The law as ``--control`` names it, its gains and the replay's other settings."""
    c = case.ctrl
    library = {"file": case.library, "rule": case.rule, "within_step": c.control} if case.library else None
    return {"control": "library" if case.library else c.control, "library": library, "gains": asdict(c.gains), "velocity": c.velocity, "index": c.index,
            "impact_window": c.impact_window, "torque_bound": c.torque_bound,
            "foot_placement": {"gain": c.placement, "max_shift": placement.MAX_SHIFT, "ramp": list(placement.RAMP),
                               "damping": placement.DAMPING, "deadband": c.placement_deadband}
            if c.placement else None,
            "trunk_lean": {"gain": c.lean, "max_lean": placement.MAX_LEAN,
                           "window": list(placement.LATCH_WINDOW if c.lean_rate else placement.WINDOW),
                           "deadband": c.lean_deadband, "rate": c.lean_rate, "latched": bool(c.lean_rate),
                           "orbit": c.lean_orbit}
            if c.lean else None}


def law_label(controller: dict) -> str:
    """The law of a report's ``controller`` in one word: ``pd``, ``computed-torque``, or with
    the reference indexed by time ``pd-time`` (by the measured phase rate ``-measured``), with
    swing-foot placement ``pd+placement0.3`` (its gain [s]), with the trunk's lean ``+lean1`` (its gain [rad·s/m]),
    latched ``-latch10`` (its rate [rad/s]), gated on the orbital energy ``-orbit``."""
    fp = controller.get("foot_placement")
    band = f"-band{fp['deadband']:g}" if fp and fp.get("deadband") else ""
    tl = controller.get("trunk_lean")
    lean_band = f"-band{tl['deadband']:g}" if tl and tl.get("deadband") else ""
    lean_band += f"-latch{tl['rate']:g}" if tl and tl.get("rate") else ""
    lean_band += "-orbit" if tl and tl.get("orbit") else ""
    reference = ("-time" if controller.get("index") == "time" else "") \
        + ("-measured" if controller.get("velocity") == "measured" else "")
    return (controller["control"] + reference + (f"+placement{fp['gain']:g}{band}" if fp else "")
            + (f"+lean{tl['gain']:g}{lean_band}" if tl else ""))


def definitions(case: Case, quick: bool) -> dict:
    """How the figures are defined (biped/robustness/perturb.py, docs/robustness.md)."""
    after = QUICK_STEPS_AFTER if quick else STEPS_AFTER
    return {"push_step": PUSH_STEP, "push_duration": PUSH_DURATION, "push_point": "trunk centre of mass",
            "survival_steps": Disturbance(steps_after=after).steps(), "steps_after_push": after,
            "riser_step": RISER_STEP, "riser_x": Disturbance.riser_x(case.plan()),
            "fall": "a body but a sole on the ground, the hip below 60 % of the plan's highest "
                    "hip, or a step over 3 planned step times"}


def robustness(case: Case, pmap, quick: bool = False,
               tick: Callable[[], None] | None = None, pushes_only: bool = False) -> dict:
    """The whole report: the baseline replay, the Floquet multipliers and every bisection
    (JSON-ready).  ``pmap`` runs the jobs (``biped.batch.executor.executor``); ``tick()`` once per
    finished bisection.  ``pushes_only``: the push envelope and its noise alone (the
    multipliers, terrain and model-error figures are null)."""
    t0 = time.perf_counter()
    plan = case.plan()
    rep = {"result": case.result, "knee": plan.knee, "gait": plan.gait, "speed": plan.speed,
           "step": plan.step, "quick": quick, "controller": controller_fields(case),
           "definitions": definitions(case, quick), "baseline": baseline(case, quick)}
    rep["pushes_only"] = pushes_only
    try:
        if pushes_only:
            raise RuntimeError("not measured (--pushes-only)")
        rep["floquet"] = floquet(case, pmap, check=not quick, steps=QUICK_CONVERGE_STEPS if quick else CONVERGE_STEPS)
    except RuntimeError as exc:
        rep["floquet"] = {"multipliers": None, "max_modulus": None, "error": str(exc)}
    t1 = time.perf_counter()
    if rep["baseline"]["survived"]:
        bisections = pmap(bisection_job, [(case, s) for s in specs(quick, pushes_only)], tick)
        rep.update(summarize(bisections))
        if not quick:  # the noise of the envelope: the weakest instant, 1 ms later
            rep["noise"] = noise(bisections, pmap(bisection_job, [(case, s) for s in noise_specs(case, bisections)]))
    else:  # no envelope without an undisturbed survivor
        bisections = []
        rep.update(push=None, step_down=None, step_up=None, mass_scale=None, mu_min=None)
    rep["bisections"] = bisections
    rep["timing"] = {"floquet": t1 - t0, "envelope": time.perf_counter() - t1,
                     "machine": f"{platform.machine()} {platform.processor() or ''}".strip()}
    return rep


def write_json(rep: dict, path: Path) -> None:
    """The report as JSON, written atomically."""
    atomic_write_text(path, json.dumps(rep, indent=1, allow_nan=False) + "\n")


def smallest_push(rep: dict) -> float | None:
    """The smallest entry of the push envelope, over the instants and both directions [N·s]."""
    if not rep.get("push"):
        return None
    return min(v for side in rep["push"].values() for v in side.values())


def summary_lines(rep: dict) -> list[str]:
    """A short summary for the terminal."""
    c = rep["controller"]
    lines = [f"{rep['knee']} {rep['gait']} at {rep['speed']:g} m/s under {law_label(c)}: "
             f"baseline {'survives' if rep['baseline']['survived'] else 'FAILS'} "
             f"{rep['definitions']['survival_steps']} steps"]
    fq = rep["floquet"]
    if fq.get("max_modulus") is not None:
        check, residual = fq.get("step_check"), fq.get("fixed_point_residual")
        verdict = ("stable" if fq["max_modulus"] < 1.0 else "UNSTABLE") if period_one(residual) else \
            f"NOT period one: the returns miss by {residual:.3g} ε, so the multipliers judge nothing"
        lines.append(f"  Floquet: largest |λ| {fq['max_modulus']:.3f} ({verdict}"
                     + (f"; ± {check:.3f} leaving one amplitude out)" if check is not None else ")"))
    else:
        lines.append(f"  Floquet: {fq.get('error')}")
    if rep.get("push"):
        for side in ("forward", "backward"):
            lines.append(f"  push {side} [N·s]: " + "  ".join(f"{k}: {v:g}" for k, v in rep["push"][side].items()))
        if rep["mass_scale"] is not None:
            lo, hi = rep["mass_scale"]
            lines.append(f"  step down {100 * rep['step_down']:.2f} cm, up {100 * rep['step_up']:.2f} cm; "
                         f"trunk mass × [{lo:.3g}, {hi:.3g}]; lowest μ {rep['mu_min']:.3g}")
    if rep.get("noise"):
        n = rep["noise"]
        lines.append(f"  noise: the weakest instant ({n['fraction']:g}) pushed 1 ms later moves its figures "
                     f"by up to {n['max_change']:g} N·s")
    return lines


def figure(rep: dict, path: Path) -> Path:
    """The envelope (push bars per instant, forward up and backward down, with the terrain
    and model-error figures) and the multipliers in the unit circle, as PNG (atomically)."""
    import matplotlib.figure

    from biped.figures.gait import save_figure
    fig = matplotlib.figure.Figure(figsize=(10, 4.4))
    ax, circle = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    if rep.get("push"):
        keys = list(rep["push"]["forward"])
        x = np.arange(len(keys))
        ax.bar(x, [rep["push"]["forward"][k] for k in keys], color="tab:blue", label="forward")
        ax.bar(x, [-rep["push"]["backward"][k] for k in keys], color="tab:orange", label="backward")
        ax.set_xticks(x, [f"{100 * float(k):g} %" for k in keys])
        if rep["mass_scale"] is not None:
            lo, hi = rep["mass_scale"]
            ax.text(0.02, 0.02, f"step down {100 * rep['step_down']:.1f} cm, up {100 * rep['step_up']:.1f} cm\n"
                    f"trunk mass × {lo:.2f}–{hi:.2f}, μ ≥ {rep['mu_min']:.2f}",
                    transform=ax.transAxes, fontsize=8, va="bottom")
        ax.legend(loc="upper right", fontsize=8)
    ax.axhline(0, color="k", lw=0.5)
    ax.set_xlabel(f"push start in step {rep['definitions']['push_step']} [% of the step time]")
    ax.set_ylabel("largest impulse survived [N·s] (backward below 0)")
    t = np.linspace(0, 2 * np.pi, 200)
    circle.plot(np.cos(t), np.sin(t), "k-", lw=0.7)
    lam = rep["floquet"].get("multipliers")
    if lam:
        lam = np.array(lam)
        circle.plot(lam[:, 0], lam[:, 1], "o", color="tab:red")
        circle.set_title(f"Floquet multipliers, max |λ| = {rep['floquet']['max_modulus']:.3f}", fontsize=9)
    else:
        circle.set_title(f"Floquet multipliers: {rep['floquet'].get('error')}", fontsize=9)
    circle.set_aspect("equal")
    circle.set_xlim(-1.15, 1.15)
    circle.set_ylim(-1.15, 1.15)
    circle.set_xlabel("Re λ")
    circle.set_ylabel("Im λ")
    fig.suptitle(f"{rep['knee']} {rep['gait']} at {rep['speed']:g} m/s, {law_label(rep['controller'])}", fontsize=10)
    return save_figure(fig, path)


#: columns of the summary table of a folder of reports (:func:`write_summary`)
SUMMARY_COLUMNS = ("knee", "gait", "speed", "control", "cost", "max_modulus", "period_one", "fixed_point_residual",
                   "push_smallest",
                   *(f"push_{side}_{f}" for side in ("forward", "backward") for f in ("0.0", "0.25", "0.5", "0.75")),
                   "step_down", "step_up", "mass_low", "mass_high", "mu_min", "baseline_survived")


def summary_row(rep: dict) -> dict:
    """One row of the summary: the report's figures and the gait's cost (its solve JSON)."""
    summary = Path(rep["result"]).with_suffix(".json")
    cost = json.loads(summary.read_text()).get("cost") if summary.exists() else None
    row = {"knee": rep["knee"], "gait": rep["gait"], "speed": rep["speed"],
           "control": law_label(rep["controller"]), "cost": cost,
           "max_modulus": rep["floquet"].get("max_modulus"), "push_smallest": smallest_push(rep),
           "fixed_point_residual": rep["floquet"].get("fixed_point_residual"),
           "period_one": period_one(rep["floquet"].get("fixed_point_residual"))
           if rep["floquet"].get("max_modulus") is not None else None,
           "step_down": rep["step_down"], "step_up": rep["step_up"], "mu_min": rep["mu_min"],
           "mass_low": (rep["mass_scale"] or [None, None])[0], "mass_high": (rep["mass_scale"] or [None, None])[1],
           "baseline_survived": rep["baseline"]["survived"]}
    for side in ("forward", "backward"):
        for f in ("0.0", "0.25", "0.5", "0.75"):
            row[f"push_{side}_{f}"] = (rep["push"] or {}).get(side, {}).get(f)
    return row


def write_summary(folder: Path | str) -> Path:
    """DIR/summary.csv: one row per ``*_robustness.json``-style report in ``folder`` (every
    JSON with a ``floquet`` key), sorted; written atomically.  With full reports among them,
    also DIR/knees.png, CK against RK (:func:`biped.figures.robustness.knee_figure`)."""
    import csv
    import io

    from biped.figures.robustness import knee_figure
    folder = Path(folder)
    reps = [json.loads(p.read_text()) for p in sorted(folder.glob("*.json"))]
    rows = sorted((summary_row(r) for r in reps if "floquet" in r),
                  key=lambda r: (r["gait"], r["speed"], r["control"], r["knee"]))
    buf = io.StringIO()
    w = csv.DictWriter(buf, SUMMARY_COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: "" if v is None else f"{v:.6g}" if isinstance(v, float) else v for k, v in r.items()})
    atomic_write_text(folder / "summary.csv", buf.getvalue())
    knee_figure(list(csv.DictReader(io.StringIO(buf.getvalue()))), folder / "knees.png")
    return folder / "summary.csv"


def commands_markdown(rep: dict) -> str:
    """Every figure of a report with the replay commands that decided it (a markdown table)."""
    lines = [f"`{rep['result']}`, {law_label(rep['controller'])}:", "",
             "| figure | value | last survived | first failed |", "|---|---|---|---|"]
    for b in rep["bisections"]:
        failed = b["first_failed"]
        lines.append(f"| {b['label']} | {b['limit']:.4g} | `{b['last_survived']['command']}` | "
                     + (f"`{failed['command']}` ({failed['reason']})" if failed else "none (capped)") + " |")
    return "\n".join(lines) + "\n"
