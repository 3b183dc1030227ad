"""``examples/train_sb3.py --resume DIR``: a saved run continues from the policy and normalisation
it saved, counts its cycles on, records what it resumed, refuses a directory it cannot continue
naming the field, and its export replays in the CLI. Training needs stable-baselines3 (torch),
which CI does not install, so those tests are skipped there; the refusal of an incomplete
directory is checked before torch is imported and runs everywhere."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import hopper
import pytest
from conftest import run_cli

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "examples" / "train_sb3.py"
# Toy size: two envs of 256 steps (one PPO rollout = 512 cycles), two test terrains, five
# training terrains.
TOY = ["--n-envs", "2", "--eval-every", "512", "--test-seeds", "1000:1001", "--train-seeds", "0:4"]


def _train(cwd: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, str(SCRIPT), *TOY, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=600, env={**os.environ, "OMP_NUM_THREADS": "1"})


def test_an_incomplete_directory_is_refused_naming_the_file(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "run.json").write_text("{}")
    proc = _train(tmp_path, "--resume", "a", "--timesteps", "512")
    assert proc.returncode == 2
    assert "--resume a: no model.zip" in proc.stderr


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    """A blind toy run of two rollouts saved in ``a``, and its resumption by one more in ``b``."""
    pytest.importorskip("stable_baselines3")
    d = tmp_path_factory.mktemp("resume")
    first = _train(d, "--blind", "--timesteps", "1024", "--save", "a", "--out", "a.json", "--keep-checkpoints")
    assert first.returncode == 0, first.stderr
    second = _train(d, "--blind", "--resume", "a", "--timesteps", "512", "--save", "b", "--out", "b.json")
    assert second.returncode == 0, second.stderr
    return d


def test_a_resumed_run_continues_the_saved_one(saved):
    a, b = (json.loads((saved / n / "run.json").read_text()) for n in "ab")
    assert a["timesteps"] == 1024 and a["resumed_from"] == []
    assert b["timesteps"] == 1024 + 512
    assert b["resumed_from"] == [{"dir": "a", "timesteps": 1024, "robot_distribution": None, "history": 0,
                                  "wall_s": a["wall_s"]}]
    ca, cb = (json.loads((saved / f"{n}.json").read_text())["curve"] for n in "ab")
    assert [p["timesteps"] for p in cb] == [1024, 1536]
    # Its first point is the saved run's last: the same policy behind the same normalisation
    # plays the same episodes (a fresh model or fresh statistics would not).
    assert (cb[0]["terrain_steps"], cb[0]["start_steps"]) == (ca[-1]["terrain_steps"], ca[-1]["start_steps"])
    assert cb[0]["terrains_0_3cm"] == ca[-1]["terrains_0_3cm"]
    # And it trained on: the model it saved is not the one it loaded.
    assert (saved / "b" / "model.zip").read_bytes() != (saved / "a" / "model.zip").read_bytes()


def test_a_mismatched_or_damaged_directory_is_refused_naming_the_field(saved):
    sighted = _train(saved, "--resume", "a", "--timesteps", "512")
    assert sighted.returncode == 2 and "a/run.json: ahead_m = []" in sighted.stderr, sighted.stderr
    other = _train(saved, "--blind", "--algo", "dqn", "--resume", "a", "--timesteps", "512")
    assert other.returncode == 2 and "a/run.json: algo = 'ppo'" in other.stderr, other.stderr
    shutil.copytree(saved / "a", saved / "damaged")
    (saved / "damaged" / "model.zip").write_bytes((saved / "a" / "model.zip").read_bytes()[:100])
    damaged = _train(saved, "--blind", "--resume", "damaged", "--timesteps", "512")
    assert damaged.returncode == 2 and "damaged/model.zip: not a PPO model" in damaged.stderr, damaged.stderr
    run = json.loads((saved / "a" / "run.json").read_text())
    (saved / "damaged" / "model.zip").write_bytes((saved / "a" / "model.zip").read_bytes())
    (saved / "damaged" / "run.json").write_text(json.dumps(dict(run, timesteps=512)))
    counted = _train(saved, "--blind", "--resume", "damaged", "--timesteps", "512")
    assert counted.returncode == 2 and "timesteps = 512, but" in counted.stderr, counted.stderr


def test_the_export_of_a_resumed_run_replays_in_the_cli(saved, hopper_bin):
    from hopper import sb3_export as sx

    out = saved / "b.policy.json"
    assert sx._main([str(saved / "b" / "model.zip"), str(saved / "b" / "vecnormalize.pkl"), "--run",
                     str(saved / "b" / "run.json"), "--blind", "--states", "60", "--out", str(out)]) == 0
    doc = json.loads(out.read_text(encoding="utf-8"))
    assert doc["training"]["cycles"] == 1536
    proc = run_cli(hopper_bin, "simulate", "--policy", str(out), "--out", "s.json", cwd=saved)
    assert proc.returncode == 0, proc.stderr
    sim = json.loads((saved / "s.json").read_text())
    replay = doc["replay"]
    assert (sim["outcome"]["distance"], sim["outcome"]["cycles_completed"]) == (
        replay["distance"], replay["cycles"] if "cycles" in replay else replay["steps"])


def test_the_report_groups_a_resumed_run_apart_from_its_seeds(saved):
    proc = subprocess.run([sys.executable, str(SCRIPT), "--report", "a.json", "b.json"], cwd=saved,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    # Two groups: the blind run from 0 and its resumption from 1,024 cycles, never averaged as seeds.
    # (The toy runs are scored on test seeds 1000–1001, not the benchmark's 1000–1099: said so.)
    assert "\nPPO blind seed 0 (scored on seeds 1000–1001), at each evaluation:" in proc.stdout
    assert "\nPPO blind seed 0, from 1,024 (scored on seeds 1000–1001), at each evaluation:" in proc.stdout
    assert "mean over" not in proc.stdout
    bad = subprocess.run([sys.executable, str(SCRIPT), "--report", "a.json", "b/run.json"], cwd=saved,
                         capture_output=True, text=True, timeout=600)
    assert bad.returncode != 0 and "b/run.json: not a train_sb3.py --out file" in bad.stderr


def test_kept_checkpoints_score_what_their_points_printed(saved):
    # --keep-checkpoints: every evaluation's checkpoint, the last one the run's final model.
    assert sorted(p.name for p in (saved / "a").glob("at-*")) == ["at-0", "at-1024", "at-512"]
    assert (saved / "a" / "at-1024" / "model.zip").read_bytes() == (saved / "a" / "model.zip").read_bytes()
    proc = _train(saved, "--blind", "--score", "a/at-512", "a/at-1024", "--out", "scores.json")
    assert proc.returncode == 0, proc.stderr
    scores = json.loads((saved / "scores.json").read_text())["scores"]
    curve = json.loads((saved / "a.json").read_text())["curve"]
    # Each checkpoint, scored again with its normalisation frozen, plays the episodes its point did.
    assert [s["timesteps"] for s in scores] == [512, 1024]
    for s, p in zip(scores, curve[1:]):
        assert (s["terrain_steps"], s["start_steps"]) == (p["terrain_steps"], p["start_steps"])
    sighted = _train(saved, "--score", "a/at-512")
    assert sighted.returncode == 2 and "ahead_m = []" in sighted.stderr


def test_a_bad_hyper_override_is_refused_naming_the_key_and_value(tmp_path):
    for arg, said in (("foo=1", "KEY one of"), ("learning_rate=x", "learning_rate='x': expected a number"),
                      ("n_steps=2.5", "n_steps='2.5': expected an integer"),
                      ("gamma=1.5", "gamma=1.5: must be at most 1"),
                      ("learning_rate=0", "learning_rate=0: must be finite and > 0")):
        proc = _train(tmp_path, "--hyper", arg, "--timesteps", "512")
        assert proc.returncode == 2, arg
        assert said in proc.stderr, (arg, proc.stderr)
    # DQN's settings that may be zero, or -1, are told apart from those that may not.
    for arg, said in (("learning_starts=-1", "learning_starts=-1: must be finite and >= 0"),
                      ("gradient_steps=-2", "gradient_steps=-2: must be finite and > 0")):
        proc = _train(tmp_path, "--algo", "dqn", "--hyper", arg, "--timesteps", "512")
        assert proc.returncode == 2, arg
        assert said in proc.stderr, (arg, proc.stderr)


def test_a_resumed_run_trains_on_with_the_overridden_settings(saved):
    """``--hyper`` on a resumed run replaces the saved settings in the model it trains (not only in
    the record): the saved zip holds the new learning rate's schedule and entropy bonus."""
    from stable_baselines3 import PPO

    proc = _train(saved, "--blind", "--resume", "b", "--timesteps", "512", "--save", "c",
                  "--hyper", "learning_rate=1e-5", "--hyper", "ent_coef=0")
    assert proc.returncode == 0, proc.stderr
    b, c = (json.loads((saved / n / "run.json").read_text()) for n in "bc")
    assert b["hyper"]["learning_rate"] == 3e-4 and b["hyper"]["ent_coef"] == 0.01
    assert c["hyper"] == dict(b["hyper"], learning_rate=1e-5, ent_coef=0.0)
    model = PPO.load(saved / "c" / "model.zip", device="cpu")
    assert model.ent_coef == 0.0
    assert model.lr_schedule(1.0) == pytest.approx(1e-5)
    assert model.policy.optimizer.param_groups[0]["lr"] == pytest.approx(1e-5)


