"""Feedback campaigns from Python: byte equality with `hopper optimize --policy feedback`, and the
servo refusing a policy it cannot run (it senses no state)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import hopper
import pytest
from conftest import run_cli
from hopper import servo


def _learn_toml(tmp_path: Path) -> Path:
    path = tmp_path / "learn.toml"
    path.write_text('max_steps = 10\n[[bins]]\nquantity = "xdot"\nedges = [0.1, 0.3]\n'
                    '[[bins]]\nquantity = "ground_ahead_0.2"\nedges = [0.0]\n')
    return path


def test_python_feedback_campaign_equals_the_cli_bytes(tmp_path: Path, hopper_bin: Path) -> None:
    learn = _learn_toml(tmp_path)
    p = run_cli(hopper_bin, "optimize", "--policy", "feedback", "--seeds", "2", "--episodes", "3", "--config",
                str(learn), "--out", "fb.json", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    expected = (tmp_path / "fb.json").read_bytes()
    c = hopper.optimize(seeds=2, episodes=3, config=learn, policy="feedback", jobs=2)
    assert c.to_json().encode() == expected
    doc = json.loads(expected)
    assert doc["config"]["policy"] == "feedback"
    assert [b["quantity"] for b in doc["config"]["learner"]["bins"]] == ["xdot", "ground_ahead_0.2"]
    assert len(doc["runs"][0]["q"]) == 6 and doc["runs"][0]["greedy"]["steps"] >= 0
    # The open-loop default is unchanged, and a wrong name is a ValueError naming it.
    assert "policy" not in hopper.optimize(seeds=1, episodes=1, config={"max_steps": 4}).config
    with pytest.raises(ValueError, match="fedback"):
        hopper.optimize(seeds=1, episodes=1, policy="fedback")


def test_the_servo_refuses_a_feedback_policy(tmp_path: Path) -> None:
    fb = tmp_path / "fb.json"
    hopper.optimize(seeds=1, episodes=2, config=_learn_toml(tmp_path), policy="feedback").save(fb)
    for spec in (fb, f"{fb}#0"):
        with pytest.raises(ValueError, match="no state sensing"):
            servo.load_policy(spec)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    proc = subprocess.run(
        [sys.executable, "-m", "hopper.servo", "play", str(fb), "--protocol", "maestro", "--dry-run",
         str(tmp_path / "stream.txt")],
        capture_output=True, text=True, timeout=60, env=env, check=False,
    )
    assert proc.returncode == 2, proc.stderr
    assert "feedback policy" in proc.stderr and "hopper simulate --policy" in proc.stderr
    assert not (tmp_path / "stream.txt").exists()
    # An open-loop campaign of the same writer still plays.
    ol = tmp_path / "ol.json"
    hopper.optimize(seeds=1, episodes=2, config={"max_steps": 4}).save(ol)
    assert len(servo.load_policy(ol)[0]) >= 1


def test_the_generalization_study_runs_small_and_its_figure_draws(tmp_path: Path, hopper_bin: Path) -> None:
    from hopper import figures

    out = tmp_path / "gen.json"
    script = Path(__file__).resolve().parents[2] / "scripts" / "study_generalization.py"
    proc = subprocess.run(
        [sys.executable, str(script), "--hopper", str(hopper_bin), "--train-seeds", "0:1", "--test-seeds",
         "1000:1002", "--runs", "1", "--episodes", "3", "--fb-episodes", "3", "--retrain-terrains", "2",
         "--jobs", "1", "--out", str(out)],
        capture_output=True, text=True, timeout=600, check=False,
    )
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(out.read_text())
    assert doc["schema"] == "hopper.generalization/1"
    methods = doc["methods"]
    assert len(methods) == 4 and "| method | perturbed starts |" in proc.stdout
    # The floor is the action-set frequency with the most mean steps on the training terrains.
    train = [hopper.Terrain.random(seed=s, kind="mixed", max_height=0.05 * (s % 5 + 1) / 5) for s in (0, 1)]
    actions = [1.5, 1.7, 1.9, 2.1, 2.3, 2.5, 2.7, 2.9, 3.1, 3.3]
    means = [sum(hopper.run_episode([w] * 50, terrain=t).steps_completed for t in train) for w in actions]
    best = actions[means.index(max(means))]
    fixed = methods[f"fixed {best} Hz"]
    test = [hopper.Terrain.random(seed=s, kind="mixed", max_height=0.05 * (s % 5 + 1) / 5) for s in (1000, 1001, 1002)]
    assert [r[0] for r in fixed["test"]] == [hopper.run_episode([best] * 50, terrain=t).steps_completed for t in test]
    # The re-trained method's price and result: one run of --episodes on each of 2 terrains.
    retrained = methods["open-loop, re-trained per terrain"]
    assert retrained["training_episodes"] == 6 and len(retrained["test"]) == 2
    assert retrained["test"][1][0] == hopper.optimize(terrain=test[1], seeds=1, episodes=3).best.steps
    assert methods["feedback (binned Q)"]["training_episodes"] == 3
    fig = figures.generalization(out)
    assert len(fig.axes) == 2 and len(fig.axes[1].get_lines()) == 4
    assert [name for name, _ in figures.figures_for(doc)] == ["generalization"]


def test_bins_given_as_a_dict_equal_the_toml_file(tmp_path: Path) -> None:
    bins = [{"quantity": "xdot", "edges": [0.1, 0.3]}, {"quantity": "ground_ahead_0.2", "edges": [0.0]}]
    from_dict = hopper.optimize(seeds=1, episodes=2, config={"max_steps": 10, "bins": bins}, policy="feedback")
    from_toml = hopper.optimize(seeds=1, episodes=2, config=_learn_toml(tmp_path), policy="feedback")
    assert from_dict.to_json() == from_toml.to_json()
    with pytest.raises(TypeError, match=r"""config\["bins"\]\[0\]\.edges\[1\] = 'a'"""):
        hopper.optimize(seeds=1, episodes=1, config={"bins": [{"quantity": "xdot", "edges": [0.1, "a"]}]},
                        policy="feedback")
    with pytest.raises(ValueError, match=r"bins\[0\]\.edges\[1\] = 0\.1"):
        hopper.optimize(seeds=1, episodes=1, config={"bins": [{"quantity": "xdot", "edges": [0.2, 0.1]}]},
                        policy="feedback")
    with pytest.raises(ValueError, match="quantity"):
        hopper.optimize(seeds=1, episodes=1, config={"bins": [{"edges": [0.2]}]}, policy="feedback")
