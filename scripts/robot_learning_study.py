#!/usr/bin/env python3
"""How many episodes learning on the robot needs, warm-started from simulation or cold, when
the robot differs from the one the campaign learnt on (docs/robot-learning.md).

Each "real" robot is simulated: :func:`hopper.servo.learning.simulated_outcome` stands it in,
as ``python -m hopper.servo learn --simulate-robot ... --no-playback`` does. The warm start is
the Q of the best run of a campaign on the default (calibrated) robot, as ``--init
results.json`` takes it; the cold start is the paper's q_init. For every robot, start and seed
the loop runs until an episode completes at least ``--target`` leg steps (or ``--cap``
episodes), through the same :func:`hopper.servo.learn` the command line uses.

    python3 scripts/robot_learning_study.py [--seeds 5] [--cap 100] [--target 20]
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys

import hopper
from hopper import _args as args
from hopper import servo
from hopper.servo import learning


def robots() -> list[tuple[str, hopper.Robot, float]]:
    """(name, robot, y0 in m) of every robot studied."""
    cal = hopper.Robot.preset("calibrated")
    d = cal.to_dict()
    m, hip = d["mass"], d["hip"]
    scaled = lambda f: cal.replace(mb=m["mb"] * f, m1=m["m1"] * f, m2=m["m2"] * f)  # noqa: E731
    return [
        ("calibrated (the campaign's robot)", cal, 0.03),
        ("calibrated, start 1 mm lower (y0 = 0.029 m)", cal, 0.029),
        ("paper preset", hopper.Robot.preset("paper"), 0.03),
        ("calibrated, masses +10%", scaled(1.1), 0.03),
        ("calibrated, masses −10%", scaled(0.9), 0.03),
        ("calibrated, Kp −30%, Kd ×3", cal.replace(kp=hip["kp"] * 0.7, kd=hip["kd"] * 3), 0.03),
        ("calibrated, servo delay 20 ms", cal.replace(delay_s=0.02), 0.03),
    ]


def episodes_to(
    target: int, cap: int, robot: hopper.Robot, y0: float, learner: hopper.Learner, seed: int
) -> int | None:
    """Episodes run until one completes ``target`` leg steps (1 = the first did), or None."""
    outcome = learning.simulated_outcome(robot, y0=y0)
    found: list[int] = []

    def stop_at_target(episode: int, policy: list[float]) -> learning.EpisodeOutcome:
        if found:
            raise learning.Quit()
        result = outcome(episode, policy)
        if result.cycles >= target:
            found.append(episode + 1)
        return result

    servo.learn(cap, stop_at_target, learner=learner, seed=seed)
    return found[0] if found else None


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=args.int_in("--seeds", 1, 100_000), default=5)
    ap.add_argument("--cap", type=args.int_in("--cap", 1, 1_000_000), default=100)
    ap.add_argument("--target", type=args.int_in("--target", 1, 100_000), default=20)
    ap.add_argument("--campaign-seeds", type=args.int_in("--campaign-seeds", 1, 100_000), default=20)
    a = ap.parse_args()

    campaign = hopper.optimize(seeds=a.campaign_seeds, episodes=100, seed=0)
    best = next(r for r in campaign.runs if r.index == campaign.summary.best_run)
    warm = hopper.Learner(**campaign.config["learner"], q=best.q)
    print(f"warm start: run {best.index} of a {a.campaign_seeds}-run × 100-episode campaign on calibrated "
          f"(its best episode: {best.best.cycles} steps, {best.best.distance:.2f} m)", file=sys.stderr)
    cold = hopper.Learner(**campaign.config["learner"])
    print(f"| robot | warm start: episodes to {a.target} steps | cold start |", flush=True)
    print("|---|---|---|")
    for name, robot, y0 in robots():
        cells = []
        for learner in (warm, cold):
            counts = [episodes_to(a.target, a.cap, robot, y0, learner, seed) for seed in range(a.seeds)]
            shown = ", ".join(str(c) if c is not None else f">{a.cap}" for c in counts)
            # Not reached within the cap counts as more than any that were.
            median = statistics.median(math.inf if c is None else c for c in counts)
            cells.append(f"{shown} (median {median:g})" if median < math.inf else f"{shown} (median >{a.cap})")
        print(f"| {name} | {cells[0]} | {cells[1]} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(args.run(main))
