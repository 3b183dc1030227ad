#!/usr/bin/env python3
"""Parallel efficiency of `hopper optimize`: measured from 1 to 2 jobs, modelled for many cores.

    python benches/scaling.py [--hopper PATH] [--runs 100] [--episodes 100] [--cores 16,64] [--model-runs N]

Runs the campaign on one job, timing every run from the runner's "run i done" lines (stderr is a
pipe, so it prints one per run), then on two jobs, and checks the two files are the same bytes.
From the per-run times it models P cores: the runs handed out in index order to whichever core is
free (what the runner's pool does), and the same with the longest runs first (an oracle: all runs of
one campaign have the same expected length, so only the measured times can order them). Efficiency
is the total work over P times the makespan. `--model-runs N` models a campaign of N runs from fewer
measured ones, run i taking the measured time of run i mod RUNS.
"""

from __future__ import annotations

import argparse
import heapq
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def timed_campaign(hopper: str, runs: int, episodes: int, jobs: int, out: Path) -> tuple[float, dict[int, float]]:
    """Wall time (s) of the campaign and the time (s) each run finished at."""
    cmd = [hopper, "optimize", "--seeds", str(runs), "--episodes", str(episodes), "--jobs", str(jobs),
           "--out", str(out), "--force"]
    t0 = time.perf_counter()
    done = {}
    with subprocess.Popen(cmd, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True) as p:
        for line in p.stderr:
            if line.startswith("optimize: run ") and line.rstrip().endswith(" done"):
                done[int(line.split()[2])] = time.perf_counter() - t0
    if p.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed with status {p.returncode}")
    return time.perf_counter() - t0, done


def makespan(times: list[float], cores: int) -> float:
    """Finish time of `times` handed out in order to the first free of `cores` workers."""
    free = [0.0] * min(cores, len(times))
    for t in times:
        heapq.heapreplace(free, free[0] + t)
    return max(free)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--hopper", default="hopper")
    ap.add_argument("--runs", type=int, default=100)
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--cores", default="16,64")
    ap.add_argument("--model-runs", type=int, help="model this many runs (default: --runs)")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        one, two = Path(tmp, "one.json"), Path(tmp, "two.json")
        t1, done = timed_campaign(a.hopper, a.runs, a.episodes, 1, one)
        t2, _ = timed_campaign(a.hopper, a.runs, a.episodes, 2, two)
        same = one.read_bytes() == two.read_bytes()
    order = sorted(done, key=done.get)
    per_run, prev = {}, 0.0
    for i in order:
        per_run[i], prev = done[i] - prev, done[i]
    measured = [per_run[i] for i in sorted(per_run)]
    times = [measured[i % len(measured)] for i in range(a.model_runs or len(measured))]
    total = sum(times)
    print(f"{a.runs} runs × {a.episodes} episodes: 1 job {t1:.1f} s, 2 jobs {t2:.1f} s: {t1 / t2:.2f}× "
          f"(efficiency {t1 / t2 / 2:.0%}); files {'byte-identical' if same else 'DIFFER'}")
    print(f"per-run time: mean {sum(measured) / len(measured):.2f} s, min {min(measured):.2f}, "
          f"max {max(measured):.2f}; modelled: {len(times)} runs")
    for cores in [2] + [int(c) for c in a.cores.split(",")]:
        in_order = total / (cores * makespan(times, cores))
        longest = total / (cores * makespan(sorted(times, reverse=True), cores))
        bound = total / (cores * max(total / cores, max(times)))
        print(f"  {cores:3d} cores: index order {in_order:.0%}, longest first {longest:.0%}, "
              f"bound (total/P or the longest run) {bound:.0%}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
