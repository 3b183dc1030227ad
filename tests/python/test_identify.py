"""``python -m hopper.servo identify`` on synthetic logs: the leg's response to a real log's
set-points made here from known Kp, Kd and delay plus measurement noise, by an independent
model (the pendulum's inertia and gravity derived from the segments' positions, integrated by
scipy's DOP853 on the exact eq. 5 input); the fit must recover the delay within ±2 ms over
5–50 ms and the gains within 10%.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import hopper
import numpy as np
import pytest
from conftest import run_cli
from hopper import servo
from hopper.servo import identification
from scipy.integrate import solve_ivp

POLICY = [2.5, 3.0, 2.0, 3.3, 2.7]
A, B, PHI = math.radians(35), math.radians(40), math.pi
NOISE_RAD = math.radians(0.1)  # about a Dynamixel position unit (0.088°)


def eq5(t):
    """θd and θ̇d of eq. 5 through POLICY at times t (s); before 0: held at θd(0), rate 0."""
    ends = np.cumsum([1 / w for w in POLICY])
    starts = np.concatenate([[0.0], ends[:-1]])
    k = np.clip(np.searchsorted(ends, t, side="right"), 0, len(POLICY) - 1)
    w = 2 * np.pi * np.asarray(POLICY)[k]
    phase = w * (t - starts[k]) + PHI
    theta = np.where(t < 0, B + A * np.sin(PHI), B + A * np.sin(phase))
    rate = np.where(t < 0, 0.0, A * w * np.cos(phase))
    return theta, rate


def pendulum(robot):
    """Inertia about the hip (kg·m²) and gravity torque (N·m, a function of θ1) of the rigid leg,
    from the segments' centres of mass moving with θ1 (numerical derivatives)."""
    d = robot.to_dict()
    g, m, k = d["geometry"], d["mass"], d["knee"]
    bend = math.pi - math.radians(k["rest_deg"])

    def coms(th):
        knee = np.array([g["l3"] * math.sin(th), -g["l3"] * math.cos(th)])
        upper = m["c1"] * np.array([math.sin(th), -math.cos(th)])
        lower = knee + m["c2"] * np.array([math.sin(th - bend), -math.cos(th - bend)])
        return upper, lower

    h = 1e-6
    (u1, l1), (u0, l0) = coms(0.3 + h), coms(0.3 - h)
    inertia = m["m1"] * np.sum(((u1 - u0) / (2 * h)) ** 2) + m["m2"] * np.sum(((l1 - l0) / (2 * h)) ** 2)
    inertia += m["i1"] + m["i2"]

    def potential(th):
        upper, lower = coms(th)
        return d["ground"]["gravity"] * (m["m1"] * upper[1] + m["m2"] * lower[1])

    return inertia, lambda th: -(potential(th + h) - potential(th - h)) / (2 * h)


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    """A real log of the rehearsal policy (dry run: nothing measured) on an unloaded host."""
    path = tmp_path_factory.mktemp("identify") / "stream.txt"
    with servo.open("dynamixel", dry_run=path, max_rate_deg_s=5000, min_angle_deg=-10, max_angle_deg=90) as hip:
        log = hip.play(POLICY, amplitude_deg=35, offset_deg=40, phase_deg=180)
    log.late[:] = 0.0
    return log


def synthetic(log, robot, kp, kd, delay, seed):
    """The log with the response of the independent model as its measured angle, plus noise."""
    inertia, gravity = pendulum(robot)

    def rhs(t, y):
        theta_d, rate_d = eq5(np.array([t - delay]))
        return [y[1], (kp * (theta_d[0] - y[0]) + kd * (rate_d[0] - y[1]) + gravity(y[0])) / inertia]

    t = np.asarray(log.t, float)
    sol = solve_ivp(rhs, (t[0], t[-1]), [B, 0.0], method="DOP853", t_eval=t, rtol=1e-10, atol=1e-12, max_step=2e-3)
    noisy = sol.y[0] + np.random.default_rng(seed).normal(0.0, NOISE_RAD, len(t))
    out = servo.ServoLog.from_dict(log.to_dict())
    out.measured = noisy
    return out


@pytest.mark.parametrize("delay_ms", [5, 15, 30, 50])
def test_the_delay_and_gains_are_recovered(log, delay_ms):
    robot = hopper.Robot()
    fit = identification.identify(synthetic(log, robot, 15.0, 0.01, delay_ms / 1000, seed=delay_ms), robot)
    assert abs(fit.delay_s * 1000 - delay_ms) <= 2.0, fit
    assert abs(fit.kp / 15.0 - 1) <= 0.10, fit
    assert abs(fit.kd / 0.01 - 1) <= 0.10, fit
    # The fit explains the log to near its noise (the set-points are samples of eq. 5, so a
    # little is left); the robot's ideal servo is far off.
    assert fit.rms_after_rad < 2.5 * NOISE_RAD and fit.rms_before_rad > 5 * fit.rms_after_rad


