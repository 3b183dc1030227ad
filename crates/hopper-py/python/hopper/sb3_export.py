"""Export a Stable-Baselines3 policy to a ``hopper.mlp/3`` file, which the core plays in Rust.

::

    python -m hopper.sb3_export MODEL.zip VECNORMALIZE.pkl --out policy.json
    hopper simulate --policy policy.json --terrain t.toml

``MODEL.zip`` is a PPO (or A2C) model saved by SB3 with an ``MlpPolicy`` on the discrete
``hopper.gym`` env (``examples/train_sb3.py --save DIR`` writes ``DIR/model.zip``), and
``VECNORMALIZE.pkl`` the ``VecNormalize`` statistics it was trained behind
(``DIR/vecnormalize.pkl``; ``--no-normalize`` where it had none). The file's network is the
policy's actor: ``VecNormalize``'s ``clip((o − mean) / sqrt(var + eps), −clip_obs, clip_obs)``
becomes ``input_mean``, ``input_scale`` and ``input_clip``; the ``mlp_extractor``'s policy
layers (``Tanh`` or ``ReLU``) and the ``action_net`` its layers (PyTorch's ``Linear`` stores
one row per output unit, as the file does); the deterministic action (the argmax of the
logits) is what the core plays. The observation is the env's (``hopper_core::observe``): the
seven state entries then the ground at ``--ahead`` (default the env's 0.1–0.5 m; ``--blind``:
none), then ``--history`` past cycles (eight entries each; the file's ``history_cycles``, which
the core's player records as it plays), checked against the model's observation space.

The file records, under ``library_actions``, the observations of whole episodes that the SB3
policy played on the benchmark's training terrains from its start (on the file's robot, at
least ``--states`` of them, one terrain an episode in seed order) with SB3's own
``predict(deterministic=True)`` action for each, so a reader without torch can check that its
play of the network is SB3's (tests/python/test_sb3_export.py and the core's tests do). The
exporter refuses to write a file whose network, evaluated as the core evaluates it (float64),
picks another action than SB3 on any of them. ``training`` says the library, algorithm,
settings (``--run`` adds a ``run.json`` of ``train_sb3.py``) and the cycles trained.

Needs ``stable-baselines3`` (and so torch); reading and playing the file does not.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import pickle
import sys
from collections.abc import Sequence
from typing import Any

import numpy as np

from . import _args, _hopper, benchmark_protocol
from ._hopper import Robot

MLP_SCHEMA = "hopper.mlp/3"
"""Schema tag of the files it writes (``hopper_core::policy::mlp``)."""

DEFAULT_AHEAD_M = (0.1, 0.2, 0.3, 0.4, 0.5)
"""The look-ahead points of the env's default observation, m."""

ALGORITHMS = ("PPO", "A2C")
"""The SB3 algorithms whose ``MlpPolicy`` (an actor-critic) it exports."""

_STATE_ENTRIES = 7
_HISTORY_ENTRIES = 8


def _activation(module: Any) -> str:
    import torch.nn as nn

    if isinstance(module, nn.Tanh):
        return "tanh"
    if isinstance(module, nn.ReLU):
        return "relu"
    raise ValueError(f"activation {type(module).__name__}: the core plays Tanh or ReLU hidden layers")


