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
from conftest import ROOT, run_cli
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
    assert len(doc["runs"][0]["q"]) == 6 and doc["runs"][0]["greedy"]["cycles"] >= 0
    # The open-loop default is unchanged, and a wrong name is a ValueError naming it.
    assert "policy" not in hopper.optimize(seeds=1, episodes=1, config={"max_steps": 4}).config
    with pytest.raises(ValueError, match="fedback"):
        hopper.optimize(seeds=1, episodes=1, policy="fedback")


def test_a_python_campaign_over_several_terrains_equals_the_cli_bytes(tmp_path: Path, hopper_bin: Path) -> None:
    terrains = [hopper.Terrain.random(seed=s, kind="mixed", max_height=0.02) for s in (3, 4)]
    for i, t in enumerate(terrains):
        (tmp_path / f"t{i}.toml").write_text(t.to_toml())
    learn = _learn_toml(tmp_path)
    p = run_cli(hopper_bin, "optimize", "--policy", "feedback", "--runs", "2", "--episodes", "4", "--config",
                str(learn), "--terrain", "t0.toml", "--terrain", "t1.toml", "--out", "fb.json", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    c = hopper.optimize(terrains, runs=2, episodes=4, config=learn, policy="feedback", jobs=2)
    assert c.to_json().encode() == (tmp_path / "fb.json").read_bytes()
    assert len(c.config["extra_terrains"]) == 1 and c.config["terrain"] == json.loads(terrains[0].to_json())
    # One terrain in a list is that terrain; none is refused.
    assert hopper.optimize(terrains[:1], runs=1, episodes=1).to_json() == \
        hopper.optimize(terrains[0], runs=1, episodes=1).to_json()
    with pytest.raises(ValueError, match=r"terrain = \[\]"):
        hopper.optimize([], runs=1, episodes=1)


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


def test_policy_info_is_the_loaders_answer_on_real_files(tmp_path: Path) -> None:
    ol, fb = tmp_path / "ol.json", tmp_path / "fb.json"
    hopper.optimize(seeds=2, episodes=2, config={"max_steps": 4}).save(ol)
    hopper.optimize(seeds=2, episodes=2, config=_learn_toml(tmp_path), policy="feedback").save(fb)
    doc = json.loads(ol.read_text())
    info = hopper._hopper.policy_info(ol.read_text(), 1)
    assert (info["kind"], info["open_loop"], info["run"]) == ("open_loop", True, 1)
    assert info["omegas"] == doc["runs"][1]["best"]["policy"]
    assert info["distance"] == doc["runs"][1]["best"]["distance"]
    assert info["start"] == doc["config"]["start"]
    assert json.loads(info["robot"].to_json()) == doc["config"]["robot"]
    info = hopper._hopper.policy_info(fb.read_text())
    assert (info["kind"], info["open_loop"], info["omegas"]) == ("feedback", False, None)
    with pytest.raises(ValueError, match='schema = "hopper.sweep/1"'):
        hopper._hopper.policy_info('{"schema": "hopper.sweep/1"}')
    with pytest.raises(ValueError, match="run = 7"):
        hopper._hopper.policy_info(ol.read_text(), 7)


SCRIPTS = Path(__file__).resolve().parents[2] / "scripts"


def _linear_script():
    sys.path.insert(0, str(SCRIPTS))
    try:
        import train_linear_cmaes
    finally:
        sys.path.remove(str(SCRIPTS))
    return train_linear_cmaes


def test_a_linear_policy_file_replays_to_its_recorded_distance(tmp_path: Path, hopper_bin: Path) -> None:
    lin = _linear_script()
    # Weights that make the frequency follow the state: the replay must compute every cycle's
    # frequency as the script did, bit for bit, or the chaotic gait drifts apart.
    w = [-0.05, 0.08, -0.06, 0.04, -0.03, -0.13, -0.05, -0.14, 0.0, -0.17, -0.16, 0.22, 0.2]
    terrain = hopper.Terrain.random(seed=3, kind="mixed", max_height=0.02)
    doc = lin.document(w, terrain, {"optimiser": "none", "episodes": 0, "settings": {}}, y0=0.035, xdot0=0.05)
    assert doc["replay"]["cycles"] >= 10, doc["replay"]
    path = tmp_path / "lin.json"
    path.write_text(json.dumps(doc))
    p = run_cli(hopper_bin, "simulate", "--policy", str(path), "--out", "r.json", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    r = json.loads((tmp_path / "r.json").read_text())
    assert r["outcome"]["distance"] == doc["replay"]["distance"]
    assert r["outcome"]["cycles_completed"] == doc["replay"]["cycles"]
    assert r["outcome"]["status"] == doc["replay"]["outcome"]
    # The frequencies were not constant: the policy read the state.
    assert len({round(w, 9) for w in r["policy"]}) > 3, r["policy"]
    # The servo refuses it: it senses no state.
    with pytest.raises(ValueError, match="linear policy.*no state sensing"):
        servo.load_policy(path)


def test_the_generalization_study_document_tabulates_and_draws(tmp_path: Path, hopper_bin: Path) -> None:
    from hopper import figures

    p = run_cli(hopper_bin, "study", "generalization", "--train-seeds", "0:1", "--test-seeds", "1000:1004",
                "--max-steps", "4", "--runs", "1", "--episodes", "2", "--fb-episodes", "2",
                "--retrain-terrains", "2", "--jobs", "2", "--out", "gen.json", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    out = tmp_path / "gen.json"
    doc = json.loads(out.read_text())
    assert doc["schema"] == "hopper.generalization/5" == hopper._hopper.GENERALIZATION_SCHEMA
    # Python runs the same study through the same core: the CLI's bytes.
    py = hopper._hopper.study_generalization(None, (0, 1), (1000, 1004), 0.05, 4, 1, 2, 2, 2, 0, None, [], True,
                                             None, None, 2)
    assert py == out.read_text(encoding="utf-8")
    assert hopper.study_generalization(train_seeds=(0, 1), test_seeds=(1000, 1004), max_steps=4, runs=1, episodes=2,
                                       feedback_episodes=2, retrain_terrains=2, reuse=out) == doc
    # A shielded row, added by either shell over the reused rows, is the same row.
    student = f"sh={ROOT / 'examples' / 'policies' / 'student.json'}"
    p = run_cli(hopper_bin, "study", "generalization", "--train-seeds", "0:1", "--test-seeds", "1000:1004",
                "--max-steps", "4", "--runs", "1", "--episodes", "2", "--fb-episodes", "2",
                "--retrain-terrains", "2", "--reuse", "gen.json", "--shielded", student, "--out", "sh.json",
                cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    sh = hopper.study_generalization(train_seeds=(0, 1), test_seeds=(1000, 1004), max_steps=4, runs=1, episodes=2,
                                     feedback_episodes=2, retrain_terrains=2, reuse=out, shielded=[student])
    assert sh == json.loads((tmp_path / "sh.json").read_text())
    assert sh["methods"][-2]["key"] == "sh" and sh["methods"][-2]["shield"] == doc["controller"]
    with pytest.raises(ValueError, match="shielded: needs the controller"):
        hopper.study_generalization(mpc=False, shielded=[student])
    assert len(doc["methods"]) == 5
    # The floor is the action-set frequency with the most steps on the training terrains (the
    # first of equals), and its test scores are plain replays.
    train = [hopper.Terrain.random(seed=s, kind="mixed", max_height=0.05 * (s % 5 + 1) / 5) for s in (0, 1)]
    actions = [1.5, 1.7, 1.9, 2.1, 2.3, 2.5, 2.7, 2.9, 3.1, 3.3]
    means = [sum(hopper.run_episode([w] * 4, terrain=t).steps_completed for t in train) for w in actions]
    best = actions[means.index(max(means))]
    fixed = doc["methods"][0]
    assert fixed["name"] == f"fixed {best} Hz (floor)"
    t = hopper.Terrain.random(seed=1002, kind="mixed", max_height=0.05 * 3 / 5)
    assert fixed["test"][2]["distance"] == hopper.run_episode([best] * 4, terrain=t).distance
    proc = subprocess.run([sys.executable, str(SCRIPTS / "study_generalization.py"), str(out)],
                          capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 0, proc.stderr
    assert "| method | perturbed starts |" in proc.stdout and "Fig. 7, 9 cm" in proc.stdout
    assert "of the controller: steps / distance" in proc.stdout
    fig = figures.generalization(out)
    assert len(fig.axes) == 2 and len(fig.axes[1].get_lines()) == 5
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


@pytest.mark.parametrize("flags, words", [
    (["--out", "no-such-folder/linear.json"], "--out no-such-folder/linear.json: folder no-such-folder does not exist"),
    (["--train-seeds", "0-99"], "--train-seeds = '0-99': expected FIRST:LAST"),
    (["--train-seeds", "0:1", "--batch", "3"], "--batch = 3: more than the 2 terrains of --train-seeds"),
    (["--generations", "0"], "--generations = 0: must be in 1..="),
    (["--max-height", "-1"], "--max-height = -1: must be a finite positive number"),
])
def test_train_linear_cmaes_refuses_bad_flags_before_training(tmp_path: Path, flags, words) -> None:
    # Refused before the optimiser is even imported: no cmaes needed.
    proc = subprocess.run([sys.executable, str(SCRIPTS / "train_linear_cmaes.py"), "--generations", "1", "--batch",
                           "2", *flags], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 2, proc.stderr
    assert words in proc.stderr and "Traceback" not in proc.stderr and "generation 0" not in proc.stderr, proc.stderr


@pytest.mark.parametrize("script, flags, words", [
    ("robot_learning_study.py", ["--campaign-seeds", "0"], "--campaign-seeds = 0: must be in 1..="),
    ("search_bins.py", ["--train-seeds", "x"], "--train-seeds = 'x': expected FIRST:LAST"),
    ("search_bins.py", ["--val-seeds", "5:1"], "--val-seeds = 5:1: needs 0 <= FIRST <= LAST"),
    ("study_generalization.py", ["study.json"], "study.json: not JSON"),
    ("study_generalization.py", ["missing.json"], "No such file or directory"),
])
def test_the_scripts_bad_flags_are_one_line_errors(tmp_path: Path, script, flags, words) -> None:
    (tmp_path / "study.json").write_text("{not json")
    proc = subprocess.run([sys.executable, str(SCRIPTS / script), *flags], cwd=tmp_path, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    # One error line (after argparse's usage, for a flag).
    assert words in proc.stderr.strip().splitlines()[-1] and "Traceback" not in proc.stderr, proc.stderr
