#!/usr/bin/env python3
"""The generalisation benchmark of issue 13 (docs/generalization.md): policies trained once, run
on terrains and starts they never saw.

Protocol: training terrains are generator seeds --train-seeds (default 0:99), test terrains
--test-seeds (1000:1099), all `mixed` (5 obstacles), seed s with obstacles up to
(s mod 5 + 1)/5 × --max-height (0.05 m: caps of 1, 2, 3, 4 and 5 cm in turn, so every height bin
is populated), on the default robot, 50 leg steps at most, start y0 = 0.03 m at rest. Test
terrains are binned by their largest single level change (1 cm bins). Perturbed starts: flat
ground from y0 in {0.02, 0.03, 0.04, 0.05} m × ẋ0 in {0, 0.1, 0.2} m/s. Methods, each with its
training cost in simulated episodes:

1. open-loop: the paper's learner on flat ground (--runs runs × --episodes episodes, 100), its best policy
   replayed;
2. open-loop re-trained on each test terrain (one run of 100 episodes per terrain, the best
   policy found there; --retrain-terrains caps how many test terrains get it);
3. feedback: `hopper optimize --policy feedback` once over the training terrains (--runs runs ×
   --fb-episodes episodes), the run whose greedy replay on training terrain 0 went farthest,
   replayed greedily;
4. linear: a bin-free linear policy over the observation trained by CMA-ES
   (scripts/train_linear_cmaes.py), when --linear FILE gives its weights;
5. fixed: the action-set frequency with the most mean steps on the training terrains.

Writes a JSON of every episode and prints the markdown table. Uses the `hopper` binary
(--hopper, default target/release/hopper) for campaigns and feedback replays, the Python module
for the rest.
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import hopper
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
ACTIONS = [1.5, 1.7, 1.9, 2.1, 2.3, 2.5, 2.7, 2.9, 3.1, 3.3]
STARTS = [(y0, v) for y0 in (0.02, 0.03, 0.04, 0.05) for v in (0.0, 0.1, 0.2)]
STEPS = 50


def seeds(text: str) -> list[int]:
    a, b = (int(s) for s in text.split(":"))
    return list(range(a, b + 1))


def terrain(seed: int, max_height: float) -> hopper.Terrain:
    """The protocol's terrain of ``seed``: `mixed`, obstacles up to (seed mod 5 + 1)/5 × max_height."""
    return hopper.Terrain.random(seed=seed, kind="mixed", max_height=max_height * (seed % 5 + 1) / 5)


def largest_obstacle(terrain: hopper.Terrain) -> float:
    """The largest single level change of a terrain, m."""
    levels = [0.0] + [s["height"] for s in terrain.to_dict()["step"]]
    return max(abs(b - a) for a, b in zip(levels, levels[1:]))


def last_edge(terrain: hopper.Terrain) -> float:
    return max(s["x"] for s in terrain.to_dict()["step"])


def cli(bin_path: Path, *args: str, cwd: Path) -> str:
    p = subprocess.run([str(bin_path), *args], cwd=cwd, capture_output=True, text=True, check=False)
    if p.returncode != 0:
        sys.exit(f"hopper {' '.join(args)}: {p.stderr}")
    return p.stdout


SIM_LINE = re.compile(r"^(\w+): (\d+) of \d+ cycles, distance (-?[\d.]+) m")


def replay_feedback(bin_path: Path, campaign: Path, terrain_file: Path, y0: float, xdot: float, cwd: Path):
    out = cli(bin_path, "simulate", "--policy", str(campaign), "--terrain", str(terrain_file), "--y0", str(y0),
              "--xdot", str(xdot), cwd=cwd)
    m = SIM_LINE.match(out)
    assert m, out
    return int(m.group(2)), float(m.group(3))


def open_loop(omegas, terrain, y0=0.03, xdot0=0.0):
    steps, _, distance = hopper.run_episode(omegas, terrain=terrain, y0=y0, xdot0=xdot0)
    return steps, distance


