"""Fig. 4: stick figures of a simulated run over its terrain, and the points they are drawn from."""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure

from ._common import SIM, FigureError, _axes, _doc, _finish, _fmt


def stick_points(sim_doc: Any) -> dict[str, np.ndarray]:
    """The robot's points at every trajectory sample of a ``hopper.sim/2`` document.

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
    """The ground profile h(x) (m) from x_lo to x_hi as a step line: 0 before the first edge (the
    terrain's ``edge`` list, ``step`` in the files of older hoppers)."""
    terrain = terrain or {}
    edges = sorted(terrain.get("edge", terrain.get("step", [])) or [], key=lambda s: float(s["x"]))
    xs, hs = [x_lo], [0.0]
    level = 0.0
    for s in edges:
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
    """Fig. 4: stick figures of a ``hopper.sim/2`` trajectory over its terrain.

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


def simulate_doc(omegas: Sequence[float], **kwargs: Any) -> dict[str, Any]:
    """Simulates a policy (Hz per leg step) with :func:`hopper.simulate` and returns its
    ``hopper.sim/2`` document, ready for :func:`stick_figure` or :func:`animate`.

    Keyword arguments go to :func:`hopper.simulate` (robot, terrain, y0 in m, xdot0 in m/s,
    sample_rate in Hz). The only function here that needs the compiled hopper module.
    """
    import hopper

    return json.loads(hopper.simulate(omegas, **kwargs).to_json())
