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
