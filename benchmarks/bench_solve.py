"""Wall time of the default `biped solve` process, CK and RK, interleaved; medians.

Usage: .venv/bin/python benchmarks/bench_solve.py [--repeats 5]
Prints the median whole-process wall time, the median time inside Ipopt (sum over all
starts and meshes, from the JSON), and the RK/CK ratios measured in the same run.
"""
from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def one(knee: str, out: Path) -> tuple[float, float]:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "biped", "solve", "--knee", knee, "--out", str(out),
                    "--name", knee], check=True, capture_output=True)
    wall = time.perf_counter() - t0
    data = json.loads((out / f"{knee}.json").read_text())
    return wall, sum(a["solve_time"] for a in data["attempts"])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    n = ap.parse_args().repeats
    res = {"CK": [], "RK": []}
    with tempfile.TemporaryDirectory() as d:
        for _ in range(n):
            for knee in res:  # interleaved, so both see the same machine load
                res[knee].append(one(knee, Path(d)))
    med = {k: (statistics.median(w for w, _ in v), statistics.median(i for _, i in v)) for k, v in res.items()}
    for k, (w, i) in med.items():
        print(f"{k}: median wall {w:.2f} s, median Ipopt {i:.2f} s  (n={n})")
    print(f"RK/CK: wall {med['RK'][0] / med['CK'][0]:.2f}, Ipopt {med['RK'][1] / med['CK'][1]:.2f}")


if __name__ == "__main__":
    main()
