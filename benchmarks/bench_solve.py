"""Wall time of the default `biped solve` process, CK and RK, interleaved; medians.

Usage: .venv/bin/python benchmarks/bench_solve.py [--repeats 5] [--cache warm,cold]

Prints, per cache state, the median whole-process wall time, the median time inside Ipopt
(sum over all starts and meshes, from the JSON), and the RK/CK ratios measured in the same
run.  ``warm``: the derivative cache (BIPED_CACHE_DIR) filled by an untimed solve first;
``cold``: an empty cache for every process (a first use); ``none``: no disk cache.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def one(knee: str, out: Path, cache: str | None) -> tuple[float, float]:
    env = dict(os.environ, BIPED_CACHE_DIR=cache or "none")
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "biped", "solve", "--knee", knee, "--out", str(out),
                    "--name", knee], check=True, capture_output=True, env=env)
    wall = time.perf_counter() - t0
    data = json.loads((out / f"{knee}.json").read_text())
    return wall, sum(a["solve_time"] for a in data["attempts"])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--cache", default="warm,cold", help="comma-separated: warm, cold, none")
    args = ap.parse_args()
    n, modes = args.repeats, args.cache.split(",")
    res = {(m, k): [] for m in modes for k in ("CK", "RK")}
    with tempfile.TemporaryDirectory() as d:
        warm = Path(d) / "warm-cache"
        for knee in ("CK", "RK"):  # fill the warm cache, untimed
            one(knee, Path(d), str(warm))
        for i in range(n):
            for m, knee in res:  # interleaved, so every case sees the same machine load
                cache = {"warm": str(warm), "cold": str(Path(d) / f"cold-{i}-{knee}"), "none": None}[m]
                res[m, knee].append(one(knee, Path(d), cache))
    for (m, k), v in res.items():
        w, i = statistics.median(x for x, _ in v), statistics.median(y for _, y in v)
        print(f"{m:>5} {k}: median wall {w:.2f} s, median Ipopt {i:.2f} s  (n={n})")
    for m in modes:
        ck, rk = res[m, "CK"], res[m, "RK"]
        print(f"{m:>5} RK/CK: wall {statistics.median(x for x, _ in rk) / statistics.median(x for x, _ in ck):.2f}")


if __name__ == "__main__":
    main()
