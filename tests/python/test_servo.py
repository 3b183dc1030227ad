"""hopper.servo against emulated servos on real pseudo-terminals (no hardware needed).

Timing is reported, never asserted: the machine running the tests may be loaded. What is
asserted is what the player guarantees whatever the load: no set-point reaches the servo before
its own deadline, stale samples are skipped and counted, and every run ends with torque off.
"""

from __future__ import annotations

import _thread
import json
import math
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))

from hopper import servo  # noqa: E402
from servo_emulator import DynamixelEmulator, MaestroEmulator, decode_dynamixel  # noqa: E402

A, B, PHI = math.radians(35), math.radians(40), math.pi
RATE = 200.0
# Wide limits: nothing in the paper's sinusoid is clipped, so targets can be compared exactly.
WIDE = dict(min_angle_deg=-10, max_angle_deg=90, max_rate_deg_s=5000)


def expected_theta(freqs, rate=RATE, a=A, b=B, phi=PHI):
    """Eq. 5 sampled at `rate`, computed independently of the Rust schedule: (θd, cycle)."""
    ends = np.cumsum([1.0 / w for w in freqs])
    thetas, cycles = [], []
    n = 0
    while True:
        t = n / rate
        k = int(np.searchsorted(ends, t + 1e-9 / rate, side="right"))
        if k >= len(freqs):
            return np.array(thetas), np.array(cycles)
        start = 0.0 if k == 0 else ends[k - 1]
        thetas.append(b + a * math.sin(2 * math.pi * freqs[k] * (t - start) + phi))
        cycles.append(k)
        n += 1


def dxl_raw(theta, zero_deg=180.0, direction=1):
    return np.round((zero_deg + direction * np.degrees(theta)) * 4096 / 360).astype(int)


def dxl_emulator(**kw):
    # Starts where the first target is (θd(0) = B), so the rate limit changes nothing.
    return DynamixelEmulator(position=int(dxl_raw(B)), **kw)


def open_dxl(emu, **kw):
    # A reply timeout long enough that an emulator thread starved by a loaded machine still answers in time:
    # a late reply would read as a retry and break the retry counts asserted below.
    args = dict(baudrate=1_000_000, timeout_s=1.0, retries=2, **WIDE)
    args.update(kw)
    return servo.open("dynamixel", port=emu.port, **args)


def torque_history(emu, settle_s=1.0):
    """Torque Enable values received; waits up to `settle_s` for the last to be a 0 (an
    unacknowledged torque-off may still be in flight to the emulator thread)."""
    deadline = time.monotonic() + settle_s
    while True:
        history = [r.value for r in emu.of_kind("torque")]
        if (history and history[-1] == 0) or time.monotonic() > deadline:
            return history
        time.sleep(0.005)


def last_command_is_torque_off(emu):
    torque_history(emu)
    with emu._lock:
        commands = [r for r in emu.received if r.kind in ("goal", "torque")]
    return commands[-1].kind == "torque" and commands[-1].value == 0


# ---------------------------------------------------------------------------------------------
# Dynamixel: the stream itself


def servo_side_period(received, samples):
    """Least-squares slope of the emulator's arrival times against sample index, s."""
    return float(np.polyfit(np.asarray(samples, float), [r.time for r in received], 1)[0])


