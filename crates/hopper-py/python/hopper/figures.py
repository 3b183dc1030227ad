"""Figures of Iida & Tedrake's paper drawn from hopper's JSON results files.

Every function takes a parsed document (a ``dict``), a path to a JSON file, or an object with
``to_json()`` such as :class:`hopper.SimResult`; it returns the :class:`matplotlib.figure.Figure`
it drew on. ``ax`` draws into existing axes instead of a new figure (a pair of axes for the
two-panel figures); ``out`` saves the figure: a path with a suffix (``.png``, ``.svg``, ``.pdf``)
is written as it is, a path without one gets both ``.png`` and ``.svg``.

Figures never touch pyplot or a display: they are built on :class:`~matplotlib.figure.Figure`
with the Agg canvas, so this module works headless and leaves the user's pyplot backend alone.

==========================  =======================  ======================================
function                    document                 paper
==========================  =======================  ======================================
:func:`return_map`          ``hopper.return_map/1``  Fig. 3: y1 and ω against y0, by gait
:func:`stick_figure`        ``hopper.sim/1``         Fig. 4: stick figures over the terrain
:func:`learning_curves`     ``hopper.campaign/1``    Fig. 5: distance and leg steps per episode
:func:`learning_process`    ``hopper.campaign/1``    Fig. 6: ω of every leg step and episode
:func:`step_heights`        ``hopper.study/1``       Fig. 8: distance and steps against height
:func:`sweep`               ``hopper.sweep/1``       speed and cycles against a fixed ω
:func:`servo_log`           ``hopper.servo-log/1``   servo target and measured angle
:func:`animate`             ``hopper.sim/1``         GIF (or MP4) of a run
==========================  =======================  ======================================

:func:`generalization` draws a ``hopper.generalization/1`` file of
``scripts/study_generalization.py`` in the manner of Fig. 8, one line per method.

Units: lengths m, times s, speeds m/s, frequencies Hz; angles are stored in rad and plotted in
degrees. Episodes are plotted 1-based (episode 1 is the first), leg steps N = 1, 2, ….

Command line: ``python -m hopper.figures FILE [FILE ...] --out figs/`` writes PNG and SVG of every
figure each file's ``"schema"`` allows and prints the paths; a bad file exits with status 2.

Besides numpy and matplotlib it uses two things of :mod:`hopper` so that each lives in one
place: the servo log's layout (:class:`hopper.servo.ServoLog`) and the rule that picks a run of a
campaign (``FILE#RUN`` and ``run=`` mean the run index, as in ``hopper simulate --policy``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import sys
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

try:
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.collections import LineCollection
    from matplotlib.colors import ListedColormap
    from matplotlib.figure import Figure
except ImportError as exc:  # pragma: no cover - exercised by a test that hides matplotlib
    raise ImportError("hopper.figures needs matplotlib, an optional dependency: pip install hopper[figures]") from exc

from . import _hopper
from .servo import LOG_SCHEMA, ServoLog

__all__ = [
    "SCHEMAS",
    "FigureError",
    "animate",
    "draw_file",
    "figures_for",
    "learning_curves",
    "learning_process",
    "load",
    "main",
    "return_map",
    "servo_log",
    "simulate_doc",
    "step_heights",
    "stick_figure",
    "stick_points",
    "sweep",
]

SIM = "hopper.sim/1"
CAMPAIGN = "hopper.campaign/1"
RETURN_MAP = "hopper.return_map/1"
SWEEP = "hopper.sweep/1"
STUDY = "hopper.study/1"
SERVO_LOG = LOG_SCHEMA
GENERALIZATION = "hopper.generalization/1"

GAIT_COLOURS = {1: "tab:blue", 2: "tab:red"}
_SAVE_SUFFIXES = {".png", ".svg", ".pdf", ".jpg", ".jpeg", ".eps", ".ps", ".tif", ".tiff", ".webp"}


class FigureError(ValueError):
    """A document that cannot be drawn: wrong schema, missing data or malformed values."""


# --------------------------------------------------------------------------------------------
# Documents and figures
# --------------------------------------------------------------------------------------------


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
    if found != schema:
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


# --------------------------------------------------------------------------------------------
# Fig. 3: the return map
# --------------------------------------------------------------------------------------------


def return_map(doc: Any, *, xdot0: float | None = None, ax: Any = None, out: Any = None) -> Figure:
    """Fig. 3: single-step dynamics from a ``hopper.return_map/1`` document.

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


