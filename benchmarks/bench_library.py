"""Time per verified gait of ``biped library``: whole processes, 1 and 2 workers, interleaved; medians.

Usage: .venv/bin/python benchmarks/bench_library.py [--repeats 3] [--knees CK,RK]
       [--speeds 0.6:0.9:0.05] [--steps 0.4:0.6:0.05] [--workers 1,2]

Each run is one ``biped library`` process on a warm derivative cache (filled, and its
compiled derivatives built, by an untimed run first).  Prints, per knee and worker count,
the median over the repeats of: the process's wall time divided by the number of verified
gaits it stored (the figure of issue 19, target ≤ 0.6 s, and issue 22, ≤ 0.25 s), its CPU
time (user + system of the process and its workers) per verified gait, and the machine's
load average when the run started (a shared machine makes the wall time an upper bound).
Also the machine (CPU model, cores) and the command.
"""
from __future__ import annotations

import argparse
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_solve import wait_for_compiles  # noqa: E402


def command(knee: str, speeds: str, steps: str, workers: int, out: Path) -> list[str]:
    return [sys.executable, "-m", "biped", "library", "--knee", knee, "--speeds", speeds, "--steps", steps,
            "--workers", str(workers), "--out", str(out), "--name", f"{knee}_w{workers}"]


def one(cmd: list[str], path: Path, cache: str) -> tuple[float, float, int, float]:
    """(wall [s], CPU [s], verified gaits, load average) of one ``biped library`` process."""
    from gaits.library import GaitLibrary
    env = dict(os.environ, BIPED_CACHE_DIR=cache)
    load = os.getloadavg()[0]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, env=env, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode not in (0, 1, 3):
        raise SystemExit(f"{' '.join(cmd)} exited {done.returncode}: {done.stderr.strip()[-400:]}")
    cpu = after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime
    wait_for_compiles(cache)
    return wall, cpu, len(GaitLibrary.load(path).gaits()), load


def machine() -> str:
    model = next((line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                  if line.startswith("model name")), platform.processor()) if Path("/proc/cpuinfo").exists() \
        else platform.processor()
    return f"{model}, {os.cpu_count()} cores, {platform.system()} {platform.release()}"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--knees", default="CK,RK")
    ap.add_argument("--speeds", default="0.6:0.9:0.05")
    ap.add_argument("--steps", default="0.4:0.6:0.05")
    ap.add_argument("--workers", default="1,2")
    args = ap.parse_args()
    knees, workers = args.knees.split(","), [int(w) for w in args.workers.split(",")]
    print(f"machine: {machine()}")
    with tempfile.TemporaryDirectory() as d:
        out, cache = Path(d), str(Path(d) / "cache")
        for knee in knees:  # fill the warm cache, untimed
            one(command(knee, args.speeds, args.steps, max(workers), out), out / f"{knee}_w{max(workers)}.json",
                cache)
        res = {(k, w): [] for k in knees for w in workers}
        for _ in range(args.repeats):
            for k, w in res:  # interleaved: every case sees the same machine load
                res[k, w].append(one(command(k, args.speeds, args.steps, w, out), out / f"{k}_w{w}.json", cache))
    for (k, w), runs in res.items():
        per = statistics.median(r[0] / max(r[2], 1) for r in runs)
        cpu = statistics.median(r[1] / max(r[2], 1) for r in runs)
        print(f"{k} workers={w}: median {per:.2f} s wall and {cpu:.2f} s CPU per verified gait "
              f"({runs[0][2]} verified; wall {statistics.median(r[0] for r in runs):.1f} s; load average "
              f"at start {', '.join(f'{r[3]:.1f}' for r in runs)}; n={len(runs)})")
        print(f"  command: biped {' '.join(command(k, args.speeds, args.steps, w, Path('DIR'))[3:])}")


if __name__ == "__main__":
    main()
