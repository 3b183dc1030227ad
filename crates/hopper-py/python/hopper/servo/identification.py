"""Servo identification: the hip's PD gains and pure delay, fitted to a log of the leg swinging
in the air (the README's rehearsal with the robot lifted off the ground).

The simulator assumes (MODEL.md §3, eq. 5) that the hip torque is
``Kp·(θd(t − τ) − θ1) + Kd·(θ̇d(t − τ) − θ̇1)``, with τ the servo's delay (``hip.delay_s``). With
the body held, the leg is one rigid pendulum about the hip (the knee at its rest angle), so

    J·θ̈1 = Kp·(θd(t − τ) − θ1) + Kd·(θ̇d(t − τ) − θ̇1) + G(θ1)

with J the leg's inertia about the hip and G the gravity torque, both from the robot's masses
and lengths. θd is the set-point the log says was sent (linear between samples, its slope the
rate), held at the first set-point before the run began, and the leg starts at rest where it was
first measured. :func:`identify` integrates this for trial values of (Kp, Kd, τ) and lets
``scipy.optimize.least_squares`` minimise the error to the measured angle.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from .. import Robot

#: Largest delay searched, s.
MAX_DELAY_S = 0.2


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


def hip_response(
    leg: Leg,
    t: np.ndarray,
    target: np.ndarray,
    kp: float,
    kd: float,
    delay_s: float,
    theta0: float,
) -> np.ndarray:
    """θ1 (rad) at the times ``t`` (s, increasing) of the leg driven by the set-points
    ``target`` (rad) sent at ``t``, with gains ``kp`` (N·m/rad), ``kd`` (N·m·s/rad) and delay
    ``delay_s`` (s), starting at rest at ``theta0`` (rad).

    Fixed-step RK4: the input is sampled, so an adaptive step gains nothing; the step is at most
    half the sample spacing and small against the servo's own time constants."""
    t = np.asarray(t, float)
    target = np.asarray(target, float)
    rate = np.gradient(target, t) if len(t) > 1 else np.zeros_like(target)
    fastest = max(math.sqrt(max(kp, 0.0) / leg.j), max(kd, 0.0) / leg.j, 1e-9)
    h_max = min(0.5 * float(np.min(np.diff(t))) if len(t) > 1 else 1e-3, 0.3 / fastest)
    # Every RK4 stage time (grid points and midpoints), and the delayed input there.
    subs = np.maximum(1, np.ceil(np.diff(t) / h_max).astype(int))
    stage_t = [t[:1]]
    for i, n in enumerate(subs):
        stage_t.append(np.linspace(t[i], t[i + 1], 2 * n + 1)[1:])
    ts = np.concatenate(stage_t)
    shifted = ts - delay_s
    u = np.interp(shifted, t, target)
    ud = np.where(shifted < t[0], 0.0, np.interp(shifted, t, rate))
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
            a2 = acc(k + 1, th + 0.5 * h * om, om + 0.5 * h * a1)
            om2 = om + 0.5 * h * a1
            a3 = acc(k + 1, th + 0.5 * h * om2, om + 0.5 * h * a2)
            om3 = om + 0.5 * h * a2
            a4 = acc(k + 2, th + h * om3, om + h * a3)
            om4 = om + h * a3
            th += h * (om + 2 * om2 + 2 * om3 + om4) / 6
            om += h * (a1 + 2 * a2 + 2 * a3 + a4) / 6
            k += 2
        out[i + 1] = th
    return out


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
        head = f"# Fitted by python -m hopper.servo identify{' from ' + source if source else ''}: RMS error "
        head += f"{math.degrees(self.rms_before_rad):.3f} deg before, {math.degrees(self.rms_after_rad):.3f} deg after.\n"
        return head + f"[hip]\nkp = {self.kp!r}\nkd = {self.kd!r}\ndelay_s = {self.delay_s!r}\n"


def _log_arrays(log: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if isinstance(log, Mapping):
        from . import ServoLog

        log = ServoLog.from_dict(log)
    t = np.asarray(log.t, float) + np.asarray(log.late, float)
    target = np.asarray(log.target, float)
    measured = np.asarray(log.measured, float)
    if len(t) < 20:
        raise ValueError(f"the log has {len(t)} samples: at least 20 are needed to fit three values")
    if not np.all(np.diff(t) > 0):
        raise ValueError("the log's send times are not increasing")
    if np.count_nonzero(np.isfinite(measured)) < 20:
        raise ValueError("the log has fewer than 20 measured angles: record it with read-back on")
    if not math.isfinite(measured[0]):
        raise ValueError("the log's first sample has no measured angle: the fit starts there")
    return t, target, measured


def identify(log: Any, robot: Robot | None = None) -> Fit:
    """Fits Kp, Kd and the delay to ``log`` (a :class:`hopper.servo.ServoLog` or its dict) of
    the leg swinging in the air, with the leg's inertia and gravity from ``robot`` (default: the
    default preset), whose hip values are also where the search starts and the "before" error.
    """
    robot = robot if robot is not None else Robot()
    leg = Leg.of(robot)
    t, target, measured = _log_arrays(log)
    known = np.isfinite(measured)
    hip = robot.to_dict()["hip"]
    kp0, kd0 = float(hip["kp"]), max(float(hip["kd"]), 1e-4)
    delay0 = float(hip.get("delay_s", 0.0))

    def residual(kp: float, kd: float, delay: float) -> np.ndarray:
        sim = hip_response(leg, t, target, kp, kd, delay, measured[0])
        return (sim - measured)[known]

    def rms(r: np.ndarray) -> float:
        return float(np.sqrt(np.mean(r * r)))

    before = rms(residual(kp0, kd0, delay0))
    # A coarse scan of the delay at the robot's gains keeps the fit out of a wrong period.
    scan = np.arange(0.0, MAX_DELAY_S + 1e-9, 0.01)
    start = min(scan, key=lambda d: rms(residual(kp0, kd0, d)))
    sol = least_squares(
        lambda x: residual(math.exp(x[0]), math.exp(x[1]), x[2]),
        x0=[math.log(kp0), math.log(kd0), start],
        bounds=([math.log(1e-3), math.log(1e-6), 0.0], [math.log(1e4), math.log(1e2), MAX_DELAY_S]),
        x_scale=[0.1, 0.1, 0.002],
        diff_step=[1e-4, 1e-4, 1e-3],
    )
    kp, kd, delay = math.exp(sol.x[0]), math.exp(sol.x[1]), float(sol.x[2])
    return Fit(kp, kd, delay, before, rms(residual(kp, kd, delay)), int(known.sum()))
