"""The built wheel, as a user without Rust gets it: installed into a fresh virtual environment
whose PATH has no cargo, its ``hopper`` command is the cargo-built CLI (same output bytes) and the
README's Python examples run as written. Also the ``hopper`` console script under Ctrl-C.

The fresh-venv tests run when ``$HOPPER_WHEEL`` names the wheel (``scripts/test.sh`` builds it
once with ``scripts/build_wheel.sh`` and sets it); the console-script tests run wherever the
wheel is installed into the test environment itself."""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import venv
from importlib import metadata
from pathlib import Path

import hopper
import pytest
from conftest import ROOT

WHEEL = os.environ.get("HOPPER_WHEEL")
needs_wheel = pytest.mark.skipif(not WHEEL, reason="HOPPER_WHEEL (the built wheel) not set")
# The console script installed beside this interpreter, when the test environment holds the wheel.
SCRIPT = Path(sys.executable).with_name("hopper")
needs_script = pytest.mark.skipif(not SCRIPT.exists(), reason="the hopper console script is not installed here")


def _readme_blocks(lang: str, start: str, end: str) -> list[str]:
    """The README's fenced ``lang`` blocks between the headings `start` and `end`."""
    text = (ROOT / "README.md").read_text()
    section = text[text.index(start) : text.index(end)]
    return re.findall(rf"```{lang}\n(.*?)```", section, flags=re.S)


