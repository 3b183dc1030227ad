"""The generalisation benchmark in the manner of Fig. 8: each method on held-out terrains."""

from __future__ import annotations

from typing import Any

from matplotlib.figure import Figure

from ._common import GENERALIZATION, _axes, _doc, _finish, _float_array, _legend, cycles


def generalization(study_doc: Any, *, ax: Any = None, out: Any = None) -> Figure:
    """The benchmark of ``hopper study generalization`` in the manner of Fig. 8: (a) mean
    distance (m) and (b) median leg steps on the held-out terrains against their largest
    obstacle (1 cm bins, drawn at the bin centre), one line per method, the model-predictive
    upper bound dashed. ``ax``: two axes."""
    d = _doc(study_doc, GENERALIZATION)
    fig, (ax_a, ax_b) = _axes(ax, 2, figsize=(6.4, 6.4), sharex=True)
    for m in d["methods"]:
        cells = [c for c in m["bins"] if c["cm"] != "0–3"]
        x = _float_array(100.0 * (c["lo_m"] + min(c["hi_m"], 0.05)) / 2 for c in cells)
        style = {"color": "k", "ls": "--"} if m["key"] == "model_predictive" else {}
        for a, key in ((ax_a, "mean_distance"), (ax_b, "median_cycles")):
            a.plot(x, _float_array(cycles(c, key) for c in cells), marker="o", ms=4, label=m["name"], **style)
    for a, ylabel, title in ((ax_a, "mean distance (m)", "(a) travelling distance"),
                             (ax_b, "median leg steps", "(b) number of leg steps")):
        a.set_ylabel(ylabel)
        a.set_title(title)
        a.grid(True, lw=0.3)
    _legend(ax_b)
    ax_b.set_xlabel("largest obstacle of the held-out terrain (cm)")
    return _finish(fig, out)