def test_dynamixel_targets_decode_to_the_sinusoid_and_switch_cycles():
    freqs = [3.0, 7.0]
    theta, cycles = expected_theta(freqs)
    assert len(theta) == 67 + 29
    with dxl_emulator() as emu:
        with open_dxl(emu) as hip:
            log = hip.play(freqs, amplitude_deg=35, offset_deg=40, rate_hz=RATE)
        got = np.array([g.value for g in emu.of_kind("goal")])
        n = log.sample
        # Every set-point sent arrived, and decodes to eq. 5 within one position unit. (On a
        # loaded machine a stale sample may be skipped; it is then counted, never sent late.)
        assert len(got) == len(log) and len(log) + log.skipped == len(theta)
        assert (log.sample < 67).any() and (log.sample >= 67).any()
        assert np.max(np.abs(got - dxl_raw(theta[n]))) <= 1
        # ω switches at the right sample: cycle 1 (7 Hz) starts at ceil(200/3) = 67.
        assert np.array_equal(log.cycle, cycles[n])
        assert np.all(log.cycle[n < 67] == 0) and np.all(log.cycle[n >= 67] == 1)
        late = n >= 67
        t_in_cycle = n[late] / RATE - 1 / 3
        assert np.max(np.abs(got[late] - dxl_raw(B + A * np.sin(2 * np.pi * 7 * t_in_cycle + PHI)))) <= 1
        still_3hz = dxl_raw(B + A * np.sin(2 * np.pi * 3 * n[late] / RATE + PHI))
        assert np.max(np.abs(got[late] - still_3hz)) > 50
        # The log: what was sent, what was read back, nothing clipped, torque on then off.
        assert np.array_equal(log.target_raw, got)
        assert np.allclose(log.measured, log.target)
        assert log.clipped_count == 0 and not log.clipped.any()
        assert log.start_from == "measured" and log.retries == 0 and log.error is None
        assert torque_history(emu) == [1, 0] and last_command_is_torque_off(emu)
        assert emu.crc_errors == 0
        assert np.all(log.late >= 0)
        c = log.cadence()
        print(
            f"\n200 Hz Dynamixel with acks and read-back over a pty: host mean period "
            f"{c['mean_period_s'] * 1e3:.3f} ms, jitter {c['jitter_s'] * 1e3:.3f} ms, late mean "
            f"{c['late_mean_s'] * 1e6:.0f} µs, max {c['late_max_s'] * 1e6:.0f} µs, skipped {log.skipped}"
        )


def test_cadence_is_the_requested_rate():
    # One second at 200 Hz, write-only (Status Return Level 1, no read-back), so the cadence is
    # the player's own and not the emulator thread's reply latency.
    with dxl_emulator() as emu:
        emu.status_return_level = 1
        with open_dxl(emu, status_return="read", read_back=False) as hip:
            before = time.monotonic()
            log = hip.play([1.0], rate_hz=RATE)
        assert torque_history(emu) == [1, 0]  # also waits for the unacknowledged last writes
        goals = emu.of_kind("goal")
        assert len(goals) == len(log) and len(log) + log.skipped == 200
        arrivals = np.array([g.time for g in goals])
        c = log.cadence()
        consecutive = np.diff(log.sample) == 1
        servo_periods = np.diff(arrivals)[consecutive]
        servo_period = servo_side_period(goals, log.sample)
        print(
            f"\n200 Hz cadence: host mean period {c['mean_period_s'] * 1e3:.4f} ms, jitter "
            f"{c['jitter_s'] * 1e6:.1f} µs, late mean {c['late_mean_s'] * 1e6:.1f} µs, p99 "
            f"{c['late_p99_s'] * 1e6:.1f} µs, max {c['late_max_s'] * 1e6:.1f} µs; servo side mean "
            f"period {servo_period * 1e3:.4f} ms, jitter {servo_periods.std() * 1e6:.1f} µs, max "
            f"{servo_periods.max() * 1e3:.3f} ms; skipped {log.skipped}"
        )
        # Absolute deadlines: set-point n reaches the servo no sooner than n / rate after the
        # clock started (which is after `before`), however late the ones before it were.
        assert np.all(arrivals >= before + log.sample / RATE)
        assert np.all(log.t == log.sample / RATE) and np.all(log.late >= 0)


def test_safety_limits_clip_and_count():
    freqs = [3.0]
    with dxl_emulator() as emu:
        with open_dxl(emu, min_angle_deg=30, max_angle_deg=60, max_rate_deg_s=300) as hip:
            log = hip.play(freqs, rate_hz=RATE)
        got = np.array([g.value for g in emu.of_kind("goal")])
    deg = (got * 360 / 4096) - 180
    unit = 360 / 4096
    assert deg.min() >= 30 - unit and deg.max() <= 60 + unit
    # One rate-limited step per period between two sends (a loaded machine may skip periods).
    assert np.all(np.abs(np.diff(deg)) <= np.diff(log.sample) * 300 / RATE + 2 * unit)
    assert log.clipped_count == int(log.clipped.sum()) > 0
    requested = np.degrees(log.requested)
    assert requested.min() < 30 and requested.max() > 60
    assert len(got) == len(log) and len(log) + log.skipped == 67


