"""Servo identification: the hip's PD gains and pure delay, fitted to a log of the leg swinging
in the air (the rehearsal of docs/servo.md, with the robot lifted off the ground).

The simulator assumes (MODEL.md §3, eq. 5) that the hip torque is
``Kp·(θd(t − τ) − θ1) + Kd·(θ̇d(t − τ) − θ̇1)``, with τ the servo's delay (``hip.delay_s``). With
the body held, the leg is one rigid pendulum about the hip (the knee at its rest angle), so

    J·θ̈1 = Kp·(θd(t − τ) − θ1) + Kd·(θ̇d(t − τ) − θ̇1) + G(θ1)

with J the leg's inertia about the hip and G the gravity torque, both from the robot's masses
and lengths. θd is eq. 5 as the logged run defined it (:func:`hip_target`), held at its first value
before the run began, and the leg starts at rest where it was first measured.
:func:`identify` integrates this for trial values of (Kp, Kd, τ) and lets
``scipy.optimize.least_squares`` minimise the error to the measured angle.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import Robot

#: The first line of every overlay ``identify`` writes: how a later run knows it may replace one.
OVERLAY_HEADER = "# Fitted by python -m hopper.servo identify"
#: Largest delay searched, s.
MAX_DELAY_S = 0.2
#: The search box of the fit: Kp (N·m/rad), Kd (N·m·s/rad), delay (s), lowest and highest.
KP_RANGE = (1e-3, 1e4)
KD_RANGE = (1e-6, 1e2)
DELAY_RANGE = (0.0, MAX_DELAY_S)
#: Most RK4 stage points one simulation of a log may take (each a float in a handful of arrays):
#: a log whose sample times would need more is refused up front, naming both numbers.
MAX_STAGES = 4_000_000


@dataclass(frozen=True)
class Leg:
    """The leg as a rigid pendulum about the hip: inertia ``j`` (kg·m²), and the gravity torque
    ``-g·s1·(p·sin a1 + q·sin a2)`` (N·m) with ``a1 = s1·θ1`` and ``a2 = a1 − bend`` (rad)."""

    j: float
    p: float
    q: float
    s1: float
    bend: float
    g: float

    @classmethod
    def of(cls, robot: Robot) -> Leg:
        """The leg of ``robot``, its knee at the rest angle."""
        d = robot.to_dict()
        geo, mass, knee, hip = d["geometry"], d["mass"], d["knee"], d["hip"]
        l3, m1, m2 = geo["l3"], mass["m1"], mass["m2"]
        c1, c2, i1, i2 = mass["c1"], mass["c2"], mass["i1"], mass["i2"]
        s1 = 1.0 if hip["forward_positive"] else -1.0
        s2 = 1.0 if knee["bends"] == "forward" else -1.0
        bend = s2 * (math.pi - math.radians(knee["rest_deg"]))
        j = m1 * c1 * c1 + i1 + m2 * (l3 * l3 + c2 * c2 + 2 * l3 * c2 * math.cos(bend)) + i2
        return cls(j, m1 * c1 + m2 * l3, m2 * c2, s1, bend, d["ground"]["gravity"])

    def gravity(self, theta1: float) -> float:
        """Gravity torque about the hip at θ1 (rad), N·m."""
        a1 = self.s1 * theta1
        return -self.g * self.s1 * (self.p * math.sin(a1) + self.q * math.sin(a1 - self.bend))


def hip_target(log: Any) -> Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """θd and θ̇d (rad, rad/s) of eq. 5 as the log's run defined it (its frequencies, A, B, φ0,
    within its angle limits), as functions of time since the first sample, s; before it, held
    at the first target with rate 0 (the servo was just enabled, the leg at rest).

    The simulator drives the servo with this continuous target, so a servo that only gets its
    samples (held between them) shows a delay half a sample longer: the fit includes it."""
    st = log.settings
    freqs = np.asarray(st["frequencies_hz"], float)
    a, b, phi = st["amplitude_rad"], st["offset_rad"], st["phase_rad"]
    lo, hi = st["min_angle_rad"], st["max_angle_rad"]
    ends = np.cumsum(1.0 / freqs)
    starts = ends - 1.0 / freqs

    def target(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        k = np.clip(np.searchsorted(ends, t, side="right"), 0, len(freqs) - 1)
        w = 2 * np.pi * freqs[k]
        phase = np.where(t < 0, phi, w * (t - starts[k]) + phi)
        theta = b + a * np.sin(phase)
        rate = np.where(t < 0, 0.0, a * w * np.cos(phase))
        inside = (theta >= lo) & (theta <= hi)
        return np.clip(theta, lo, hi), np.where(inside, rate, 0.0)

    return target


def hip_response(
    leg: Leg,
    t: np.ndarray,
    target: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
    kp: float,
    kd: float,
    delay_s: float,
    theta0: float,
) -> np.ndarray:
    """θ1 (rad) at the times ``t`` (s, increasing) of the leg driven by ``target`` (θd and θ̇d
    as functions of time, see :func:`hip_target`) through gains ``kp`` (N·m/rad), ``kd``
    (N·m·s/rad) and the delay ``delay_s`` (s), starting at rest at ``theta0`` (rad) at ``t[0]``.

    Fixed-step RK4 with every stage's input evaluated up front (one numpy call, not one per
    step); the step is at most half the sample spacing and small against the servo's own time
    constants, so the integration error stays far below a position unit."""
    t = np.asarray(t, float)
    subs = _sub_steps(leg, t, kp, kd)
    if 2 * int(subs.sum()) + 1 > MAX_STAGES:
        raise ValueError(f"the log's sample times need {2 * int(subs.sum()) + 1} integration stages: the limit "
                         f"is {MAX_STAGES} (a log of at most a few minutes at a steady rate)")
    # Every RK4 stage time (the sub-steps' midpoints and ends) and the delayed input there.
    ts = np.concatenate([t[:1]] + [np.linspace(t[i], t[i + 1], 2 * n + 1)[1:] for i, n in enumerate(subs)])
    u, ud = target(ts - delay_s)
    j, g = leg.j, leg.gravity

    def acc(k: int, th: float, om: float) -> float:
        return (kp * (u[k] - th) + kd * (ud[k] - om) + g(th)) / j

    out = np.empty(len(t))
    th, om = float(theta0), 0.0
    out[0] = th
    k = 0
    for i, n in enumerate(subs):
        h = (t[i + 1] - t[i]) / n
        for _ in range(n):
            a1 = acc(k, th, om)
            om2 = om + 0.5 * h * a1
            a2 = acc(k + 1, th + 0.5 * h * om, om2)
            om3 = om + 0.5 * h * a2
            a3 = acc(k + 1, th + 0.5 * h * om2, om3)
            om4 = om + h * a3
            a4 = acc(k + 2, th + h * om3, om4)
            th += h * (om + 2 * om2 + 2 * om3 + om4) / 6
            om += h * (a1 + 2 * a2 + 2 * a3 + a4) / 6
            k += 2
        out[i + 1] = th
    return out


def _sub_steps(leg: Leg, t: np.ndarray, kp: float, kd: float) -> np.ndarray:
    """RK4 sub-steps between consecutive times ``t`` (s): each at most half the smallest
    spacing and small against the servo's time constants at gains ``kp`` and ``kd``."""
    fastest = max(math.sqrt(max(kp, 0.0) / leg.j), max(kd, 0.0) / leg.j, 1e-9)
    dt = np.diff(t)
    h_max = min(0.5 * float(np.min(dt)), 0.3 / fastest)
    # In floats first: a wild spacing must not overflow the int conversion.
    subs = np.maximum(1.0, np.ceil(dt / h_max))
    return subs.astype(np.int64) if float(subs.sum()) <= MAX_STAGES else np.full(len(dt), MAX_STAGES, np.int64)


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
    try:
        from scipy.optimize import least_squares
    except ImportError:
        raise ImportError("identify needs scipy: pip install 'hopper-sim[identify]' (or scipy)") from None
    robot = robot if robot is not None else Robot()
    leg = Leg.of(robot)
    t, measured = _log_arrays(log)
    target = hip_target(log)
    known = np.isfinite(measured)
    hip = robot.to_dict()["hip"]
    kp0, kd0 = float(hip["kp"]), max(float(hip["kd"]), 1e-4)
    delay0 = float(hip.get("delay_s", 0.0))

    # Bounded memory up front: the simulation at the stiffest gains searched must fit.
    stages = 2 * int(_sub_steps(leg, t, KP_RANGE[1], KD_RANGE[1]).sum()) + 1
    if stages > MAX_STAGES:
        raise ValueError(f"the log's sample times need {stages} integration stages at the stiffest gains searched: "
                         f"the limit is {MAX_STAGES} (a log of at most a few minutes at a steady rate)")

    def residual(kp: float, kd: float, delay: float) -> np.ndarray:
        sim = hip_response(leg, t, target, kp, kd, delay, measured[0])
        return (sim - measured)[known]

    def rms(r: np.ndarray) -> float:
        return float(np.sqrt(np.mean(r * r)))

    before = rms(residual(kp0, kd0, delay0))
    # A coarse scan of the delay at the robot's gains keeps the fit out of a wrong period.
    scan = np.arange(0.0, MAX_DELAY_S + 1e-9, 0.01)
    start = min(scan, key=lambda d: rms(residual(kp0, kd0, d)))
    lo = [math.log(KP_RANGE[0]), math.log(KD_RANGE[0]), DELAY_RANGE[0]]
    hi = [math.log(KP_RANGE[1]), math.log(KD_RANGE[1]), DELAY_RANGE[1]]
    sol = least_squares(
        lambda x: residual(math.exp(x[0]), math.exp(x[1]), x[2]),
        x0=np.clip([math.log(kp0), math.log(kd0), start], lo, hi),
        bounds=(lo, hi),
        x_scale=[0.1, 0.1, 0.002],
        diff_step=[1e-4, 1e-4, 1e-3],
    )
    kp, kd, delay = math.exp(sol.x[0]), math.exp(sol.x[1]), float(sol.x[2])
    stuck = _at_bounds(sol.x, lo, hi)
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
