"""The robustness envelope: the largest disturbance of each kind a replay survives, by bisection.

Each bisection grows one magnitude a ≥ 0 from the undisturbed replay (a = 0, which must
survive): it doubles a from a first guess while the trial survives, up to a cap, then halves
the bracket [last survived, first failed] until it is at most the tolerance wide, and reports
the last survived value.  It assumes survival is monotone in a; the JSON keeps every trial so
that a non-monotone case shows, and the replay command of the last survived and the first failed
trial.

| kind | the disturbance at magnitude a | first guess | tolerance (``--quick``) | cap |
|---|---|---|---|---|
| push forward/backward at F | ±a [N·s] at F of step 3, 0.1 s | 16 | 0.5 (8) N·s | 400 N·s |
| step_down / step_up | a ground riser of ∓a / +a [m] | 0.01 | 0.0025 (0.02) m | 0.3 m |
| mass_low / mass_high | trunk mass × (1 ∓ a) | 0.25 | 0.025 (0.25 / 0.5) | 0.95 / 9 |
| mu | μ = 0.7 − a | 0.2 | 0.02 (0.2) | 0.68 (μ 0.02) |

The pushes are tried at 0, 25, 50 and 75 % of the step.  ``--quick`` (tests) tries 50 % only,
judges survival over 2 steps from the push step on instead of 10, and its Floquet part walks
6 steps to the orbit and fits one pair (±ε) only, with no jackknife.  Push trials
resume the replay from the push's start (``perturb.Prefix``, simulated once per process and
fraction); the others run from the plan's start.  Every trial stops as soon as it has failed.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass, replace

from biped.robustness.perturb import STEPS_AFTER, Case, Disturbance, Outcome, Prefix, Push, trial
from models.mjcf import MU

FRACTIONS = (0.0, 0.25, 0.5, 0.75)
QUICK_FRACTIONS = (0.5,)
QUICK_STEPS_AFTER = 2  # --quick: survival over 2 steps from the push step on [1]
#: kind → (first guess, tolerance, quick tolerance, cap) of the magnitude a
SEARCH = {"push": (16.0, 0.5, 8.0, 400.0), "step_down": (0.01, 0.0025, 0.02, 0.3),
          "step_up": (0.01, 0.0025, 0.02, 0.3), "mass_low": (0.25, 0.025, 0.25, 0.95),
          "mass_high": (0.25, 0.025, 0.5, 9.0), "mu": (0.2, 0.02, 0.2, MU - 0.02)}


@dataclass(frozen=True)
class Bisection:
    """One bisection: its kind (:data:`SEARCH`), and for a push its start fraction and
    direction (+1 forward, −1 backward)."""

    kind: str
    fraction: float | None = None
    direction: int = 1
    quick: bool = False

    @property
    def label(self) -> str:
        if self.kind != "push":
            return self.kind
        return f"push {'forward' if self.direction > 0 else 'backward'} at {self.fraction:g}"

    def disturbance(self, a: float) -> Disturbance:
        """The disturbance at magnitude ``a`` (the module's table)."""
        base = Disturbance(steps_after=QUICK_STEPS_AFTER if self.quick else STEPS_AFTER)
        if self.kind == "push":
            return replace(base, pushes=(Push(self.direction * a, self.fraction),))
        if self.kind in ("step_down", "step_up"):
            return replace(base, step_height=-a if self.kind == "step_down" else a)
        if self.kind in ("mass_low", "mass_high"):
            return replace(base, mass_scale=1.0 - a if self.kind == "mass_low" else 1.0 + a)
        return replace(base, mu=MU - a)

    def value(self, a: float) -> float:
        """The figure reported for magnitude ``a``: the impulse [N·s] or step height [m]
        magnitude, the mass scale or μ."""
        if self.kind in ("push", "step_down", "step_up"):
            return a
        d = self.disturbance(a)
        return d.mass_scale if self.kind.startswith("mass") else d.mu


def specs(quick: bool, pushes_only: bool = False) -> list[Bisection]:
    """Every bisection of an envelope, pushes first (the longest jobs); ``pushes_only``: the
    pushes alone."""
    out = [Bisection("push", f, sgn, quick) for f in (QUICK_FRACTIONS if quick else FRACTIONS)
           for sgn in (1, -1)]
    return out + ([] if pushes_only else [Bisection(k, quick=quick) for k in SEARCH if k != "push"])


@functools.lru_cache(maxsize=8)
def _prefix(case: Case, fraction: float) -> Prefix:
    return Prefix(case.plan(), case.ctrl, fraction, chooser=case.chooser())


def run_trial(case: Case, spec: Bisection, a: float) -> Outcome:
    """One trial of ``spec`` at magnitude ``a``: from the push's prefix or from the start."""
    dist = spec.disturbance(a)
    if spec.kind == "push":
        return _prefix(case, spec.fraction).trial(dist)
    return trial(case.plan(), case.ctrl, dist, case.chooser())


def _record(case: Case, spec: Bisection, a: float | None, out: Outcome | None) -> dict | None:
    if a is None:
        return None
    return {"value": spec.value(a), "magnitude": a, "command": case.command(spec.disturbance(a)),
            **({"reason": out.reason, "steps": out.steps} if out is not None and not out.survived else {})}


def bisect(case: Case, spec: Bisection) -> dict:
    """The bisection's result (JSON-ready): ``limit`` (the last survived value, see
    :meth:`Bisection.value`), ``capped`` (survived at the cap), ``last_survived`` and
    ``first_failed`` with their replay commands, and every trial."""
    guess, tol, quick_tol, cap = SEARCH[spec.kind]
    tol = quick_tol if spec.quick else tol
    trials: list[dict] = []

    def attempt(a: float) -> Outcome:
        out = run_trial(case, spec, a)
        trials.append({"magnitude": a, "survived": out.survived, "steps": out.steps, "reason": out.reason})
        return out

    lo, hi, failed = 0.0, min(guess, cap), None
    while (out := attempt(hi)).survived:
        lo = hi
        if hi >= cap:
            break
        hi = min(2.0 * hi, cap)
    else:
        failed = out
    if failed is not None:
        while hi - lo > tol:
            mid = 0.5 * (lo + hi)
            out = attempt(mid)
            if out.survived:
                lo = mid
            else:
                hi, failed = mid, out
    return {"kind": spec.kind, "fraction": spec.fraction, "direction": spec.direction,
            "label": spec.label, "tolerance": tol, "limit": spec.value(lo), "capped": failed is None,
            "last_survived": _record(case, spec, lo, None),
            "first_failed": _record(case, spec, hi, failed) if failed is not None else None,
            "trials": trials}


def bisection_job(job: tuple[Case, Bisection]) -> dict:
    """:func:`bisect` as one executor job."""
    return bisect(*job)


def baseline(case: Case, quick: bool = False) -> dict:
    """The undisturbed replay over the survival horizon: it must survive for a = 0."""
    dist = Bisection("push", 0.0, 1, quick).disturbance(0.0)
    dist = replace(dist, pushes=())
    out = trial(case.plan(), case.ctrl, dist, case.chooser())
    return {"survived": out.survived, "steps": out.steps, "reason": out.reason,
            "command": case.command(dist)}


def summarize(results: list[dict]) -> dict:
    """The issue's keys from the bisections: ``push.forward``/``push.backward`` (fraction →
    N·s), ``step_down``, ``step_up`` [m], ``mass_scale`` [lowest, highest], ``mu_min``."""
    by = {r["label"]: r for r in results}
    push = {"forward": {}, "backward": {}}
    for r in results:
        if r["kind"] == "push":
            push["forward" if r["direction"] > 0 else "backward"][repr(float(r["fraction"]))] = r["limit"]
    def limit(kind: str) -> float | None:  # None: not measured (--pushes-only)
        return by[kind]["limit"] if kind in by else None

    mass = [limit("mass_low"), limit("mass_high")]
    return {"push": push, "step_down": limit("step_down"), "step_up": limit("step_up"),
            "mass_scale": None if None in mass else mass, "mu_min": limit("mu")}


#: the noise probe: the weakest instant's bisections repeated with the push this much later [s]
NOISE_SHIFT = 1e-3


def weakest_fraction(results: list[dict]) -> float:
    """The push start fraction with the smallest entry over both directions."""
    return min((r for r in results if r["kind"] == "push"), key=lambda r: r["limit"])["fraction"]


def noise_specs(case: Case, results: list[dict]) -> list[Bisection]:
    """The push bisections of the weakest start fraction repeated with the push
    :data:`NOISE_SHIFT` later."""
    shifted = weakest_fraction(results) + NOISE_SHIFT / case.plan().duration
    return [Bisection("push", shifted, sgn) for sgn in (1, -1)]


def noise(results: list[dict], shifted: list[dict]) -> dict:
    """How much the weakest instant's figures move with a 1 ms later push [N·s]: the
    envelope's noise, against which a CK-vs-RK difference is read."""
    weakest = weakest_fraction(results)
    out = {"shift": NOISE_SHIFT, "fraction": weakest, "shifted_fraction": shifted[0]["fraction"], "changes": {}}
    for r in shifted:
        base = next(b for b in results if b["kind"] == "push" and b["direction"] == r["direction"]
                    and b["fraction"] == weakest)
        side = "forward" if r["direction"] > 0 else "backward"
        out["changes"][side] = {"limit": base["limit"], "shifted": r["limit"], "change": r["limit"] - base["limit"]}
    out["max_change"] = max(abs(c["change"]) for c in out["changes"].values())
    return out
