"""hopper.study_robustness: the CLI's document from Python, at a toy size."""

from __future__ import annotations

import json
from pathlib import Path

import hopper
import pytest
from conftest import ROOT, run_cli

VARIANTS = """[[variant]]
name = "nominal"

[[variant]]
name = "weak hip"
[variant.scale]
hip.kp = 0.7
hip.kd = 0.7
"""


def test_the_python_study_is_the_cli_document(tmp_path: Path, hopper_bin: Path) -> None:
    (tmp_path / "v.toml").write_text(VARIANTS)
    (tmp_path / "mpc.toml").write_text("depth = 1\n")
    p = run_cli(hopper_bin, "study", "robustness", "--variants", "v.toml", "--mpc", "mpc.toml",
                "--test-seeds", "1000:1000", "--max-steps", "2", "--out", "r.json", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    cli = json.loads((tmp_path / "r.json").read_text())
    py = hopper.study_robustness(variants=tmp_path / "v.toml", mpc_settings=tmp_path / "mpc.toml",
                                 test_seeds=(1000, 1000), max_steps=2, jobs=1)
    assert py == cli
    assert py["schema"] == hopper._hopper.ROBUSTNESS_SCHEMA
    weak = py["variants"][1]["rows"][1]["prediction_error_m"]
    assert weak["median_m"] > 0.0 and py["variants"][0]["rows"][1]["prediction_error_m"]["max_m"] == 0.0


def test_a_shielded_file_is_the_same_row_from_python_and_the_cli(tmp_path: Path, hopper_bin: Path) -> None:
    (tmp_path / "v.toml").write_text(VARIANTS)
    student = ROOT / "examples" / "policies" / "student.json"
    # Without the ensemble (whose first cycles are the costly part), for the adapting shield and row.
    no_ensemble = ROOT / "examples" / "robustness" / "adapt-no-ensemble.toml"
    p = run_cli(hopper_bin, "study", "robustness", "--variants", "v.toml", "--no-mpc", "--policy", str(student),
                "--shielded", str(student), "--adapt-shielded", str(student), "--adapt", str(no_ensemble),
                "--test-seeds", "1000:1000", "--max-cycles", "2", "--out", "r.json", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    cli = json.loads((tmp_path / "r.json").read_text())
    py = hopper.study_robustness(variants=tmp_path / "v.toml", mpc=False, policies=[student], shielded=[student],
                                 adapt_shielded=[student], adapt=no_ensemble, test_seeds=(1000, 1000), max_cycles=2,
                                 jobs=1)
    assert py == cli
    names = [r["policy"] for r in py["variants"][0]["rows"]]
    assert names == ["student.json", "student.json, shielded (depth 3, on the nominal robot)",
                     "student.json, shielded by the adapting controller (depth 3, from the nominal robot)",
                     "fixed 2.7 Hz", "adapting model-predictive (depth 3, from the nominal robot)"]
    with pytest.raises(TypeError, match="shielded"):
        hopper.study_robustness(shielded="student.json", mpc=False)


def test_bad_arguments_are_named() -> None:
    with pytest.raises(ValueError, match="test_seeds"):
        hopper.study_robustness(test_seeds=(5, 1), mpc=False)
    with pytest.raises(TypeError, match="policies"):
        hopper.study_robustness(policies="c.json", mpc=False)
    with pytest.raises(ValueError, match="max_cycles"):
        hopper.study_robustness(max_cycles=0, mpc=False, test_seeds=(1000, 1000))
    with pytest.raises(TypeError, match="old name of max_cycles"):
        hopper.study_robustness(max_cycles=3, max_steps=3, mpc=False, test_seeds=(1000, 1000))


def test_the_python_study_with_adapt_is_the_cli_document(tmp_path: Path, hopper_bin: Path) -> None:
    (tmp_path / "v.toml").write_text(VARIANTS)
    (tmp_path / "mpc.toml").write_text("depth = 1\n")
    (tmp_path / "adapt.toml").write_text('parameters = ["hip_gain_scale"]\n')
    common = ["--variants", "v.toml", "--mpc", "mpc.toml", "--test-seeds", "1000:1000", "--max-steps", "3", "--no-mpc"]
    for flag, adapt, out in ((["--adapt", "adapt.toml"], tmp_path / "adapt.toml", "a.json"),
                             (["--adapt"], True, "d.json")):
        p = run_cli(hopper_bin, "study", "robustness", *common, *flag, "--out", out, cwd=tmp_path)
        assert p.returncode == 0, p.stderr
        cli = json.loads((tmp_path / out).read_text())
        py = hopper.study_robustness(variants=tmp_path / "v.toml", mpc_settings=tmp_path / "mpc.toml", mpc=False,
                                     test_seeds=(1000, 1000), max_steps=3, jobs=2, adapt=adapt)
        assert py == cli
        rows = py["variants"][1]["rows"]
        policies = [r["policy"] for r in rows]
        assert policies == ["fixed 2.7 Hz", "adapting model-predictive (depth 1, from the nominal robot)"]
        fitted = rows[1]["adaptation"]["parameters"]
        assert fitted == (["hip_gain_scale"] if adapt is not True else
                          ["friction_scale", "hip_gain_scale", "hip_delay_s", "mass_scale"])
    with pytest.raises(TypeError, match="adapt"):
        hopper.study_robustness(adapt=1, mpc=False, test_seeds=(1000, 1000), max_steps=1)
