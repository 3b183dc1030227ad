"""A hip servo log: target and measured angle, and lateness, against time."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure

from ..servo import ServoLog
from ._common import SERVO_LOG, SIM, FigureError, _axes, _doc, _finish, _float_array


def servo_log(log_doc: Any, sim_doc: Any = None, *, ax: Any = None, out: Any = None) -> Figure:
    """A hip servo log: (a) target and measured angle (deg) against time (s); (b) lateness (ms).

    Reads the samples' ``t`` (s), ``target`` and ``measured`` (rad; NaN where no reading) and
    ``late`` (s) from a ``hopper.servo-log/1`` document, as ``python -m hopper.servo play --out``
    and :meth:`hopper.servo.ServoLog.save` write it. ``sim_doc``: a ``hopper.sim/2`` document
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
