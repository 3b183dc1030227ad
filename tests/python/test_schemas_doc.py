"""docs/schemas.md lists every schema tag the crates and the Python package write, at its
current revision."""

from __future__ import annotations

import re

from conftest import ROOT


def _tags_in_code() -> set[str]:
    rust = "".join(p.read_text() for p in (ROOT / "crates").glob("*/src/**/*.rs"))
    python = "".join(p.read_text() for p in (ROOT / "crates" / "hopper-py" / "python").rglob("*.py"))
    tags = set(re.findall(r'pub const [A-Z_]*SCHEMA: &str = "(hopper\.[^"]+)"', rust))
    tags |= set(re.findall(r'^[A-Z_]*SCHEMA = "(hopper\.[^"]+)"', python, flags=re.M))
    return tags


def test_every_schema_tag_has_its_row() -> None:
    table = (ROOT / "docs" / "schemas.md").read_text()
    documented = set(re.findall(r"^\| `(hopper\.[^`]+)` \|", table, flags=re.M))
    tags = _tags_in_code()
    assert len(tags) >= 10 and "hopper.sim/2" in tags, tags
    assert tags == documented, f"in the code only: {tags - documented}; in the table only: {documented - tags}"


def test_every_tag_written_separates_its_words_by_hyphens() -> None:
    scripts = "".join(p.read_text() for d in ("scripts", "benches") for p in (ROOT / d).glob("*.py"))
    written = set(re.findall(r'(?:^SCHEMA = |"schema": )"(hopper\.[^"]+)"', scripts, flags=re.M))
    assert {"hopper.work-precision/2", "hopper.fidelity-search/2"} <= written, written
    for tag in _tags_in_code() | written:
        assert re.fullmatch(r"hopper\.[a-z]+(-[a-z]+)*/[1-9][0-9]*", tag), tag