# --------------------------------------------------------------------------------------------
# Fig. 4: stick figures
# --------------------------------------------------------------------------------------------


def stick_points(sim_doc: Any) -> dict[str, np.ndarray]:
    """The robot's points at every trajectory sample of a ``hopper.sim/1`` document.

    Returns arrays of shape (n, 2), in m: ``hip``, ``knee``, ``foot``, ``body_back``,
    ``body_front``, and ``t`` (s, shape (n,)). The geometry is ``robot.geometry``; the absolute
    segment angles from straight down are ``a1 = s1·θ1`` and ``a2 = a1 − s2·(π − θ2)`` with
    ``s1 = ±1`` from ``robot.hip.forward_positive`` and ``s2 = ±1`` from ``robot.knee.bends``;
    with ``u(a) = (sin a, −cos a)``: ``knee = hip + l3·u(a1)``, ``foot = knee + l0·u(a2)``.
    """
    d = _doc(sim_doc, SIM)
    traj = d.get("trajectory")
    if not traj:
        raise FigureError("the simulation has no trajectory (simulate with a sample rate)")
    geo = d["robot"]["geometry"]
    s1 = 1.0 if d["robot"]["hip"]["forward_positive"] else -1.0
    s2 = 1.0 if d["robot"]["knee"]["bends"] == "forward" else -1.0
    x = np.asarray(traj["x"], dtype=float)
    y = np.asarray(traj["y"], dtype=float)
    a1 = s1 * np.asarray(traj["theta1"], dtype=float)
    a2 = a1 - s2 * (np.pi - np.asarray(traj["theta2"], dtype=float))
    hip = np.column_stack([x, y])
    knee = hip + float(geo["l3"]) * np.column_stack([np.sin(a1), -np.cos(a1)])
    foot = knee + float(geo["l0"]) * np.column_stack([np.sin(a2), -np.cos(a2)])
    return {
        "t": np.asarray(traj["t"], dtype=float),
        "hip": hip,
        "knee": knee,
        "foot": foot,
        "body_back": np.column_stack([x + float(geo["body_back"]), y]),
        "body_front": np.column_stack([x + float(geo["body_front"]), y]),
    }


def _terrain_line(terrain: Mapping[str, Any] | None, x_lo: float, x_hi: float) -> tuple[np.ndarray, np.ndarray]:
    """The ground profile h(x) (m) from x_lo to x_hi as a step line: 0 before the first step."""
    steps = sorted((terrain or {}).get("step", []) or [], key=lambda s: float(s["x"]))
    xs, hs = [x_lo], [0.0]
    level = 0.0
    for s in steps:
        sx, sh = float(s["x"]), float(s["height"])
        if sx <= x_lo:
            level = sh
            hs[0] = level
            continue
        if sx >= x_hi:
            break
        xs += [sx, sx]
        hs += [level, sh]
        level = sh
    xs.append(x_hi)
    hs.append(level)
    return np.array(xs), np.array(hs)


def _y_range(pts: Mapping[str, np.ndarray], terrain: Any, x_lo: float, x_hi: float) -> tuple[float, float]:
    ys = np.concatenate([pts[k][:, 1] for k in ("hip", "knee", "foot")] + [_terrain_line(terrain, x_lo, x_hi)[1]])
    y_lo, y_hi = float(np.nanmin(ys)), float(np.nanmax(ys))
    return min(y_lo, 0.0) - 0.02, y_hi + 0.1


