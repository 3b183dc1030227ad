"""docs/MODEL.md is the whole model spec: every "MODEL.md §N" the code and the docs cite is one
of its numbered sections, and nothing points to a copy of it outside the repository."""

from __future__ import annotations

import os
import re
from pathlib import Path

from conftest import ROOT

# The files a citation may sit in: source, scripts, configuration and prose.
SUFFIXES = {".rs", ".py", ".pyi", ".toml", ".md", ".sh", ".ipynb"}
# Build outputs, environments and caches are not the repository's own text.
SKIP = {"target", ".venv", ".git", "dist", "__pycache__", "node_modules", ".pytest_cache", ".ruff_cache"}

# "MODEL.md §5", "MODEL.md §4–5", "MODEL.md §1-3", "MODEL.md's §7" (spaces optional).
CITATION = re.compile(r"MODEL\.md(?:`|'s)? ?§ ?(\d+)(?: ?[–-] ?§?(\d+))?")
HEADING = re.compile(r"^## (\d+)\. \S", flags=re.M)


def _repository_files() -> list[Path]:
    files = []
    for folder, dirs, names in os.walk(ROOT):
        # Prune in place so that build folders are never walked.
        dirs[:] = [d for d in dirs if d not in SKIP and not d.startswith(("mutants.out", "test-venv"))]
        for name in names:
            path = Path(folder) / name
            if path.suffix in SUFFIXES and path != Path(__file__).resolve():
                files.append(path)
    return files


def _cited_sections() -> dict[int, list[str]]:
    cited: dict[int, list[str]] = {}
    for path in _repository_files():
        for match in CITATION.finditer(path.read_text(errors="replace")):
            first = int(match.group(1))
            last = int(match.group(2) or first)
            for n in range(first, last + 1):
                cited.setdefault(n, []).append(str(path.relative_to(ROOT)))
    return cited


def test_citation_pattern_reads_single_sections_and_ranges() -> None:
    found = [m.groups() for m in CITATION.finditer("MODEL.md §3, MODEL.md §4–5, `MODEL.md` §7, MODEL.md §1-3")]
    assert found == [("3", None), ("4", "5"), ("7", None), ("1", "3")]


def test_every_cited_section_is_a_heading_of_model_md() -> None:
    headings = {int(n) for n in HEADING.findall((ROOT / "docs" / "MODEL.md").read_text())}
    cited = _cited_sections()
    # The code cites the spec in dozens of places: an empty scan would prove nothing.
    assert sum(len(where) for where in cited.values()) >= 30, cited
    assert {1, 3, 4, 5, 6, 7} <= set(cited), sorted(cited)
    missing = {n: sorted(set(where)) for n, where in cited.items() if n not in headings}
    assert not missing, f"cited but not a section of docs/MODEL.md: {missing}"
    # Sections are numbered 1, 2, … without a gap, so a citation cannot fall between them.
    assert sorted(headings) == list(range(1, len(headings) + 1)), sorted(headings)


def test_nothing_points_to_a_model_spec_outside_the_repository() -> None:
    outside = re.compile(r"shared/MODEL\.md|\.\./shared/")
    pointing = [str(p.relative_to(ROOT)) for p in _repository_files() if outside.search(p.read_text(errors="replace"))]
    assert pointing == [], pointing
