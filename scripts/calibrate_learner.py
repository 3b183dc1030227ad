#!/usr/bin/env python3
"""Chooses the learner's defaults (α, γ, ε of eq. 6–8) so that a typical flat-ground learning
run on the default robot behaves as the paper's Fig. 5: about 26 leg steps and 2.5 m after 100
episodes. Every grid point is a campaign (`hopper.optimize`, the bytes of `hopper optimize`); the
score of a point is the relative distance of the median run's last-episode steps and distance
from (26, 2.5 m).

    python3 scripts/calibrate_learner.py [--seeds 8] [--preset calibrated] [--out docs/calibration/learner.json]
"""

from __future__ import annotations

import argparse
import itertools
import json
import statistics
import sys
from pathlib import Path

import hopper

ROOT = Path(__file__).resolve().parents[1]
TARGET_STEPS, TARGET_DISTANCE = 26.0, 2.5


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--preset", default="calibrated")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "calibration" / "learner.json")
    a = ap.parse_args()
    grid = list(itertools.product((0.2, 0.5, 0.9), (0.7, 0.95), (0.2, 0.5, 1.0)))
    rows = []
    print("| α | γ | ε | median last steps | median last distance (m) | mean first-10 steps | score |")
    print("|---|---|---|---|---|---|---|")
    robot = hopper.Robot.preset(a.preset)
    for alpha, gamma, eps in grid:
        learner = {"alpha": alpha, "gamma": gamma, "epsilon": eps}
        runs = hopper.optimize(robot=robot, runs=a.seeds, episodes=100, config=learner).runs
        steps = statistics.median(int(r.cycles[-1]) for r in runs)
        dist = statistics.median(float(r.distance[-1]) for r in runs)
        first = statistics.mean(int(s) for r in runs for s in r.cycles[:10])
        score = abs(steps - TARGET_STEPS) / TARGET_STEPS + abs(dist - TARGET_DISTANCE) / TARGET_DISTANCE
        rows.append({"alpha": alpha, "gamma": gamma, "epsilon": eps, "median_last_steps": steps,
                     "median_last_distance": dist, "mean_first10_steps": first, "score": score})
        print(f"| {alpha} | {gamma} | {eps} | {steps:.1f} | {dist:.2f} | {first:.1f} | {score:.2f} |", flush=True)
    best = min(rows, key=lambda r: r["score"])
    print(f"best: α = {best['alpha']}, γ = {best['gamma']}, ε = {best['epsilon']} (score {best['score']:.2f})")
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps({"schema": "hopper.learner-calibration/2", "preset": a.preset, "seeds": a.seeds,
                                 "target": {"steps": TARGET_STEPS, "distance": TARGET_DISTANCE}, "rows": rows,
                                 "best": best}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
