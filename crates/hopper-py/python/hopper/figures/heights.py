"""Fig. 8: distance and leg steps of a step-height study against the step height."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure

from ._common import STUDY, _axes, _doc, _finish, _float_array, cycles


def step_heights(study_doc: Any, *, which: str = "final", ax: Any = None, out: Any = None) -> Figure:
    """Fig. 8: (a) distance (m) and (b) leg steps against the terrain's step height (m).

    Max over the runs dashed, mean solid. ``which``: ``"final"`` (the last episode of the
    learning runs, as in the paper) or ``"best"`` (each run's best episode). ``ax``: two axes.
    """
    if which not in ("final", "best"):
        raise ValueError(f"which: expected 'final' or 'best', got {which!r}")
    d = _doc(study_doc, STUDY)
    rows = sorted(d["heights"], key=lambda h: float(h["height"]))
    h = np.array([float(r["height"]) for r in rows])
    stats = {
        k: _float_array(r[which][k] for r in rows) for k in ("distance_max", "distance_mean")
    } | {k: _float_array(cycles(r[which], k) for r in rows) for k in ("cycles_max", "cycles_mean")}
    fig, (ax_a, ax_b) = _axes(ax, 2, figsize=(6.4, 6.4), sharex=True)
    for a, key, ylabel, title in (
        (ax_a, "distance", "distance (m)", "(a) travelling distance"),
        (ax_b, "cycles", "leg steps", "(b) number of leg steps"),
    ):
        a.plot(h, stats[f"{key}_max"], color="k", ls="--", marker="o", ms=4, label="max")
        a.plot(h, stats[f"{key}_mean"], color="k", ls="-", marker="o", ms=4, label="mean")
        a.set_ylabel(ylabel)
        a.set_title(f"{title} ({which} episode)")
        a.grid(True, lw=0.3)
        a.legend(loc="best", fontsize="small")
    ax_b.set_xlabel("step height (m)")
    return _finish(fig, out)
