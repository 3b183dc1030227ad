#!/usr/bin/env python3
"""DAgger's labelling throughput: labelled states a second on 1 and 2 threads, and over Ray.

    python benches/labelling.py [--episodes 8] [--cycles 30] [--rounds 2] [--rtol 1e-4] [--ray]

Labels the cycle-start states of `--episodes` expert rollouts (the controller plays and labels
every state, as in DAgger's round 0) on the benchmark's training terrains, with the lookahead at
`--rtol` (what `python -m hopper.dagger` uses), through `hopper._hopper.dagger_rollouts` on 1 and
on 2 threads, `--rounds` times alternating. Prints the wall and process CPU time of each, the
labels a second, and the ratio of the medians; checks every run gives the same labels and work.
`--ray` also splits the episodes into one task per core over a local Ray cluster (each task on one
thread) and checks the labels are the same. Times vary with what else the machine runs: run it on
a quiet machine, and read the CPU column to see whether the second thread found a core.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

import hopper
import numpy as np
from hopper import _hopper


def plan(episodes: int, cycles: int) -> tuple[list, list]:
    """Terrains and episodes `(terrain, y0, xdot0, plant, expert)`: training terrains 0, 1, ... in turn."""
    protocol = hopper.benchmark_protocol(max_cycles=cycles)
    terrains = protocol["train_terrains"][:episodes]
    eps = [(i % len(terrains), 0.02 + 0.003 * (i % 10), 0.02 * (i % 8), 0, 0) for i in range(episodes)]
    return terrains, eps


def label(terrains: list, eps: list, cycles: int, settings: str, jobs: int) -> dict:
    """One labelling run: the rollouts' labels and the expert's work."""
    r = _hopper.dagger_rollouts([hopper.Robot()], terrains, eps, expert=True, settings=settings,
                                max_cycles=cycles, jobs=jobs)
    return {"labels": np.asarray(r["labels"]), "episode": np.asarray(r["episode"]), "work": dict(r["work"])}


def timed(fn, *args) -> tuple[float, float, dict]:
    """Wall and process CPU seconds of `fn(*args)`, and its result."""
    w0, c0 = time.perf_counter(), time.process_time()
    out = fn(*args)
    return time.perf_counter() - w0, time.process_time() - c0, out


def same(a: dict, b: dict) -> bool:
    return bool(np.array_equal(a["labels"], b["labels"]) and a["work"] == b["work"])


def over_ray(terrains: list, eps: list, cycles: int, settings: str, tasks: int) -> dict:
    """The episodes split into `tasks` contiguous chunks, each a Ray task on one thread."""
    import ray

    @ray.remote(num_cpus=1)
    def chunk(lo: int, hi: int) -> dict:
        return label(terrains, eps[lo:hi], cycles, settings, 1)

    bounds = [(len(eps) * k // tasks, len(eps) * (k + 1) // tasks) for k in range(tasks)]
    parts = ray.get([chunk.remote(lo, hi) for lo, hi in bounds])
    work = {k: sum(p["work"][k] for p in parts) for k in parts[0]["work"]}
    return {"labels": np.concatenate([p["labels"] for p in parts]), "work": work}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--episodes", type=int, default=8)
    ap.add_argument("--cycles", type=int, default=30)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--rtol", type=float, default=1e-4)
    ap.add_argument("--ray", action="store_true")
    a = ap.parse_args()
    for name in ("episodes", "cycles", "rounds"):
        if getattr(a, name) < 1:
            sys.exit(f"--{name} must be at least 1, got {getattr(a, name)}")
    settings = f"rtol = {a.rtol!r}\n"
    terrains, eps = plan(a.episodes, a.cycles)
    print(f"load average before: {os.getloadavg()[0]:.2f}; {a.episodes} episodes, {a.cycles} cycles at most, "
          f"lookahead rtol {a.rtol:g}")
    runs: dict[str, list[tuple[float, float]]] = {"1 thread": [], "2 threads": []}
    first = None
    for _ in range(a.rounds):
        for name, jobs in (("1 thread", 1), ("2 threads", 2)):
            wall, cpu, out = timed(label, terrains, eps, a.cycles, settings, jobs)
            first = first or out
            if not same(first, out):
                sys.exit(f"{name}: labels or work differ from the first run")
            runs[name].append((wall, cpu))
            print(f"{name}: {wall:.2f} s wall, {cpu:.2f} s CPU, {len(out['labels']) / wall:.2f} labels/s")
    if a.ray:
        import ray

        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
        over_ray(terrains, eps[:2], min(a.cycles, 2), settings, 2)  # workers up, module imported
        for _ in range(a.rounds):
            wall, _, out = timed(over_ray, terrains, eps, a.cycles, settings, 2)
            if not np.array_equal(first["labels"], out["labels"]) or first["work"] != out["work"]:
                sys.exit("ray: labels or work differ from the first run")
            runs.setdefault("ray, 2 tasks", []).append((wall, float("nan")))
            print(f"ray, 2 tasks: {wall:.2f} s wall, {len(out['labels']) / wall:.2f} labels/s")
        ray.shutdown()
    n = len(first["labels"])
    base = statistics.median(w for w, _ in runs["1 thread"])
    print(f"\n{n} labels, {first['work']['rhs_evals'] / n:,.0f} RHS evaluations a label; "
          f"load average after: {os.getloadavg()[0]:.2f}")
    print("| | wall, median | CPU, median | labels/s | vs 1 thread |\n|---|---|---|---|---|")
    for name, rs in runs.items():
        wall = statistics.median(w for w, _ in rs)
        cpu = statistics.median(c for _, c in rs)
        cpu_text = "–" if cpu != cpu else f"{cpu:.2f} s"
        print(f"| {name} | {wall:.2f} s | {cpu_text} | {n / wall:.2f} | {base / wall:.2f}× |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