def _draw_terrain(ax: Any, terrain: Mapping[str, Any] | None, x_lo: float, x_hi: float, floor: float) -> None:
    tx, th = _terrain_line(terrain, x_lo, x_hi)
    ax.fill_between(tx, th, floor, color="0.88", lw=0, zorder=0)
    ax.plot(tx, th, color="0.3", lw=1.2, zorder=1, label="terrain")


def _x_range(pts: Mapping[str, np.ndarray]) -> tuple[float, float]:
    xs = np.concatenate([pts[k][:, 0] for k in ("body_back", "body_front", "knee", "foot")])
    x_lo, x_hi = float(np.nanmin(xs)), float(np.nanmax(xs))
    pad = 0.05 + 0.02 * (x_hi - x_lo)
    return x_lo - pad, x_hi + pad


def stick_figure(
    sim_doc: Any,
    every: float | None = None,
    *,
    t_range: tuple[float, float] | None = None,
    ax: Any = None,
    out: Any = None,
) -> Figure:
    """Fig. 4: stick figures of a ``hopper.sim/1`` trajectory over its terrain.

    Draws the body bar (black), upper segment (blue, hip to knee) and lower segment (red, knee to
    foot) every ``every`` seconds of simulated time (default: about 60 figures over the run, at
    least one sample apart), the hip's path (grey) and the terrain's step profile. ``t_range``:
    (start, end) in s to draw only part of the run. Axes in m, equal aspect.
    """
    d = _doc(sim_doc, SIM)
    pts = stick_points(d)
    t = pts["t"]
    if t.size == 0:
        raise FigureError("the trajectory is empty")
    keep = np.ones(t.size, dtype=bool)
    if t_range is not None:
        keep = (t >= t_range[0]) & (t <= t_range[1])
        if not keep.any():
            raise FigureError(f"no trajectory sample in t_range {t_range}")
    idx_all = np.flatnonzero(keep)
    t_sel = t[idx_all]
    span = float(t_sel[-1] - t_sel[0])
    if every is None:
        every = span / 60.0
    if every < 0:
        raise ValueError("every: expected a time step >= 0 s")
    idx = [int(idx_all[0])]
    for i in idx_all[1:]:
        if t[i] - t[idx[-1]] >= every - 1e-12:
            idx.append(int(i))
    idx = np.array(idx)
    sub = {k: v[idx_all] for k, v in pts.items() if k != "t"}
    x_lo, x_hi = _x_range(sub)
    y_lo, y_hi = _y_range(sub, d.get("terrain"), x_lo, x_hi)
    width = 12.0
    height = min(8.0, max(2.5, width * (y_hi - y_lo) / (x_hi - x_lo) + 1.2))
    fig, (ax0,) = _axes(ax, 1, figsize=(width, height))
    _draw_terrain(ax0, d.get("terrain"), x_lo, x_hi, y_lo)
    ax0.plot(pts["hip"][idx_all, 0], pts["hip"][idx_all, 1], color="0.6", lw=0.6, zorder=2, label="hip path")
    segs = {
        "body": (pts["body_back"], pts["body_front"], "k", 1.6),
        "upper segment": (pts["hip"], pts["knee"], "tab:blue", 1.0),
        "lower segment": (pts["knee"], pts["foot"], "tab:red", 1.0),
    }
    for label, (p, q, colour, lw) in segs.items():
        lines = np.stack([p[idx], q[idx]], axis=1)
        ax0.add_collection(LineCollection(lines, colors=colour, linewidths=lw, label=label, zorder=3))
    ax0.set_xlim(x_lo, x_hi)
    ax0.set_ylim(y_lo, y_hi)
    ax0.set_aspect("equal", adjustable="box")
    ax0.set_xlabel("x (m)")
    ax0.set_ylabel("y (m)")
    o = d.get("outcome") or {}
    terrain_name = (d.get("terrain") or {}).get("name", "")
    ax0.set_title(
        f"{terrain_name}: {o.get('status', '?')}, {o.get('cycles_completed', '?')} cycles, "
        f"{_fmt(o.get('distance'))} m in {_fmt(o.get('duration'))} s (every {every:.3g} s)"
    )
    ax0.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), fontsize="small", ncol=5, frameon=False)
    return _finish(fig, out)