def test_status_return_level_read_only():
    with dxl_emulator() as emu:
        emu.status_return_level = 1
        with open_dxl(emu, status_return="read") as hip:
            log = hip.play([8.0], rate_hz=RATE)
        assert torque_history(emu) == [1, 0]  # also waits for the unacknowledged last writes
        assert len(emu.of_kind("goal")) == len(log) and len(log) + log.skipped == 25
        assert log.retries == 0


# ---------------------------------------------------------------------------------------------
# Dynamixel: faults


def test_no_such_port_is_a_clear_error():
    with pytest.raises(servo.ServoError, match="no such port"):
        servo.open("dynamixel", port="/dev/ttyNOSUCHPORT9")


def test_silent_servo_times_out_at_open():
    with dxl_emulator() as emu:
        emu.mute_after_goals = 0
        with pytest.raises(servo.ServoTimeoutError, match="no reply to PING"):
            open_dxl(emu, timeout_s=0.05, retries=1)
        assert len(emu.of_kind("ping")) == 2  # one try and one retry, then it gives up


def test_unplugged_mid_stream_raises_at_once():
    with dxl_emulator() as emu:
        emu.unplug_after_goals = 20
        with open_dxl(emu) as hip:
            with pytest.raises(servo.ServoError) as info:
                hip.play([1.0, 1.0], rate_hz=RATE)
        # The next send failed: nothing after the 20th goal was attempted (19 were answered).
        msg = str(info.value)
        assert "closed or unplugged" in msg and "making the servo safe failed too" in msg
        log = info.value.log
        assert isinstance(log, servo.ServoLog) and len(log) == 19
        assert log.error == msg and log.release_error


@pytest.mark.parametrize("level, request_", [(2, "WRITE Goal Position"), (1, "READ Present Position")])
def test_reply_timeout_mid_stream_then_torque_off(level, request_):
    with dxl_emulator() as emu:
        emu.status_return_level = level
        emu.mute_after_goals = 10
        status_return = "all" if level == 2 else "read"
        with open_dxl(emu, timeout_s=0.03, retries=1, status_return=status_return) as hip:
            with pytest.raises(servo.ServoTimeoutError, match=f"no reply to {request_} within 30 ms") as info:
                hip.play([1.0], rate_hz=RATE)
        # It gave up on the sample that went unanswered, long before the 200 of the schedule.
        assert len(info.value.log) <= 10
        # The servo went silent, but the torque-off instruction still reached it (with level 2
        # twice: its acknowledgement never came, so it was sent again).
        assert torque_history(emu) == ([1, 0, 0] if level == 2 else [1, 0])
        assert last_command_is_torque_off(emu)


def test_corrupted_status_is_detected_and_retried():
    with dxl_emulator() as emu:
        with open_dxl(emu) as hip:
            emu.corrupt_replies = 2
            log = hip.play([8.0], rate_hz=RATE)
        assert log.retries == 2 and log.error is None
        assert len(log) + log.skipped == 25 and torque_history(emu) == [1, 0]


def test_corrupted_status_fails_after_retries():
    with dxl_emulator() as emu:
        emu.corrupt_after_goals = 5
        with open_dxl(emu, retries=2) as hip:
            with pytest.raises(servo.ServoProtocolError, match=r"3 attempts; last: .*CRC") as info:
                hip.play([2.0], rate_hz=RATE)
        assert len(info.value.log) == 4
        assert last_command_is_torque_off(emu)


