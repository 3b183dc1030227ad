"""scripts/fidelity_search.py: its hypervolume and frontier against hand-computed answers, and a
three-trial study that resumes from its storage, and the validation of its frontier (skipped
without optuna)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import hopper
import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "fidelity_search.py"


def _script():
    spec = importlib.util.spec_from_file_location("fidelity_search", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_hypervolume_of_boxes():
    fs = _script()
    ref = (0.0, 0.0, 0.0)
    assert fs.hypervolume([[1.0, 2.0, 3.0]], ref) == pytest.approx(6.0)
    # Two overlapping boxes: 2·1·1 + 1·2·1 − their 1·1·1 overlap.
    assert fs.hypervolume([[2.0, 1.0, 1.0], [1.0, 2.0, 1.0]], ref) == pytest.approx(3.0)
    # A dominated point adds nothing; a point below the reference counts from it.
    assert fs.hypervolume([[2.0, 2.0, 2.0], [1.0, 1.0, 1.0], [-1.0, 5.0, 5.0]], ref) == pytest.approx(8.0)
    # Boxes at different heights: 1·1·2 + (2·2 − 1·1)·... computed by inclusion–exclusion.
    a, b = [1.0, 1.0, 2.0], [2.0, 2.0, 1.0]
    assert fs.hypervolume([a, b], ref) == pytest.approx(2.0 + 4.0 - 1.0)


def test_pareto_keeps_the_undominated():
    fs = _script()
    pts = [[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.5, 0.5, 0.0], [0.4, 0.4, 0.0], [0.0, 1.0, 0.0]]
    assert fs.pareto(pts) == [0, 1, 2, 4]


def test_calibrated_point_is_the_calibrated_preset():
    fs = _script()
    robot = hopper.Robot.preset("paper").replace(**fs.overrides(fs.PRESET_POINTS["calibrated"]))
    got, want = robot.to_dict(), hopper.Robot.preset("calibrated").to_dict()
    got.pop("preset", None), want.pop("preset", None)
    got.pop("name", None), want.pop("name", None)
    for section in want:
        for k, v in want[section].items():
            if isinstance(v, float):
                assert got[section][k] == pytest.approx(v, rel=1e-12, abs=1e-15), (section, k)
            else:
                assert got[section][k] == v, (section, k)


def test_a_tiny_study_resumes(tmp_path):
    pytest.importorskip("optuna")
    fs = _script()
    storage = f"sqlite:///{tmp_path / 's.db'}"
    assert fs.main(["search", "--storage", storage, "--trials", "2", "--random", "2", "--population", "4"]) == 0
    assert fs.main(["search", "--storage", storage, "--trials", "3", "--random", "2", "--population", "4"]) == 0
    out = tmp_path / "s.json"
    assert fs.main(["export", "--storage", storage, "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert len(doc["trials"]) == 3
    # The two presets went first; the stored margins are the candidate's scorecard.
    cal = doc["trials"][1]
    assert cal["params"] == fs.PRESET_POINTS["calibrated"]
    robot = hopper.Robot.preset("paper").replace(**cal["overrides"])
    card = hopper.scorecard(robot, random=2, return_map=False)
    assert cal["margins"] == pytest.approx(card["margins"])
    assert set(doc["pareto"]) <= {t["number"] for t in doc["trials"]}


def test_validation_scores_each_robot_once_and_adds_to_its_file(tmp_path):
    pytest.importorskip("optuna")
    fs = _script()
    storage = f"sqlite:///{tmp_path / 's.db'}"
    assert fs.main(["search", "--storage", storage, "--trials", "2", "--random", "2", "--population", "4"]) == 0
    search = tmp_path / "s.json"
    assert fs.main(["export", "--storage", storage, "--out", str(search)]) == 0
    doc = json.loads(search.read_text())
    # NSGA-II may propose a point again: the same robot under a second number, on the frontier.
    first = doc["trials"][0]
    doc["trials"].append({**first, "number": 99})
    doc["pareto"] = [t["number"] for t in doc["trials"]]
    search.write_text(json.dumps(doc))
    out = tmp_path / "v.json"
    common = ["validate", "--search", str(search), "--out", str(out), "--no-presets", "--sets", "2", "--random", "2",
              "--resamples", "0"]
    assert fs.main([*common, "--top", "1"]) == 0
    one = json.loads(out.read_text())["candidates"]
    assert len(one) == 1 and len(one[0]["sets"]) == 2
    assert fs.main([*common, "--top", "5", "--add"]) == 0
    both = json.loads(out.read_text())["candidates"]
    names = [c["name"] for c in both]
    # The copy is left out, the robot already validated is kept as it was, the other is added.
    assert "trial 99" not in names and len(names) == 2 == len(set(names))
    assert both[0] == one[0]
    # The two sets are independent draws: different sequences, so the claim-7 shares are
    # measured on different samples, and each set's verdicts are the scorecard's.
    other = both[1]
    robot = hopper.Robot.preset("paper").replace(**other["overrides"])
    card = hopper.scorecard(robot, random=2, first=2, return_map=True, resamples=0, seed=3)
    assert other["sets"][1]["margins"] == pytest.approx(card["margins"])
    assert other["claims_met_robustly"] == sum(all(s["met"][k] for s in other["sets"]) for k in other["sets"][0]["met"])


def test_the_defaults_write_under_the_current_folder_never_into_the_repository(tmp_path, monkeypatch):
    pytest.importorskip("optuna")
    import subprocess
    import sys

    # Without docs/calibration here, the default storage is refused in one line.
    proc = subprocess.run([sys.executable, str(SCRIPT), "export"], cwd=tmp_path, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert "folder docs/calibration does not exist here" in proc.stderr and "Traceback" not in proc.stderr
    fs = _script()
    repo_file = SCRIPT.parents[1] / "docs" / "calibration" / "fidelity-search.json"
    before = repo_file.read_bytes() if repo_file.exists() else None
    (tmp_path / "docs" / "calibration").mkdir(parents=True)
    monkeypatch.chdir(tmp_path)
    storage = "sqlite:///docs/calibration/fidelity.db"
    assert fs.main(["search", "--storage", storage, "--trials", "2", "--random", "2", "--population", "4"]) == 0
    assert fs.main(["export"]) == 0
    assert len(json.loads((tmp_path / "docs" / "calibration" / "fidelity-search.json").read_text())["trials"]) == 2
    assert (repo_file.read_bytes() if repo_file.exists() else None) == before


@pytest.mark.parametrize("flag, value, words", [("--trials", "0", "--trials = 0: must be in 1..="),
                                                ("--random", "x", "--random = 'x': expected a whole number"),
                                                ("--until", "nan", "--until = nan: must be a finite positive")])
def test_bad_flags_are_named(tmp_path, flag, value, words):
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, str(SCRIPT), "search", f"{flag}={value}"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and words in proc.stderr and "Traceback" not in proc.stderr, proc.stderr