def _fmt(v: Any) -> str:
    return f"{float(v):.3g}" if isinstance(v, (int, float)) else "?"


# --------------------------------------------------------------------------------------------
# Figs. 5 and 6: a learning campaign
# --------------------------------------------------------------------------------------------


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
        return _float_array(summary["distance_mean"]), _float_array(summary["steps_mean"])
    dist = _padded([r["distance"] for r in d["runs"]])
    steps = _padded([r["steps"] for r in d["runs"]])
    with np.errstate(all="ignore"):
        return np.nanmean(dist, axis=0), np.nanmean(steps, axis=0)


def learning_curves(campaign_doc: Any, run: int | None = None, *, ax: Any = None, out: Any = None) -> Figure:
    """Fig. 5: (a) distance (m) and (b) leg steps completed against episode (1-based).

    Plots one run (thin line with markers; ``run`` is its run index, default the summary's
    ``best_run``) and the mean over all runs (thick line; the
    summary's ``distance_mean`` / ``steps_mean`` when there is a summary). ``ax``: two axes.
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
        (ax_b, r["steps"], steps_mean, "leg steps", "(b) number of leg steps"),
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
    episode had already ended. The image has ``config.learner.max_steps`` rows and one column per
    episode; a colourbar gives ω in Hz.
    """
    d = _doc(campaign_doc, CAMPAIGN)
    i = _run_index(d, run)
    actions = d["runs"][i]["actions"]
    hz = _float_array(d["config"]["learner"]["actions_hz"])
    if hz.size == 0:
        raise FigureError("config.learner.actions_hz is empty")
    n_steps = max(int(d["config"]["learner"]["max_steps"]), max((len(a) for a in actions), default=0))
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


# --------------------------------------------------------------------------------------------
# Fig. 8: step heights
# --------------------------------------------------------------------------------------------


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
        k: _float_array(r[which][k] for r in rows) for k in ("distance_max", "distance_mean", "steps_max", "steps_mean")
    }
    fig, (ax_a, ax_b) = _axes(ax, 2, figsize=(6.4, 6.4), sharex=True)
    for a, key, ylabel, title in (
        (ax_a, "distance", "distance (m)", "(a) travelling distance"),
        (ax_b, "steps", "leg steps", "(b) number of leg steps"),
    ):
        a.plot(h, stats[f"{key}_max"], color="k", ls="--", marker="o", ms=4, label="max")
        a.plot(h, stats[f"{key}_mean"], color="k", ls="-", marker="o", ms=4, label="mean")
        a.set_ylabel(ylabel)
        a.set_title(f"{title} ({which} episode)")
        a.grid(True, lw=0.3)
        a.legend(loc="best", fontsize="small")
    ax_b.set_xlabel("step height (m)")
    return _finish(fig, out)


def generalization(study_doc: Any, *, ax: Any = None, out: Any = None) -> Figure:
    """The benchmark of ``scripts/study_generalization.py`` in the manner of Fig. 8: (a) mean
    distance (m) and (b) median leg steps of 50 on the held-out terrains against their largest
    obstacle (1 cm bins, drawn at the bin centre), one line per method. ``ax``: two axes."""
    d = _doc(study_doc, GENERALIZATION)
    fig, (ax_a, ax_b) = _axes(ax, 2, figsize=(6.4, 6.4), sharex=True)
    for name, m in d["methods"].items():
        cells = [c for c in m["bins"] if c["cm"] != "0–3"]
        x = _float_array(100.0 * (c["lo_m"] + min(c["hi_m"], 0.05)) / 2 for c in cells)
        ax_a.plot(x, _float_array(c["mean_distance"] for c in cells), marker="o", ms=4, label=name)
        ax_b.plot(x, _float_array(c["median_steps"] for c in cells), marker="o", ms=4, label=name)
    for a, ylabel, title in ((ax_a, "mean distance (m)", "(a) travelling distance"),
                             (ax_b, "median leg steps", "(b) number of leg steps")):
        a.set_ylabel(ylabel)
        a.set_title(title)
        a.grid(True, lw=0.3)
    _legend(ax_b)
    ax_b.set_xlabel("largest obstacle of the held-out terrain (cm)")
    return _finish(fig, out)


