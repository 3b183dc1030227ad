"""A simulation in Jupyter: ``SimResult._repr_html_`` (outcome, cycles, an inline SVG of the
paths), ``SimResult.to_pandas()``, and ``examples/notebook.ipynb`` executed from top to bottom."""

from __future__ import annotations

import re
import sys

import hopper
import numpy as np
import pytest
from conftest import ROOT


def test_repr_html_shows_the_outcome_and_the_paths() -> None:
    run = hopper.simulate([2.7] * 6)
    page = run._repr_html_()
    assert f"{len(run.cycles)} cycles" in page
    assert f"<td>{run.outcome['status']}</td>" in page
    assert f"<td>{run.outcome['distance']:.4g}</td>" in page
    (svg,) = re.findall(r"<svg .*?</svg>", page)
    lines = re.findall(r'points="([^"]*)"', svg)
    assert len(lines) == 2, "the hip and the foot"
    width = float(re.search(r'width="(\d+)"', svg).group(1))
    height = float(re.search(r'height="(\d+)"', svg).group(1))
    hip = np.array([[float(v) for v in p.split(",")] for p in lines[0].split()])
    assert hip[:, 0].min() >= 0 and hip[:, 0].max() <= width and hip[:, 1].min() >= 0 and hip[:, 1].max() <= height
    # Forward progress is drawn left to right; up is up (SVG's y grows downwards).
    assert (hip[-1, 0] > hip[0, 0]) == (run.x[-1] > run.x[0])
    top = np.argmax(run.y[:: max(1, len(run.x) // 400)])
    assert hip[top, 1] == hip[:, 1].min()


def test_repr_html_without_a_trajectory_says_so() -> None:
    page = hopper.simulate([2.7] * 3, sample_rate=None)._repr_html_()
    assert "<svg" not in page and "no trajectory" in page


def test_to_pandas_holds_one_row_per_cycle_record() -> None:
    pd = pytest.importorskip("pandas")
    run = hopper.simulate([2.5, 2.7, 2.9, 3.1])
    frame = run.to_pandas()
    assert isinstance(frame, pd.DataFrame) and len(frame) == len(run.cycles)
    for i, record in enumerate(run.cycles):
        for key, value in record.items():
            got = frame[key].iloc[i]
            assert (pd.isna(got) if value is None else got == value), (i, key)
    assert list(frame["omega_hz"]) == [c["omega_hz"] for c in run.cycles]


def test_to_pandas_without_pandas_says_how_to_get_it(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "pandas", None)
    with pytest.raises(ImportError, match="pip install"):
        hopper.simulate([2.7] * 2).to_pandas()


def test_the_example_notebook_runs() -> None:
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    pytest.importorskip("pandas")
    pytest.importorskip("matplotlib")
    nb = nbformat.read(ROOT / "examples" / "notebook.ipynb", as_version=4)
    assert all(not c.get("outputs") for c in nb.cells if c.cell_type == "code"), "commit it without outputs"
    where = {"metadata": {"path": str(ROOT)}}
    client = nbclient.NotebookClient(nb, timeout=120, kernel_name="python3", resources=where)
    client.execute()
    shown = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in shown if o.output_type == "error"]
    html = [o["data"]["text/html"] for o in shown if "text/html" in o.get("data", {})]
    assert any("<svg" in h and "hopper.SimResult" in h for h in html), "the run shows itself"
    assert any("image/png" in o.get("data", {}) for o in shown), "the stick figure is drawn"
