"""SB3 policies exported to ``hopper.mlp/3`` (or the older ``/2``) (``hopper.sb3_export``): the committed exported file
plays, in the core, exactly the actions SB3 chose on the states it recorded, and replays its
recorded episodes cycle for cycle; the exporter's float64 forward pass is the core's; its
normalisation is VecNormalize's. The end-to-end export needs stable-baselines3 (torch), which CI
does not install, so that one test is skipped there."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import hopper
import numpy as np
import pytest
from conftest import run_cli
from hopper import _hopper
from hopper import sb3_export as sx

ROOT = Path(__file__).resolve().parents[2]
EXPORTED = [p for p in sorted((ROOT / "examples" / "policies").glob("*.json"))
            if "library_actions" in json.loads(p.read_text(encoding="utf-8"))]


def _replay(doc: dict) -> tuple[np.ndarray, np.ndarray]:
    """The core playing the file's network over its recorded episodes: the observations it
    computed at every cycle start and the actions it played."""
    rec = doc["library_actions"]
    seeds = [e["terrain_seed"] for e in rec["episodes"]]
    max_cycles = doc.get("max_cycles", doc.get("max_steps"))  # hopper.mlp/3, /2
    p = hopper.benchmark_protocol(train_seeds=(0, max(seeds)), max_cycles=max_cycles)
    eps = [(p["train_seeds"].index(e["terrain_seed"]), e["y0"], e["xdot0"], 0, 0) for e in rec["episodes"]]
    robot = _hopper.policy_info(json.dumps(doc))["robot"]
    r = _hopper.dagger_rollouts([robot], p["train_terrains"], eps, student=json.dumps(doc["policy"]), expert=False,
                                max_cycles=max_cycles, ahead_m=list(doc["policy"]["ahead_m"]), jobs=2)
    return np.asarray(r["observations"]), np.asarray(r["played"])


def test_the_sb3_exports_are_committed():
    assert EXPORTED, "no hopper.mlp file with library_actions in examples/policies"


@pytest.mark.parametrize("path", EXPORTED, ids=[p.name for p in EXPORTED])
def test_the_committed_export_plays_what_sb3_chose(path):
    text = path.read_text(encoding="utf-8")
    doc = json.loads(text)
    assert doc["schema"] in ("hopper.mlp/2", "hopper.mlp/3") and doc["policy"]["hidden_activation"] == "tanh"
    assert doc["training"]["algorithm"] == "PPO" and doc["training"]["cycles"] > 0
    rec = doc["library_actions"]
    obs, actions = np.asarray(rec["observations"]), np.asarray(rec["actions"])
    assert len(actions) >= 1000 and len(set(actions.tolist())) > 1, "1,000 states, more than one action"
    # The network as the exporter evaluates it (float64, as the core) picks SB3's action on each.
    assert (np.argmax(sx.forward(doc["policy"], obs), axis=1) == actions).all()
    # The core, playing the file from each recorded episode's start, sees the same observations
    # (the env's: same entries, order, look-ahead) and plays SB3's actions, cycle for cycle.
    seen, played = _replay(doc)
    assert seen.shape == obs.shape
    assert np.array_equal(seen, obs)
    assert np.array_equal(played, actions)


@pytest.mark.parametrize("path", EXPORTED, ids=[p.name for p in EXPORTED])
def test_the_cli_replays_what_the_export_records(hopper_bin, tmp_path, path):
    doc = json.loads(path.read_text(encoding="utf-8"))
    proc = run_cli(hopper_bin, "simulate", "--policy", str(path), "--out", "s.json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    sim = json.loads((tmp_path / "s.json").read_text())
    assert (sim["outcome"]["distance"], sim["outcome"]["cycles_completed"]) == (
        doc["replay"]["distance"], doc["replay"].get("cycles", doc["replay"].get("steps")))  # "steps" before /3


def test_the_exporters_forward_pass_is_the_cores():
    """A random tanh network with an input clip tight enough to bite: the exporter's float64
    forward pass (its check against SB3) picks what the core plays on every visited state."""
    rng = np.random.default_rng(4)
    n, hidden = 12, 16
    policy = {"ahead_m": list(sx.DEFAULT_AHEAD_M), "input_mean": rng.normal(0, 0.1, n).tolist(),
              "input_scale": rng.uniform(0.05, 0.5, n).tolist(), "input_clip": 1.5, "hidden_activation": "tanh",
              "layers": [{"weights": rng.normal(0, 1, (h, k)).tolist(), "biases": rng.normal(0, 1, h).tolist()}
                         for h, k in ((hidden, n), (10, hidden))],
              "actions_hz": list(_hopper.PAPER_ACTIONS_HZ)}
    p = hopper.benchmark_protocol(train_seeds=(0, 9))
    eps = [(k, 0.03, 0.05 * (k % 4), 0, 0) for k in range(10)]
    r = _hopper.dagger_rollouts([hopper.Robot()], p["train_terrains"], eps, student=json.dumps(policy),
                                expert=False, max_cycles=30, ahead_m=policy["ahead_m"], jobs=2)
    obs, played = np.asarray(r["observations"]), np.asarray(r["played"])
    x = (obs - policy["input_mean"]) / np.asarray(policy["input_scale"])
    assert (np.abs(x) > 1.5).any(), "the clip bites on some state"
    assert len(set(played.tolist())) > 1
    assert (np.argmax(sx.forward(policy, obs), axis=1) == played).all()
    # Without the clip the same states give other actions somewhere: the clip is played.
    unclipped = dict(policy, input_clip=None)
    assert (np.argmax(sx.forward(unclipped, obs), axis=1) != played).any()


def test_normalisation_is_vecnormalizes():
    vn = SimpleNamespace(norm_obs=True, obs_rms=SimpleNamespace(mean=np.array([1.0, -2.0]), var=np.array([4.0, 0.0])),
                         epsilon=1e-8, clip_obs=10.0)
    mean, scale, clip = sx.normalisation(vn, 2)
    assert mean == [1.0, -2.0] and clip == 10.0
    np.testing.assert_allclose(scale, [np.sqrt(4.0 + 1e-8), 1e-4], rtol=1e-15)
    assert sx.normalisation(None, 3) == ([0.0] * 3, [1.0] * 3, None)
    with pytest.raises(ValueError, match=r"obs_rms.mean has shape \(2,\), the model's observation \(3,\)"):
        sx.normalisation(vn, 3)


def test_an_sb3_model_exports_to_a_file_the_core_plays(tmp_path):
    """End to end, where SB3 is installed: a tiny PPO behind VecNormalize, saved as train_sb3.py
    saves it, exported; the core plays SB3's recorded actions."""
    pytest.importorskip("stable_baselines3")
    import gymnasium
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    venv = VecNormalize(DummyVecEnv([lambda: gymnasium.make("hopper.gym:hopper/Hop-v0", max_steps=10)]))
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=32, n_epochs=1, seed=0, device="cpu")
    model.learn(64)
    model.save(tmp_path / "model.zip")
    venv.save(tmp_path / "vecnormalize.pkl")
    out = tmp_path / "ppo.json"
    assert sx._main([str(tmp_path / "model.zip"), str(tmp_path / "vecnormalize.pkl"), "--out", str(out),
                     "--states", "60"]) == 0
    doc = json.loads(out.read_text(encoding="utf-8"))
    assert doc["training"]["cycles"] == model.num_timesteps and len(doc["library_actions"]["actions"]) >= 60
    seen, played = _replay(doc)
    assert np.array_equal(seen, np.asarray(doc["library_actions"]["observations"]))
    assert np.array_equal(played, np.asarray(doc["library_actions"]["actions"]))
    assert sx._main([str(tmp_path / "model.zip"), str(tmp_path / "vecnormalize.pkl"), "--out", str(out),
                     "--blind"]) == 1, "a blind export of a sighted model is refused"
