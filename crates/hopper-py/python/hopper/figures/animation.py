"""A GIF (or MP4) of a simulated run."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from ._common import SIM, FigureError, _doc, _new_figure
from .sticks import _draw_terrain, _x_range, _y_range, stick_points


def animate(
    sim_doc: Any,
    out: str | os.PathLike[str],
    *,
    fps: float = 25.0,
    speed: float = 1.0,
    max_frames: int = 125,
    trail: float = 0.5,
) -> Path:
    """Animates a ``hopper.sim/2`` trajectory and writes it to ``out``.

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
