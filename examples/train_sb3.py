#!/usr/bin/env python3
"""Stable-Baselines3 PPO and DQN on the generalisation benchmark's terrains, RL-Zoo style.

Trained on the benchmark's training terrains and scored on its test set.

    pip install "./crates/hopper-py[gym]" stable-baselines3 matplotlib
    python examples/train_sb3.py --algo ppo --seed 0 --timesteps 250000 --out ppo-0.json
    python examples/train_sb3.py --report ppo-*.json dqn-*.json --figure sb3.png

Training: ``hopper.benchmark_protocol()``'s training terrains (seeds ``--train-seeds``, default
0:99, both ends included, the benchmark's height rule), one drawn per episode by the run's seed,
from the benchmark's start (y0 = 0.03 m at rest), 50 leg steps at most. The environments are
``--n-envs`` slots of ``hopper.gym.HopVectorEnv`` (one Rust call a step) behind SB3's ``VecEnv``
interface, with ``VecNormalize`` (observations and rewards, as RL-Zoo's ``normalize: true``).
The hyper-parameters are ``HYPER`` below, printed and written to ``--out``.

Every ``--eval-every`` leg steps (and at the end) the deterministic policy, with the observation
statistics frozen, plays the benchmark's test set: each test terrain (``--test-seeds``, default
1000:1099) from the same start and each of the 12 perturbed starts on flat ground, all in one
vector of episodes. The curve (median / mean leg steps and mean distance on the terrains up to
3 cm, per height bin and from the perturbed starts, with the wall time) is printed and written
to ``--out`` after every point, so an interrupted run keeps its curve. ``--report`` prints the
markdown tables of several such files; ``--figure`` draws their curves. ``--save DIR`` keeps the
model (``DIR/model.zip``), its ``VecNormalize`` statistics (``DIR/vecnormalize.pkl``) and the
run's settings (``DIR/run.json``) at every evaluation and at the end, for ``python -m
hopper.sb3_export DIR/model.zip DIR/vecnormalize.pkl --run DIR/run.json --out policy.json``.
``--blind`` drops the ``ground_ahead_*`` inputs (training and test); ``--history K`` adds the
last K cycles' start states and frequencies (``hopper.gym``'s ``history``); ``--robot-distribution
DIST.toml`` trains each episode on a robot drawn from it (domain randomisation; the test set
stays on the nominal robot). Points and checkpoints are taken at rollout boundaries (after the
update of the rollout before), so a checkpoint is the policy its point scored.

``--resume DIR`` continues a ``--save DIR`` run for ``--timesteps`` more leg steps: the model
and its ``VecNormalize`` statistics (which keep updating), the cycle count going on from the
saved one, the terrain and robot draws and SB3's sampling re-seeded from (``--seed``, cycles
trained) so the run does not replay its first leg's draws. It must be the same algorithm,
observation (``--blind`` or not) and action space as the saved run (``--robot-distribution``
may differ: fine-tuning a nominal policy on randomised robots); a damaged or mismatched
directory is refused naming the file and field. A PPO run may be resumed with an observation
that adds entries at the end of its own: more past cycles (``--history K``), or more look-ahead
points beyond its farthest (``--ahead``, where it had some and no history). The network's first
layers get a zero column for each new input (so it plays as before until training moves them),
the new entries' ``VecNormalize`` statistics start as those of the entries they repeat (the
farthest ground point, the state entries, the action set's frequencies), and the optimiser
starts afresh. The new ``run.json`` records the total cycles
and, under ``resumed_from``, each directory it continued (its cycles, robot distribution and
wall time). ::

    python examples/train_sb3.py --blind --resume runs/blind --timesteps 200000 --save runs/blind-2

``--keep-checkpoints`` (with ``--save``) also keeps each evaluation's checkpoint in
``DIR/at-CYCLES/``; ``--score DIR ...`` plays saved checkpoints on ``--test-seeds``, so a
checkpoint can be chosen on a validation range (``--test-seeds 2000:2099``, disjoint from the
benchmark's test set) and only then scored on the benchmark::

    python examples/train_sb3.py --blind --resume runs/blind --timesteps 200000 --save runs/blind-2 \
        --keep-checkpoints --test-seeds 2000:2099 --out blind-2-validation.json
    python examples/train_sb3.py --blind --score runs/blind-2/at-* --test-seeds 2000:2099

``--hyper KEY=VALUE`` (repeatable) replaces one of ``HYPER``'s numbers for this run: a fresh run
trains with it, and a resumed one continues with it (a fine-tuning leg at a lower learning rate or
entropy bonus, say); the saved ``hyper`` and ``--out``'s record what the run used. The key must
be one of the algorithm's (not ``n_envs``: ``--n-envs``), the value a number of the same kind
and sign as the default. ::

    python examples/train_sb3.py --resume runs/nominal --timesteps 150000 --save runs/nominal-slow \
        --hyper learning_rate=1e-4 --hyper ent_coef=0.001 --keep-checkpoints --test-seeds 2000:2099

The end-to-end training is tested at toy size where SB3 is installed
(tests/python/test_train_sb3.py).
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import time
import zipfile
from collections.abc import Callable, Sequence
from typing import Any

import hopper
import hopper.gym
import numpy as np

HYPER: dict[str, dict[str, Any]] = {
    # RL-Zoo's settings where it has not tuned an env (``normalize: true`` and SB3's PPO defaults,
    # its mujoco-defaults; 8 envs as its MiniGrid and Minitaur entries), the rollout cut to 256
    # steps an env (2,048 an update, about 40 episodes of this env), with its LunarLander entry's
    # entropy bonus for the discrete action. γ 0.99 is a horizon of about 100 steps, past the 50
    # of an episode.
    "ppo": {"n_envs": 8, "n_steps": 256, "batch_size": 64, "n_epochs": 10, "gamma": 0.99,
            "gae_lambda": 0.95, "learning_rate": 3e-4, "clip_range": 0.2, "ent_coef": 0.01},
    # RL-Zoo's tuned DQN for LunarLander (and Acrobot): a 256 × 256 Q network, 50,000
    # transitions, one gradient step per transition in batches of 128, target net every 250
    # steps, ε from 1 to 0.1 over the first 12%; 4 envs (RL-Zoo: 1), learning from 1,000 on (0).
    "dqn": {"n_envs": 4, "learning_rate": 6.3e-4, "batch_size": 128, "buffer_size": 50_000,
            "learning_starts": 1_000, "gamma": 0.99, "target_update_interval": 250, "train_freq": 4,
            "gradient_steps": -1, "exploration_fraction": 0.12, "exploration_final_eps": 0.1,
            "policy_kwargs": {"net_arch": [256, 256]}},
}
"""Each algorithm's settings: ``n_envs`` for the vector env, the rest passed to SB3 as they are."""