# --------------------------------------------------------------------------------------------
# Fixed-frequency sweep
# --------------------------------------------------------------------------------------------


def sweep(sweep_doc: Any, *, ax: Any = None, out: Any = None) -> Figure:
    """Fixed-frequency sweep: (a) speed (m/s) and (b) cycles completed against ω (Hz).

    Frequencies whose run failed (``status`` other than ``"completed"``) are marked with red
    crosses; the best frequency with a star; (b) shows the requested cycle count dashed.
    ``ax``: two axes.
    """
    d = _doc(sweep_doc, SWEEP)
    rows = sorted(d["rows"], key=lambda r: float(r["omega"]))
    om = np.array([float(r["omega"]) for r in rows])
    speed = _float_array(r["speed"] for r in rows)
    cycles = _float_array(r["cycles_completed"] for r in rows)
    failed = np.array([r.get("status") != "completed" for r in rows], dtype=bool)
    fig, (ax_a, ax_b) = _axes(ax, 2, figsize=(6.4, 6.4), sharex=True)
    for a, v, ylabel, title in (
        (ax_a, speed, "speed (m/s)", "(a) mean forward speed"),
        (ax_b, cycles, "cycles completed", "(b) cycles completed"),
    ):
        a.plot(om, v, color="k", lw=1.0, marker="o", ms=4, label="all ω")
        if failed.any():
            a.scatter(om[failed], v[failed], marker="x", s=50, color="tab:red", zorder=3, label="failed")
        a.set_ylabel(ylabel)
        a.set_title(title)
        a.grid(True, lw=0.3)
    best = d.get("best")
    if best:
        ax_a.scatter(
            [float(best["omega"])],
            [float(best["speed"])],
            marker="*",
            s=140,
            color="tab:orange",
            zorder=4,
            label=f"best {float(best['omega']):.3g} Hz",
        )
    if d.get("cycles") is not None:
        ax_b.axhline(float(d["cycles"]), color="0.5", ls="--", lw=0.8, label="cycles requested")
    ax_a.axhline(0.0, color="0.5", lw=0.5)
    for a in (ax_a, ax_b):
        a.legend(loc="best", fontsize="small")
    ax_b.set_xlabel("ω (Hz)")
    return _finish(fig, out)


# --------------------------------------------------------------------------------------------
# Servo log
# --------------------------------------------------------------------------------------------


