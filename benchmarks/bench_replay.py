"""CPU time of one closed-loop replay (`biped.replay.walk.simulate`), this tree against a
baseline git revision, interleaved in one run; medians and their ratio.

Usage: .venv/bin/python benchmarks/bench_replay.py RESULT.csv [--baseline REV] [--steps 12]
       [--control pd] [--repeats 3]

The baseline's package tree (``git archive REV``) is unpacked in a temporary folder and each
replay runs in its own process, alternately from that tree and from this one, so that both
see the same load.  The figure is the process's CPU time (user + system, ``resource``) inside
``simulate`` only (the imports, the plan's reading and CasADi's model terms are left out), and
its wall time; on a shared machine both are upper bounds, the ratio is the figure to read.
Each run also prints the touchdown times' checksum, so a change of the trajectory shows.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
from io import BytesIO
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: run inside the tree under test: time ``simulate`` only, print the figures as JSON
CHILD = """
import json, resource, sys, time
from pathlib import Path
from biped.replay.walk import Controller, Plan, simulate
csv, steps, control = Path(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
plan = Plan.load(csv, csv.with_suffix(".json"))
ctrl = Controller(control=control)
simulate(plan, 1, ctrl)  # warm: the model's terms and MuJoCo built once
r0, t0 = resource.getrusage(resource.RUSAGE_SELF), time.perf_counter()
walk, sim, _ = simulate(plan, steps, ctrl)
wall, r1 = time.perf_counter() - t0, resource.getrusage(resource.RUSAGE_SELF)
print(json.dumps({"wall": wall, "cpu": r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime,
                  "steps": len(walk.touchdowns), "mj_steps": walk.control_steps,
                  "touchdowns": sum(walk.touchdowns), "module": __import__("biped").__file__}))
"""


def unpack(rev: str, into: Path) -> Path:
    """The packages of ``rev`` (``git archive``) in ``into``."""
    tar = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "biped", "gaits", "models", "ocp",
                          "biped_fileio"], check=True, capture_output=True).stdout
    with tarfile.open(fileobj=BytesIO(tar)) as t:
        t.extractall(into, filter="data")
    return into


def one(tree: Path, a: argparse.Namespace) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree))
    out = subprocess.run([sys.executable, "-c", CHILD, str(Path(a.result).resolve()), str(a.steps), a.control],
                         check=True, capture_output=True, text=True, env=env, cwd=tree)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("result")
    ap.add_argument("--baseline", default="dd1787d", help="git revision to compare with")
    ap.add_argument("--steps", type=int, default=12)
    ap.add_argument("--control", default="pd")
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    runs: dict[str, list[dict]] = {"baseline": [], "this tree": []}
    with tempfile.TemporaryDirectory() as tmp:
        trees = {"baseline": unpack(a.baseline, Path(tmp)), "this tree": ROOT}
        for i in range(a.repeats):
            for name, tree in trees.items():
                load = os.getloadavg()[0]
                r = one(tree, a)
                runs[name].append(r)
                print(f"{name} run {i + 1} ({r['module']}): CPU {r['cpu']:.2f} s, wall {r['wall']:.2f} s, {r['steps']} steps, "
                      f"{r['mj_steps']} MuJoCo steps, Σ touchdowns {r['touchdowns']:.6f} s "
                      f"(load average before: {load:.1f})", flush=True)
    med = {k: statistics.median(r["cpu"] for r in v) for k, v in runs.items()}
    per = {k: med[k] / runs[k][0]["mj_steps"] * 1e6 for k in runs}
    print(f"median CPU: baseline {med['baseline']:.2f} s ({per['baseline']:.0f} µs per MuJoCo step), "
          f"this tree {med['this tree']:.2f} s ({per['this tree']:.0f} µs); "
          f"speed-up {med['baseline'] / med['this tree']:.2f}×")


if __name__ == "__main__":
    main()