def test_a_run_resumed_with_history_plays_as_before_and_its_export_plays_in_the_core(saved, hopper_bin):
    """``--history 1`` on a run saved without one: the new inputs get zero weights and the
    statistics of what they repeat, so its first point is the saved run's last; it records the
    history, refuses to be continued without it, and its export plays, in the core, SB3's
    actions on inputs that hold the cycle before."""
    import numpy as np
    from hopper import _hopper
    from hopper import sb3_export as sx
    from stable_baselines3 import PPO

    proc = _train(saved, "--blind", "--history", "1", "--resume", "a", "--timesteps", "512", "--save", "h",
                  "--out", "h.json")
    assert proc.returncode == 0, proc.stderr
    assert "its network widened to 0 look-ahead points and 1 past cycles" in proc.stdout
    ca, ch = (json.loads((saved / f"{n}.json").read_text())["curve"] for n in "ah")
    assert (ch[0]["terrain_steps"], ch[0]["start_steps"]) == (ca[-1]["terrain_steps"], ca[-1]["start_steps"])
    run = json.loads((saved / "h" / "run.json").read_text())
    assert run["history"] == 1 and run["resumed_from"][-1]["history"] == 0
    model = PPO.load(saved / "h" / "model.zip", device="cpu")
    assert model.observation_space.shape == (15,)
    assert model.policy.mlp_extractor.policy_net[0].weight[:, 7:].abs().sum() > 0, "training moved the new columns"
    lost = _train(saved, "--blind", "--resume", "h", "--timesteps", "512")
    assert lost.returncode == 2 and "h/run.json: history = 1" in lost.stderr, lost.stderr

    out = saved / "h.policy.json"
    assert sx._main([str(saved / "h" / "model.zip"), str(saved / "h" / "vecnormalize.pkl"), "--run",
                     str(saved / "h" / "run.json"), "--blind", "--states", "60", "--out", str(out)]) == 0
    doc = json.loads(out.read_text(encoding="utf-8"))
    assert doc["policy"]["history_cycles"] == 1 and len(doc["policy"]["input_mean"]) == 15
    rec = doc["library_actions"]
    obs = np.asarray(rec["observations"])
    assert obs.shape[1] == 15 and obs[0, 7:].tolist() == [0.0] * 8 and obs[1, 14] > 0
    # The core, the student alone from each recorded episode's start, builds the same inputs and
    # plays SB3's actions.
    p = hopper.benchmark_protocol(train_seeds=(0, 99), max_cycles=doc["max_cycles"])
    eps = [(p["train_seeds"].index(e["terrain_seed"]), e["y0"], e["xdot0"], 0, 0) for e in rec["episodes"]]
    r = _hopper.dagger_rollouts([hopper.Robot()], p["train_terrains"], eps, student=json.dumps(doc["policy"]),
                                expert=False, max_cycles=doc["max_cycles"], ahead_m=[], jobs=1)
    assert np.array_equal(np.asarray(r["observations"]), obs)
    assert np.array_equal(np.asarray(r["played"]), np.asarray(rec["actions"]))
    sim = run_cli(hopper_bin, "simulate", "--policy", str(out), "--out", "hs.json", cwd=saved)
    assert sim.returncode == 0, sim.stderr
    outcome = json.loads((saved / "hs.json").read_text())["outcome"]
    assert (outcome["distance"], outcome["cycles_completed"]) == (doc["replay"]["distance"], doc["replay"]["cycles"])


