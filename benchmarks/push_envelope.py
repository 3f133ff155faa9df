"""Push envelope of a replayed gait, a small harness until ``biped robustness`` (issue 19) lands.

A horizontal force J/τ on the trunk (MuJoCo ``xfrc_applied``, at its centre of mass) over
τ = 0.1 s, starting at the fraction F of the third step's planned duration after its
touchdown, forward (+x) or backward; the push is survived when the replay completes the
third step and 10 more (13 touchdowns) with the replay's own fall checks: no body but a foot
on the floor, the hip above 0.8 × the plan's lowest hip height (stricter than the issue's
60 % of the planned height) and no step over 3 planned step times.  The largest survived
impulse is found by bisection to 0.5 N·s, from the bracket [0, 64] N·s (doubled while the
upper end survives).  Every (direction, F) is one job through ``biped.batch.executor.executor``.

    .venv/bin/python benchmarks/push_envelope.py RESULT.csv --control pd [--library LIB.json]
        [--fractions 0,0.25,0.5,0.75] [--directions forward,backward] [--workers 2] [--out FILE.json]
"""
from __future__ import annotations

import argparse
import json
import time
from dataclasses import dataclass
from pathlib import Path

from biped.batch.executor import executor
from biped.replay.library import controller_parts
from biped.replay.walk import Controller, Plan, simulate

DURATION = 0.1  # [s]
PUSHED_STEP = 3  # the push comes during this step (after touchdown PUSHED_STEP − 1)
AFTER = 10  # steps to complete after the pushed one
RESOLUTION = 0.5  # [N·s]
FIRST_BRACKET = 64.0  # [N·s]


@dataclass(frozen=True)
class PushCase:
    result: str  # the plan's CSV (its JSON beside it)
    control: str  # pd, computed-torque or library
    library: str | None
    direction: float  # +1 forward, −1 backward
    fraction: float  # of the pushed step's planned duration [1]
    sigma: tuple[tuple[str, object], ...] = ()  # the library chooser's options, if not the default


class Push:
    """A replay hook (``biped.replay.walk.Hook``): the force J/τ on the trunk from t0 to
    t0 + τ of the pushed step."""

    def __init__(self, impulse: float, case: PushCase, plan: Plan) -> None:
        self.force = case.direction * impulse / DURATION
        self.fraction, self.duration, self.t0 = case.fraction, plan.duration, None

    def before(self, run) -> None:
        sim, walk = run.sim, run.walk
        if self.t0 is None and len(walk.touchdowns) == PUSHED_STEP - 1:
            self.t0 = walk.t_step + self.fraction * self.duration
        on = self.t0 is not None and self.t0 <= sim.data.time < self.t0 + DURATION
        sim.data.xfrc_applied[sim.model.body("trunk").id, 0] = self.force if on else 0.0

    def after(self, run) -> bool:
        return False


def survives(case: PushCase, impulse: float) -> tuple[bool, str | None]:
    """Does the replay complete the pushed step and :data:`AFTER` more under the push?"""
    plan = Plan.load(Path(case.result), Path(case.result).with_suffix(".json"))
    law, chooser = controller_parts(case.control, case.library, plan, **dict(case.sigma))
    steps = PUSHED_STEP + AFTER
    walk, _, _ = simulate(plan, steps, Controller(control=law),
                          hooks=(Push(impulse, case, plan),) + ((chooser,) if chooser else ()))
    return len(walk.touchdowns) >= steps, walk.fall_reason


def envelope_entry(case: PushCase) -> dict:
    """The largest survived impulse [N·s] by bisection, with the last survived and first
    failed values and the reason of that failure."""
    t0 = time.perf_counter()
    lo, hi, replays, reason = 0.0, FIRST_BRACKET, 0, None
    ok, why = survives(case, hi)
    replays += 1
    while ok and hi < 4 * FIRST_BRACKET:
        lo, hi = hi, 2 * hi
        ok, why = survives(case, hi)
        replays += 1
    reason = why
    while hi - lo > RESOLUTION:
        mid = 0.5 * (lo + hi)
        ok, why = survives(case, mid)
        replays += 1
        if ok:
            lo = mid
        else:
            hi, reason = mid, why
    return {"direction": "forward" if case.direction > 0 else "backward", "fraction": case.fraction,
            "survived": lo, "failed": hi, "failure": reason, "replays": replays,
            "seconds": time.perf_counter() - t0}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("result")
    ap.add_argument("--control", default="pd", choices=("pd", "computed-torque", "library"))
    ap.add_argument("--library")
    ap.add_argument("--fractions", default="0,0.25,0.5,0.75")
    ap.add_argument("--directions", default="forward,backward")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--sigma-position", type=float, help="the library metric's σ for positions")
    ap.add_argument("--sigma-rate", type=float, help="... and for rates")
    ap.add_argument("--rule", choices=("state", "speed"), help="the library's choice rule")
    ap.add_argument("--out")
    args = ap.parse_args()
    sign = {"forward": 1.0, "backward": -1.0}
    sigma = tuple((k, v) for k, v in (("sigma_position", args.sigma_position), ("sigma_rate", args.sigma_rate),
                                                      ("rule", args.rule))
                  if v is not None)
    cases = [PushCase(args.result, args.control, args.library, sign[d], float(f), sigma)
             for d in args.directions.split(",") for f in args.fractions.split(",")]
    t0 = time.perf_counter()
    with executor(args.workers) as pmap:
        entries = pmap(envelope_entry, cases)
    out = {"result": args.result, "control": args.control, "library": args.library, "sigma": dict(sigma),
           "duration": DURATION, "resolution": RESOLUTION, "entries": entries,
           "smallest": min(e["survived"] for e in entries), "seconds": time.perf_counter() - t0}
    for e in entries:
        print(f"{e['direction']:>8} {e['fraction']:.2f}: {e['survived']:5.1f} N·s "
              f"(fails at {e['failed']:.1f}: {e['failure']})")
    print(f"smallest {out['smallest']:.1f} N·s  ({out['seconds']:.0f} s)")
    if args.out:
        Path(args.out).write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
