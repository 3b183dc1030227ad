"""``hopper completions SHELL`` and ``hopper man``: scripts a shell accepts and a page man renders,
both naming the subcommands the CLI has."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest
from conftest import run_cli

SUBCOMMANDS = ("simulate", "optimize", "return-map", "sweep", "fixed-points", "scorecard", "study", "terrain")


@pytest.mark.parametrize("shell", ["bash", "zsh", "fish"])
def test_completions_name_every_subcommand(shell: str, hopper_bin: Path, tmp_path: Path) -> None:
    done = run_cli(hopper_bin, "completions", shell, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    for name in SUBCOMMANDS:
        assert name in done.stdout, f"{shell} completion lacks {name}"
    assert "--omega" in done.stdout or "omega" in done.stdout, "the flags of simulate"
    exe = shutil.which(shell)
    if exe is not None:
        script = tmp_path / f"hopper.{shell}"
        script.write_text(done.stdout)
        # The shell parses the script without running anything (-n: syntax only).
        flags = ["--no-execute"] if shell == "fish" else ["-n"]
        checked = subprocess.run([exe, *flags, str(script)], capture_output=True, text=True)
        assert checked.returncode == 0, checked.stderr


def test_completions_refuse_an_unknown_shell(hopper_bin: Path, tmp_path: Path) -> None:
    done = run_cli(hopper_bin, "completions", "tcsh", cwd=tmp_path)
    assert done.returncode == 2 and "tcsh" in done.stderr


def test_the_man_page_is_roff_naming_the_subcommands(hopper_bin: Path, tmp_path: Path) -> None:
    page = run_cli(hopper_bin, "man", cwd=tmp_path)
    assert page.returncode == 0, page.stderr
    assert any(line.startswith(".TH hopper 1") for line in page.stdout.splitlines()), "a section-1 page"
    for name in SUBCOMMANDS:
        assert name.replace("-", "\\-") in page.stdout, name  # roff writes a hyphen as \-
    written = run_cli(hopper_bin, "man", "--out", "hopper.1", cwd=tmp_path)
    assert written.returncode == 0 and written.stdout == ""
    assert (tmp_path / "hopper.1").read_text() == page.stdout
    again = run_cli(hopper_bin, "man", "--out", "hopper.1", cwd=tmp_path)
    assert again.returncode == 2 and "--out" in again.stderr and "--force" in again.stderr, again.stderr
    forced = run_cli(hopper_bin, "man", "--out", "hopper.1", "--force", cwd=tmp_path)
    assert forced.returncode == 0 and (tmp_path / "hopper.1").read_text() == page.stdout
    groff = shutil.which("groff")
    if groff is None:
        pytest.skip("no groff to render the page")
    # -k: the page is UTF-8 (ω, ẋ), read through preconv as man does.
    render = [groff, "-k", "-man", "-Tutf8", "-ww", str(tmp_path / "hopper.1")]
    shown = subprocess.run(render, capture_output=True, text=True)
    assert shown.returncode == 0 and not shown.stderr, shown.stderr
    text = re.sub(".\b", "", shown.stdout)  # grotty's overstrike bold and underline
    assert "SYNOPSIS" in text and "simulate" in text


def test_man_out_into_a_missing_folder_is_refused(hopper_bin: Path, tmp_path: Path) -> None:
    done = run_cli(hopper_bin, "man", "--out", "no/such/hopper.1", cwd=tmp_path)
    assert done.returncode == 2 and "--out" in done.stderr