def servo_log(log_doc: Any, sim_doc: Any = None, *, ax: Any = None, out: Any = None) -> Figure:
    """A hip servo log: (a) target and measured angle (deg) against time (s); (b) lateness (ms).

    Reads the samples' ``t`` (s), ``target`` and ``measured`` (rad; NaN where no reading) and
    ``late`` (s) from a ``hopper.servo-log/1`` document, as ``python -m hopper.servo play --out``
    and :meth:`hopper.servo.ServoLog.save` write it. ``sim_doc``: a ``hopper.sim/1`` document
    whose simulated hip angle θ1 (deg) is drawn over the same time axis. ``ax``: two axes.
    """
    log = ServoLog.from_dict(_doc(log_doc, SERVO_LOG))
    t = _float_array(log.t)
    target = np.degrees(_float_array(log.target))
    measured = np.degrees(_float_array(log.measured))
    late = _float_array(log.late) * 1e3
    if not (t.size == target.size == measured.size):
        raise FigureError(f"t, target and measured differ in length ({t.size}, {target.size}, {measured.size})")
    fig, (ax_a, ax_b) = _axes(ax, 2, figsize=(8.0, 6.0), sharex=True, gridspec_kw={"height_ratios": [3, 1]})
    ax_a.plot(t, target, color="k", lw=1.0, label="target")
    ax_a.plot(t, measured, color="tab:blue", lw=1.0, marker=".", ms=2, label="measured")
    if sim_doc is not None:
        s = _doc(sim_doc, SIM)
        traj = s.get("trajectory")
        if not traj:
            raise FigureError("sim_doc has no trajectory (simulate with a sample rate)")
        ax_a.plot(
            _float_array(traj["t"]),
            np.degrees(_float_array(traj["theta1"])),
            color="tab:orange",
            lw=1.0,
            ls="--",
            label="simulated θ1",
        )
    ax_a.set_ylabel("hip angle (deg)")
    ax_a.set_title("hip servo")
    ax_a.grid(True, lw=0.3)
    ax_a.legend(loc="best", fontsize="small")
    ax_b.plot(t[: late.size], late[: t.size], color="tab:red", lw=0.8)
    ax_b.set_ylabel("late (ms)")
    ax_b.set_xlabel("t (s)")
    ax_b.grid(True, lw=0.3)
    return _finish(fig, out)


# --------------------------------------------------------------------------------------------
# Animation and simulation
# --------------------------------------------------------------------------------------------


def animate(
    sim_doc: Any,
    out: str | os.PathLike[str],
    *,
    fps: float = 25.0,
    speed: float = 1.0,
    max_frames: int = 125,
    trail: float = 0.5,
) -> Path:
    """Animates a ``hopper.sim/1`` trajectory and writes it to ``out``.

    ``.gif`` is written with Pillow, ``.mp4`` with ffmpeg (``RuntimeError`` if there is none).
    ``speed``: simulated seconds per real second (0.5: half speed); ``fps``: frames per second;
    at most ``max_frames`` frames (the run is shortened to them); ``trail`` (s): how long the
    hip's path stays drawn. Returns the path written.
    """
    from matplotlib import animation

    d = _doc(sim_doc, SIM)
    pts = stick_points(d)
    t = pts["t"]
    if t.size == 0:
        raise FigureError("the trajectory is empty")
    path = Path(out)
    suffix = path.suffix.lower()
    if suffix == ".gif":
        writer: Any = animation.PillowWriter(fps=fps)
    elif suffix == ".mp4":
        if not animation.FFMpegWriter.isAvailable():
            raise RuntimeError("writing .mp4 needs ffmpeg on PATH; write a .gif instead")
        writer = animation.FFMpegWriter(fps=fps)
    else:
        raise ValueError(f"out: expected a .gif or .mp4 path, got {str(path)!r}")
    frame_t = t[0] + np.arange(max_frames) * speed / fps
    frame_t = frame_t[frame_t <= t[-1] + 1e-12]
    frames = np.unique(np.clip(np.searchsorted(t, frame_t), 0, t.size - 1))
    sub = {k: v for k, v in pts.items() if k != "t"}
    x_lo, x_hi = _x_range(sub)
    y_lo, y_hi = _y_range(sub, d.get("terrain"), x_lo, x_hi)
    width = 8.0
    fig, (ax0,) = _new_figure(figsize=(width, min(6.0, max(2.0, width * (y_hi - y_lo) / (x_hi - x_lo) + 0.8))))
    _draw_terrain(ax0, d.get("terrain"), x_lo, x_hi, y_lo)
    ax0.set_xlim(x_lo, x_hi)
    ax0.set_ylim(y_lo, y_hi)
    ax0.set_aspect("equal", adjustable="box")
    ax0.set_xlabel("x (m)")
    ax0.set_ylabel("y (m)")
    (path_line,) = ax0.plot([], [], color="0.6", lw=0.6)
    (body,) = ax0.plot([], [], color="k", lw=3)
    (upper,) = ax0.plot([], [], color="tab:blue", lw=2, marker="o", ms=3)
    (lower,) = ax0.plot([], [], color="tab:red", lw=2)
    label = ax0.text(0.01, 0.95, "", transform=ax0.transAxes, va="top", fontsize="small")

    def draw(i: int):
        j = int(i)
        start = int(np.searchsorted(t, t[j] - trail))
        path_line.set_data(pts["hip"][start : j + 1, 0], pts["hip"][start : j + 1, 1])
        body.set_data([pts["body_back"][j, 0], pts["body_front"][j, 0]], [pts["body_back"][j, 1]] * 2)
        upper.set_data([pts["hip"][j, 0], pts["knee"][j, 0]], [pts["hip"][j, 1], pts["knee"][j, 1]])
        lower.set_data([pts["knee"][j, 0], pts["foot"][j, 0]], [pts["knee"][j, 1], pts["foot"][j, 1]])
        label.set_text(f"t = {t[j]:.2f} s")
        return path_line, body, upper, lower, label

    draw(int(frames[0]))
    fig.canvas.draw()  # lay the figure out once, then keep it fixed: much faster per frame
    fig.set_layout_engine("none")
    anim = animation.FuncAnimation(fig, draw, frames=frames, interval=1000.0 / fps, blit=False)
    path.parent.mkdir(parents=True, exist_ok=True)
    anim.save(str(path), writer=writer, dpi=80)
    return path


