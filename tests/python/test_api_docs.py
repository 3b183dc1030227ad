"""The Python API docs (``scripts/python_docs.py``: pdoc over the docstrings and the ``.pyi``)
build without warnings, and every cross-reference in them points at something that exists."""

from __future__ import annotations

import html
import importlib.util
import re
from pathlib import Path

import pytest
from conftest import ROOT

pytest.importorskip("pdoc")
_spec = importlib.util.spec_from_file_location("python_docs", ROOT / "scripts" / "python_docs.py")
python_docs = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(python_docs)


def test_the_reference_check_tells_a_broken_reference_from_a_good_one() -> None:
    assert python_docs.resolves("simulate", "hopper", None)
    assert python_docs.resolves("hopper.figures.stick_figure", "hopper.gym", None)
    assert python_docs.resolves("frequencies", "hopper.gym", "hopper.gym.HopEnv")
    assert python_docs.resolves("observation_space", "hopper.gym", "hopper.gym.HopEnv"), "declared on a base"
    assert python_docs.resolves("SimResult.events", "hopper", None), "a dataclass field"
    assert not python_docs.resolves("simulat", "hopper", None)
    assert not python_docs.resolves("hopper.figures.no_such_figure", "hopper.gym", None)
    assert not python_docs.resolves("Quit", "hopper.servo", None), "not in hopper.servo's namespace..."
    assert python_docs.resolves("Quit", "hopper.servo", None, "hopper.servo.learning"), "...but where learn is"


def test_the_api_docs_build_with_every_reference_resolved(tmp_path: Path) -> None:
    broken = python_docs.build(tmp_path)
    assert broken == [], "\n".join(broken)
    pages = {p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*.html")}
    assert {"hopper.html", "hopper/gym.html", "hopper/servo.html", "hopper/figures.html"} <= pages
    # The compiled module's page carries the .pyi's signatures (the runtime has no annotations).
    page = html.unescape(re.sub(r"<[^>]+>", "", (tmp_path / "hopper" / "_hopper.html").read_text()))
    assert "def preset(name: str) -> Robot" in " ".join(page.split())
