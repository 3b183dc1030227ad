#!/usr/bin/env python3
"""Leg steps per second of hopper's Gymnasium environments, and gymnasium's MuJoCo Hopper-v5 in
the same process for comparison.

    python benches/gym_steps.py [--steps 2000] [--envs 8]

Measures, each over the same fixed stream of random actions (seeded):
- ``Hop-v0`` (one HopEnv, one thread): leg steps (motor cycles) per second of wall time;
- ``HopVectorEnv`` with ``--envs`` environments at 1 and 2 threads: leg steps per second over all
  environments, and the 2-thread speed-up;
- MuJoCo ``Hopper-v5`` ``env.step`` (if ``mujoco`` is installed): steps per second.
Both are also given per simulated second (wall time ÷ simulated time) and in CPU time per step
(all threads), which a loaded machine disturbs less than wall time. Episodes reset when they
end; every environment starts on random terrains (``terrain="random"``, the generator's defaults).
Needs ``pip install "./crates/hopper-py[gym]"`` (and ``mujoco`` for the comparison).
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import gymnasium
import hopper.gym
import numpy as np


def bench_hop(steps: int) -> tuple[float, float, float]:
    """(leg steps per s, simulated s per wall s, CPU s per leg step) of one HopEnv."""
    env = gymnasium.make("hopper/Hop-v0", terrain="random").unwrapped
    env.reset(seed=0)
    actions = np.random.default_rng(0).integers(0, 10, size=steps)
    sim_t = 0.0
    t0, c0 = time.perf_counter(), time.process_time()
    for a in actions:
        _, _, term, trunc, info = env.step(int(a))
        sim_t += info["t_end"] - info["t_start"]
        if term or trunc:
            env.reset()
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return steps / wall, sim_t / wall, cpu / steps


def bench_vector(steps: int, envs: int, threads: int) -> tuple[float, float, float]:
    """(leg steps per s over all envs, simulated s per wall s, CPU s per leg step) of a
    HopVectorEnv."""
    env = hopper.gym.HopVectorEnv(envs, threads=threads, terrain="random")
    env.reset(seed=0)
    rounds = max(1, steps // envs)
    actions = np.random.default_rng(0).integers(0, 10, size=(rounds, envs))
    done, sim_t = 0, 0.0
    t0, c0 = time.perf_counter(), time.process_time()
    for a in actions:
        _, _, _, _, info = env.step(a)
        mask = info.get("_t_end", np.zeros(envs, dtype=bool))
        done += int(mask.sum())  # steps that ran a cycle (not an autoreset)
        sim_t += float(np.sum((info["t_end"] - info["t_start"])[mask])) if mask.any() else 0.0
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return done / wall, sim_t / wall, cpu / done


def bench_mujoco(steps: int) -> tuple[float, float, float] | None:
    """(steps per s, simulated s per wall s, CPU s per step) of MuJoCo Hopper-v5, or None
    without mujoco."""
    try:
        env = gymnasium.make("Hopper-v5")
    except (gymnasium.error.Error, ImportError, OSError) as e:  # not installed, or fails to load
        print(f"MuJoCo Hopper-v5 unavailable: {e}")
        return None
    env.reset(seed=0)
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(steps)]
    dt = env.unwrapped.dt
    t0, c0 = time.perf_counter(), time.process_time()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return steps / wall, steps * dt / wall, cpu / steps


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=2000, help="leg steps (env steps) per measurement")
    p.add_argument("--envs", type=int, default=8, help="environments of the vector env")
    a = p.parse_args()
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    rate, sim, cpu = bench_hop(a.steps)
    print(f"Hop-v0 (1 thread):            {rate:8.0f} leg steps/s, {1e3 / sim:6.2f} ms per simulated s, "
          f"{1e3 * cpu:.3f} CPU ms a step")
    one, sim1, cpu1 = bench_vector(a.steps, a.envs, 1)
    print(f"HopVectorEnv x{a.envs} (1 thread):  {one:8.0f} leg steps/s, {1e3 / sim1:6.2f} ms per simulated s, "
          f"{1e3 * cpu1:.3f} CPU ms a step")
    two, sim2, cpu2 = bench_vector(a.steps, a.envs, 2)
    print(f"HopVectorEnv x{a.envs} (2 threads): {two:8.0f} leg steps/s, {1e3 / sim2:6.2f} ms per simulated s, "
          f"{1e3 * cpu2:.3f} CPU ms a step")
    print(f"  2 threads / 1 thread: {two / one:.2f}x")
    mj = bench_mujoco(a.steps * 5)
    if mj is not None:
        mrate, msim, mcpu = mj
        print(f"MuJoCo Hopper-v5 env.step:    {mrate:8.0f} steps/s,     {1e3 / msim:6.2f} ms per simulated s, "
          f"{1e3 * mcpu:.3f} CPU ms a step")
        print(f"  per simulated second, Hopper-v5 / Hop-v0: {sim / msim:.1f}x")


if __name__ == "__main__":
    main()