def simulate_doc(omegas: Sequence[float], **kwargs: Any) -> dict[str, Any]:
    """Simulates a policy (Hz per leg step) with :func:`hopper.simulate` and returns its
    ``hopper.sim/1`` document, ready for :func:`stick_figure` or :func:`animate`.

    Keyword arguments go to :func:`hopper.simulate` (robot, terrain, y0 in m, xdot0 in m/s,
    sample_rate in Hz). The only function here that needs the compiled hopper module.
    """
    import hopper

    return json.loads(hopper.simulate(omegas, **kwargs).to_json())


# --------------------------------------------------------------------------------------------
# Files and the command line
# --------------------------------------------------------------------------------------------

SCHEMAS: dict[str, list[tuple[str, Callable[..., Figure]]]] = {
    RETURN_MAP: [("return_map", return_map)],
    SIM: [("stick_figure", stick_figure)],
    CAMPAIGN: [("learning_curves", learning_curves), ("learning_process", learning_process)],
    STUDY: [("step_heights", step_heights)],
    SWEEP: [("sweep", sweep)],
    SERVO_LOG: [("servo_log", servo_log)],
    GENERALIZATION: [("generalization", generalization)],
}
"""The figures drawn for each schema: (name, function of the document)."""


def figures_for(doc: Mapping[str, Any]) -> list[tuple[str, Callable[..., Figure]]]:
    """The (name, function) of every figure for the document's ``"schema"``; FigureError if none."""
    schema = doc.get("schema")
    if schema not in SCHEMAS:
        known = ", ".join(sorted(SCHEMAS))
        raise FigureError(f"unknown schema {schema!r} (known: {known})")
    if schema == SIM and not doc.get("trajectory"):
        raise FigureError("the simulation has no trajectory to draw (simulate with a sample rate)")
    return SCHEMAS[schema]