def test_malformed_status_is_retried_then_fails():
    with dxl_emulator() as emu:
        with open_dxl(emu, retries=1) as hip:
            emu.malformed_replies = 1
            log = hip.play([8.0], rate_hz=RATE)
            assert log.retries == 1
            emu.malformed_replies = 1
            assert hip.play([8.0], rate_hz=RATE).retries == 1  # counted per run
            # Both attempts at the start-position READ are malformed: the run fails before torque
            # is enabled, and torque-off is still sent.
            emu.malformed_replies = 2
            with pytest.raises(servo.ServoProtocolError, match="2 parameter bytes, expected 4") as info:
                hip.play([8.0], rate_hz=RATE)
            assert len(info.value.log) == 0
        assert torque_history(emu) == [1, 0, 1, 0, 0]


def test_servo_error_bits_raise_and_torque_goes_off():
    with dxl_emulator() as emu:
        emu.error_after_goals = (5, 0x80)
        with open_dxl(emu) as hip:
            with pytest.raises(servo.ServoFaultError, match="hardware alert"):
                hip.play([2.0], rate_hz=RATE)
        assert last_command_is_torque_off(emu)


def test_keyboard_interrupt_turns_torque_off(sigint_raises):
    with dxl_emulator() as emu:
        with open_dxl(emu) as hip:
            timer = threading.Timer(0.3, _thread.interrupt_main)
            timer.start()
            try:
                with pytest.raises(KeyboardInterrupt) as info:
                    hip.play([0.5], rate_hz=RATE)  # 2 s if not interrupted
            finally:
                timer.cancel()
        # Stopped early: fewer set-points than the 400 of the schedule.
        assert 0 < len(info.value.log) + info.value.log.skipped < 400
        assert last_command_is_torque_off(emu)


def test_open_rejects_bad_settings():
    with pytest.raises(ValueError, match="protocol"):
        servo.open("rs485", port="/dev/null")
    with pytest.raises(ValueError, match="exactly one of port"):
        servo.open("dynamixel", port="/dev/null", dry_run="x.txt")
    with pytest.raises(ValueError, match="max_angle_deg"):
        servo.open("dynamixel", dry_run=os.devnull, min_angle_deg=50, max_angle_deg=10)
    with pytest.raises(ValueError, match="dynamixel calibration: unknown field"):
        servo.open("dynamixel", dry_run=os.devnull, calibration={"zero_offset": 3})
    with pytest.raises(ValueError, match="direction"):
        servo.open("dynamixel", dry_run=os.devnull, calibration={"zero_offset_deg": 180, "direction": 2,
                                                                 "min_position": 0, "max_position": 4095})
    with pytest.raises(ValueError, match="Dynamixel id 253"):
        servo.open("dynamixel", dry_run=os.devnull, servo_id=253)
    with servo.open("dynamixel", dry_run=os.devnull) as hip:
        with pytest.raises(ValueError, match="frequencies_hz\\[1\\]"):
            hip.play([2.0, -1.0])
        with pytest.raises(TypeError):
            hip.play("2.0")
    with pytest.raises(servo.ServoError, match="closed"):
        hip.play([2.0])


def test_the_protocols_are_hopper_servos_registry(tmp_path):
    from hopper import _hopper

    registry = _hopper.SERVO_PROTOCOLS
    assert servo.PROTOCOLS == tuple(p["name"] for p in registry) == ("dynamixel", "maestro")
    assert servo.DEFAULT_BAUDRATE == {p["name"]: p["default_baudrate"] for p in registry}
    assert servo.DEFAULT_BAUDRATE == {"dynamixel": 1_000_000, "maestro": 115_200}
    assert {p["name"]: (p["read_back"], p["address"]) for p in registry} == {
        "dynamixel": (True, "servo_id"), "maestro": (False, "channel")}
    # Opened without a baud rate, each protocol runs at its registry's default and is addressed
    # by its own keyword (the dry run's header says both).
    for p in registry:
        stream = tmp_path / f"{p['name']}.txt"
        cal = MAESTRO_CAL if p["name"] == "maestro" else None
        with servo.open(p["name"], dry_run=stream, servo_id=7, channel=5, calibration=cal) as hip:
            hip.play([10.0])
        header = stream.read_text().splitlines()[0]
        address = 7 if p["address"] == "servo_id" else 5
        assert header.endswith(f" {address}, {p['default_baudrate']} baud"), header
    # The compiled half looks the name up in the registry too, and lists what it holds.
    with pytest.raises(ValueError, match='protocol = "rs485": expected "dynamixel" or "maestro"'):
        _hopper.ServoPort("rs485", None, os.devnull, 9600, 1, None, 0.05, 0, False, True)
    usage = subprocess.run([sys.executable, "-m", "hopper.servo", "play", "--help"], capture_output=True, text=True,
                           timeout=60, env=dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path)))
    words = " ".join(usage.stdout.split())
    assert "{dynamixel,maestro}" in words and "(default: dynamixel 1000000, maestro 115200)" in words, usage


