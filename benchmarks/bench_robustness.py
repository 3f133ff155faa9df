"""Wall and CPU time of one robustness envelope (`biped robustness RESULT.csv`), whole
process; medians.

Usage: .venv/bin/python benchmarks/bench_robustness.py RESULT.csv [--control pd]
       [--workers 2] [--repeats 3] [--quick]

Each run writes to a temporary folder.  Prints the command, the machine (processor, cores,
load average before each run: the machine may be shared, so the wall time is an upper bound),
each run's wall and CPU time (user + system of the process and its workers), their medians,
and the envelope's own split between the Floquet linearization and the bisections.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def one(argv: list[str], out: Path) -> tuple[float, float, dict]:
    """(wall [s], CPU [s], the report's timing) of one `biped robustness` process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "biped", *argv, "--out", str(out), "--name", "bench"],
                   check=True, capture_output=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    timing = json.loads((out / "bench.json").read_text())["timing"]
    return wall, after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime, timing


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("result")
    ap.add_argument("--control", default="pd")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args()
    argv = ["robustness", a.result, "--control", a.control, "--workers", str(a.workers)] + (["--quick"] if a.quick else [])
    print("command: biped " + " ".join(argv))
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}")
    walls, cpus = [], []
    for i in range(a.repeats):
        load = os.getloadavg()[0]
        with tempfile.TemporaryDirectory() as tmp:
            wall, cpu, timing = one(argv, Path(tmp))
        walls.append(wall)
        cpus.append(cpu)
        print(f"run {i + 1}: wall {wall:.1f} s, CPU {cpu:.1f} s (load average before: {load:.1f}); "
              f"Floquet {timing['floquet']:.1f} s, bisections {timing['envelope']:.1f} s", flush=True)
    print(f"median of {a.repeats}: wall {statistics.median(walls):.1f} s, CPU {statistics.median(cpus):.1f} s")


if __name__ == "__main__":
    main()