def draw_file(
    path: Any,
    out_dir: str | os.PathLike[str],
    *,
    formats: Sequence[str] = ("png", "svg"),
    stem: str | None = None,
    sim_doc: Any = None,
    animation: bool = False,
) -> list[Path]:
    """Draws every figure of a results file into ``out_dir`` as ``{stem}_{figure}.{fmt}``.

    ``path``: the JSON file (or an already loaded document, then give ``stem``). ``sim_doc`` is
    passed to :func:`servo_log`; ``animation`` also writes a GIF of a simulation (and an MP4 if
    ffmpeg is present). Every figure is drawn before any is written, so a bad document leaves no
    partial output. Returns the paths written; raises OSError, ValueError (json.JSONDecodeError,
    FigureError), KeyError or TypeError for a bad file.
    """
    doc = load(path if isinstance(path, Mapping) else Path(path))
    todo = figures_for(doc)
    stem = stem or (Path(path).stem if not isinstance(path, Mapping) else str(doc["schema"]).split("/")[0])
    figs = [(name, fn(doc, sim_doc=sim_doc) if fn is servo_log else fn(doc)) for name, fn in todo]
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, fig in figs:
        for fmt in formats:
            p = out / f"{stem}_{name}.{fmt}"
            fig.savefig(p, dpi=150)
            written.append(p)
    if animation and doc.get("schema") == SIM:
        written.append(animate(doc, out / f"{stem}_animation.gif"))
        if shutil.which("ffmpeg"):
            written.append(animate(doc, out / f"{stem}_animation.mp4"))
    return written


def _unique_stems(paths: Sequence[str]) -> list[str]:
    stems: list[str] = []
    for p in paths:
        base = Path(p).stem
        stem, k = base, 2
        while stem in stems:
            stem, k = f"{base}-{k}", k + 1
        stems.append(stem)
    return stems


def _error(path: str, message: str) -> int:
    print(f"hopper.figures: error: {path}: {message}", file=sys.stderr)
    return 2


def main(argv: Sequence[str] | None = None) -> int:
    """The command line; returns the exit status (0, or 2 if any file could not be drawn)."""
    parser = argparse.ArgumentParser(
        prog="python -m hopper.figures",
        description="Draw the paper's figures from hopper's JSON results files (PNG and SVG).",
        epilog="Schemas: " + ", ".join(f"{s} ({', '.join(n for n, _ in f)})" for s, f in SCHEMAS.items()),
    )
    parser.add_argument("files", nargs="+", metavar="FILE", help="hopper JSON results files")
    parser.add_argument("--out", default="figs", metavar="DIR", help="output folder (default: figs/)")
    parser.add_argument(
        "--format", dest="formats", default="png,svg", help="comma-separated formats to write (default: png,svg)"
    )
    parser.add_argument("--sim", metavar="FILE", help="hopper.sim/1 file to overlay on servo logs")
    parser.add_argument(
        "--animate", action="store_true", help="also write a GIF of every simulation (and an MP4 if ffmpeg is present)"
    )
    args = parser.parse_args(argv)
    formats = [f.strip().lstrip(".") for f in args.formats.split(",") if f.strip()]
    sim_doc = None
    if args.sim:
        try:
            sim_doc = _doc(Path(args.sim), SIM)
        except (OSError, ValueError, KeyError, TypeError) as exc:
            return _error(args.sim, str(exc))
    status = 0
    for path, stem in zip(args.files, _unique_stems(args.files)):
        try:
            doc = load(Path(path))
        except json.JSONDecodeError as exc:
            status = _error(path, f"not valid JSON: {exc}")
            continue
        except (OSError, UnicodeDecodeError) as exc:
            status = _error(path, f"cannot read: {getattr(exc, 'strerror', None) or exc}")
            continue
        except (ValueError, TypeError) as exc:
            status = _error(path, str(exc))
            continue
        try:
            for p in draw_file(doc, args.out, formats=formats, stem=stem, sim_doc=sim_doc, animation=args.animate):
                print(p, flush=True)
        except FigureError as exc:
            status = _error(path, str(exc))
        except OSError as exc:
            status = _error(path, f"cannot write its figures to {args.out}: {exc}")
        except KeyError as exc:
            status = _error(path, f"missing field {exc} for a {doc.get('schema')} document")
        except (ValueError, TypeError, IndexError, AttributeError) as exc:
            status = _error(path, f"cannot draw this {doc.get('schema')!s} document: {exc}")
    return status


if __name__ == "__main__":
    sys.exit(main())