# ---------------------------------------------------------------------------------------------
# Maestro

MAESTRO_CAL = dict(angle_deg_a=0.0, pulse_us_a=1000.0, angle_deg_b=90.0, pulse_us_b=2000.0,
                   min_pulse_us=1000.0, max_pulse_us=2000.0, neutral_pulse_us=1000 + 40 / 90 * 1000)


def maestro_qus(theta):
    return np.round((1000 + np.degrees(theta) / 90 * 1000) * 4)


def test_maestro_targets_decode_and_neutral_pulse_at_the_end():
    freqs = [4.0, 6.0]
    theta, _ = expected_theta(freqs)
    with MaestroEmulator() as emu:
        with servo.open("maestro", port=emu.port, channel=3, calibration=MAESTRO_CAL, timeout_s=1.0, **WIDE) as hip:
            log = hip.play(freqs, rate_hz=RATE)
        got = np.array([r.value for r in emu.of_kind("target")])
        assert set(emu.channels) == {3}
        # All but the last: the sinusoid within one quarter-µs; the last: the neutral pulse.
        assert len(got) == len(log) + 1 and len(log) + log.skipped == len(theta)
        assert np.max(np.abs(got[:-1] - maestro_qus(theta[log.sample]))) <= 1
        assert got[-1] == round(MAESTRO_CAL["neutral_pulse_us"] * 4)
        assert log.start_from == "rest pose" and log.clipped_count == 0
        assert np.isnan(log.measured).all()  # read-back is off by default
        assert len(emu.of_kind("get_errors")) == 2  # presence check at open, error check at the end
        period = servo_side_period(emu.of_kind("target")[:-1], log.sample)
        assert abs(period - 1 / RATE) < 0.05 / RATE


def test_maestro_read_back_and_error_register():
    with MaestroEmulator() as emu:
        emu.errors_after_targets = (10, 0x10)
        with servo.open("maestro", port=emu.port, calibration=MAESTRO_CAL, read_back=True, **WIDE) as hip:
            with pytest.raises(servo.ServoFaultError, match="serial protocol error") as info:
                hip.play([8.0], rate_hz=RATE)
        targets = emu.of_kind("target")
        assert targets[-1].value == round(MAESTRO_CAL["neutral_pulse_us"] * 4)
        assert len(emu.of_kind("get_position")) == 1 + len(info.value.log)  # start, every sample


def test_maestro_unplugged_mid_stream():
    with MaestroEmulator() as emu:
        emu.unplug_after_targets = 15
        with servo.open("maestro", port=emu.port, calibration=MAESTRO_CAL, **WIDE) as hip:
            with pytest.raises(servo.ServoError, match="closed or unplugged") as info:
                hip.play([1.0], rate_hz=RATE)
        assert 15 <= len(info.value.log) < 200


# ---------------------------------------------------------------------------------------------
# Dry run, log, comparison, command line