def network_layers(model: Any) -> tuple[list[dict[str, Any]], str]:
    """The actor of an SB3 ``ActorCriticPolicy`` as the file's ``layers`` and
    ``hidden_activation``: each ``Linear`` of ``mlp_extractor.policy_net`` (each followed by
    one activation, the same throughout), then ``action_net``. ValueError for any other shape."""
    import torch.nn as nn
    from stable_baselines3.common.torch_layers import FlattenExtractor

    policy = model.policy
    for name in ("mlp_extractor", "action_net", "pi_features_extractor"):
        if not hasattr(policy, name):
            raise ValueError(f"policy: {type(policy).__name__} has no {name}; expected an SB3 ActorCriticPolicy")
    if not isinstance(policy.pi_features_extractor, FlattenExtractor):
        raise ValueError(f"features extractor {type(policy.pi_features_extractor).__name__}: expected FlattenExtractor")
    mods = list(policy.mlp_extractor.policy_net)
    if len(mods) % 2:
        raise ValueError(f"mlp_extractor.policy_net: {len(mods)} modules, expected Linear, activation pairs")
    layers, kinds = [], set()
    for lin, act in zip(mods[0::2], mods[1::2]):
        if not isinstance(lin, nn.Linear):
            raise ValueError(f"mlp_extractor.policy_net: {type(lin).__name__} where a Linear was expected")
        kinds.add(_activation(act))
        layers.append(lin)
    if len(kinds) > 1:
        raise ValueError(f"mlp_extractor.policy_net: mixed activations {sorted(kinds)}; the file has one")
    if not isinstance(policy.action_net, nn.Linear):
        raise ValueError(f"action_net: {type(policy.action_net).__name__}, expected a Linear (a discrete action)")
    layers.append(policy.action_net)
    out = [{"weights": lin.weight.detach().double().cpu().numpy().tolist(),
            "biases": lin.bias.detach().double().cpu().numpy().tolist()} for lin in layers]
    return out, (kinds.pop() if kinds else "relu")


def normalisation(vecnormalize: Any, n: int) -> tuple[list[float], list[float], float | None]:
    """``input_mean``, ``input_scale`` and ``input_clip`` of a ``VecNormalize`` (None: the
    identity, for a model trained without one) over observations of ``n`` entries."""
    if vecnormalize is None:
        return [0.0] * n, [1.0] * n, None
    if not getattr(vecnormalize, "norm_obs", False):
        return [0.0] * n, [1.0] * n, None
    rms = vecnormalize.obs_rms
    mean = np.asarray(rms.mean, dtype=np.float64)
    scale = np.sqrt(np.asarray(rms.var, dtype=np.float64) + float(vecnormalize.epsilon))
    if mean.shape != (n,):
        raise ValueError(f"VecNormalize: obs_rms.mean has shape {mean.shape}, the model's observation ({n},)")
    clip = float(vecnormalize.clip_obs)
    return mean.tolist(), scale.tolist(), (clip if math.isfinite(clip) else None)


def forward(policy: dict[str, Any], obs: np.ndarray) -> np.ndarray:
    """The file's network over a batch of observations, float64, as the core computes it:
    the logits (n × actions)."""
    x = (np.asarray(obs, dtype=np.float64) - np.asarray(policy["input_mean"])) / np.asarray(policy["input_scale"])
    if policy.get("input_clip") is not None:
        x = np.clip(x, -policy["input_clip"], policy["input_clip"])
    act = np.tanh if policy["hidden_activation"] == "tanh" else (lambda v: np.maximum(v, 0.0))
    for k, layer in enumerate(policy["layers"]):
        x = x @ np.asarray(layer["weights"]).T + np.asarray(layer["biases"])
        if k + 1 < len(policy["layers"]):
            x = act(x)
    return x


def record(predict: Any, robot: Robot, protocol: dict[str, Any], ahead_m: Sequence[float],
           states: int, history: int = 0) -> dict[str, Any]:
    """Whole episodes of ``predict`` (raw observations to action indices) on the protocol's
    training terrains in seed order from its start, on ``robot``, until at least ``states``
    cycle-start observations are recorded: ``observations``, ``actions`` and ``episodes``
    (``terrain_seed``, ``y0``, ``xdot0``, ``cycles``)."""
    start, terrains = protocol["start"], protocol["train_terrains"]
    stepper = _hopper.Episodes(1, list(ahead_m), threads=1, history=history)
    observations: list[list[float]] = []
    actions: list[int] = []
    episodes: list[dict[str, Any]] = []
    k = 0
    while len(observations) < states:
        if k == len(terrains):
            raise ValueError(f"states = {states}: the {len(terrains)} training terrains gave only {len(observations)}")
        obs = stepper.reset(0, robot, terrains[k], start["y0"], start["xdot0"])
        cycles = 0
        for _ in range(protocol["max_cycles"]):
            a = int(np.asarray(predict(obs[None, :])).reshape(-1)[0])
            observations.append([float(v) for v in obs])
            actions.append(a)
            cycles += 1
            out = stepper.step(np.array([protocol["actions_hz"][a]]), np.array([True]))
            obs = np.asarray(out["obs"][0])
            if bool(out["failed"][0]):
                break
        episodes.append({"terrain_seed": int(protocol["train_seeds"][k]), "y0": start["y0"],
                         "xdot0": start["xdot0"], "cycles": cycles})
        k += 1
    return {"observations": observations, "actions": actions, "episodes": episodes}