def test_the_command_writes_an_overlay_the_simulator_reads(log, tmp_path):
    robot = hopper.Robot()
    src = tmp_path / "hip-log.json"
    synthetic(log, robot, 25.0, 0.03, 0.02, seed=1).save(src)
    out = tmp_path / "fit.toml"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    proc = subprocess.run([sys.executable, "-m", "hopper.servo", "identify", str(src), "--out", str(out)],
                          capture_output=True, text=True, timeout=600, env=env)
    assert proc.returncode == 0, proc.stderr
    assert "RMS error" in proc.stderr and "fitted" in proc.stderr
    fitted = hopper.Robot.from_toml(out).to_dict()["hip"]
    assert abs(fitted["delay_s"] - 0.02) <= 0.002 and abs(fitted["kp"] / 25 - 1) <= 0.1
    assert abs(fitted["kd"] / 0.03 - 1) <= 0.1
    # A log without measured angles cannot be fitted: a clear error, nothing written.
    log.save(src)
    out.unlink()
    proc = subprocess.run([sys.executable, "-m", "hopper.servo", "identify", str(src), "--out", str(out)],
                          capture_output=True, text=True, timeout=600, env=env)
    assert proc.returncode == 2 and "read-back on" in proc.stderr and not out.exists()


def _edited(log, edit):
    doc = json.loads(json.dumps(log.to_dict()))  # a deep copy: the settings' lists are the log's own
    edit(doc)
    return doc


def _measured(log, values):
    out = servo.ServoLog.from_dict(log.to_dict())
    out.measured = np.asarray(values, float)
    return out.to_dict()


BAD_LOGS = {
    # The leg never moved: every fit would sit at the search bounds.
    "constant": (lambda log: _measured(log, np.full(len(log.t), B)), "the measured angle is constant"),
    # Perfect tracking needs infinite stiffness: Kp runs into its bound.
    "stuck": (lambda log: _measured(log, log.target), "the fit is stuck at its search bounds ("),
    "negative frequency": (lambda log: _edited(log, lambda d: d["settings"]["frequencies_hz"].__setitem__(1, -3.0)),
                           "settings.frequencies_hz[1] = -3.0"),
    "no frequencies": (lambda log: _edited(log, lambda d: d["settings"].__setitem__("frequencies_hz", [])),
                       "settings.frequencies_hz = []"),
    "min > max": (lambda log: _edited(log, lambda d: d["settings"].__setitem__("min_angle_rad", 2.0)),
                  "settings.min_angle_rad = 2.0 is not below settings.max_angle_rad"),
    # One send a million seconds late: the integration would need 10^9 stages (GiBs).
    "garbage time": (lambda log: _edited(synthetic(log, hopper.Robot(), 15.0, 0.01, 0.01, seed=3),
                                         lambda d: d["samples"]["late"].__setitem__(-1, 1e6)),
                     "integration stages at the stiffest gains searched: the limit is 4000000"),
    "a list": (lambda log: [1, 2, 3], "a list, not a JSON object"),
    "no late": (lambda log: _edited(log, lambda d: d["samples"].pop("late")), "samples.late: expected a list"),
}


@pytest.mark.parametrize("case", list(BAD_LOGS))
def test_a_log_that_cannot_be_fitted_is_a_one_line_error_and_nothing_is_written(log, tmp_path, case):
    make, words = BAD_LOGS[case]
    src, out = tmp_path / "hip-log.json", tmp_path / "fit.toml"
    doc = make(servo.ServoLog.from_dict(json.loads(json.dumps(log.to_dict()))))
    src.write_text(json.dumps(doc))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    proc = subprocess.run([sys.executable, "-m", "hopper.servo", "identify", str(src), "--out", str(out)],
                          capture_output=True, text=True, timeout=600, env=env)
    assert proc.returncode == 2, proc.stderr
    assert words in proc.stderr and "Traceback" not in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert not out.exists()


def test_identify_replaces_only_its_own_overlay_without_force(log, tmp_path, hopper_bin):
    src = tmp_path / "hip-log.json"
    synthetic(log, hopper.Robot(), 25.0, 0.03, 0.02, seed=2).save(src)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))

    def identify_into(out, *extra):
        return subprocess.run([sys.executable, "-m", "hopper.servo", "identify", str(src), "--out", str(out), *extra],
                              capture_output=True, text=True, timeout=600, env=env)

    # A document of the real writer's (a simulation) is not replaced without --force.
    other = tmp_path / "sim.json"
    assert run_cli(hopper_bin, "simulate", "--omega", "2.7", "--cycles", "2", "--out", str(other),
                   cwd=tmp_path).returncode == 0
    before = other.read_bytes()
    proc = identify_into(other)
    assert proc.returncode == 2 and "--out" in proc.stderr and "--force" in proc.stderr
    assert other.read_bytes() == before
    # Its own overlay is rewritten, and --force replaces anything.
    own = tmp_path / "fit.toml"
    assert identify_into(own).returncode == 0
    assert identify_into(own).returncode == 0
    assert identify_into(other, "--force").returncode == 0
    assert hopper.Robot.from_toml(other).to_dict()["hip"]["kp"] > 0


