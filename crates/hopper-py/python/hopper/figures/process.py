"""Fig. 6: the learning process of a campaign run, ω of every leg step and episode."""

from __future__ import annotations

from typing import Any

import matplotlib
import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure

from ._common import CAMPAIGN, FigureError, _axes, _doc, _finish, _float_array, _run_index, cycles


def _discrete_cmap(name: str, n: int):
    cmap = matplotlib.colormaps[name]
    colours = cmap(np.linspace(0.0, 1.0, max(n, 1)))
    return ListedColormap(colours, name=f"{name}_{n}").with_extremes(bad=(0.0, 0.0, 0.0, 0.0))


def learning_process(
    campaign_doc: Any, run: int | None = None, *, cmap: str = "viridis", ax: Any = None, out: Any = None
) -> Figure:
    """Fig. 6: the frequency ω (Hz) chosen at every leg step N (y) of every episode (x, 1-based).

    One tile per (episode, leg step) of run ``run`` (default as in :func:`learning_curves`),
    coloured by ``config.learner.actions_hz[action]`` of the executed step; blank where the
    episode had already ended. The image has ``config.learner.max_cycles`` rows and one column per
    episode; a colourbar gives ω in Hz.
    """
    d = _doc(campaign_doc, CAMPAIGN)
    i = _run_index(d, run)
    actions = d["runs"][i]["actions"]
    hz = _float_array(d["config"]["learner"]["actions_hz"])
    if hz.size == 0:
        raise FigureError("config.learner.actions_hz is empty")
    n_steps = max(int(cycles(d["config"]["learner"], "max_cycles")), max((len(a) for a in actions), default=0))
    n_eps = len(actions)
    tiles = np.full((n_steps, n_eps), np.nan)
    for e, acts in enumerate(actions):
        idx = np.asarray(acts, dtype=int)
        if idx.size and (idx.min() < 0 or idx.max() >= hz.size):
            raise FigureError(f"run {i}, episode {e}: action index outside 0..{hz.size - 1}")
        tiles[: idx.size, e] = hz[idx]
    fig, (ax0,) = _axes(ax, 1, figsize=(8.0, 5.0))
    half = (float(np.min(np.diff(np.sort(hz)))) / 2.0) if hz.size > 1 else 0.1
    if half <= 0:
        half = 0.1
    uniform = hz.size > 1 and np.allclose(np.diff(np.sort(hz)), 2 * half)
    colours = _discrete_cmap(cmap, hz.size) if uniform else matplotlib.colormaps[cmap].with_extremes(bad=(0, 0, 0, 0))
    image = ax0.imshow(
        np.ma.masked_invalid(tiles),
        origin="lower",
        aspect="auto",
        interpolation="nearest",
        cmap=colours,
        vmin=float(hz.min()) - half,
        vmax=float(hz.max()) + half,
        extent=(0.5, n_eps + 0.5, 0.5, n_steps + 0.5),
    )
    bar = fig.colorbar(image, ax=ax0)
    bar.set_label("ω (Hz)")
    if uniform:
        bar.set_ticks(np.sort(hz))
    ax0.set_xlabel("episode")
    ax0.set_ylabel("leg step N")
    ax0.set_title(f"learning process of run {i} (seed {d['runs'][i].get('seed', i)})")
    return _finish(fig, out)
