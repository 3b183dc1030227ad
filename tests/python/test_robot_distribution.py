"""Domain randomisation from Python: ``hopper.RobotDistribution`` and the Gymnasium env's
``robot_distribution`` (a robot drawn per reset, the same sequence for the same seed), and a
randomised campaign's file recording its distribution."""

from __future__ import annotations

import json
from pathlib import Path

import hopper
import pytest
from conftest import run_cli

gymnasium = pytest.importorskip("gymnasium")
import hopper.gym  # noqa: E402

DIST = """[[parameter]]
keys = ["ground.mu_stick", "ground.mu_slide"]
scale = { uniform = [0.6, 1.0] }
[[parameter]]
keys = ["hip.kp", "hip.kd"]
scale = { normal = [0.85, 0.05] }
[[parameter]]
keys = ["hip.delay_s"]
value = { uniform = [0.0, 0.03] }
"""


def test_a_seed_gives_the_same_robots_within_their_ranges() -> None:
    d = hopper.RobotDistribution(DIST)
    nominal = d.robot.to_dict()
    assert d.sample(5, 2).to_json() == hopper.RobotDistribution(DIST).sample(5, 2).to_json()
    assert d.sample(5, 2).to_json() != d.sample(5, 3).to_json()
    for i in range(50):
        r = d.sample(5, i).to_dict()
        f = r["ground"]["mu_stick"] / nominal["ground"]["mu_stick"]
        g = r["hip"]["kp"] / nominal["hip"]["kp"]
        assert 0.6 <= f <= 1.0 and 0.7 <= g <= 1.0 and 0.0 <= r["hip"].get("delay_s", 0.0) <= 0.03
        assert d.draws(5, i)[0] == pytest.approx(f, rel=1e-12)


def test_bad_distributions_are_named(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"ground\.mu"):
        hopper.RobotDistribution('[[parameter]]\nkeys = ["ground.mu"]\nscale = { uniform = [0.5, 1.0] }\n')
    with pytest.raises(ValueError, match=r"parameter\[0\]\.value\.uniform"):
        hopper.RobotDistribution('[[parameter]]\nkeys = ["hip.delay_s"]\nvalue = { uniform = [0.03, 0.0] }\n')
    with pytest.raises(OSError):
        hopper.RobotDistribution.from_toml(tmp_path / "missing.toml")
    with pytest.raises(TypeError, match="robot_distribution"):
        gymnasium.make("hopper/Hop-v0", robot_distribution=3)


def test_the_env_draws_a_robot_per_reset_and_the_same_sequence_for_the_same_seed(tmp_path: Path) -> None:
    path = tmp_path / "d.toml"
    path.write_text(DIST)
    env = gymnasium.make("hopper/Hop-v0", robot_distribution=path)

    def robots(seed: int) -> list[str]:
        seen = []
        for k in range(3):
            _, info = env.reset(seed=seed if k == 0 else None)
            seen.append(info["robot"].to_json())
            assert info["robot"].to_json() == hopper.RobotDistribution(DIST).sample(info["robot_seed"]).to_json()
        return seen

    first = robots(4)
    assert len(set(first)) == 3
    assert robots(4) == first
    assert robots(5) != first
    # The episode runs on the robot drawn: a cycle's progress is hopper.simulate's on it, and not
    # on the nominal robot.
    _, info = env.reset(seed=9)
    _, _, _, _, step = env.step(6)
    w = hopper.gym.PAPER_ACTIONS_HZ[6]
    assert step["distance"] == hopper.simulate([w], robot=info["robot"]).outcome["distance"]
    assert step["distance"] != hopper.simulate([w]).outcome["distance"]
    # A reset option turns it off (None) or sets another.
    _, info = env.reset(seed=4, options={"robot_distribution": None})
    assert info == {}


def test_a_randomised_campaign_records_its_distribution(tmp_path: Path, hopper_bin: Path) -> None:
    (tmp_path / "d.toml").write_text(DIST)
    args = ["optimize", "--runs", "2", "--episodes", "3", "--jobs", "1"]
    p = run_cli(hopper_bin, *args, "--robot-distribution", "d.toml", "--out", "r.json", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    p = run_cli(hopper_bin, *args, "--out", "plain.json", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    doc, plain = (json.loads((tmp_path / f).read_text()) for f in ("r.json", "plain.json"))
    assert doc["config"]["robot_distribution"] == json.loads(hopper.RobotDistribution(DIST).to_json())
    assert doc["config_digest"] != plain["config_digest"]
    # Other robots, other outcomes, from the same learner draws.
    assert doc["runs"][0]["distance"] != plain["runs"][0]["distance"]
    p = run_cli(hopper_bin, *args, "--robot-distribution", "missing.toml", "--out", "x.json", cwd=tmp_path)
    assert p.returncode == 2 and "--robot-distribution" in p.stderr