def export(
    model_path: str | os.PathLike[str],
    vecnormalize_path: str | os.PathLike[str] | None,
    out: str | os.PathLike[str],
    ahead_m: Sequence[float] = DEFAULT_AHEAD_M,
    actions_hz: Sequence[float] | None = None,
    states: int = 1000,
    run: dict[str, Any] | None = None,
    train_seeds: tuple[int, int] = (0, 99),
    algorithm: str = "PPO",
    force: bool = False,
    history: int = 0,
) -> dict[str, Any]:
    """Writes the ``hopper.mlp/3`` file of an SB3 model (the module's doc) to ``out``
    (atomically; a file of another kind refused unless ``force``) and returns it as a dict.
    ``actions_hz`` defaults to the env's (the paper's ten frequencies); ``run`` (a
    ``train_sb3.py`` ``run.json``) goes into ``training.settings``; ``algorithm`` is the SB3
    class that saved the model (``PPO`` or ``A2C``); ``history``, the past cycles its observation
    held (``hopper.gym``'s ``history``, the file's ``history_cycles``). ValueError for a model the
    core cannot play or whose export would play differently."""
    import stable_baselines3
    import torch

    from . import dagger, gym

    actions_hz = [float(a) for a in (gym.PAPER_ACTIONS_HZ if actions_hz is None else actions_hz)]
    ahead = [float(d) for d in ahead_m]
    if algorithm not in ALGORITHMS:
        raise ValueError(f"algorithm = {algorithm!r}: expected one of {list(ALGORITHMS)}")
    algo_name = algorithm
    model = getattr(stable_baselines3, algo_name).load(os.fspath(model_path), device="cpu")
    if isinstance(history, bool) or not isinstance(history, int) or not 0 <= history <= 8:
        raise ValueError(f"history = {history!r}: expected an int in 0..=8 (past cycles observed)")
    n = _STATE_ENTRIES + len(ahead) + _HISTORY_ENTRIES * history
    shape = tuple(model.observation_space.shape or ())
    if shape != (n,):
        raise ValueError(f"{model_path}: observation shape {shape}; ahead_m = {ahead} and history = {history} "
                         f"read {n} entries (give the look-ahead and history it was trained with, or --blind)")
    if getattr(model.action_space, "n", None) != len(actions_hz):
        raise ValueError(f"{model_path}: action space {model.action_space}; expected Discrete({len(actions_hz)}) "
                         "over actions_hz")
    vn = None
    if vecnormalize_path is not None:
        with open(vecnormalize_path, "rb") as f:
            vn = pickle.load(f)  # noqa: S301 - the user's own training output
    layers, activation = network_layers(model)
    mean, scale, clip = normalisation(vn, n)
    policy: dict[str, Any] = {"ahead_m": ahead, **({"history_cycles": history} if history else {}),
                              "input_mean": mean, "input_scale": scale}
    if clip is not None:
        policy["input_clip"] = clip
    policy.update({"hidden_activation": activation, "layers": layers, "actions_hz": actions_hz})

    def predict(obs: np.ndarray) -> np.ndarray:
        x = vn.normalize_obs(obs) if vn is not None and vn.norm_obs else obs
        return model.predict(x, deterministic=True)[0]

    robot = Robot()
    protocol = dict(benchmark_protocol(train_seeds=train_seeds), actions_hz=actions_hz)
    rec = record(predict, robot, protocol, ahead, states, history)
    mine = np.argmax(forward(policy, np.asarray(rec["observations"])), axis=1)
    wrong = np.flatnonzero(mine != np.asarray(rec["actions"]))
    if wrong.size:
        raise ValueError(f"export: the network as the core plays it differs from SB3 on {wrong.size} of "
                         f"{len(mine)} recorded states (first: {int(wrong[0])})")
    settings: dict[str, Any] = {"policy": "MlpPolicy", "net_arch": [len(layer["biases"]) for layer in layers[:-1]]}
    if vn is not None:
        settings["vecnormalize"] = {"norm_obs": bool(vn.norm_obs), "norm_reward": bool(vn.norm_reward),
                                    "clip_obs": float(vn.clip_obs), "epsilon": float(vn.epsilon),
                                    "gamma": float(vn.gamma)}
    if run is not None:
        settings["run"] = run
    library = f"stable-baselines3 {stable_baselines3.__version__} (torch {torch.__version__.split('+')[0]})"
    training = {"library": library, "algorithm": algo_name, "settings": settings, "cycles": int(model.num_timesteps)}
    doc = dagger._mlp_doc(policy, robot, protocol, training, dagger._replay(policy, robot, protocol))
    doc["library_actions"] = {
        "library": f"{library} {algo_name}.predict(deterministic=True)"
                   + (" on VecNormalize.normalize_obs" if vn is not None and vn.norm_obs else ""),
        "recorded_on": (f"whole episodes of the {algo_name} policy on the benchmark's training terrains in seed "
                        f"order (seeds {train_seeds[0]}:{train_seeds[1]}) from its start, nominal robot, "
                        f"{protocol['max_cycles']} cycles at most"),
        **rec,
    }
    text = dagger._doc_text(doc)
    _hopper.policy_info(text)  # the core's own checks, naming the field
    _hopper.write_output(os.fspath(out), text.encode(), list(dagger.MLP_SCHEMAS), force)
    return doc


