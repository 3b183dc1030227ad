"""The fixed-frequency sweep: speed and cycles completed against ω."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure

from ._common import SWEEP, _axes, _doc, _finish, _float_array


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