@pytest.fixture(scope="module")
def fresh(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    """A fresh venv holding only the wheel (with its gym and figures extras); the environment
    to run in it: PATH is the venv's bin and the system folders, which hold no cargo."""
    root = tmp_path_factory.mktemp("wheel-venv")
    venv.create(root / "venv", with_pip=True)
    bin_dir = root / "venv" / "bin"
    path = os.pathsep.join([str(bin_dir), "/usr/bin", "/bin"])
    assert shutil.which("cargo", path=path) is None, "cargo is on the fresh venv's PATH"
    env = {"PATH": path, "HOME": str(root), "LANG": "C.UTF-8", "MPLBACKEND": "Agg"}
    pip = [str(bin_dir / "python"), "-m", "pip", "install", "--quiet", "--disable-pip-version-check"]
    # pip keeps the user's HOME, so its download cache serves the dependencies.
    pip_env = {**os.environ, "PATH": path}
    done = subprocess.run([*pip, f"{WHEEL}[gym,figures]"], env=pip_env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return env


def _run(env: dict[str, str], *args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(list(args), env=env, cwd=cwd, capture_output=True, text=True, timeout=600)


@needs_wheel
def test_the_wheel_is_abi3_and_named_for_the_index() -> None:
    name = Path(WHEEL).name
    assert name.startswith("hopper_sim-" + hopper.__version__ + "-"), name
    assert "-cp39-abi3-" in name, "one wheel for every CPython >= 3.9"


@needs_wheel
def test_the_wheels_cli_is_the_cargo_cli(fresh: dict[str, str], hopper_bin: Path, tmp_path: Path) -> None:
    version = _run(fresh, "hopper", "--version", cwd=tmp_path)
    assert version.returncode == 0, version.stderr
    cargo_version = _run(fresh, str(hopper_bin), "--version", cwd=tmp_path)
    assert version.stdout == cargo_version.stdout == f"hopper {hopper.__version__}\n"

    args = ("simulate", "--omega", "2.7", "--cycles", "5")
    summary = _run(fresh, "hopper", *args, cwd=tmp_path)
    assert summary.returncode == 0, summary.stderr
    assert summary.stdout == _run(fresh, str(hopper_bin), *args, cwd=tmp_path).stdout
    assert "5" in summary.stdout
    for who, exe in (("wheel", "hopper"), ("cargo", str(hopper_bin))):
        done = _run(fresh, exe, *args, "--out", f"{who}.json", cwd=tmp_path)
        assert done.returncode == 0, done.stderr
    assert (tmp_path / "wheel.json").read_bytes() == (tmp_path / "cargo.json").read_bytes()

    bad = _run(fresh, "hopper", "simulate", "--omega", "-1", cwd=tmp_path)
    assert bad.returncode == 2 and "--omega" in bad.stderr, bad.stderr


@needs_wheel
def test_the_module_and_the_gym_import_without_rust(fresh: dict[str, str], tmp_path: Path) -> None:
    code = "import hopper, hopper.gym; print(hopper.__version__, hopper.__file__)"
    done = _run(fresh, "python", "-c", code, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    version, where = done.stdout.split()
    assert version == hopper.__version__
    assert "wheel-venv" in where, f"imported {where}, not the wheel's copy"


@needs_wheel
def test_the_readmes_python_examples_run_as_written(fresh: dict[str, str], tmp_path: Path) -> None:
    blocks = _readme_blocks("python", "## Python", "## Run it on the robot")
    assert len(blocks) >= 2, "the README's Python and Gymnasium examples"
    for i, code in enumerate(blocks):
        done = _run(fresh, "python", "-c", code, cwd=tmp_path)
        assert done.returncode == 0, f"README Python block {i}:\n{code}\n{done.stderr}"
    assert (tmp_path / "results.json").exists() and (tmp_path / "fig5.png").exists()


@needs_wheel
def test_the_readmes_simulate_and_terrain_lines_run_as_written(fresh: dict[str, str], tmp_path: Path) -> None:
    """The README's command-line lines that stand alone and take seconds (the rest are campaigns)."""
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    (block,) = _readme_blocks("sh", "## The command line", "Robots are TOML files")
    lines = [line.split("  #")[0].split() for line in block.splitlines()]
    cheap = [w for w in lines if w[:2] in (["hopper", "simulate"], ["hopper", "terrain"]) and "--policy" not in w]
    assert len(cheap) >= 3
    for words in cheap:
        done = _run(fresh, *words, cwd=tmp_path)
        assert done.returncode == 0, f"{' '.join(words)}: {done.stderr}"
    assert (tmp_path / "s.json").exists() and (tmp_path / "s.csv").exists() and (tmp_path / "t.toml").exists()


def test_the_distribution_and_the_module_have_one_version() -> None:
    try:
        dist = metadata.version("hopper-sim")
    except metadata.PackageNotFoundError:
        pytest.skip("hopper-sim is not installed as a distribution here")
    assert dist == hopper.__version__


@needs_script
def test_the_console_script_is_the_cli(hopper_bin: Path, tmp_path: Path) -> None:
    for args in (["--version"], ["simulate", "--omega", "2.7", "--cycles", "3"], ["sweep", "--omega", "x"]):
        ours = subprocess.run([str(SCRIPT), *args], cwd=tmp_path, capture_output=True, text=True)
        cargo = subprocess.run([str(hopper_bin), *args], cwd=tmp_path, capture_output=True, text=True)
        assert (ours.returncode, ours.stdout, ours.stderr) == (cargo.returncode, cargo.stdout, cargo.stderr), args


def _sigint_default() -> None:
    # The child must see Ctrl-C even when the test runner runs in the background (SIGINT ignored).
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@needs_script
@pytest.mark.parametrize("which", ["console-script", "cargo"])
def test_ctrl_c_checkpoints_a_campaign_under_python_as_under_cargo(
    which: str, hopper_bin: Path, tmp_path: Path
) -> None:
    exe = str(SCRIPT) if which == "console-script" else str(hopper_bin)
    args = [exe, "optimize", "--runs", "400", "--episodes", "100", "--jobs", "1", "--out", "part.json"]
    proc = subprocess.Popen(args, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_sigint_default)
    try:
        seen = []
        for line in proc.stderr:
            seen.append(line)
            if "run" in line and "done" in line:
                break
        proc.send_signal(signal.SIGINT)
        _, rest = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    err = "".join(seen) + rest
    assert proc.returncode == 130, err
    assert "interrupted" in err and "--resume" in err, err
    part = json.loads((tmp_path / "part.json").read_text())
    assert part["partial"] is True and 0 < len(part["runs"]) < 400
