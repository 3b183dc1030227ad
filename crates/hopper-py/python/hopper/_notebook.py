"""How a :class:`hopper.SimResult` shows itself in Jupyter (``_repr_html_``: its outcome and a
small inline SVG of the hip's and the foot's paths) and its cycle records as a pandas table."""

from __future__ import annotations

import html
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    import pandas

    from . import SimResult

_WIDTH_PX, _HEIGHT_PX, _PAD_PX = 480, 160, 6
_MAX_POINTS = 400


def _polyline(x: np.ndarray, y: np.ndarray, box: tuple[float, float, float, float], colour: str) -> str:
    """An SVG polyline of (x, y) in metres, scaled into the picture with equal axes."""
    x0, y0, scale, height = box
    step = max(1, len(x) // _MAX_POINTS)
    px = _PAD_PX + (x[::step] - x0) * scale
    py = height - _PAD_PX - (y[::step] - y0) * scale
    points = " ".join(f"{a:.1f},{b:.1f}" for a, b in zip(px, py))
    return f'<polyline fill="none" stroke="{colour}" stroke-width="1.2" points="{points}"/>'


def _svg(run: SimResult) -> str:
    """The hip (blue) and foot (orange) paths in the x–y plane, equal axes; '' without a trajectory."""
    if run.x is None or run.y is None or len(run.x) < 2:
        return ""
    xs = np.concatenate([run.x, run.foot_x])
    ys = np.concatenate([run.y, run.foot_y])
    span_x, span_y = max(np.ptp(xs), 1e-6), max(np.ptp(ys), 1e-6)
    scale = min((_WIDTH_PX - 2 * _PAD_PX) / span_x, (_HEIGHT_PX - 2 * _PAD_PX) / span_y)
    height = int(round(span_y * scale + 2 * _PAD_PX))
    box = (float(xs.min()), float(ys.min()), scale, height)
    lines = _polyline(run.x, run.y, box, "#1f77b4") + _polyline(run.foot_x, run.foot_y, box, "#ff7f0e")
    return (
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{_WIDTH_PX}" height="{height}" '
        f'role="img" aria-label="hip (blue) and foot (orange) paths, x–y">{lines}</svg>'
    )


def _cell(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return html.escape(str(value))


def sim_html(run: SimResult) -> str:
    """The outcome as a table, the cycle count and the paths' picture, as HTML."""
    rows = "".join(
        f"<tr><th style='text-align:left'>{html.escape(str(k))}</th><td>{_cell(v)}</td></tr>"
        for k, v in run.outcome.items()
    )
    picture = _svg(run)
    caption = "hip (blue) and foot (orange), x–y, m, equal axes" if picture else "no trajectory (sample_rate=None)"
    return (
        f"<div><b>hopper.SimResult</b>: {len(run.cycles)} cycles"
        f"<table>{rows}</table>{picture}<div><small>{caption}</small></div></div>"
    )


def cycles_frame(run: SimResult) -> pandas.DataFrame:
    """One row per cycle record (``run.cycles``); a value a cycle lacks (None) reads NaN or None."""
    try:
        import pandas as pd
    except ImportError as exc:
        raise ImportError(
            "SimResult.to_pandas needs pandas, an optional dependency: pip install 'hopper-sim[notebook]' (or pandas)"
        ) from exc
    return pd.DataFrame.from_records(run.cycles)
