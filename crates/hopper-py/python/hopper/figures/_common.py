"""What every figure shares: the documents' schema tags, reading a document, new or given axes,
and saving."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

try:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
except ImportError as exc:  # pragma: no cover - exercised by a test that hides matplotlib
    raise ImportError(
        "hopper.figures needs matplotlib, an optional dependency: pip install hopper-sim[figures]"
    ) from exc

from .. import _hopper
from ..servo import LOG_SCHEMA

SIM = _hopper.SIM_SCHEMA
CAMPAIGN = _hopper.CAMPAIGN_SCHEMA
CAMPAIGNS = tuple(_hopper.CAMPAIGN_SCHEMAS)  # the older campaign files draw too
RETURN_MAP = _hopper.RETURN_MAP_SCHEMA
SWEEP = _hopper.SWEEP_SCHEMA
STUDY = _hopper.STUDY_SCHEMA
SERVO_LOG = LOG_SCHEMA
GENERALIZATION = _hopper.GENERALIZATION_SCHEMA
GENERALIZATIONS = (GENERALIZATION, "hopper.generalization/4", "hopper.generalization/3")  # older files draw too
OLDER = dict(_hopper.OLDER_SCHEMAS)  # an older tag still read: the current tag of its kind


def cycles(d: Mapping[str, Any], key: str) -> Any:
    """``d[key]`` of a ``cycles`` key (``cycles``, ``cycles_mean``, ``median_cycles``,
    ``max_cycles``, …), or the same entry under its older name (``steps``, ``steps_mean``,
    ``median_steps``, ``max_steps``, …) in a document of an older revision."""
    return d[key] if key in d else d[key.replace("cycles", "steps")]


def current(tag: Any) -> Any:
    """The current tag of the kind ``tag`` is an older revision of (``OLDER``), else ``tag``."""
    return OLDER.get(tag, tag) if isinstance(tag, str) else tag

GAIT_COLOURS = {1: "tab:blue", 2: "tab:red"}
_SAVE_SUFFIXES = {".png", ".svg", ".pdf", ".jpg", ".jpeg", ".eps", ".ps", ".tif", ".tiff", ".webp"}


class FigureError(ValueError):
    """A document that cannot be drawn: wrong schema, missing data or malformed values."""


def load(doc: Any) -> dict[str, Any]:
    """The document as a dict: a dict itself, a JSON file path, JSON text, or ``obj.to_json()``."""
    if isinstance(doc, Mapping):
        return dict(doc)
    if hasattr(doc, "to_json") and callable(doc.to_json):
        doc = doc.to_json()
        if isinstance(doc, Mapping):
            return dict(doc)
    if isinstance(doc, str) and doc.lstrip().startswith("{"):
        parsed = json.loads(doc)
    elif isinstance(doc, (str, os.PathLike)):
        with open(doc, encoding="utf-8") as fh:
            parsed = json.load(fh)
    else:
        raise TypeError(f"expected a document (dict, path or JSON text), got {type(doc).__name__}")
    if not isinstance(parsed, dict):
        raise FigureError(f"expected a JSON object, got {type(parsed).__name__}")
    return parsed


def _doc(doc: Any, schema: str) -> dict[str, Any]:
    d = load(doc)
    found = d.get("schema")
    if current(found) != schema and not (schema == CAMPAIGN and found in CAMPAIGNS) and not (
        schema == GENERALIZATION and found in GENERALIZATIONS
    ):
        raise FigureError(f"expected a {schema!r} document, got schema {found!r}")
    return d


def _new_figure(nrows: int = 1, ncols: int = 1, figsize: tuple[float, float] = (6.4, 4.8), **kw: Any):
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False, **kw)
    return fig, list(axes.ravel())


def _axes(ax: Any, n: int, figsize: tuple[float, float], **kw: Any):
    """(figure, list of n axes): new ones if ``ax`` is None, else the given axes."""
    if ax is None:
        return _new_figure(n, 1, figsize=figsize, **kw) if n > 1 else _new_figure(figsize=figsize)
    axes = list(ax) if isinstance(ax, (list, tuple, np.ndarray)) else [ax]
    if len(axes) != n:
        raise ValueError(f"ax: expected {n} axes, got {len(axes)}")
    return axes[0].figure, axes


def save(fig: Figure, out: str | os.PathLike[str]) -> list[Path]:
    """Saves ``fig`` to ``out`` (its suffix picks the format; no suffix: ``.png`` and ``.svg``).

    Creates missing parent folders and returns the paths written.
    """
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    paths = [path] if path.suffix.lower() in _SAVE_SUFFIXES else [Path(f"{path}.png"), Path(f"{path}.svg")]
    for p in paths:
        fig.savefig(p, dpi=150)
    return paths


def _finish(fig: Figure, out: str | os.PathLike[str] | None) -> Figure:
    if out is not None:
        save(fig, out)
    return fig


def _legend(ax: Any) -> None:
    """A legend if anything in ``ax`` has a label."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="best", fontsize="small")


def _float_array(values: Iterable[Any]) -> np.ndarray:
    """Floats, with JSON null (None) as NaN."""
    return np.array([math.nan if v is None else float(v) for v in values], dtype=float)


def _fmt(v: Any) -> str:
    return f"{float(v):.3g}" if isinstance(v, (int, float)) else "?"


def _run_index(d: Mapping[str, Any], run: int | None) -> int:
    """The list position of run index ``run`` (None: the summary's best run), by the rule
    every reader of a campaign shares (:func:`hopper._hopper.select_run`)."""
    runs = d["runs"]
    if not runs:
        raise FigureError("the campaign has no runs")
    summary = d.get("summary")
    best_run = int(summary["best_run"]) if isinstance(summary, Mapping) else None
    try:
        return _hopper.select_run([int(r["seed"]) for r in runs], best_run, run)
    except ValueError as exc:
        raise FigureError(str(exc)) from None
