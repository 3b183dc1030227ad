#!/usr/bin/env python3
"""A bin-free feedback policy for the generalisation benchmark: ω = 2.5 + tanh(w · x + b) Hz
(within 1.5–3.5 Hz, the continuous Gymnasium env's range), x the `hopper_core::observe`
observation scaled by fixed typical magnitudes, trained by CMA-ES (the `cmaes` package).

Each generation, every candidate runs one episode (50 leg steps at most, start y0 = 0.03 m at
rest) on each of --batch training terrains drawn afresh from generator seeds --train-seeds
(the benchmark's terrains: `mixed`, seed s with obstacles up to (s mod 5 + 1)/5 × --max-height),
all candidates on the same terrains, played in parallel on the core's thread pool with the GIL
released. Fitness: mean leg steps survived + mean distance (m).

Writes the mean of the last generation as a `hopper.linear/3` document (`hopper_core::linear`):
the policy in full, its training cost in episodes, and its replay on training terrain 0 from the
start, which `hopper simulate --policy linear.json` reproduces. The policy is the core's own: the
candidates are played, and the document is made and written, by `hopper_core::policy::Linear`
through the one play loop (`_hopper.play_linear`, `_hopper.linear_document`, `_hopper.write_output`),
so what trains is what replays, bit for bit; this script holds only the trainer.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import hopper
import numpy as np
from hopper import _args as args
from hopper import _hopper

AHEAD = (0.1, 0.2, 0.3, 0.4, 0.5)
#: Typical magnitudes of the observation entries (m, m/s, rad, rad/s, m): x = obs / SCALE.
SCALE = np.array([0.05, 0.5, 1.0, 1.0, 1.0, 50.0, 50.0] + [0.05] * len(AHEAD))
STEPS = 50
#: The frequency band: ω = CENTER_HZ + HALF_RANGE_HZ · tanh(z), the continuous env's 1.5–3.5 Hz.
CENTER_HZ, HALF_RANGE_HZ = 2.5, 1.0


def run_batch(ws: list[np.ndarray], terrains: list, y0: float = 0.03, xdot0: float = 0.0, threads=None):
    """One episode per (weights, terrain) pair, played by the core's linear policy: (steps,
    distance) arrays of shape (len(ws), len(terrains))."""
    played = _hopper.play_linear([policy_of(w) for w in ws], hopper.Robot.preset("calibrated"), terrains, y0, xdot0,
                                 STEPS, threads=threads)
    return played["cycles"], played["distance"]


def policy_of(w) -> dict:
    """The `policy` table of a `hopper.linear/3` document for weights ``w`` (the bias last)."""
    w = [float(v) for v in w]
    return {"ahead_m": list(AHEAD), "scale": SCALE.tolist(), "weights": w[:-1], "bias": w[-1],
            "center_hz": CENTER_HZ, "half_range_hz": HALF_RANGE_HZ}


def document_text(w, terrain, training: dict, y0: float = 0.03, xdot0: float = 0.0) -> str:
    """The `hopper.linear/3` document of weights ``w`` as the core writes it: the policy, its
    training record (``optimiser``, ``episodes``, ``settings``) and its replay on ``terrain``
    from (y0, ẋ0)."""
    return _hopper.linear_document(policy_of(w), hopper.Robot.preset("calibrated"), terrain, y0, xdot0, STEPS, training)


def document(w, terrain, training: dict, y0: float = 0.03, xdot0: float = 0.0) -> dict:
    """:func:`document_text` as a dict."""
    return json.loads(document_text(w, terrain, training, y0, xdot0))


def check_out(path: Path) -> None:
    """Refuses, before any training, an ``--out`` that could not be written: a folder, a missing
    folder, a folder without write permission (``OSError`` naming it)."""
    folder = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise OSError(f"--out {path}: is a folder; give a file name")
    if not folder.is_dir():
        raise OSError(f"--out {path}: folder {folder} does not exist")
    if not os.access(folder, os.W_OK):
        raise OSError(f"--out {path}: cannot write in folder {folder}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--train-seeds", type=args.seed_range("--train-seeds"), default="0:99")
    ap.add_argument("--max-height", type=args.finite("--max-height", positive=True), default=0.05)
    ap.add_argument("--batch", type=args.int_in("--batch", 1, 100_000), default=16,
                    help="training terrains per generation")
    ap.add_argument("--generations", type=args.int_in("--generations", 1, 1_000_000), default=30)
    ap.add_argument("--sigma", type=args.finite("--sigma", positive=True), default=0.5)
    ap.add_argument("--seed", type=args.int_in("--seed", 0, 2**32 - 1), default=0)
    ap.add_argument("--threads", type=args.int_in("--threads", 1, 1024), default=2)
    ap.add_argument("--out", type=Path, default=Path("linear.json"))
    ap.add_argument("--force", action="store_true",
                    help="replace an --out holding a file of another kind than a linear policy")
    a = ap.parse_args(argv)
    if len(a.train_seeds) < a.batch:
        ap.error(f"--batch = {a.batch}: more than the {len(a.train_seeds)} terrains of --train-seeds")
    check_out(a.out)
    from cmaes import CMA

    # The benchmark's own training terrains (`hopper_core::generalization::Protocol`).
    first, last = a.train_seeds.start, a.train_seeds.stop - 1
    train = hopper.benchmark_protocol(train_seeds=(first, last), max_height_m=a.max_height)["train_terrains"]
    rng = np.random.default_rng(a.seed)
    # Start from the best fixed frequency of the action set on training terrains, 2.7 Hz:
    # tanh(b) = 0.2.
    mean0 = np.zeros(len(SCALE) + 1)
    mean0[-1] = np.arctanh(0.2)
    opt = CMA(mean=mean0, sigma=a.sigma, seed=a.seed)
    episodes, t0 = 0, time.time()
    for g in range(a.generations):
        batch = [train[k] for k in rng.choice(len(train), size=a.batch, replace=False)]
        ws = [opt.ask() for _ in range(opt.population_size)]
        steps, distance = run_batch(ws, batch, threads=a.threads)
        episodes += steps.size
        fitness = steps.mean(axis=1) + distance.mean(axis=1)
        opt.tell([(w, -f) for w, f in zip(ws, fitness)])
        print(f"generation {g}: best {fitness.max():.2f}, mean {fitness.mean():.2f} "
              f"({episodes} episodes, {time.time() - t0:.0f} s)", file=sys.stderr)
    settings = {k: str(v) if isinstance(v, Path) else v for k, v in vars(a).items() if k != "force"}
    settings["train_seeds"] = f"{first}:{last}"
    training = {"optimiser": "CMA-ES (cmaes package)", "episodes": int(episodes), "settings": settings}
    text = document_text(opt.mean, train[0], training)
    _hopper.write_output(os.fspath(a.out), text.encode(), [_hopper.LINEAR_SCHEMA], a.force)
    print(f"wrote {a.out}: {episodes} training episodes in {time.time() - t0:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(args.run(main))
