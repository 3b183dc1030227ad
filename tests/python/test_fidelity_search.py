"""scripts/fidelity_search.py: its hypervolume and frontier against hand-computed answers, and a
three-trial study that resumes from its storage (skipped without optuna)."""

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
