#!/usr/bin/env python3
"""The search that picked the feedback learner's default bins (docs/generalization.md).

Each candidate bin set trains a feedback campaign (`hopper.optimize(terrains, policy="feedback")`,
the bytes of `hopper optimize --policy feedback`) over the benchmark's training terrains (generator
seeds --train-seeds, `mixed`, seed s with obstacles up to (s mod 5 + 1)/5 × --max-height) with
--runs runs × --episodes episodes and the default learner otherwise. The campaign's policy (the run
whose greedy replay on training terrain 0 went farthest) is then replayed greedily on validation
terrains (--val-seeds, generated the same way, disjoint from the training seeds and from the
benchmark's test seeds 1000–1099, so the test set never picks the bins) and from the benchmark's 12
perturbed starts on flat ground. The score is the mean leg steps over all of those episodes; ties go
to fewer states. Prints one line per candidate and a markdown table, and writes every result as JSON
(--out).

    python scripts/search_bins.py --hopper target/release/hopper --out bins.json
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
from pathlib import Path

import hopper
from hopper import _args as args

ROOT = Path(__file__).resolve().parents[1]
STARTS = [(y0, v) for y0 in (0.02, 0.03, 0.04, 0.05) for v in (0.0, 0.1, 0.2)]
SIM_LINE = re.compile(r"^(\w+): (\d+) of \d+ cycles, distance (-?[\d.]+) m")

#: The candidates: name and bins (quantity, edges). The first is the hand-made default the
#: search started from.
CANDIDATES: list[tuple[str, list[tuple[str, list[float]]]]] = [
    ("xdot × clearance × ahead 0.3 (hand-made)",
     [("xdot", [0.1, 0.2, 0.3, 0.4]), ("foot_clearance", [0.0, 0.01, 0.03]), ("ground_ahead_0.3", [-0.02, 0.0, 0.02])]),
    ("xdot × ahead 0.3", [("xdot", [0.1, 0.2, 0.3, 0.4]), ("ground_ahead_0.3", [-0.02, 0.0, 0.02])]),
    ("xdot × clearance", [("xdot", [0.1, 0.2, 0.3, 0.4]), ("foot_clearance", [0.0, 0.01, 0.03])]),
    ("xdot (fine) × ahead 0.3",
     [("xdot", [0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.5]), ("ground_ahead_0.3", [-0.02, 0.0, 0.02])]),
    ("xdot × ahead 0.2 × ahead 0.5",
     [("xdot", [0.1, 0.2, 0.3, 0.4]), ("ground_ahead_0.2", [-0.01, 0.01]), ("ground_ahead_0.5", [-0.01, 0.01])]),
    ("xdot × ydot × ahead 0.3",
     [("xdot", [0.1, 0.2, 0.3, 0.4]), ("ydot", [-0.3, 0.0, 0.3]), ("ground_ahead_0.3", [-0.02, 0.0, 0.02])]),
    ("xdot × theta1 × ahead 0.3",
     [("xdot", [0.1, 0.2, 0.3, 0.4]), ("theta1", [-0.1, 0.0, 0.1]), ("ground_ahead_0.3", [-0.02, 0.0, 0.02])]),
    ("coarse: xdot × ahead 0.3", [("xdot", [0.15, 0.3]), ("ground_ahead_0.3", [-0.01, 0.01])]),
]


def terrain(seed: int, max_height: float) -> hopper.Terrain:
    return hopper.Terrain.random(seed=seed, kind="mixed", max_height=max_height * (seed % 5 + 1) / 5)


def cli(bin_path: Path, *args: str, cwd: Path) -> str:
    p = subprocess.run([str(bin_path), *args], cwd=cwd, capture_output=True, text=True, check=False)
    if p.returncode != 0:
        sys.exit(f"hopper {' '.join(args)}: {p.stderr}")
    return p.stdout


def shown(value: object) -> str:
    """A setting as the file records it: a seed range as its flag's ``FIRST:LAST``."""
    return f"{value.start}:{value.stop - 1}" if isinstance(value, range) else str(value)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--hopper", type=Path, default=ROOT / "target" / "release" / "hopper")
    ap.add_argument("--train-seeds", type=args.seed_range("--train-seeds", 100_000), default="0:99")
    ap.add_argument("--val-seeds", type=args.seed_range("--val-seeds", 100_000), default="500:539")
    ap.add_argument("--max-height", type=args.finite("--max-height", positive=True), default=0.05)
    ap.add_argument("--runs", type=args.int_in("--runs", 1, 100_000), default=4)
    ap.add_argument("--episodes", type=args.int_in("--episodes", 1, 10_000_000), default=1000)
    ap.add_argument("--seed", type=args.int_in("--seed", 0, 2**64 - 1), default=0)
    ap.add_argument("--jobs", type=args.int_in("--jobs", 1, 1024), default=2)
    ap.add_argument("--out", type=Path, default=Path("bins.json"))
    a = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="hopper-bins-"))
    train = [terrain(s, a.max_height) for s in a.train_seeds]
    val = []
    for s in a.val_seeds:
        f = work / f"val-{s}.toml"
        f.write_text(terrain(s, a.max_height).to_toml())
        val.append(f)
    flat = work / "flat.toml"
    flat.write_text(hopper.Terrain.flat().to_toml())
    results = []
    for name, bins in CANDIDATES:
        t0 = time.time()
        config = {"bins": [{"quantity": q, "edges": e} for q, e in bins]}
        campaign = hopper.optimize(train, runs=a.runs, episodes=a.episodes, config=config, seed=a.seed,
                                   policy="feedback", jobs=a.jobs)
        campaign.save(work / "fb.json", force=True)
        episodes = [(f, 0.03, 0.0) for f in val] + [(flat, y0, v) for y0, v in STARTS]
        steps = []
        for f, y0, v in episodes:
            out = cli(a.hopper, "simulate", "--policy", "fb.json", "--terrain", str(f), "--y0", str(y0),
                      "--xdot", str(v), cwd=work)
            m = SIM_LINE.match(out)
            assert m, out
            steps.append(int(m.group(2)))
        states = len(campaign.runs[0].q)
        row = {"name": name, "bins": [{"quantity": b, "edges": e} for b, e in bins], "states": states,
               "val_steps": steps[:len(val)], "start_steps": steps[len(val):], "score": statistics.mean(steps),
               "val_median": statistics.median(steps[:len(val)]), "start_median": statistics.median(steps[len(val):]),
               "seconds": round(time.time() - t0, 1)}
        results.append(row)
        print(f"{name}: {states} states, mean {row['score']:.2f} steps (validation median {row['val_median']:g}, "
              f"starts median {row['start_median']:g}), {row['seconds']:.0f} s", file=sys.stderr, flush=True)
    best = max(results, key=lambda r: (r["score"], -r["states"]))
    a.out.write_text(json.dumps({"settings": {k: shown(v) for k, v in vars(a).items()}, "candidates": results,
                                 "best": best["name"]}, indent=1))
    print("| bins | states | mean leg steps (all) | validation median | perturbed-start median |")
    print("|---|---|---|---|---|")
    for r in results:
        mark = "**" if r is best else ""
        print(f"| {mark}{r['name']}{mark} | {r['states']} | {r['score']:.2f} | {r['val_median']:g} | "
              f"{r['start_median']:g} |")
    return 0


if __name__ == "__main__":
    sys.exit(args.run(main))