def test_identify_then_the_controller_planning_on_its_overlay_recovers_the_distance(log, tmp_path, hopper_bin):
    """The loop of issue 25: a servo log of a hip 20 ms late with Kp, Kd −30 % → ``identify``
    (the real command) → its robot overlay → the controller planning on that overlay
    (``--mpc-robot``) keeps ≥ 95 % of the distance it makes when its model is the plant; on the
    nominal robot's model it makes far less."""
    robot = hopper.Robot()
    src = tmp_path / "hip-log.json"
    synthetic(log, robot, 10.5, 0.007, 0.02, seed=2).save(src)
    fit = tmp_path / "fit.toml"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    proc = subprocess.run([sys.executable, "-m", "hopper.servo", "identify", str(src), "--out", str(fit)],
                          capture_output=True, text=True, timeout=600, env=env)
    assert proc.returncode == 0, proc.stderr
    plant = tmp_path / "plant.toml"
    plant.write_text("[hip]\nkp = 10.5\nkd = 0.007\ndelay_s = 0.02\n")
    nominal = tmp_path / "nominal.toml"
    nominal.write_text("")

    def distance(model: Path) -> float:
        out = tmp_path / f"mpc-{model.stem}.json"
        args = ["simulate", "--robot", str(plant), "--mpc", "--mpc-robot", str(model), "--cycles", "15",
                "--out", str(out)]
        done = subprocess.run([str(hopper_bin), *args], capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, done.stderr
        return json.loads(out.read_text())["outcome"]["distance"]

    on_plant, on_fit, on_nominal = distance(plant), distance(fit), distance(nominal)
    assert on_plant > 1.0, on_plant
    assert on_fit >= 0.95 * on_plant, (on_fit, on_plant, fit.read_text())
    assert on_nominal < 0.5 * on_plant, (on_nominal, on_plant)


def test_the_cores_leg_and_target_are_the_independent_models(log):
    """The leg and the eq. 5 input the fit simulates (the core's, ``_hopper.SwingingLeg`` and
    ``HipTarget``) are this file's independent pendulum and eq. 5."""
    robot = hopper.Robot()
    inertia, gravity = pendulum(robot)
    leg = hopper._hopper.SwingingLeg(robot)
    assert abs(leg.inertia / inertia - 1) < 1e-6, (leg.inertia, inertia)
    for theta in (-0.3, 0.2, 1.0):
        assert abs(leg.gravity_torque(theta) - gravity(theta)) < 1e-6, theta
    # Before the run, through every cycle and past its end; B ± A stays within the log's limits.
    t = np.linspace(-0.2, 2.5, 541)
    angle, rate = identification.hip_target(log)(t)
    want_angle, want_rate = eq5(t)
    assert np.max(np.abs(angle - want_angle)) < 1e-9 and np.max(np.abs(rate - want_rate)) < 1e-7


def test_the_cores_fitter_recovers_a_known_parameter():
    """``_hopper.least_squares``, the core's fitter (the adapting controller's too): a decay
    a·exp(−b·t) sampled from a = 2.5, b = 1.3 is fitted back from a = 1, b = 0.5."""
    t = np.linspace(0.0, 2.0, 30)

    def decay(x):
        return x[0] * np.exp(-x[1] * t) - 2.5 * np.exp(-1.3 * t)

    kw = dict(lower=[0.0, 0.0], upper=[10.0, 10.0], scale=[1.0, 1.0], step_abs=[1e-7, 1e-7], step_rel=[1e-7, 1e-7])
    sol = hopper._hopper.least_squares(decay, [1.0, 0.5], **kw)
    assert abs(sol["x"][0] - 2.5) < 1e-8 and abs(sol["x"][1] - 1.3) < 1e-8, sol
    assert sol["cost"] < 1e-16 and sol["evaluations"] > sol["iterations"] > 0
    assert np.allclose(sol["residuals"], decay(np.asarray(sol["x"])))
    # A bound holds: b at most 1.
    bounded = hopper._hopper.least_squares(decay, [1.0, 0.5], **{**kw, "upper": [10.0, 1.0]})
    assert bounded["x"][1] == 1.0 and bounded["cost"] > 1e-6
    with pytest.raises(ValueError, match=r"least_squares\.lower\[1\]"):
        hopper._hopper.least_squares(decay, [1.0, 0.5], **{**kw, "lower": [0.0, 20.0]})
    with pytest.raises(TypeError, match="1-D float64 array"):
        hopper._hopper.least_squares(lambda x: [1.0, 2.0], [1.0, 0.5], **kw)
    with pytest.raises(ZeroDivisionError):
        hopper._hopper.least_squares(lambda x: 1 / 0, [1.0, 0.5], **kw)


def test_identify_needs_no_scipy(log, tmp_path):
    """The fit is the core's: identify runs with scipy unimportable."""
    src = tmp_path / "hip-log.json"
    synthetic(log, hopper.Robot(), 15.0, 0.01, 0.02, seed=4).save(src)
    code = ("import sys; sys.modules['scipy'] = None; from hopper.servo import identification, ServoLog; "
            f"f = identification.identify(ServoLog.load({str(src)!r})); print(f.delay_s)")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600, env=env)
    assert proc.returncode == 0, proc.stderr
    assert abs(float(proc.stdout) - 0.02) <= 0.002