def linear_policy(weights: dict, terrain, y0=0.03, xdot0=0.0):
    from train_linear_cmaes import play  # the script beside this one

    return play(np.asarray(weights["w"]), terrain, y0, xdot0)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--hopper", type=Path, default=ROOT / "target" / "release" / "hopper")
    ap.add_argument("--train-seeds", default="0:99")
    ap.add_argument("--test-seeds", default="1000:1099")
    ap.add_argument("--max-height", type=float, default=0.05)
    ap.add_argument("--runs", type=int, default=10, help="learning runs of methods 1 and 3")
    ap.add_argument("--episodes", type=int, default=100, help="episodes per run of methods 1 and 2 (the paper: 100)")
    ap.add_argument("--fb-episodes", type=int, default=1000)
    ap.add_argument("--fb-config", type=Path, help="learn.toml of method 3 (default: the default bins)")
    ap.add_argument("--retrain-terrains", type=int, default=100)
    ap.add_argument("--linear", type=Path, help="weights JSON of method 4 (train_linear_cmaes.py)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", type=Path, default=Path("generalization.json"))
    a = ap.parse_args()
    t_start = time.time()
    work = Path(tempfile.mkdtemp(prefix="hopper-gen-"))
    train = [terrain(s, a.max_height) for s in seeds(a.train_seeds)]
    train_dir = work / "train"
    train_dir.mkdir()
    for s, t in zip(seeds(a.train_seeds), train):
        (train_dir / f"train-{s:05d}.toml").write_text(t.to_toml())
    test_seeds = seeds(a.test_seeds)
    test = [terrain(s, a.max_height) for s in test_seeds]
    test_files = []
    for s, t in zip(test_seeds, test):
        f = work / f"test-{s}.toml"
        f.write_text(t.to_toml())
        test_files.append(f)
    flat = work / "flat.toml"
    flat.write_text(hopper.Terrain.flat().to_toml())
    results: dict = {"schema": "hopper.generalization/1", "protocol": vars(a), "methods": {}}
    results["test_terrains"] = [{"seed": s, "largest_obstacle_m": largest_obstacle(t), "last_edge_m": last_edge(t)}
                                for s, t in zip(test_seeds, test)]

    def record(name, cost, on_test, on_starts, seconds):
        results["methods"][name] = {"training_episodes": cost, "test": on_test, "starts": on_starts,
                                    "seconds": round(seconds, 1)}
        print(f"{name}: {cost} training episodes, {seconds:.0f} s", file=sys.stderr)

    # 5. The best fixed frequency of the action set, chosen on the training terrains.
    t0 = time.time()
    mean_steps = [statistics.mean(open_loop([w] * STEPS, t)[0] for t in train) for w in ACTIONS]
    w_best = ACTIONS[int(np.argmax(mean_steps))]
    record(f"fixed {w_best} Hz", len(ACTIONS) * len(train), [open_loop([w_best] * STEPS, t) for t in test],
           [open_loop([w_best] * STEPS, hopper.Terrain.flat(), y0, v) for y0, v in STARTS], time.time() - t0)

    # 1. The paper's learner on flat ground, replayed.
    t0 = time.time()
    flat_c = hopper.optimize(seeds=a.runs, episodes=a.episodes, jobs=a.jobs)
    best = flat_c.best.policy
    record("open-loop, flat-trained", a.runs * a.episodes, [open_loop(best, t) for t in test],
           [open_loop(best, hopper.Terrain.flat(), y0, v) for y0, v in STARTS], time.time() - t0)

    # 3. The feedback learner, trained once on the training terrains.
    t0 = time.time()
    fb = work / "fb.json"
    flags = ["--config", str(a.fb_config)] if a.fb_config else []
    cli(a.hopper, "optimize", "--policy", "feedback", *flags, "--seeds", str(a.runs), "--episodes",
        str(a.fb_episodes), "--terrain", str(train_dir), "--jobs", str(a.jobs), "--out", str(fb), cwd=work)
    record("feedback (binned Q)", a.runs * a.fb_episodes,
           [replay_feedback(a.hopper, fb, f, 0.03, 0.0, work) for f in test_files],
           [replay_feedback(a.hopper, fb, flat, y0, v, work) for y0, v in STARTS], time.time() - t0)

    # 4. The bin-free linear policy.
    if a.linear:
        t0 = time.time()
        lin = json.loads(a.linear.read_text())
        record("linear (CMA-ES)", lin["training_episodes"], [linear_policy(lin, t) for t in test],
               [linear_policy(lin, hopper.Terrain.flat(), y0, v) for y0, v in STARTS], time.time() - t0)

    # 2. The paper's learner re-trained on each test terrain: the best policy found there.
    t0 = time.time()
    n2 = min(a.retrain_terrains, len(test))

    def retrain(t):
        c = hopper.optimize(terrain=t, seeds=1, episodes=a.episodes, jobs=1)
        return c.best.steps, c.best.distance

    # One run per terrain: terrains go in parallel (the runs release the GIL).
    with ThreadPoolExecutor(a.jobs) as pool:
        retrained = list(pool.map(retrain, test[:n2]))
    record("open-loop, re-trained per terrain", a.episodes * n2, retrained, None, time.time() - t0)

    results["seconds"] = round(time.time() - t_start, 1)
    summarize(results)
    a.out.write_text(json.dumps(results, indent=1, default=str))
    print(table(results))
    return 0


