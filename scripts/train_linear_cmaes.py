#!/usr/bin/env python3
"""A bin-free feedback policy for the generalisation benchmark: ω = 2.5 + tanh(w · x + b) Hz
(within 1.5–3.5 Hz, the continuous Gymnasium env's range), x the `hopper_core::observe`
observation scaled by fixed typical magnitudes, trained by CMA-ES (the `cmaes` package).

Each generation, every candidate runs one episode (50 leg steps at most, start y0 = 0.03 m at
rest) on each of --batch training terrains drawn afresh from generator seeds --train-seeds
(the benchmark's terrains: `mixed`, seed s with obstacles up to (s mod 5 + 1)/5 × --max-height),
all candidates on the same terrains; hopper's episode
stepper (`hopper._hopper.Episodes`) advances all of them one cycle per call on its thread pool
with the GIL released. Fitness: mean leg steps survived + mean distance (m).

Writes the mean of the last generation as a `hopper.linear/1` document (`hopper_core::linear`):
the policy in full, its training cost in episodes, and its replay on training terrain 0 from the
start, which `hopper simulate --policy linear.json` reproduces. That replay is played by
:func:`play`, which computes each frequency with the same floating-point operations in the same
order as the core, so the two agree bit for bit.
"""

from __future__ import annotations

import argparse
import json
import math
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


def frequencies(w: np.ndarray, obs: np.ndarray) -> np.ndarray:
    """Each row's frequency, Hz, for weights ``w`` (len(SCALE) + 1 entries, the bias last)."""
    return CENTER_HZ + HALF_RANGE_HZ * np.tanh((obs / SCALE) @ w[:-1] + w[-1])


def run_batch(ws: list[np.ndarray], terrains: list, y0: float = 0.03, xdot0: float = 0.0, threads=None):
    """One episode per (weights, terrain) pair, all stepped together: (steps, distance) arrays of
    shape (len(ws), len(terrains))."""
    robot = hopper.Robot.preset("calibrated")
    n = len(ws) * len(terrains)
    eps = _hopper.Episodes(n, list(AHEAD), threads=threads)
    obs = np.array([eps.reset(i, robot, terrains[i % len(terrains)], y0, xdot0) for i in range(n)])
    wi = [ws[i // len(terrains)] for i in range(n)]
    active = np.ones(n, dtype=np.bool_)
    steps = np.zeros(n, dtype=np.int64)
    distance = np.zeros(n)
    for _ in range(STEPS):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        omegas = np.zeros(n)
        for i in idx:
            omegas[i] = frequencies(wi[i], obs[i][None, :])[0]
        out = eps.step(omegas, active)
        for j, i in enumerate(idx):
            obs[i] = out["obs"][j]
            distance[i] = out["distance"][j]
            if out["failed"][j]:
                active[i] = False
            else:
                steps[i] += 1
    shape = (len(ws), len(terrains))
    return steps.reshape(shape), distance.reshape(shape)


def policy_of(w) -> dict:
    """The `policy` table of a `hopper.linear/1` document for weights ``w`` (the bias last)."""
    w = [float(v) for v in w]
    return {"ahead_m": list(AHEAD), "scale": SCALE.tolist(), "weights": w[:-1], "bias": w[-1],
            "center_hz": CENTER_HZ, "half_range_hz": HALF_RANGE_HZ}


def omega(policy: dict, obs) -> float:
    """The policy's frequency for observation ``obs``, Hz, as `hopper_core::linear` computes it:
    the scaled entries weighted and summed in order, the bias added last, then squashed."""
    z = 0.0
    for o, s, w in zip(obs, policy["scale"], policy["weights"]):
        z += w * (float(o) / s)
    return policy["center_hz"] + policy["half_range_hz"] * math.tanh(z + policy["bias"])


def play(policy: dict, terrain, y0: float = 0.03, xdot0: float = 0.0, steps: int = STEPS,
         robot=None) -> tuple[int, float, str]:
    """One episode of ``policy`` (a `policy_of` table): (leg steps completed, distance m, how it
    ended: `completed` or the failure)."""
    robot = robot or hopper.Robot.preset("calibrated")
    eps = _hopper.Episodes(1, list(policy["ahead_m"]), threads=1)
    obs = eps.reset(0, robot, terrain, y0, xdot0)
    done, distance, outcome = 0, 0.0, "completed"
    for _ in range(steps):
        out = eps.step(np.array([omega(policy, obs)]), np.ones(1, dtype=np.bool_))
        obs, distance = out["obs"][0], float(out["distance"][0])
        if out["failed"][0]:
            outcome = out["failure"][0]
            break
        done += 1
    return done, distance, outcome


def document(w, terrain, training: dict, y0: float = 0.03, xdot0: float = 0.0) -> dict:
    """The `hopper.linear/1` document of weights ``w``: the policy, its training record
    (``optimiser``, ``episodes``, ``settings``) and its replay on ``terrain`` from (y0, ẋ0)."""
    robot = hopper.Robot.preset("calibrated")
    policy = policy_of(w)
    steps, distance, outcome = play(policy, terrain, y0, xdot0, robot=robot)
    return {"schema": _hopper.LINEAR_SCHEMA, "version": hopper.__version__, "robot": json.loads(robot.to_json()),
            "terrain": json.loads(terrain.to_json()), "start": {"y0": y0, "xdot0": xdot0}, "max_steps": STEPS,
            "policy": policy, "training": training,
            "replay": {"distance": distance, "steps": steps, "outcome": outcome}}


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
    a = ap.parse_args(argv)
    if len(a.train_seeds) < a.batch:
        ap.error(f"--batch = {a.batch}: more than the {len(a.train_seeds)} terrains of --train-seeds")
    check_out(a.out)
    from cmaes import CMA

    train = [hopper.Terrain.random(seed=s, kind="mixed", max_height=a.max_height * (s % 5 + 1) / 5)
             for s in a.train_seeds]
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
    settings = {k: str(v) if isinstance(v, Path) else v for k, v in vars(a).items()}
    settings["train_seeds"] = f"{a.train_seeds.start}:{a.train_seeds.stop - 1}"
    training = {"optimiser": "CMA-ES (cmaes package)", "episodes": int(episodes), "settings": settings}
    doc = document(opt.mean, train[0], training)
    tmp = a.out.with_name(a.out.name + ".tmp")
    tmp.write_text(json.dumps(doc) + "\n")
    tmp.replace(a.out)
    print(f"wrote {a.out}: {episodes} training episodes in {time.time() - t0:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(args.run(main))