def test_a_run_resumed_with_farther_look_ahead_plays_as_before(saved):
    """``--ahead`` with points beyond a saved run's farthest: the first point of the continued
    run is the saved run's last; points that do not extend the saved ones are refused, as is a
    blind run given a look-ahead."""
    first = _train(saved, "--ahead", "0.1,0.2", "--timesteps", "512", "--save", "near", "--out", "near.json")
    assert first.returncode == 0, first.stderr
    far = _train(saved, "--ahead", "0.1,0.2,0.4", "--resume", "near", "--timesteps", "512", "--out", "far.json")
    assert far.returncode == 0, far.stderr
    assert "widened to 3 look-ahead points and 0 past cycles" in far.stdout
    cn, cf = (json.loads((saved / f"{n}.json").read_text())["curve"] for n in ("near", "far"))
    assert (cf[0]["terrain_steps"], cf[0]["start_steps"]) == (cn[-1]["terrain_steps"], cn[-1]["start_steps"])
    assert json.loads((saved / "far.json").read_text())["ahead_m"] == [0.1, 0.2, 0.4]
    other = _train(saved, "--ahead", "0.1,0.3", "--resume", "near", "--timesteps", "512")
    assert other.returncode == 2 and "near/run.json: ahead_m = [0.1, 0.2]" in other.stderr, other.stderr
    sighted = _train(saved, "--ahead", "0.1", "--resume", "a", "--timesteps", "512")
    assert sighted.returncode == 2 and "a/run.json: ahead_m = []" in sighted.stderr, sighted.stderr
    both = _train(saved, "--blind", "--ahead", "0.1", "--timesteps", "512")
    assert both.returncode == 2 and "--blind: no --ahead" in both.stderr