#: Bins of the test terrains' largest obstacle, m: (label in cm, [lo, hi)); the last one pools
#: every terrain up to 3 cm, the goal's range.
BINS = [("0–1", 0.0, 0.01), ("1–2", 0.01, 0.02), ("2–3", 0.02, 0.03), ("3–4", 0.03, 0.04), ("4–5", 0.04, 0.0501),
        ("0–3", 0.0, 0.0301)]


def stats(rows: list, last_edges: list) -> dict:
    """Median and mean leg steps, share crossing the last edge, mean distance of episodes
    ``rows`` of (steps, distance)."""
    steps = [r[0] for r in rows]
    crossed = [r[1] > e for r, e in zip(rows, last_edges)] if last_edges else []
    return {"n": len(rows), "median_steps": statistics.median(steps), "mean_steps": statistics.mean(steps),
            "all_crossed": statistics.mean(crossed) if crossed else None,
            "mean_distance": statistics.mean(r[1] for r in rows)}


def summarize(results: dict) -> None:
    """Adds each method's statistics per obstacle-height bin, up to 3 cm, and from the starts."""
    terrains = results["test_terrains"]
    for m in results["methods"].values():
        m["bins"] = []
        for label, lo, hi in BINS:
            rows = [(r, t) for r, t in zip(m["test"], terrains) if lo <= t["largest_obstacle_m"] < hi]
            if rows:
                cell = stats([r for r, _ in rows], [t["last_edge_m"] for _, t in rows])
                m["bins"].append({"cm": label, "lo_m": lo, "hi_m": hi} | cell)
        m["start_stats"] = stats(m["starts"], []) if m["starts"] else None


def table(results: dict) -> str:
    """The markdown tables of :func:`summarize`'s statistics."""
    header = ("| method | training episodes | largest obstacle (cm) | terrains | median / mean steps "
              "| all crossed | mean distance (m) |")
    lines = [header, "|---|---|---|---|---|---|---|"]
    for name, m in results["methods"].items():
        for c in m["bins"]:
            label = c["cm"] if c["cm"] != "0–3" else "**0–3 (pooled)**"
            lines.append(f"| {name} | {m['training_episodes']} | {label} | {c['n']} | "
                         f"{c['median_steps']:g} / {c['mean_steps']:.1f} | {c['all_crossed']:.0%} | "
                         f"{c['mean_distance']:.2f} |")
    lines += ["", "| method | perturbed starts | median / mean steps | mean distance (m) |", "|---|---|---|---|"]
    for name, m in results["methods"].items():
        if m["start_stats"]:
            c = m["start_stats"]
            lines.append(f"| {name} | {c['n']} | {c['median_steps']:g} / {c['mean_steps']:.1f} | "
                         f"{c['mean_distance']:.2f} |")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
