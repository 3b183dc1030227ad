"""Fig. 5: the learning curves of a campaign, distance and leg steps per episode."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from ._common import CAMPAIGN, _axes, _doc, _finish, _float_array, _run_index, cycles


def _padded(rows: Sequence[Sequence[Any]]) -> np.ndarray:
    """Rows of unequal length as a 2-D float array padded with NaN."""
    n = max((len(r) for r in rows), default=0)
    out = np.full((len(rows), n), np.nan)
    for i, r in enumerate(rows):
        out[i, : len(r)] = _float_array(r)
    return out


def _campaign_means(d: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    summary = d.get("summary")
    if summary is not None:
        return _float_array(summary["distance_mean"]), _float_array(cycles(summary, "cycles_mean"))
    dist = _padded([r["distance"] for r in d["runs"]])
    steps = _padded([cycles(r, "cycles") for r in d["runs"]])
    with np.errstate(all="ignore"):
        return np.nanmean(dist, axis=0), np.nanmean(steps, axis=0)


def learning_curves(campaign_doc: Any, run: int | None = None, *, ax: Any = None, out: Any = None) -> Figure:
    """Fig. 5: (a) distance (m) and (b) leg steps completed against episode (1-based).

    Plots one run (thin line with markers; ``run`` is its run index, default the summary's
    ``best_run``) and the mean over all runs (thick line; the
    summary's ``distance_mean`` / ``cycles_mean`` when there is a summary). ``ax``: two axes.
    """
    d = _doc(campaign_doc, CAMPAIGN)
    i = _run_index(d, run)
    r = d["runs"][i]
    dist_mean, steps_mean = _campaign_means(d)
    fig, (ax_a, ax_b) = _axes(ax, 2, figsize=(6.4, 6.4), sharex=True)
    n_runs = len(d["runs"])
    run_label = f"run {i} (seed {r.get('seed', i)})"
    mean_label = f"mean over {n_runs} run{'s' if n_runs != 1 else ''}"
    for a, values, mean, ylabel, title in (
        (ax_a, r["distance"], dist_mean, "distance (m)", "(a) travelling distance"),
        (ax_b, cycles(r, "cycles"), steps_mean, "leg steps", "(b) number of leg steps"),
    ):
        v = _float_array(values)
        a.plot(np.arange(1, v.size + 1), v, color="tab:blue", lw=0.8, marker=".", ms=3, label=run_label)
        a.plot(np.arange(1, mean.size + 1), mean, color="k", lw=1.8, label=mean_label)
        a.set_ylabel(ylabel)
        a.set_title(title)
        a.grid(True, lw=0.3)
        a.legend(loc="best", fontsize="small")
    ax_b.set_xlabel("episode")
    return _finish(fig, out)