def test_dry_run_records_bytes_and_timing(tmp_path):
    path = tmp_path / "stream.txt"
    freqs = [8.0, 10.0]
    theta, _ = expected_theta(freqs)
    with servo.open("dynamixel", dry_run=path, servo_id=7, **WIDE) as hip:
        log = hip.play(freqs, rate_hz=RATE)
    lines = path.read_text().splitlines()
    assert lines[0].startswith("# hopper.servo dry run: Dynamixel id 7")
    rows = [line.split() for line in lines if not line.startswith("#")]
    times = np.array([float(r[0]) for r in rows])
    assert all(r[1] == "tx" for r in rows)
    packets = decode_dynamixel(b"".join(bytes.fromhex("".join(r[2:])) for r in rows))
    assert all(p[0] == 7 and p[1] == 0x03 for p in packets)
    addresses = [int.from_bytes(p[2][:2], "little") for p in packets]
    assert addresses == [64] + [116] * len(log) + [64] and len(log) + log.skipped == len(theta)
    assert packets[0][2][2] == 1 and packets[-1][2][2] == 0
    goals = np.array([int.from_bytes(p[2][2:6], "little", signed=True) for p in packets[1:-1]])
    assert np.max(np.abs(goals - dxl_raw(theta[log.sample]))) <= 1
    period = float(np.polyfit(log.sample.astype(float), times[1:-1], 1)[0])
    assert abs(period - 1 / RATE) < 0.05 / RATE
    assert log.start_from == "first target" and np.isnan(log.measured).all()


