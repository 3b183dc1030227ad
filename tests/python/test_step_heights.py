"""hopper.study_step_heights: the CLI's step-heights document from Python, at a toy size."""

from __future__ import annotations

import json
from pathlib import Path

import hopper
import pytest
from conftest import run_cli


def test_the_step_heights_study_is_the_cli_bytes(tmp_path: Path, hopper_bin: Path) -> None:
    (tmp_path / "learn.toml").write_text("max_steps = 12\nepsilon = 0.5\n")
    p = run_cli(hopper_bin, "study", "step-heights", "--heights=-0.02,0.03", "--runs", "2", "--episodes", "3",
                "--seed", "5", "--y0", "0.04", "--config", "learn.toml", "--jobs", "2", "--out", "st.json",
                cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    cli = (tmp_path / "st.json").read_text(encoding="utf-8")
    cfg = hopper._hopper.campaign_config(None, None, 2, 3, tmp_path / "learn.toml", 5, 0.04, 0.0)
    # The compiled half gives the file's very bytes, on any number of threads.
    assert hopper._hopper.study_step_heights([-0.02, 0.03], cfg, 1) == cli
    doc = hopper.study_step_heights([-0.02, 0.03], runs=2, episodes=3, config={"max_steps": 12, "epsilon": 0.5},
                                    seed=5, y0=0.04, jobs=2)
    assert doc == json.loads(cli)
    assert [r["height"] for r in doc["heights"]] == [-0.02, 0.03]
    assert doc["heights"][1]["terrain"]["edge"][2]["height"] == pytest.approx(0.09)
    # Each height is the campaign of its course: the same runs as optimize on that terrain.
    course = hopper.Terrain.from_toml_str(
        "\n".join(f"[[step]]\nx = {0.6 * i}\nheight = {0.03 * i}" for i in (1, 2, 3)))
    c = hopper.optimize(course, runs=2, episodes=3, config={"max_steps": 12, "epsilon": 0.5}, seed=5, y0=0.04)
    assert doc["heights"][1]["best"]["distance_max"] == max(r.best.distance for r in c.runs)


def test_bad_heights_are_refused_naming_them() -> None:
    with pytest.raises(ValueError, match="height = 0.5"):
        hopper.study_step_heights([0.01, 0.5], runs=1, episodes=1)
    with pytest.raises(ValueError, match="heights"):
        hopper.study_step_heights([], runs=1, episodes=1)
    with pytest.raises(TypeError, match="heights"):
        hopper.study_step_heights("0.01", runs=1, episodes=1)
    with pytest.raises(ValueError, match="runs"):
        hopper.study_step_heights([0.01], runs=0, episodes=1)
