#!/usr/bin/env python3
"""Does the integrator's tolerance change what a campaign concludes? Two-sample tests against rtol 1e-6.

    python benches/tolerance.py --dir DIR [--hopper PATH] [--runs 50] [--rtols 1e-3,1e-4,1e-5,1e-6,1e-7,1e-8]

For each rtol, runs `hopper optimize --robot R --seeds RUNS --episodes 100 --jobs 1` (the README's flat
campaign on the default robot, `[solver] rtol` overridden, atol left at 1e-9) unless DIR already holds
its file `c-RTOL.json`, then compares every tolerance with 1e-6 (the default) on
- per-episode steps and distances (all runs' episodes pooled; episodes of one run are not independent,
  so these p-values are optimistic),
- per-run means of the same (one number per run: independent),
- per-run best speeds (the campaign's answer),
with the two-sample Kolmogorov-Smirnov and Mann-Whitney U tests (scipy.stats). The power column is the
smallest shift of the per-run quantity, in its own units, that a two-sided Mann-Whitney test at 5% finds
with 80% power (normal approximation, 0.955 efficiency against the t-test).
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time
from pathlib import Path

import hopper
import numpy as np
from scipy import stats


def campaign(hopper_bin: str, directory: Path, rtol: str, runs: int) -> tuple[hopper.Campaign, float | None]:
    """The campaign at `rtol` (read, its digests checked, by the module's typed reader), run if
    missing, and its wall time (s) if it was run now."""
    out = directory / f"c-{rtol}.json"
    (directory / f"robot-{rtol}.toml").write_text(f"[solver]\nrtol = {rtol}\n")
    if out.exists():
        return hopper.Campaign.load(out), None
    robot = directory / f"robot-{rtol}.toml"
    t0 = time.perf_counter()
    subprocess.run([hopper_bin, "optimize", "--robot", str(robot), "--seeds", str(runs), "--episodes", "100",
                    "--jobs", "1", "--out", str(out)], check=True, stderr=subprocess.DEVNULL)
    return hopper.Campaign.load(out), time.perf_counter() - t0


def evals_per_second(hopper_bin: str, directory: Path, rtol: str) -> float:
    """RHS evaluations per simulated second over 10 s at 2.7 Hz on the campaign's robot at `rtol`."""
    out = directory / f"sim-{rtol}.json"
    robot = directory / f"robot-{rtol}.toml"
    subprocess.run([hopper_bin, "simulate", "--robot", str(robot), "--omega", "2.7", "--cycles", "27",
                    "--out", str(out)], check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    doc = json.loads(out.read_text())
    return doc["counters"]["rhs_evals"] / doc["outcome"]["duration"]


def samples(c: hopper.Campaign) -> dict[str, np.ndarray]:
    """The per-episode and per-run samples of campaign `c` (a file of any revision: the typed
    reader gives its leg cycles as `Run.cycles`)."""
    runs = c.runs
    return {
        "steps": np.concatenate([r.cycles for r in runs]).astype(float),
        "distance": np.concatenate([r.distance for r in runs]),
        "run_steps": np.array([np.mean(r.cycles) for r in runs]),
        "run_distance": np.array([np.mean(r.distance) for r in runs]),
        "best_speed": np.array([r.best.speed for r in runs]),
    }


def detectable(a: np.ndarray, b: np.ndarray) -> float:
    """Shift a 5% two-sided Mann-Whitney test finds with 80% power, in the samples' units."""
    sd = math.sqrt((a.var(ddof=1) + b.var(ddof=1)) / 2)
    return (1.96 + 0.8416) * sd * math.sqrt(1 / len(a) + 1 / len(b)) / math.sqrt(0.955)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dir", type=Path, required=True)
    ap.add_argument("--hopper", default="hopper")
    ap.add_argument("--runs", type=int, default=50)
    ap.add_argument("--rtols", default="1e-3,1e-4,1e-5,1e-6,1e-7,1e-8")
    a = ap.parse_args()
    a.dir.mkdir(parents=True, exist_ok=True)
    docs = {r: campaign(a.hopper, a.dir, r, a.runs) for r in a.rtols.split(",")}
    ref = samples(docs["1e-6"][0])
    print("| rtol | RHS evaluations per simulated s | runs | steps/episode | distance/episode, m | "
          "best speed, m/s (mean ± sd) | episodes: KS p steps, distance | "
          "runs: MW p mean steps, mean distance, best speed | best speed shift detectable (80%) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for rtol, (doc, _) in docs.items():
        s = samples(doc)
        row = [rtol, f"{evals_per_second(a.hopper, a.dir, rtol):,.0f}", str(len(doc.runs)),
               f"{s['steps'].mean():.2f}", f"{s['distance'].mean():.3f}",
               f"{s['best_speed'].mean():.3f} ± {s['best_speed'].std(ddof=1):.3f}"]
        if rtol == "1e-6":
            row += ["(reference)", "(reference)", "—"]
        else:
            ks = [stats.ks_2samp(s[k], ref[k]).pvalue for k in ("steps", "distance")]
            mw = [stats.mannwhitneyu(s[k], ref[k]).pvalue for k in ("run_steps", "run_distance", "best_speed")]
            row += [", ".join(f"{p:.2g}" for p in ks), ", ".join(f"{p:.2g}" for p in mw),
                    f"{detectable(s['best_speed'], ref['best_speed']):.3f} m/s"]
        print("| " + " | ".join(row) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