def test_log_save_load_and_compare_with_simulation(tmp_path):
    import hopper

    freqs = [2.7, 2.7]
    with servo.open("dynamixel", dry_run=tmp_path / "s.txt", **WIDE) as hip:
        log = hip.play(freqs, rate_hz=100)
    path = tmp_path / "log.json"
    log.save(path)
    doc = json.loads(path.read_text())
    assert doc["schema"] == servo.LOG_SCHEMA and doc["samples"]["measured"][0] is None
    back = servo.ServoLog.load(path)
    assert np.array_equal(back.target_raw, log.target_raw) and np.isnan(back.measured).all()
    assert back.settings["frequencies_hz"] == freqs and back.cycle.dtype == np.int64

    sim = hopper.simulate(freqs, sample_rate=500)
    cmp = servo.compare_with_simulation(log, sim)
    assert cmp.simulated.shape == log.t.shape and np.isfinite(cmp.simulated[: len(log) // 2]).all()
    # The simulated θ1 follows the same eq. 5 target through the PD servo: close, not equal.
    assert 0 < cmp.rms_target_rad < math.radians(20)
    doc_cmp = servo.compare_with_simulation(log, json.loads(sim.to_json()))
    assert np.allclose(doc_cmp.simulated, cmp.simulated, equal_nan=True)


def real_campaign(path, runs=(0, 1, 2), seeds=3, **robot):
    """A campaign file from the real writer holding learning runs ``runs`` of ``seeds`` (a
    partial campaign if some are missing), learnt on ``hopper.Robot(**robot)``."""
    import hopper
    from hopper import _hopper

    cfg = _hopper.campaign_config(robot=hopper.Robot(**robot), runs=seeds, episodes=3, config={"max_steps": 6})
    _hopper.Campaign.from_runs(cfg, [_hopper.run_one(cfg, i) for i in runs]).save(path)
    return json.loads(Path(path).read_text())


def test_load_policy_picks_runs_by_index_with_the_campaigns_hip(tmp_path, hopper_bin):
    path = tmp_path / "results.json"
    doc = real_campaign(path, runs=(0, 2), amplitude_deg=20, offset_deg=42, phase_deg=90)
    assert [r["seed"] for r in doc["runs"]] == [0, 2]
    policy, info = servo.load_policy(f"{path}#2")
    assert policy == doc["runs"][1]["best"]["policy"] and "run 2" in info["source"]
    assert (info["amplitude_deg"], info["offset_deg"], info["phase_deg"]) == (20, 42, 90)
    best = doc["summary"]["best_run"]
    assert servo.load_policy(path)[0] == doc["runs"][[0, 2].index(best)]["best"]["policy"]
    with pytest.raises(ValueError, match="0, 2"):
        servo.load_policy(f"{path}#1")
    with pytest.raises(ValueError, match="run index"):
        servo.load_policy(f"{path}#x")
    # The same rule as the CLI's replay: the same policy.
    p = subprocess.run([str(hopper_bin), "simulate", "--policy", f"{path}#2", "--out", "r.json"], cwd=tmp_path,
                       capture_output=True, text=True, timeout=120, check=False)
    assert p.returncode == 0, p.stderr
    replay = json.loads((tmp_path / "r.json").read_text())
    assert replay["policy"] == policy
    policy, info = servo.load_policy(tmp_path / "r.json")  # a hopper.sim/1 file: its robot's hip
    assert policy == replay["policy"] and info["amplitude_deg"] == 20
    (tmp_path / "other.json").write_text('{"schema": "x"}')
    with pytest.raises(ValueError, match="schema"):
        servo.load_policy(tmp_path / "other.json")


def test_play_refuses_an_unwritable_out_before_the_servo_moves(tmp_path):
    sim = tmp_path / "sim.json"
    sim.write_text(json.dumps({"schema": "hopper.sim/1", "policy": [10.0]}))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    (tmp_path / "folder").mkdir()
    for out in (tmp_path / "folder", tmp_path / "nowhere" / "log.json"):
        stream = tmp_path / "stream.txt"
        proc = subprocess.run(
            [sys.executable, "-m", "hopper.servo", "play", str(sim), "--protocol", "maestro",
             "--dry-run", str(stream), "--out", str(out)],
            capture_output=True, text=True, timeout=60, env=env, check=False,
        )
        assert proc.returncode == 2 and "--out" in proc.stderr, proc.stderr
        assert not stream.exists(), "the servo was opened before the check"


def test_command_line_read_and_dry_run(tmp_path):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    with dxl_emulator() as emu:
        proc = subprocess.run(
            [sys.executable, "-m", "hopper.servo", "read", "--protocol", "dynamixel", "--port", emu.port],
            capture_output=True, text=True, timeout=60, env=env,
        )
    assert proc.returncode == 0, proc.stderr
    assert f"raw {int(dxl_raw(B))}, theta1 39.99 deg" in proc.stdout  # 2503 units = 39.99°
    sim = tmp_path / "sim.json"
    sim.write_text(json.dumps({"schema": "hopper.sim/1", "policy": [10.0]}))
    stream = tmp_path / "stream.txt"
    proc = subprocess.run(
        [sys.executable, "-m", "hopper.servo", "play", str(sim), "--protocol", "maestro", "--dry-run", str(stream)],
        capture_output=True, text=True, timeout=60, env=env,
    )
    assert proc.returncode == 0, proc.stderr
    rows = [line.split() for line in stream.read_text().splitlines() if not line.startswith("#")]
    assert all(r[1] == "tx" and r[2] == "84" for r in rows) and len(rows) >= 2
    assert rows[-1][2:] == ["84", "00", "70", "2E"]  # the neutral pulse, 1500 µs


def test_command_line_play(tmp_path):
    results = tmp_path / "results.json"
    doc = real_campaign(results)
    best = doc["runs"][doc["summary"]["best_run"]]["best"]["policy"]
    out = tmp_path / "log.json"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    with dxl_emulator() as emu:
        proc = subprocess.run(
            [sys.executable, "-m", "hopper.servo", "play", str(results), "--protocol", "dynamixel",
             "--port", emu.port, "--baudrate", "1000000", "--id", "1", "--timeout-s", "0.2",
             "--max-rate-deg-s", "5000", "--cycles", "1", "--out", str(out)],
            capture_output=True, text=True, timeout=60, env=env,
        )
        assert proc.returncode == 0, proc.stderr
        assert f"best run {doc['summary']['best_run']}" in proc.stderr and "set-points" in proc.stderr
        log = servo.ServoLog.load(out)
        assert len(emu.of_kind("goal")) == len(log) and torque_history(emu) == [1, 0]
    assert log.settings["frequencies_hz"] == best[:1] and set(log.cycle.tolist()) == {0}
    assert len(log) + log.skipped >= int(200 / best[0]) and log.t[-1] < 1.0 / best[0]
    bad = subprocess.run(
        [sys.executable, "-m", "hopper.servo", "play", str(results), "--protocol", "dynamixel",
         "--port", "/dev/ttyNOSUCHPORT9"],
        capture_output=True, text=True, timeout=60, env=env,
    )
    assert bad.returncode == 1 and "no such port" in bad.stderr