def seed_range(text: str) -> tuple[int, int]:
    """``"A:B"`` (both ends included) as ``(A, B)``; argparse's error otherwise."""
    try:
        a, b = (int(v) for v in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected FIRST:LAST, e.g. 0:99") from None
    if a > b or a < 0:
        raise argparse.ArgumentTypeError(f"{text!r}: expected 0 <= FIRST <= LAST")
    return a, b


def omegas_of(actions: np.ndarray, continuous: bool) -> np.ndarray:
    """The hip frequencies (Hz) of a batch of actions, as ``hopper.gym`` maps them."""
    if continuous:
        return 2.5 + np.asarray(actions, dtype=np.float64).reshape(-1)
    return np.asarray(hopper.gym.PAPER_ACTIONS_HZ)[np.asarray(actions, dtype=np.int64).reshape(-1)]


class Evaluator:
    """The benchmark's test episodes (every test terrain from its start, then the perturbed starts
    on flat ground), stepped together through ``hopper._hopper.Episodes`` (the vector env's
    stepper) on the nominal robot, at most ``max_cycles`` cycles each, the observation reading
    the ground at ``ahead`` (m). Leg steps are the cycles completed without a
    failure; distance is the episode's final ``distance`` (m)."""

    def __init__(self, protocol: dict[str, Any], continuous: bool, ahead: Sequence[float], history: int = 0) -> None:
        self.protocol, self.continuous = protocol, continuous
        start = protocol["start"]
        flat = hopper.Terrain.flat()
        self.episodes = [(t, start["y0"], start["xdot0"]) for t in protocol["test_terrains"]]
        self.episodes += [(flat, y0, x0) for y0, x0 in protocol["starts"]]
        self.n_terrains = len(protocol["test_terrains"])
        self.stepper = hopper._hopper.Episodes(len(self.episodes), list(ahead), threads=1, history=history)

    def play(self, act: Callable[[np.ndarray], np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Leg steps and distance (m) of every episode under ``act`` (a batch of observations to
        a batch of actions)."""
        n = len(self.episodes)
        robot = hopper.Robot()
        obs = np.stack([self.stepper.reset(i, robot, t, y0, x0) for i, (t, y0, x0) in enumerate(self.episodes)])
        alive = np.ones(n, dtype=np.bool_)
        steps = np.zeros(n, dtype=np.int64)
        dist = np.zeros(n)
        for _ in range(self.protocol["max_cycles"]):
            idx = np.flatnonzero(alive)
            omegas = np.zeros(n)
            omegas[idx] = omegas_of(act(obs[idx]), self.continuous)
            out = self.stepper.step(omegas, alive)
            failed = np.asarray(out["failed"], dtype=np.bool_)
            obs[idx] = out["obs"]
            dist[idx] = out["distance"]
            steps[idx] += ~failed
            alive[idx[failed]] = False
            if not alive.any():
                break
        return steps, dist

    def score(self, act: Callable[[np.ndarray], np.ndarray]) -> dict[str, Any]:
        """``play``'s episodes summarised as the benchmark reports them: per height bin (``"0–3"``
        pools the terrains up to 3 cm) and over the perturbed starts."""
        steps, dist = self.play(act)
        k = self.n_terrains

        def stats(idx: Sequence[int]) -> dict[str, Any]:
            s, d = steps[list(idx)], dist[list(idx)]
            return {"n": len(idx), "median_steps": float(np.median(s)) if len(idx) else None,
                    "mean_steps": float(np.mean(s)) if len(idx) else None,
                    "mean_distance": float(np.mean(d)) if len(idx) else None}

        largest = [r["largest_obstacle_m"] for r in self.protocol["test_records"]]
        bins = {cm: stats([i for i in range(k) if lo <= largest[i] < hi])
                for cm, lo, hi in self.protocol["height_bins"]}
        return {"terrains_0_3cm": bins["0–3"], "bins": bins, "perturbed_starts": stats(range(k, len(steps))),
                "terrain_steps": steps[:k].tolist(), "start_steps": steps[k:].tolist()}


def make_vec_env(protocol: dict[str, Any], n_envs: int, seed: int, continuous: bool, ahead: Sequence[float],
                 robot_distribution: str | None, history: int = 0) -> Any:
    """``n_envs`` slots of ``HopVectorEnv`` as an SB3 ``VecEnv``: each episode on a training
    terrain drawn by a generator seeded with ``seed``, reset as soon as it ends (SB3's
    convention: ``terminal_observation`` and ``TimeLimit.truncated`` in the info). The
    observation reads the ground at ``ahead`` (m; empty: blind) and ``history`` past cycles;
    with ``robot_distribution`` (a ``hopper.RobotDistribution`` TOML) each episode plays on a
    robot drawn from it, slot ``i``'s draws seeded by ``seed + i``. A resumed run passes
    ``stream_seed(seed, cycles)`` so it does not replay the terrains and robots of the run it
    continues."""
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv

    class BenchmarkVecEnv(VecEnv):
        def __init__(self) -> None:
            self.vec = hopper.gym.HopVectorEnv(n_envs, threads=1, continuous=continuous, ahead=list(ahead),
                                               y0=protocol["start"]["y0"], xdot0=protocol["start"]["xdot0"],
                                               max_steps=protocol["max_cycles"], robot_distribution=robot_distribution,
                                               history=history)
            # Seeds each slot's own generator (the robots it draws); terrains come from ``rng``.
            self.vec.reset(seed=seed)
            super().__init__(n_envs, self.vec.single_observation_space, self.vec.single_action_space)
            self.terrains = protocol["train_terrains"]
            self.rng = np.random.default_rng(seed)
            self.actions: np.ndarray | None = None
            self.picks = np.zeros(len(self.terrains), dtype=np.int64)

        def _reset_slot(self, i: int) -> np.ndarray:
            mask = np.zeros(n_envs, dtype=np.bool_)
            mask[i] = True
            k = int(self.rng.integers(len(self.terrains)))
            self.picks[k] += 1
            obs, _ = self.vec.reset(options={"reset_mask": mask, "terrain": self.terrains[k]})
            return obs[i]

        def reset(self) -> np.ndarray:
            obs = np.stack([self._reset_slot(i) for i in range(n_envs)])
            self._reset_seeds()
            self._reset_options()
            return obs

        def step_async(self, actions: np.ndarray) -> None:
            self.actions = actions

        def step_wait(self) -> Any:
            obs, rewards, terminated, truncated, _ = self.vec.step(self.actions)
            dones = terminated | truncated
            infos: list[dict[str, Any]] = [{} for _ in range(n_envs)]
            for i in np.flatnonzero(dones):
                infos[i]["terminal_observation"] = obs[i].copy()
                infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
                obs[i] = self._reset_slot(int(i))
            return obs, rewards.astype(np.float32), dones, infos

        def close(self) -> None:
            pass

        def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
            return [getattr(self.vec, attr_name)] * len(self._get_indices(indices))

        def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
            setattr(self.vec, attr_name, value)

        def env_method(self, method_name: str, *args: Any, indices: Any = None, **kwargs: Any) -> list[Any]:
            raise AttributeError(f"{method_name}: the hopper vector env has no per-env methods")

        def env_is_wrapped(self, wrapper_class: Any, indices: Any = None) -> list[bool]:
            return [False] * len(self._get_indices(indices))

    return BenchmarkVecEnv()


def stream_seed(seed: int, cycles: int) -> int:
    """The seed of a run's random streams (terrain draws, robot draws, SB3's sampling) after
    ``cycles`` already trained: ``seed`` itself for a fresh run, otherwise a 32-bit seed derived
    from both by NumPy's ``SeedSequence``, so each resumed leg draws its own streams."""
    if cycles == 0:
        return seed
    return int(np.random.SeedSequence([seed, cycles]).generate_state(1)[0])


def observed_ahead(a: argparse.Namespace) -> list[float]:
    """Where the observation reads the ground, m: ``--ahead``'s points, else the env's default
    ones, none with ``--blind``."""
    if a.blind:
        return []
    return list(a.ahead) if a.ahead else list(hopper.gym.DEFAULT_AHEAD_M)


def appended(old_ahead: Sequence[float], old_history: int, ahead: Sequence[float], history: int) -> bool:
    """Whether the observation of (``ahead``, ``history``) is that of (``old_ahead``,
    ``old_history``) with entries added at its end only: more look-ahead points after the old
    ones (where the old one had some and no history), more past cycles, or both."""
    old, new = [float(x) for x in old_ahead], [float(x) for x in ahead]
    if new[:len(old)] != old or history < old_history:
        return False
    return len(new) == len(old) or (bool(old) and old_history == 0)


def ahead_points(text: str) -> list[float]:
    """``--ahead``'s comma-separated distances, m (the env checks their range)."""
    try:
        return [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected comma-separated numbers (m)") from None


class ResumeError(ValueError):
    """A ``--resume`` directory this run cannot continue (missing, damaged or mismatched)."""


RESUME_FILES = ("model.zip", "vecnormalize.pkl", "run.json")
"""What ``--save DIR`` writes and ``--resume DIR`` reads."""


# The settings that are fractions.
_AT_MOST_ONE = ("gamma", "gae_lambda", "exploration_fraction", "exploration_final_eps")
# The settings that may be zero (every other one must be positive).
_MAY_BE_ZERO = ("ent_coef", "learning_starts", "exploration_final_eps")


def hyper_override(algo: str, text: str) -> tuple[str, int | float]:
    """One ``--hyper KEY=VALUE``: a scalar key of ``HYPER[algo]`` (not ``n_envs``) and a finite
    value of its default's kind (an int where the default is one), positive (zero where
    ``_MAY_BE_ZERO`` allows it; DQN's ``gradient_steps`` may be −1) and at most 1 for a fraction.
    ValueError naming the key and the value."""
    key, sep, value = text.partition("=")
    key = key.strip()
    scalars = {k: v for k, v in HYPER[algo].items() if k != "n_envs" and isinstance(v, (int, float))}
    if not sep or key not in scalars:
        raise ValueError(f"--hyper {text!r}: expected KEY=VALUE with KEY one of {', '.join(sorted(scalars))}")
    default = scalars[key]
    try:
        v: int | float = int(value) if isinstance(default, int) else float(value)
    except ValueError:
        kind = "an integer" if isinstance(default, int) else "a number"
        raise ValueError(f"--hyper {key}={value!r}: expected {kind}, like the default {default!r}") from None
    if key == "gradient_steps" and v == -1:
        return key, v  # SB3's "as many gradient steps as env steps", DQN's default
    floor = ">= 0" if key in _MAY_BE_ZERO else "> 0"
    if not np.isfinite(v) or v < 0 or (v == 0 and key not in _MAY_BE_ZERO):
        raise ValueError(f"--hyper {key}={value}: must be finite and {floor}")
    if key in _AT_MOST_ONE and v > 1:
        raise ValueError(f"--hyper {key}={value}: must be at most 1")
    return key, v


def read_resume(directory: str, algo: str, ahead: Sequence[float], continuous: bool, history: int = 0,
                widen: bool = False) -> dict[str, Any]:
    """The ``run.json`` of a ``--save`` directory that this run may continue; ``ResumeError``
    naming the file, and the field where there is one, if a file is missing, damaged, or the run
    was trained for another algorithm, observation (look-ahead vs blind, its history) or action
    space. With ``widen`` a PPO run may be continued with an observation that adds entries at the
    end of its own (``appended``: look-ahead points beyond its farthest, past cycles)."""
    for name in RESUME_FILES:
        path = os.path.join(directory, name)
        if not os.path.isfile(path):
            raise ResumeError(f"--resume {directory}: no {name} (a --save directory holds {', '.join(RESUME_FILES)})")
    path = os.path.join(directory, "run.json")
    try:
        run = json.loads(open(path, encoding="utf-8").read())
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ResumeError(f"{path}: not a JSON document ({e})") from None
    if not isinstance(run, dict):
        raise ResumeError(f"{path}: expected an object, got {type(run).__name__}")
    for key, kind in (("algo", str), ("seed", int), ("timesteps", int), ("ahead_m", list)):
        if not isinstance(run.get(key), kind) or isinstance(run.get(key), bool):
            raise ResumeError(f"{path}: {key} = {run.get(key)!r}: expected {kind.__name__}")
    if run["timesteps"] < 1:
        raise ResumeError(f"{path}: timesteps = {run['timesteps']}: expected >= 1 cycles trained")
    if run["algo"] != algo:
        raise ResumeError(f"{path}: algo = {run['algo']!r}, but this run trains {algo!r} (--algo)")
    was = run.get("history", 0)
    if isinstance(was, bool) or not isinstance(was, int) or not 0 <= was <= 8:
        raise ResumeError(f"{path}: history = {was!r}: expected an int in 0..=8")
    grows = widen and algo == "ppo" and appended(run["ahead_m"], was, ahead, history)
    if [float(x) for x in run["ahead_m"]] != [float(x) for x in ahead] and not grows:
        was = "blind" if not run["ahead_m"] else f"the ground at {run['ahead_m']} m"
        now = "blind (--blind)" if not ahead else f"the ground at {list(ahead)} m"
        raise ResumeError(f"{path}: ahead_m = {run['ahead_m']}: it observed {was}, this run observes {now}")
    if bool(run.get("continuous", False)) != continuous:
        raise ResumeError(f"{path}: continuous = {run.get('continuous', False)}, but this run has "
                         f"continuous = {continuous} (--continuous)")
    if was != history and not grows:
        how = " (a PPO run may gain past cycles)" if widen else ""
        raise ResumeError(f"{path}: history = {was}: it observed {was} past cycles, this run {history} "
                         f"(--history){how}")
    return run


def widened(old: Any, new: Any, n_old: int) -> dict[str, Any]:
    """``new``'s policy state dict holding ``old``'s weights: each parameter of the same shape
    copied, each that reads the observation (its last dimension ``n_old`` there, more here) copied
    with zero columns for the added inputs, so the network computes what ``old``'s did."""
    import torch

    mine, theirs = new.policy.state_dict(), old.policy.state_dict()
    out = {}
    for key, value in mine.items():
        was = theirs[key]
        if was.shape == value.shape:
            out[key] = was.clone()
        elif was.dim() == 2 and was.shape[0] == value.shape[0] and was.shape[1] == n_old:
            pad = torch.zeros(value.shape[0], value.shape[1] - n_old, dtype=was.dtype)
            out[key] = torch.cat([was, pad], dim=1)
        else:
            raise ResumeError(f"{key}: shape {tuple(was.shape)} in the saved model, {tuple(value.shape)} here")
    return out


def widened_normalisation(old: Any, new: Any, n_old: int, added_ahead: int, added_history: int) -> None:
    """``new`` (a fresh ``VecNormalize``) takes ``old``'s statistics over its ``n_old`` entries;
    each added look-ahead point starts as the farthest one ``old`` read, each added history
    entry as the state entry it repeats (its seven state entries) or as the action set's
    frequencies (its ``omega_hz``), with ``old``'s count, so every scale is right from the first
    step."""
    m, v = np.asarray(old.obs_rms.mean), np.asarray(old.obs_rms.var)
    if len(m) != n_old:
        raise ValueError(f"obs_rms.mean has {len(m)} entries, the saved run's observation {n_old}")
    hz = np.asarray(hopper.gym.PAPER_ACTIONS_HZ)
    mean = [m, np.full(added_ahead, m[-1])] + [np.r_[m[:7], hz.mean()]] * added_history
    var = [v, np.full(added_ahead, v[-1])] + [np.r_[v[:7], hz.var()]] * added_history
    new.obs_rms.mean, new.obs_rms.var = np.concatenate(mean), np.concatenate(var)
    new.obs_rms.count = old.obs_rms.count
    new.ret_rms = old.ret_rms
    new.clip_obs, new.clip_reward, new.epsilon, new.gamma = old.clip_obs, old.clip_reward, old.epsilon, old.gamma


def train(a: argparse.Namespace, resumed: dict[str, Any] | None) -> None:
    """Trains as ``a`` says; ``resumed``: ``read_resume``'s ``run.json`` of ``--resume``."""
    import torch
    from stable_baselines3 import DQN, PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.env_checker import check_env
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    torch.set_num_threads(a.torch_threads)
    protocol = hopper.benchmark_protocol(train_seeds=a.train_seeds, test_seeds=a.test_seeds)
    continuous = a.continuous
    ahead = observed_ahead(a)
    check_env(hopper.gym.HopEnv(continuous=continuous, ahead=ahead, terrain=protocol["train_terrains"][0],
                                history=a.history), warn=True)
    hyper = dict(HYPER[a.algo])
    n_envs = hyper.pop("n_envs")
    overrides = dict(a.hyper)
    if a.n_envs is not None:
        n_envs = a.n_envs
    start = resumed["timesteps"] if resumed else 0
    seed = stream_seed(a.seed, start)
    inner = VecMonitor(make_vec_env(protocol, n_envs, seed, continuous, ahead, a.robot_distribution, a.history))
    old_ahead, old_history = (resumed["ahead_m"], resumed.get("history", 0)) if resumed else (ahead, a.history)
    widen = bool(resumed) and (len(old_ahead) != len(ahead) or old_history != a.history)
    n_old = 7 + len(old_ahead) + 8 * old_history
    if widen:
        path = os.path.join(a.resume, "vecnormalize.pkl")
        try:
            with open(path, "rb") as f:
                old_norm = pickle.load(f)  # noqa: S301 - the user's own training output
            venv = VecNormalize(inner, gamma=hyper["gamma"])
            widened_normalisation(old_norm, venv, n_old, len(ahead) - len(old_ahead), a.history - old_history)
        except (pickle.UnpicklingError, EOFError, AttributeError, ValueError, AssertionError) as e:
            raise ResumeError(f"{path}: not the VecNormalize of the run it names ({type(e).__name__}: {e})") from None
    elif resumed:
        try:
            venv = VecNormalize.load(os.path.join(a.resume, "vecnormalize.pkl"), inner)
        except (pickle.UnpicklingError, EOFError, AttributeError, ValueError, AssertionError) as e:
            raise ResumeError(f"{os.path.join(a.resume, 'vecnormalize.pkl')}: not the VecNormalize of this env "
                             f"({type(e).__name__}: {e})") from None
        shape = venv.obs_rms.mean.shape
        if shape != inner.observation_space.shape:
            raise ResumeError(f"{os.path.join(a.resume, 'vecnormalize.pkl')}: obs_rms.mean has shape {shape}, "
                             f"this run's observation {inner.observation_space.shape}")
        # The statistics keep updating, as in the run it continues.
        venv.training, venv.norm_obs, venv.norm_reward = True, True, True
    else:
        venv = VecNormalize(inner, gamma=hyper["gamma"])
    evaluator = Evaluator(protocol, continuous, ahead, a.history)
    floor_i = hopper.gym.PAPER_ACTIONS_HZ.index(a.floor_hz)
    floor_action = np.float32(a.floor_hz - 2.5) if continuous else floor_i
    floor = evaluator.score(lambda o: np.full((len(o), 1) if continuous else len(o), floor_action))
    print(f"fixed {a.floor_hz} Hz on the test set: terrains <= 3 cm {floor['terrains_0_3cm']}, "
          f"perturbed starts {floor['perturbed_starts']}", flush=True)

    cls = PPO if a.algo == "ppo" else DQN
    if resumed:
        path = os.path.join(a.resume, "model.zip")
        if isinstance(resumed.get("hyper"), dict):
            hyper = dict(resumed["hyper"])
        hyper.update(overrides)
        try:
            if widen:
                old = cls.load(path, device="cpu")
                model = cls("MlpPolicy", venv, seed=a.seed, verbose=0, device="cpu", **hyper)
                model.policy.load_state_dict(widened(old, model, n_old))
                model.num_timesteps = old.num_timesteps
            else:
                # SB3 rebuilds its schedules and rollout buffer from these on load.
                model = cls.load(path, env=venv, device="cpu", custom_objects=overrides)
        except (zipfile.BadZipFile, KeyError, ValueError, RuntimeError) as e:
            raise ResumeError(f"{path}: not a {a.algo.upper()} model of this env ({type(e).__name__}: {e})") from None
        if model.num_timesteps != start:
            raise ResumeError(f"{os.path.join(a.resume, 'run.json')}: timesteps = {start}, but {path} "
                             f"has trained {model.num_timesteps}")
        model.set_random_seed(seed)
        print(f"resumed {a.resume} after {start} leg steps; {a.timesteps} more"
              + (f", its network widened to {len(ahead)} look-ahead points and {a.history} past cycles"
                 if widen else ""), flush=True)
    else:
        hyper.update(overrides)
        model = cls("MlpPolicy", venv, seed=a.seed, verbose=0, **hyper)
    print(f"{a.algo} (seed {a.seed}, {n_envs} envs, {'continuous' if continuous else 'discrete'}): {hyper}", flush=True)
    # What this run continues: the directory as given, its cycles, robot distribution and wall time,
    # after what that run itself had continued.
    history = ([*resumed.get("resumed_from", []),
                {"dir": a.resume, "timesteps": start, "robot_distribution": resumed.get("robot_distribution"),
                 "history": resumed.get("history", 0), "wall_s": resumed.get("wall_s")}] if resumed else [])
    t0 = time.perf_counter()
    eval_s = 0.0
    points: list[dict[str, Any]] = []

    def save(done: bool) -> None:
        if not a.out:
            return
        doc = {"algo": a.algo, "seed": a.seed, "continuous": continuous, "timesteps": start + a.timesteps,
               "resumed_from": history, "n_envs": n_envs, "hyper": hyper, "train_seeds": list(a.train_seeds),
               "test_seeds": list(a.test_seeds),
               "torch_threads": a.torch_threads, "ahead_m": ahead, "history": a.history,
               "robot_distribution": a.robot_distribution,
               "done": done, "wall_s": time.perf_counter() - t0,
               "eval_s": eval_s, "fixed": {"hz": a.floor_hz, **floor}, "curve": points}
        tmp = f"{a.out}.tmp"
        with open(tmp, "w") as f:
            json.dump(doc, f, indent=1)
        os.replace(tmp, a.out)

    def save_model() -> None:
        """The model (SB3's zip) and the normalisation (VecNormalize's pickle) under ``--save``,
        each written beside and renamed into place, for ``python -m hopper.sb3_export``; with
        ``--keep-checkpoints`` also into ``--save``'s ``at-CYCLES/``."""
        if not a.save:
            return
        dirs = [a.save] + ([os.path.join(a.save, f"at-{model.num_timesteps}")] if a.keep_checkpoints else [])
        for d in dirs:
            os.makedirs(d, exist_ok=True)
            model.save(os.path.join(d, "model.tmp.zip"))
            os.replace(os.path.join(d, "model.tmp.zip"), os.path.join(d, "model.zip"))
            venv.save(os.path.join(d, "vecnormalize.tmp.pkl"))
            os.replace(os.path.join(d, "vecnormalize.tmp.pkl"), os.path.join(d, "vecnormalize.pkl"))
            with open(os.path.join(d, "run.tmp.json"), "w") as f:
                json.dump({"algo": a.algo, "seed": a.seed, "continuous": continuous,
                           "timesteps": int(model.num_timesteps), "resumed_from": history, "n_envs": n_envs,
                           "hyper": hyper, "train_seeds": list(a.train_seeds), "ahead_m": ahead, "history": a.history,
                           "robot_distribution": a.robot_distribution, "wall_s": time.perf_counter() - t0}, f, indent=1)
            os.replace(os.path.join(d, "run.tmp.json"), os.path.join(d, "run.json"))

    def point(timesteps: int, episodes: int) -> None:
        nonlocal eval_s
        t = time.perf_counter()
        norm = venv.normalize_obs

        def act(o: np.ndarray) -> np.ndarray:
            return model.predict(norm(o), deterministic=True)[0]

        r = {"timesteps": timesteps, "episodes": episodes, "wall_s": t - t0, "eval_s_before": eval_s,
             **evaluator.score(act)}
        eval_s += time.perf_counter() - t
        points.append(r)
        s, p = r["terrains_0_3cm"], r["perturbed_starts"]
        print(f"  {timesteps:7d} leg steps ({r['wall_s']:6.0f} s): terrains <= 3 cm {s['median_steps']:4.1f} / "
              f"{s['mean_steps']:4.1f} leg steps, {s['mean_distance']:6.3f} m; perturbed starts "
              f"{p['median_steps']:4.1f} / {p['mean_steps']:4.1f}, {p['mean_distance']:6.3f} m", flush=True)
        save(False)
        save_model()

    class Curve(BaseCallback):
        """A point (and a checkpoint) at the first rollout boundary after every ``--eval-every``
        leg steps: there the policy has taken the update of the rollout before, so the saved
        model is the one evaluated and a resumed run starts from it."""

        def __init__(self) -> None:
            super().__init__()
            self.next = start + a.eval_every

        def _on_rollout_start(self) -> None:
            if self.num_timesteps >= self.next:
                self.next = self.num_timesteps + a.eval_every
                point(self.num_timesteps, int(venv.venv.venv.picks.sum()))

        def _on_step(self) -> bool:
            return True

    point(start, 0)
    model.learn(total_timesteps=a.timesteps, callback=Curve(), reset_num_timesteps=not resumed)
    if points[-1]["timesteps"] != model.num_timesteps:
        point(model.num_timesteps, int(venv.venv.venv.picks.sum()))
    save(True)
    save_model()
    last = points[-1]
    print(f"{a.algo} seed {a.seed} after {model.num_timesteps} leg steps: {time.perf_counter() - t0:.0f} s "
          f"({eval_s:.0f} s of it evaluating); terrains <= 3 cm {last['terrains_0_3cm']}", flush=True)


def score_saved(a: argparse.Namespace) -> None:
    """``--score DIR ...``: each saved checkpoint's deterministic policy, its normalisation
    frozen, on the test episodes of ``--test-seeds`` (a validation range when choosing among
    checkpoints: not the benchmark's 1000:1099), printed and with ``--out`` written as JSON."""
    from stable_baselines3 import DQN, PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    protocol = hopper.benchmark_protocol(train_seeds=a.train_seeds, test_seeds=a.test_seeds)
    rows = []
    for d in a.score:
        run = read_resume(d, a.algo, observed_ahead(a), a.continuous, a.history)
        env = hopper.gym.HopEnv(continuous=a.continuous, ahead=observed_ahead(a), history=a.history)
        model = (PPO if a.algo == "ppo" else DQN).load(os.path.join(d, "model.zip"), device="cpu")
        norm = VecNormalize.load(os.path.join(d, "vecnormalize.pkl"), DummyVecEnv([lambda env=env: env]))
        norm.training = False
        r = Evaluator(protocol, a.continuous, observed_ahead(a), a.history).score(
            lambda o, m=model, n=norm: m.predict(n.normalize_obs(o), deterministic=True)[0])
        rows.append({"dir": d, "timesteps": run["timesteps"], **r})
        s, p = r["terrains_0_3cm"], r["perturbed_starts"]
        print(f"{d} ({run['timesteps']} leg steps): terrains <= 3 cm {cell(s)}; perturbed starts {cell(p)}", flush=True)
    if a.out:
        tmp = f"{a.out}.tmp"
        with open(tmp, "w") as f:
            json.dump({"test_seeds": list(a.test_seeds), "train_seeds": list(a.train_seeds), "scores": rows}, f,
                      indent=1)
        os.replace(tmp, a.out)


def cell(s: dict[str, Any]) -> str:
    return f"{s['median_steps']:g} / {s['mean_steps']:.1f} | {s['mean_distance']:.2f}"


def _steps_keys(stats: dict[str, Any] | None) -> dict[str, Any] | None:
    """A generalisation document's statistics in this script's keys: ``median_cycles`` and
    ``mean_cycles`` (``hopper.generalization/5``) as ``median_steps``, ``mean_steps`` (what /4
    and older documents, and this script's own files, call them)."""
    return None if stats is None else {k.replace("_cycles", "_steps"): v for k, v in stats.items()}


def references(benchmark: str | None, students: Sequence[str]) -> list[dict[str, Any]]:
    """Rows to compare with: the controller of a ``hopper study generalization`` document and
    ``hopper.mlp`` students played on the same test set (``hopper.dagger.evaluate``)."""
    rows = []
    if benchmark:
        doc = json.loads(open(benchmark, encoding="utf-8").read())
        for m in doc["methods"]:
            if m["key"] == "model_predictive":
                pooled = next(b for b in m["bins"] if b["cm"] == "0–3")
                rows.append({"name": "model-predictive controller", "terrains_0_3cm": _steps_keys(pooled),
                             "perturbed_starts": _steps_keys(m["start_stats"])})
    for spec in students:
        name, _, path = spec.rpartition("=")
        from hopper import dagger

        r = dagger.evaluate(path, jobs=1)
        rows.append({"name": name or os.path.splitext(os.path.basename(path))[0], "terrains_0_3cm": r["terrains_0_3cm"],
                     "perturbed_starts": r["perturbed_starts"]})
    return rows


def variant(run: dict[str, Any]) -> str:
    """What a run trained: ``"randomised"`` (a robot distribution), ``"blind"`` (no look-ahead) or
    ``"nominal"`` (the look-ahead observation on the nominal robot; files written before
    ``ahead_m`` was recorded trained that)."""
    if run.get("robot_distribution"):
        return "randomised"
    return "blind" if run.get("ahead_m", None) == [] else "nominal"


def scored_on(run: dict[str, Any]) -> str:
    """``""`` for a curve on the benchmark's test set, else which seeds it was scored on."""
    seeds = run.get("test_seeds", [1000, 1099])
    return "" if list(seeds) == [1000, 1099] else f" (scored on seeds {seeds[0]}–{seeds[1]})"


def run_name(run: dict[str, Any]) -> str:
    """``"PPO blind seed 0"``, with where a resumed run's curve starts and the seeds it was scored
    on where they are not the benchmark's test set."""
    start = run["curve"][0]["timesteps"]
    tail = f", from {start:,}" if start else ""
    past = f" with {run['history']} past cycles" if run.get("history") else ""
    return f"{run['algo'].upper()} {variant(run)}{past} seed {run['seed']}{tail}{scored_on(run)}"


def groups(runs: Sequence[dict[str, Any]]) -> list[list[dict[str, Any]]]:
    """The runs by algorithm and variant, and within those by their evaluation points: runs whose
    curves have the same leg steps at each point (up to the shortest) are seeds of one group,
    averaged; a resumed run (its curve starting where another ended) or one on another grid is
    its own group."""
    out: list[list[dict[str, Any]]] = []
    for r in runs:
        xs = [p["timesteps"] for p in r["curve"]]
        for g in out:
            ys = [p["timesteps"] for p in g[0]["curve"]]
            n = min(len(xs), len(ys))
            same = (g[0]["algo"], variant(g[0]), scored_on(g[0])) == (r["algo"], variant(r), scored_on(r))
            if same and n > 1 and xs[:n] == ys[:n]:
                g.append(r)
                break
        else:
            out.append([r])
    return out


def group_name(group: list[dict[str, Any]]) -> str:
    """The group's runs as a heading: one run's name, or the seeds averaged."""
    if len(group) == 1:
        return run_name(group[0])
    r = group[0]
    seeds = ", ".join(str(g["seed"]) for g in group)
    return f"{r['algo'].upper()} {variant(r)}, mean over {len(group)} runs (seeds {seeds}){scored_on(r)}"


def report(files: Sequence[str], refs: list[dict[str, Any]], figure: str | None) -> None:
    runs = []
    for f in files:
        doc = json.loads(open(f, encoding="utf-8").read())
        if not isinstance(doc, dict) or not doc.get("curve") or "algo" not in doc:
            raise SystemExit(f"{f}: not a train_sb3.py --out file (no algo or curve)")
        runs.append(doc)
    runs.sort(key=lambda r: (r["algo"], ("nominal", "blind", "randomised").index(variant(r)), r["seed"],
                             r["curve"][0]["timesteps"]))
    # The floor of the benchmark's test set (a run scored on other seeds has its own).
    floor = next((r for r in runs if not scored_on(r)), runs[0])["fixed"]
    print("| run | leg steps trained | wall (s), of it evaluating | terrains ≤ 3 cm: median / mean leg steps "
          "| mean distance (m) | perturbed starts: median / mean | mean distance (m) "
          "| highest point on the test set: mean leg steps ≤ 3 cm (at; not a selection) |")
    print("|---|---|---|---|---|---|---|---|")
    print(f"| fixed {floor['hz']} Hz (floor) | – | – | {cell(floor['terrains_0_3cm'])} | "
          f"{cell(floor['perturbed_starts'])} | – |")
    for ref in refs:
        print(f"| {ref['name']} | – | – | {cell(ref['terrains_0_3cm'])} | {cell(ref['perturbed_starts'])} | – |")
    for r in runs:
        last = r["curve"][-1]
        best = max(r["curve"], key=lambda p: p["terrains_0_3cm"]["mean_steps"])
        tag = "" if r["done"] else " (unfinished)"
        print(f"| {run_name(r)}{tag} | {last['timesteps']:,} | {r['wall_s']:.0f}, "
              f"{r['eval_s']:.0f} | {cell(last['terrains_0_3cm'])} | {cell(last['perturbed_starts'])} | "
              f"{best['terrains_0_3cm']['mean_steps']:.1f} ({best['timesteps']:,}) |")
    for group in groups(runs):
        n = min(len(r["curve"]) for r in group)
        print(f"\n{group_name(group)}, at each evaluation:\n")
        print("| leg steps trained | wall (s) | terrains ≤ 3 cm: median / mean leg steps | mean distance (m) "
              "| perturbed starts: median / mean | mean distance (m) |")
        print("|---|---|---|---|---|---|")
        for j in range(n):
            ps = [r["curve"][j] for r in group]

            def avg(key: str, stat: str, ps: list[dict[str, Any]] = ps) -> float:
                return float(np.mean([p[key][stat] for p in ps]))

            print(f"| {ps[0]['timesteps']:,} | {np.mean([p['wall_s'] for p in ps]):.0f} | "
                  f"{avg('terrains_0_3cm', 'median_steps'):.1f} / {avg('terrains_0_3cm', 'mean_steps'):.1f} | "
                  f"{avg('terrains_0_3cm', 'mean_distance'):.2f} | {avg('perturbed_starts', 'median_steps'):.1f} / "
                  f"{avg('perturbed_starts', 'mean_steps'):.1f} | {avg('perturbed_starts', 'mean_distance'):.2f} |")
        if n < 3:
            continue
        targets = [(f"fixed {floor['hz']} Hz", floor), *((ref["name"], ref) for ref in refs)]
        for stat, unit in (("mean_steps", "mean leg steps"), ("mean_distance", "m mean distance")):
            print()
            for name, row in targets:
                print(f"- to {name}'s {row['terrains_0_3cm'][stat]:.2f} {unit} on the terrains ≤ 3 cm: "
                      + reach(group, n, "terrains_0_3cm", stat, row["terrains_0_3cm"][stat]))
    if figure:
        draw(runs, refs, figure)


def reach(group: list[dict[str, Any]], n: int, key: str, stat: str, target: float) -> str:
    """Where the seeds' mean curve first reaches ``target``; if it never does, an extrapolation:
    the least-squares line through the last half of its points against log10(leg steps)."""
    x = np.array([group[0]["curve"][j]["timesteps"] for j in range(n)], dtype=np.float64)
    y = np.array([np.mean([r["curve"][j][key][stat] for r in group]) for j in range(n)])
    hit = np.flatnonzero(y >= target)
    if hit.size:
        return f"reached at the evaluation after {int(x[hit[0]]):,} leg steps ({y[hit[0]]:.2f})"
    tail = slice(max(1, n // 2), n)
    slope, icept = np.polyfit(np.log10(x[tail]), y[tail], 1)
    if slope <= 0:
        return f"not reached; the last half of the curve does not rise ({slope:+.2f} per decade)"
    return (f"not reached ({y[-1]:.2f} at {int(x[-1]):,}); the last half's trend, {slope:+.2f} per decade of "
            f"leg steps, would reach it at about {10 ** ((target - icept) / slope):,.0f} (an extrapolation)")


COLOURS = {("ppo", "nominal"): "tab:blue", ("ppo", "blind"): "tab:green", ("ppo", "randomised"): "tab:red",
           ("dqn", "nominal"): "tab:orange"}
"""The figure's colour of each (algorithm, variant)."""


def draw(runs: list[dict[str, Any]], refs: list[dict[str, Any]], out: str) -> None:
    """The curves, one colour per algorithm and variant and one line style per group of it
    (``groups``): a group's mean thick, each of its runs thin where it has several; a resumed
    run's line continues where the run it resumed ended. Curves scored on other seeds than the
    benchmark's test set are left out (the reference lines are the test set's)."""
    runs = [r for r in runs if not scored_on(r)]
    if not runs:
        raise SystemExit(f"{out}: no curve on the benchmark's test set to draw")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [("terrains_0_3cm", "mean_steps", "test terrains ≤ 3 cm: mean leg steps (of 50)"),
              ("terrains_0_3cm", "mean_distance", "test terrains ≤ 3 cm: mean distance (m)"),
              ("perturbed_starts", "mean_steps", "12 perturbed starts (flat): mean leg steps")]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6))
    floor = runs[0]["fixed"]
    lines = [(f"fixed {floor['hz']} Hz", floor, "grey")]
    lines += [(ref["name"], ref, c) for ref, c in zip(refs, ("black", "tab:purple", "tab:olive", "tab:brown"))]
    for ax, (key, stat, title) in zip(axes, panels):
        seen: dict[tuple[str, str], int] = {}
        for group in groups(runs):
            kind = (group[0]["algo"], variant(group[0]))
            colour = COLOURS.get(kind, "k")
            style = ("-", "-.", ":", (0, (5, 1)))[seen.setdefault(kind, 0) % 4]
            seen[kind] += 1
            n = min(len(r["curve"]) for r in group)
            if len(group) > 1:
                for r in group:
                    ax.plot([p["timesteps"] for p in r["curve"]], [p[key][stat] for p in r["curve"]],
                            color=colour, alpha=0.3, lw=1)
            ax.plot([group[0]["curve"][j]["timesteps"] for j in range(n)],
                    [np.mean([r["curve"][j][key][stat] for r in group]) for j in range(n)],
                    color=colour, lw=2.0, ls=style, label=group_name(group))
        for name, row, c in lines:
            ax.axhline(row[key][stat], color=c, ls="--", lw=1, label=name)
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("leg steps trained")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=6.5)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                epilog="Hyper-parameters: " + json.dumps(HYPER))
    p.add_argument("--algo", choices=sorted(HYPER), default="ppo")
    p.add_argument("--continuous", action="store_true",
                   help="PPO on the continuous env (1.5–3.5 Hz) instead of the paper's ten frequencies")
    p.add_argument("--timesteps", type=int, default=250_000, help="leg steps to train, over all envs")
    p.add_argument("--eval-every", type=int, default=10_000, help="leg steps between evaluations")
    p.add_argument("--n-envs", type=int, default=None, help="override HYPER's n_envs")
    p.add_argument("--train-seeds", type=seed_range, default=(0, 99), help="benchmark training seeds FIRST:LAST")
    p.add_argument("--test-seeds", type=seed_range, default=(1000, 1099), help="benchmark test seeds FIRST:LAST")
    p.add_argument("--floor-hz", type=float, default=2.7, choices=hopper.gym.PAPER_ACTIONS_HZ,
                   help="the fixed frequency scored as the floor (the benchmark's: 2.7)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--torch-threads", type=int, default=1)
    p.add_argument("--out", default=None, help="write the run's curve here (JSON)")
    p.add_argument("--save", default=None, metavar="DIR",
                   help="write the model (model.zip), its VecNormalize statistics (vecnormalize.pkl) and the "
                        "run's settings (run.json) here, at every evaluation and at the end")
    p.add_argument("--keep-checkpoints", action="store_true",
                   help="with --save: also keep every evaluation's checkpoint in DIR/at-CYCLES/ (to choose one on "
                        "a validation range: --test-seeds other than the benchmark's 1000:1099)")
    p.add_argument("--blind", action="store_true", help="no ground_ahead_* in the observation")
    p.add_argument("--ahead", type=ahead_points, default=None, metavar="D,...",
                   help="the look-ahead points, m, comma-separated (default: the env's 0.1,...,0.5); a PPO run "
                        "may be resumed with more points beyond its farthest")
    p.add_argument("--history", type=int, default=0, metavar="K",
                   help="the observation also holds the last K cycles' start states and frequencies (0..8; 0); "
                        "a PPO run saved without history may be resumed with one")
    p.add_argument("--resume", default=None, metavar="DIR",
                   help="continue the run saved in DIR (--save's model.zip, vecnormalize.pkl, run.json) for "
                        "--timesteps more leg steps; same --algo, --blind and --continuous as it, other "
                        "--robot-distribution allowed (fine-tuning)")
    p.add_argument("--hyper", action="append", default=[], metavar="KEY=VALUE",
                   help="replace one of HYPER's numbers for this run, fresh or resumed (repeatable)")
    p.add_argument("--robot-distribution", default=None, metavar="DIST.toml",
                   help="domain randomisation: each training episode on a robot drawn from this distribution")
    p.add_argument("--score", nargs="+", metavar="DIR",
                   help="score these --save directories on --test-seeds instead of training (choose a checkpoint on a "
                        "validation range, e.g. --test-seeds 2000:2099, not on the benchmark's test set)")
    p.add_argument("--report", nargs="+", metavar="RUN.json", help="print the tables of these runs instead")
    p.add_argument("--figure", default=None, help="with --report: draw the curves here (PNG)")
    p.add_argument("--benchmark", default=None, metavar="GEN.json",
                   help="with --report: a hopper study generalization document; its controller becomes a row")
    p.add_argument("--student", action="append", default=[], metavar="[NAME=]FILE",
                   help="with --report: a hopper.mlp policy played on the test set as a row (repeatable)")
    a = p.parse_args()
    if a.report:
        report(a.report, references(a.benchmark, a.student), a.figure)
        return
    try:
        a.hyper = [hyper_override(a.algo, h) for h in a.hyper]
    except ValueError as e:
        p.error(str(e))
    if a.continuous and a.algo != "ppo":
        p.error("--continuous: only PPO has a continuous action")
    if a.timesteps < 1 or a.eval_every < 1 or (a.n_envs is not None and a.n_envs < 1):
        p.error("--timesteps, --eval-every and --n-envs must be >= 1")
    if a.blind and a.ahead:
        p.error("--blind: no --ahead")
    if not 0 <= a.history <= 8:
        p.error(f"--history {a.history}: expected 0..8 past cycles")
    try:
        if a.score:
            score_saved(a)
            return
        resumed = (read_resume(a.resume, a.algo, observed_ahead(a), a.continuous, a.history, widen=True)
                   if a.resume else None)
        train(a, resumed)
    except ResumeError as e:
        p.exit(2, f"{p.prog}: error: {e}\n")


if __name__ == "__main__":
    main()
