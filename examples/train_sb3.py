#!/usr/bin/env python3
"""Stable-Baselines3 on hopper: DQN on the discrete env, PPO on the continuous one, trained on
random terrains and evaluated on held-out ones.

    pip install "./crates/hopper-py[gym]" stable-baselines3
    python examples/train_sb3.py --algo dqn --timesteps 20000 --out dqn.json

Training terrains are the generator's seeds ``--train-seeds`` (default 0:100, as in
docs/generalization.md), one drawn per episode by the env's RNG; the held-out set is
``--test-seeds`` (default 1000:1020). Every ``--eval-every`` timesteps the deterministic policy
runs one episode on each held-out terrain; the learning curve (mean distance in m, mean leg steps
survived of 50) is printed and written to ``--out`` with the baselines: each fixed frequency of
the paper's set on the same terrains, the best of them reported. SB3's ``check_env`` runs first.
Not part of the test suite (torch is large).
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import gymnasium
import hopper
import hopper.gym
import numpy as np
from stable_baselines3 import DQN, PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_checker import check_env


def seed_range(text: str) -> list[int]:
    a, b = (int(v) for v in text.split(":"))
    return list(range(a, b))


class TrainTerrains(gymnasium.Wrapper):
    """Each episode on one of ``terrains``, picked by the env's own RNG."""

    def __init__(self, env: gymnasium.Env, terrains: list[hopper.Terrain]) -> None:
        super().__init__(env)
        self.terrains = terrains

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if seed is not None:
            self.env.reset(seed=seed)  # seeds the RNG that picks the terrain
        k = int(self.env.unwrapped.np_random.integers(len(self.terrains)))
        return self.env.reset(options={**(options or {}), "terrain": self.terrains[k]})


def evaluate(act: Any, terrains: list[hopper.Terrain], continuous: bool) -> dict[str, float]:
    """Mean distance (m) and mean leg steps survived of one episode per terrain."""
    env = hopper.gym.HopEnv(continuous=continuous)
    dist, steps = [], []
    for t in terrains:
        obs, _ = env.reset(options={"terrain": t})
        n, info = 0, {}
        while True:
            obs, _, term, trunc, info = env.step(act(obs))
            n += 0 if term else 1
            if term or trunc:
                break
        dist.append(info["distance"])
        steps.append(n)
    return {
        "distance_mean": float(np.mean(dist)),
        "steps_mean": float(np.mean(steps)),
        "steps_median": float(np.median(steps)),
    }


class Curve(BaseCallback):
    """Evaluates on the held-out terrains every ``every`` timesteps."""

    def __init__(self, every: int, terrains: list[hopper.Terrain], continuous: bool, save: Any) -> None:
        super().__init__()
        self.every, self.terrains, self.continuous, self.save = every, terrains, continuous, save
        self.points: list[dict[str, float]] = []
        self.next = 0

    def _on_step(self) -> bool:
        if self.num_timesteps >= self.next:
            self.next += self.every

            def act(o):
                return self.model.predict(o, deterministic=True)[0]

            r = {"timesteps": self.num_timesteps, **evaluate(act, self.terrains, self.continuous)}
            self.points.append(r)
            print(f"  {r['timesteps']:7d} steps: held-out mean {r['distance_mean']:6.3f} m, "
                  f"{r['steps_mean']:5.1f} leg steps (median {r['steps_median']:.0f})", flush=True)
            self.save(None)  # the curve so far survives an interrupted run
        return True


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--algo", choices=["dqn", "ppo"], default="dqn")
    p.add_argument("--timesteps", type=int, default=20_000)
    p.add_argument("--eval-every", type=int, default=2_000)
    p.add_argument("--train-seeds", default="0:100")
    p.add_argument("--test-seeds", default="1000:1020")
    p.add_argument("--kind", default="mixed", help="generator kind of every terrain")
    p.add_argument("--max-height", type=float, default=0.03, help="generator max_height, m")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=None, help="write the curve and the baselines here (JSON)")
    a = p.parse_args()

    def make(s):
        return hopper.Terrain.random(seed=s, kind=a.kind, max_height=a.max_height)

    train = [make(s) for s in seed_range(a.train_seeds)]
    test = [make(s) for s in seed_range(a.test_seeds)]
    continuous = a.algo == "ppo"
    env = TrainTerrains(hopper.gym.HopEnv(continuous=continuous), train)
    check_env(env, warn=True)
    env.reset(seed=a.seed)

    fixed = {}
    for i, w in enumerate(hopper.gym.PAPER_ACTIONS_HZ):
        act = (lambda o, w=w: np.array([w - 2.5], dtype=np.float32)) if continuous else (lambda o, i=i: i)
        fixed[w] = evaluate(act, test, continuous)
    best_w = max(fixed, key=lambda w: fixed[w]["steps_mean"] + 1e-3 * fixed[w]["distance_mean"])
    print(f"best fixed frequency on the held-out set: {best_w} Hz: {fixed[best_w]}")

    if a.algo == "dqn":
        model = DQN("MlpPolicy", env, learning_starts=1_000, buffer_size=50_000, exploration_fraction=0.3,
                    target_update_interval=500, seed=a.seed, verbose=0)
    else:
        model = PPO("MlpPolicy", env, n_steps=512, batch_size=128, seed=a.seed, verbose=0)
    t0 = time.perf_counter()

    def save(final: dict[str, float] | None) -> None:
        if a.out:
            doc = {"algo": a.algo, "timesteps": a.timesteps, "wall_s": time.perf_counter() - t0, "args": vars(a),
                   "curve": curve.points, "final": final, "fixed": {str(w): v for w, v in fixed.items()},
                   "best_fixed_hz": best_w}
            with open(a.out, "w") as f:
                json.dump(doc, f, indent=1)

    curve = Curve(a.eval_every, test, continuous, save)
    model.learn(total_timesteps=a.timesteps, callback=curve)
    final = evaluate(lambda o: model.predict(o, deterministic=True)[0], test, continuous)
    print(f"{a.algo} after {a.timesteps} leg steps ({time.perf_counter() - t0:.0f} s): held-out {final}")
    save(final)


if __name__ == "__main__":
    main()
