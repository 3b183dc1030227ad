"""Fig. 3: the return map, single-step dynamics by gait."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure

from ._common import GAIT_COLOURS, RETURN_MAP, _axes, _doc, _finish, _legend


def return_map(doc: Any, *, xdot0: float | None = None, ax: Any = None, out: Any = None) -> Figure:
    """Fig. 3: single-step dynamics from a ``hopper.return-map/2`` document.

    Panel (a): the apex height after one cycle ``y1`` (m) against the start apex height ``y0`` (m)
    with the line ``y1 = y0``; panel (b): the hip frequency ω (Hz) against ``y0`` (m). Only rows
    whose outcome is ``"ok"`` are drawn, one scatter per gait (Gait 1 blue, Gait 2 red).

    ``xdot0`` (m/s): draw only the rows started at this forward speed (default: all rows).
    ``ax``: two axes for panels (a) and (b).
    """
    d = _doc(doc, RETURN_MAP)
    rows = [r for r in d["rows"] if r.get("outcome") == "ok"]
    if xdot0 is not None:
        rows = [r for r in rows if abs(float(r["xdot0"]) - xdot0) <= 1e-9 + 1e-6 * abs(xdot0)]
    fig, (ax_a, ax_b) = _axes(ax, 2, figsize=(6.4, 8.0))
    gaits = sorted({r.get("gait") for r in rows}, key=lambda g: (g is None, g if g is not None else 0))
    for gait in gaits:
        sel = [r for r in rows if r.get("gait") == gait]
        y0 = np.array([float(r["y0"]) for r in sel])
        y1 = np.array([float(r["y1"]) for r in sel])
        om = np.array([float(r["omega"]) for r in sel])
        colour = GAIT_COLOURS.get(gait, "0.5")
        label = f"Gait {gait}" if gait is not None else "gait unknown"
        ax_a.scatter(y0, y1, s=12, color=colour, label=label, alpha=0.7, edgecolors="none")
        ax_b.scatter(y0, om, s=12, color=colour, label=label, alpha=0.7, edgecolors="none")
    all_y = [float(r["y0"]) for r in rows] + [float(r["y1"]) for r in rows]
    grid_y0 = [float(v) for v in d.get("grid", {}).get("y0", [])]
    lo, hi = (min(all_y + grid_y0), max(all_y + grid_y0)) if all_y or grid_y0 else (0.0, 0.1)
    ax_a.plot([lo, hi], [lo, hi], color="k", lw=0.8, ls="--", label="$y_1 = y_0$")
    ax_a.set_xlabel("$y_0$ (m)")
    ax_a.set_ylabel("$y_1$ (m)")
    ax_a.set_title("(a) apex height after one cycle")
    ax_b.set_xlabel("$y_0$ (m)")
    ax_b.set_ylabel("ω (Hz)")
    ax_b.set_title("(b) hip frequency of the successful steps")
    for a in (ax_a, ax_b):
        a.grid(True, lw=0.3)
        _legend(a)
    return _finish(fig, out)
