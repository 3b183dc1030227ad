"""Servo identification: the hip's PD gains and pure delay, fitted to a log of the leg swinging
in the air (the rehearsal of docs/servo.md, with the robot lifted off the ground).

The simulator assumes (MODEL.md §3, eq. 5) that the hip torque is
``Kp·(θd(t − τ) − θ1) + Kd·(θ̇d(t − τ) − θ̇1)``, with τ the servo's delay (``hip.delay_s``). With
the body held, the leg is one rigid pendulum about the hip (the knee at its rest angle), so

    J·θ̈1 = Kp·(θd(t − τ) − θ1) + Kd·(θ̇d(t − τ) − θ̇1) + G(θ1)

with J the leg's inertia about the hip and G the gravity torque, both from the robot's masses
and lengths. θd is eq. 5 as the logged run defined it (:func:`hip_target`), held at its first value
before the run began, and the leg starts at rest where it was first measured. The pendulum, its
eq. 5 input and its integration are the core's (``hopper_core::swing``, ``hopper_core::hip``,
through ``_hopper.SwingingLeg`` and ``_hopper.HipTarget``); :func:`identify` has it integrated for
trial values of (Kp, Kd, τ) and lets the core's least-squares fitter (``_hopper.least_squares``,
``hopper_core::least_squares``: the Levenberg–Marquardt the adapting controller re-fits its model
with) minimise the error to the measured angle.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import Robot, _hopper

#: The first line of every overlay ``identify`` writes: how a later run knows it may replace one.
OVERLAY_HEADER = "# Fitted by python -m hopper.servo identify"
#: Largest delay searched, s.
MAX_DELAY_S = 0.2
#: The search box of the fit: Kp (N·m/rad), Kd (N·m·s/rad), delay (s), lowest and highest.
KP_RANGE = (1e-3, 1e4)
KD_RANGE = (1e-6, 1e2)
DELAY_RANGE = (0.0, MAX_DELAY_S)
#: Most RK4 stage points one simulation of a log may take (the core's bound on one response): a
#: log whose sample times would need more is refused up front, naming both numbers.
MAX_STAGES = _hopper.HIP_RESPONSE_MAX_STAGES


def hip_target(log: Any) -> _hopper.HipTarget:
    """θd and θ̇d (rad, rad/s) of eq. 5 as the log's run defined it (its frequencies, A, B, φ0,
    within its angle limits), as functions of time since the first sample, s
    (``_hopper.HipTarget``: call it with an array of times); before it, held at the first target
    with rate 0 (the servo was just enabled, the leg at rest).

    The simulator drives the servo with this continuous target, so a servo that only gets its
    samples (held between them) shows a delay half a sample longer: the fit includes it."""
    st = log.settings
    return _hopper.HipTarget([float(w) for w in st["frequencies_hz"]], float(st["amplitude_rad"]),
                             float(st["offset_rad"]), float(st["phase_rad"]), float(st["min_angle_rad"]),
                             float(st["max_angle_rad"]))


@dataclass(frozen=True)
class Fit:
    """The fitted ``kp`` (N·m/rad), ``kd`` (N·m·s/rad) and ``delay_s`` (s); the RMS error to the
    measured angle with the robot's own values (``rms_before_rad``) and with the fitted ones
    (``rms_after_rad``); the samples used (``samples``)."""

    kp: float
    kd: float
    delay_s: float
    rms_before_rad: float
    rms_after_rad: float
    samples: int

    def overlay_toml(self, source: str = "") -> str:
        """A robot TOML overlay with the fitted ``[hip]`` values."""
        head = f"{OVERLAY_HEADER}{' from ' + source if source else ''}: RMS error "
        head += f"{math.degrees(self.rms_before_rad):.3f} deg before, "
        head += f"{math.degrees(self.rms_after_rad):.3f} deg after.\n"
        return head + f"[hip]\nkp = {self.kp!r}\nkd = {self.kd!r}\ndelay_s = {self.delay_s!r}\n"


def _log_arrays(log: Any) -> tuple[np.ndarray, np.ndarray]:
    # Each angle was read right after its set-point was sent: at t + late.
    t = np.asarray(log.t, float) + np.asarray(log.late, float)
    measured = np.asarray(log.measured, float)
    if t.ndim != 1 or measured.shape != t.shape:
        raise ValueError(f"the log's t, late and measured differ in length ({len(log.t)}, {len(log.late)}, "
                         f"{len(log.measured)})")
    _check_settings(log.settings)
    if len(t) < 20:
        raise ValueError(f"the log has {len(t)} samples: at least 20 are needed to fit three values")
    if not np.all(np.isfinite(t)):
        raise ValueError(f"the log's send times (t + late) are not all finite: sample {int(np.argmin(np.isfinite(t)))}")
    if not np.all(np.diff(t) > 0):
        raise ValueError("the log's send times are not increasing")
    if np.count_nonzero(np.isfinite(measured)) < 20:
        raise ValueError("the log has fewer than 20 measured angles: record it with read-back on")
    if not math.isfinite(measured[0]):
        raise ValueError("the log's first sample has no measured angle: the fit starts there")
    known = measured[np.isfinite(measured)]
    if float(np.ptp(known)) < 1e-6:
        raise ValueError(f"the measured angle is constant ({math.degrees(float(known[0])):.3f}° throughout): the leg "
                         "did not move (torque off? the wrong servo?), so nothing can be fitted")
    return t, measured


def _check_settings(st: Any) -> None:
    """The run's settings that define the target: present, finite, frequencies positive, the
    angle limits in order. ``ValueError`` naming the setting."""
    if not isinstance(st, Mapping):
        raise ValueError("the log has no settings object: not a log of python -m hopper.servo play")
    missing = [k for k in _SETTINGS if k not in st]
    if missing:
        raise ValueError(f"the log's settings lack {', '.join(missing)}: not a log of python -m hopper.servo play")
    for key in _SETTINGS[1:]:
        value = st[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ValueError(f"settings.{key} = {value!r}: expected a finite number")
    freqs = st["frequencies_hz"]
    if not isinstance(freqs, (list, tuple)) or not freqs:
        raise ValueError(f"settings.frequencies_hz = {freqs!r:.60}: expected a non-empty list of frequencies, Hz")
    for i, w in enumerate(freqs):
        if isinstance(w, bool) or not isinstance(w, (int, float)) or not (math.isfinite(w) and w > 0):
            raise ValueError(f"settings.frequencies_hz[{i}] = {w!r}: expected a finite positive frequency, Hz")
    if not st["min_angle_rad"] < st["max_angle_rad"]:
        raise ValueError(f"settings.min_angle_rad = {st['min_angle_rad']} is not below settings.max_angle_rad = "
                         f"{st['max_angle_rad']}")


_SETTINGS = ("frequencies_hz", "amplitude_rad", "offset_rad", "phase_rad", "min_angle_rad", "max_angle_rad")


def identify(log: Any, robot: Robot | None = None) -> Fit:
    """Fits Kp, Kd and the delay to ``log`` (a :class:`hopper.servo.ServoLog` or its dict) of
    the leg swinging in the air, with the leg's inertia and gravity from ``robot`` (default: the
    default preset), whose hip values are also where the search starts and the "before" error.
    """
    if isinstance(log, Mapping):
        from . import ServoLog

        log = ServoLog.from_dict(log)
    robot = robot if robot is not None else Robot()
    leg = _hopper.SwingingLeg(robot)
    t, measured = _log_arrays(log)
    target = hip_target(log)
    known = np.isfinite(measured)
    hip = robot.to_dict()["hip"]
    kp0, kd0 = float(hip["kp"]), max(float(hip["kd"]), 1e-4)
    delay0 = float(hip.get("delay_s", 0.0))

    # Bounded memory up front: the simulation at the stiffest gains searched must fit.
    stages = leg.stages(t, KP_RANGE[1], KD_RANGE[1])
    if stages > MAX_STAGES:
        raise ValueError(f"the log's sample times need {stages} integration stages at the stiffest gains searched: "
                         f"the limit is {MAX_STAGES} (a log of at most a few minutes at a steady rate)")

    def residual(kp: float, kd: float, delay: float) -> np.ndarray:
        sim = leg.response(t, target, kp, kd, delay, float(measured[0]))
        return (sim - measured)[known]

    def rms(r: np.ndarray) -> float:
        return float(np.sqrt(np.mean(r * r)))

    before = rms(residual(kp0, kd0, delay0))
    # A coarse scan of the delay at the robot's gains keeps the fit out of a wrong period.
    scan = np.arange(0.0, MAX_DELAY_S + 1e-9, 0.01)
    start = min(scan, key=lambda d: rms(residual(kp0, kd0, d)))
    lo = [math.log(KP_RANGE[0]), math.log(KD_RANGE[0]), DELAY_RANGE[0]]
    hi = [math.log(KP_RANGE[1]), math.log(KD_RANGE[1]), DELAY_RANGE[1]]
    # Steps in units of (0.1, 0.1, 2 ms); forward differences of 1e-4, 1e-4, 1e-3 times max(1, |x|).
    step = [1e-4, 1e-4, 1e-3]
    sol = _hopper.least_squares(
        lambda x: residual(math.exp(x[0]), math.exp(x[1]), x[2]),
        [float(v) for v in np.clip([math.log(kp0), math.log(kd0), start], lo, hi)],
        lower=lo,
        upper=hi,
        scale=[0.1, 0.1, 0.002],
        step_abs=step,
        step_rel=step,
        iterations=200,
        ftol=0.0,
        xtol=1e-10,
    )
    x = sol["x"]
    kp, kd, delay = math.exp(x[0]), math.exp(x[1]), float(x[2])
    stuck = _at_bounds(x, lo, hi)
    if stuck:
        raise ValueError(f"the fit is stuck at its search bounds ({'; '.join(stuck)}): the log does not determine "
                         "the servo (too short, too little motion, or not a leg swinging freely); nothing written")
    return Fit(kp, kd, delay, before, rms(residual(kp, kd, delay)), int(known.sum()))


def _at_bounds(x: Sequence[float], lo: Sequence[float], hi: Sequence[float]) -> list[str]:
    """The fitted values at (within 0.1% of the range of) a bound of the search box: Kp and Kd at
    either bound, the delay at its largest (a delay of 0 is a fast servo, not a failed fit)."""
    names = [("Kp", "N·m/rad", math.exp), ("Kd", "N·m·s/rad", math.exp), ("delay", "s", float)]
    out = []
    for i, (name, unit, value) in enumerate(names):
        margin = 1e-3 * (hi[i] - lo[i])
        ends = ((lo[i], x[i] - lo[i] <= margin, "lowest"), (hi[i], hi[i] - x[i] <= margin, "highest"))
        for bound, near, which in ends:
            if near and not (name == "delay" and which == "lowest"):
                out.append(f"{name} = {value(x[i]):.6g} {unit}, the {which} searched is {value(bound):.6g}")
    return out
