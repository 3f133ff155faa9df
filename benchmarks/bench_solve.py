"""Wall time of the default `biped solve` process, CK and RK, interleaved; medians.

Usage: .venv/bin/python benchmarks/bench_solve.py [--repeats 5] [--cache warm,cold]
       [--gait ss] [--schemes hermite-simpson:40,radau3:20,radau4:10] [--knees CK,RK]

Prints, per cache state, the median whole-process wall time, the median CPU time of the
process (user + system: on a shared machine the wall time is an upper bound, the CPU time
what the solve itself costs), the median time inside Ipopt (sum over all starts and meshes,
from the JSON), and the RK/CK ratios measured in the same run.  ``warm``: the derivative
cache (BIPED_CACHE_DIR) filled by an untimed solve first, and its compiled derivatives
(ocp/compiled.py) built; ``cold``: an empty cache for every process (a first use; its
background compile is waited for before the next process starts, untimed); ``none``: no
disk cache.

``--schemes METHOD:INTERVALS,…`` times each transcription on its mesh (``biped solve --method
M --intervals N``) interleaved with the others, and prints each one's verdict and cost and
its wall time over the first scheme's (the default: the default solve alone).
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


def wait_for_compiles(cache: str | None, limit: float = 300.0) -> None:
    """Until the background compiles in ``cache`` (their lock files) are done."""
    t0 = time.perf_counter()
    while cache and list(Path(cache).glob("*.lock")) and time.perf_counter() - t0 < limit:
        time.sleep(0.2)


def one(knee: str, out: Path, cache: str | None, extra: tuple[str, ...] = ()) -> tuple[float, float, float]:
    """(wall [s], CPU [s], time in Ipopt [s]) of one `biped solve` process (``extra``: more
    of its options)."""
    env = dict(os.environ, BIPED_CACHE_DIR=cache or "none")
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "biped", "solve", "--knee", knee, "--out", str(out),
                    "--name", knee, *extra], check=True, capture_output=True, env=env)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime
    data = json.loads((out / f"{knee}.json").read_text())
    one.last = data  # the verdict and cost, for --schemes
    wait_for_compiles(cache)
    return wall, cpu, sum(a["solve_time"] for a in data["attempts"])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--cache", default="warm,cold", help="comma-separated: warm, cold, none")
    ap.add_argument("--gait", default="ss")
    ap.add_argument("--schemes", default=None, help="METHOD:INTERVALS,… timed against each other (warm cache)")
    ap.add_argument("--knees", default="CK,RK", help="with --schemes: the knees timed")
    args = ap.parse_args()
    if args.schemes:
        return compare_schemes(args.repeats, args.gait, [tuple(x.split(":")) for x in args.schemes.split(",")],
                               args.knees.split(","))
    n, modes = args.repeats, args.cache.split(",")
    res = {(m, k): [] for m in modes for k in ("CK", "RK")}
    with tempfile.TemporaryDirectory() as d:
        warm = Path(d) / "warm-cache"
        for knee in ("CK", "RK"):  # fill the warm cache (and compile it), untimed
            one(knee, Path(d), str(warm))
        for i in range(n):
            for m, knee in res:  # interleaved, so every case sees the same machine load
                cache = {"warm": str(warm), "cold": str(Path(d) / f"cold-{i}-{knee}"), "none": None}[m]
                res[m, knee].append(one(knee, Path(d), cache))
    for (m, k), v in res.items():
        w, c, i = (statistics.median(x[j] for x in v) for j in range(3))
        print(f"{m:>5} {k}: median wall {w:.2f} s, median CPU {c:.2f} s, median Ipopt {i:.2f} s  (n={n})")
    for m in modes:
        ck, rk = res[m, "CK"], res[m, "RK"]
        print(f"{m:>5} RK/CK: wall {statistics.median(x[0] for x in rk) / statistics.median(x[0] for x in ck):.2f}")


def compare_schemes(n: int, gait: str, schemes: list[tuple[str, str]], knees: list[str]) -> None:
    """Each (method, intervals) of ``schemes`` for each of ``knees`` on ``gait``, warm cache, ``n``
    interleaved repeats: median wall, CPU and Ipopt time, the verdict and cost, and the wall
    time over the first scheme's of the same knee."""
    res: dict[tuple, list] = {(k, m, i): [] for k in knees for m, i in schemes}
    verdicts: dict[tuple, tuple] = {}
    with tempfile.TemporaryDirectory() as d:
        warm = str(Path(d) / "warm-cache")
        runs = [(key, ("--gait", gait, "--method", key[1], "--intervals", key[2])) for key in res]
        for key, extra in runs:  # fill the warm cache (and compile it), untimed
            one(key[0], Path(d), warm, extra)
            verdicts[key] = (one.last["verified"], one.last["cost"], one.last["nodes"])
        for _ in range(n):
            for key, extra in runs:
                res[key].append(one(key[0], Path(d), warm, extra))
    print(f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, gait {gait}, n={n}, "
          f"load average at the end {os.getloadavg()[0]:.2f}")
    for key, v in res.items():
        w, c, i = (statistics.median(x[j] for x in v) for j in range(3))
        base = statistics.median(x[0] for x in res[(key[0],) + schemes[0]])
        ok, cost, nodes = verdicts[key]
        print(f"{key[0]} {key[1]:>15} N={key[2]:>3} (final {nodes}): wall {w:.2f} s ({w / base:.2f}x), CPU {c:.2f} s, "
              f"Ipopt {i:.2f} s, cost {cost:.3f}, verified {ok}")


if __name__ == "__main__":
    main()