def _main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m hopper.sb3_export", description=__doc__.splitlines()[0])
    p.add_argument("model", help="the SB3 model zip (PPO or A2C, MlpPolicy, discrete env)")
    p.add_argument("vecnormalize", nargs="?", default=None,
                   help="its VecNormalize pickle (needed unless --no-normalize)")
    p.add_argument("--algo", choices=ALGORITHMS, default="PPO", help="the SB3 class that saved MODEL (PPO)")
    p.add_argument("--no-normalize", action="store_true", help="the model was trained without VecNormalize")
    p.add_argument("--out", required=True, help="the hopper.mlp/3 file (written atomically)")
    p.add_argument("--ahead", default=None, help="look-ahead points, m, comma-separated (0.1,0.2,0.3,0.4,0.5)")
    p.add_argument("--blind", action="store_true", help="the model saw no ground_ahead_* inputs")
    p.add_argument("--history", type=_args.int_in("--history", 0, 8), default=None,
                   help="past cycles the model observed (default: --run's history, else 0)")
    p.add_argument("--states", type=_args.int_in("--states", 1, 5000), default=1000,
                   help="observations recorded with SB3's action (1000)")
    p.add_argument("--run", default=None, metavar="RUN.json", help="train_sb3.py's run.json, kept in training.settings")
    p.add_argument("--force", action="store_true", help="replace an --out that is not a hopper.mlp file")
    a = p.parse_args(argv)
    if (a.vecnormalize is None) != a.no_normalize:
        p.error("give VECNORMALIZE or --no-normalize (one of them)")
    if a.blind and a.ahead is not None:
        p.error("--blind: no --ahead")
    ahead = [] if a.blind else (DEFAULT_AHEAD_M if a.ahead is None else _floats(p, a.ahead))
    run = None
    try:
        if a.run is not None:
            with open(a.run, encoding="utf-8") as f:
                run = json.load(f)
        history = a.history if a.history is not None else int((run or {}).get("history", 0))
        doc = export(a.model, a.vecnormalize, a.out, ahead_m=ahead, states=a.states, run=run, algorithm=a.algo,
                     force=a.force, history=history)
    except (OSError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    rec = doc["library_actions"]
    print(json.dumps({"out": a.out, "cycles_trained": doc["training"]["cycles"], "states": len(rec["actions"]),
                      "episodes": len(rec["episodes"]), "replay": doc["replay"]}))
    return 0


def _floats(p: argparse.ArgumentParser, text: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",")]
    except ValueError:
        p.error(f"--ahead = {text!r}: expected comma-separated numbers (m)")
        raise


if __name__ == "__main__":
    sys.exit(_main())
