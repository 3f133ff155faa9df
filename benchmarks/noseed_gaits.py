"""Gait files written without a ``seed``: the automatic seed against the kinematic starts alone.

Usage: .venv/bin/python benchmarks/noseed_gaits.py [--knees CK,RK] [--baseline-max-cpu 120]
       [--no-baseline] [--plain-cut] [--out results/noseed] [FILE.toml ...]
       (default: the six of benchmarks/gaits)

Each file is solved for each knee at 0.75 m/s and a 0.5 m step on the default mesh, twice,
one after the other in the same process:

- ``auto``: ``GaitSolver`` as ``biped solve`` runs it, seeded from
  :func:`gaits.discovery.automatic_seed`'s built-in gait (the kinematic starts only if the
  seeded solve fails);
- ``kinematic``: ``GaitSolver(autoseed=False)``, the kinematic multi-start alone (what the
  files got before), stopped at ``--baseline-max-cpu`` seconds of this process's CPU time;
- ``plain cut`` (with ``--plain-cut``): seeded as ``auto``, but from the seed's rows cut into
  the phases without projecting them onto the phases' contacts (``GaitSolver.fit_seed =
  False``; docs/performance.md, "The seed's projection safeguarded").

Both are then verified and refined (``verify_and_refine``, ``auto``), as ``biped solve`` does.
Each NLP is built once, untimed, before the two runs, so both find the derivatives in the disk
cache, as a second ``biped solve`` would.  Wall and CPU time (``time.process_time``: this
process and its threads) cover the solve and the verification.  The table goes to stdout and
to OUT/table.md; the auto path's trajectories (CSV, JSON) and their chronophotography and
heel and toe heights to OUT.
"""
from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

from biped.figures.gait import chronophotography_figure, foot_heights_figure, save_figure
from gaits.files import load_gait
from gaits.refine import verify_and_refine
from gaits.results import write_outputs
from gaits.solve import GaitSolver, default_intervals
from models import BipedModel
from ocp.budget import BudgetExceeded, monitored

SPEED, STEP = 0.75, 0.5  # [m/s], [m]
HERE = Path(__file__).resolve().parent
#: the gait files of benchmarks/gaits, in the order run (the issue's cases first)
FILES = ("heel-toe-loose.toml", "toe-walk.toml", "flat-ds-toe.toml", "heel-ds.toml", "heel-ss.toml",
         "flat-toe.toml")


def run(model: BipedModel, gait, autoseed: bool, max_cpu: float | None, fit_seed: bool = True) -> dict:
    """One path on one gait: solved, verified and refined; its figures [s, cost units]."""
    solver = GaitSolver(model, gait, intervals=default_intervals(SPEED, STEP), autoseed=autoseed)
    solver.fit_seed = fit_seed
    w0, c0 = time.perf_counter(), time.process_time()
    try:
        with monitored(max_cpu, clock=time.process_time):
            sol = solver.solve(SPEED, STEP)
            done = verify_and_refine(solver, sol, "auto")
    except BudgetExceeded as exc:
        return dict(status=f"stopped at {max_cpu:g} s CPU ({exc.monitor.attempt}, iteration "
                    f"{exc.monitor.iteration})", verified=False, cost=None, intervals=None,
                    iterations=sum(r.iterations for _, r in exc.monitor.records), start="",
                    wall=time.perf_counter() - w0, cpu=time.process_time() - c0, done=None)
    seeded = next((e for e in done.solution.events if e["kind"] == "seeded"), None)
    return dict(status=done.solution.result.status, verified=done.verified, cost=done.solution.result.cost,
                intervals=done.solution.task.intervals, iterations=sum(a["iterations"] for a in sol.attempts),
                start=f"from {seeded['seed']}" if seeded else done.solution.result.label,
                wall=time.perf_counter() - w0, cpu=time.process_time() - c0, done=done)


def warm(model: BipedModel, gait) -> None:
    """Build (and cache) the gait's NLPs on both meshes, untimed."""
    solver = GaitSolver(model, gait, intervals=default_intervals(SPEED, STEP))
    solver.problem(solver.coarse)
    solver.problem(solver.intervals)


def figures(done, out: Path, name: str) -> None:
    """The auto path's trajectory and its figures under ``out``."""
    paths = write_outputs(done.solution, out, name, extra=done.json())
    tr = done.solution.trajectory
    model = done.solution.model
    save_figure(chronophotography_figure(model, tr, title=f"{name}, later = darker"),
                out / f"{name}_chronophotography.png")
    save_figure(foot_heights_figure(model, tr, f"Heel and toe heights, {name}"), out / f"{name}_foot_heights.png")
    print(f"  wrote {paths['json']}", flush=True)


def cell(r: dict) -> str:
    cost = "" if r["cost"] is None else f"{r['cost']:.2f}"
    return (f"{r['status']} | {r['verified']} | {cost} | {r['intervals']} | {r['iterations']} | "
            f"{r['wall']:.1f} | {r['cpu']:.1f}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("files", nargs="*", default=[str(HERE / "gaits" / f) for f in FILES])
    ap.add_argument("--knees", default="CK,RK")
    ap.add_argument("--baseline-max-cpu", type=float, default=120.0)
    ap.add_argument("--max-cpu", type=float, default=600.0, help="limit of the auto path [s CPU]")
    ap.add_argument("--no-baseline", action="store_true")
    ap.add_argument("--plain-cut", action="store_true", help="also the auto path without the seed's fit")
    ap.add_argument("--out", default="results/noseed")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    lines = [f"load average at the start: {' '.join(f'{x:.1f}' for x in os.getloadavg())}", "",
             "| file | knee | path | status | verified | cost | intervals | Ipopt iterations | wall [s] | CPU [s] "
             "| start | CPU / auto |", "|" + "---|" * 12]
    print("\n".join(lines), flush=True)
    for path in args.files:
        gait = load_gait(path)
        for knee in args.knees.split(","):
            model = BipedModel(knee)
            warm(model, gait)
            auto = run(model, gait, True, args.max_cpu)
            if auto["done"] is not None and auto["done"].solution.success:
                figures(auto["done"], out, f"{knee}_{gait.name}")
            rows = [("auto", auto)]
            if not args.no_baseline:
                rows.append(("kinematic", run(model, gait, False, args.baseline_max_cpu)))
            if args.plain_cut:
                rows.append(("plain cut", run(model, gait, True, args.max_cpu, fit_seed=False)))
            for label, r in rows:
                ratio = f"{r['cpu'] / auto['cpu']:.1f}" if label != "auto" else ""
                line = f"| {Path(path).name} | {knee} | {label} | {cell(r)} | {r['start']} | {ratio} |"
                lines.append(line)
                print(line, flush=True)
                write_table(out, lines)  # after every row: an interrupted run keeps its rows
    lines.append(f"\nload average at the end: {' '.join(f'{x:.1f}' for x in os.getloadavg())}")
    print(lines[-1])
    write_table(out, lines)


def write_table(out: Path, lines: list[str]) -> None:
    """OUT/table.md, atomically (a temporary file, then rename)."""
    tmp = out / "table.md.tmp"
    tmp.write_text("\n".join(lines) + "\n")
    tmp.replace(out / "table.md")


if __name__ == "__main__":
    main()
