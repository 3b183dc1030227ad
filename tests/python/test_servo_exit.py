"""Every way ``python -m hopper.servo`` ends leaves the servo safe, and bad flags are clear
errors: SIGTERM and SIGHUP during ``play`` (a ``kill``, a ``timeout``, a closed SSH session)
turn the torque off as Ctrl-C does; a bad number for a servo flag names the flag, exit 2, no
traceback.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from conftest import default_sigint, wait_for
from hopper import servo  # noqa: E402
from servo_emulator import DynamixelEmulator

ENV = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP, signal.SIGQUIT, signal.SIGUSR1, signal.SIGUSR2,
                                 signal.SIGALRM, signal.SIGTSTP])
def test_a_signal_during_play_turns_torque_off(tmp_path, sig):
    sim = tmp_path / "sim.json"
    sim.write_text(json.dumps({"schema": "hopper.sim/1", "policy": [0.5] * 4}))  # 8 s if not stopped
    out = tmp_path / "log.json"
    with DynamixelEmulator(position=2503) as emu:
        p = subprocess.Popen(
            [sys.executable, "-m", "hopper.servo", "play", str(sim), "--protocol", "dynamixel", "--port", emu.port,
             "--timeout-s", "0.2", "--out", str(out)],
            stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=ENV,
        )
        try:
            wait_for(lambda: len(emu.of_kind("goal")) > 10, "streaming")
            p.send_signal(sig)
            _, err = p.communicate(timeout=30)
        finally:
            p.kill()
        assert p.returncode == 128 + sig, err
        assert f"ended by {signal.Signals(sig).name}; the servo was made safe" in err
        assert "Traceback" not in err
        wait_for(lambda: emu.of_kind("torque")[-1].value == 0, "torque off", 5)
        assert [r.value for r in emu.of_kind("torque")] == [1, 0]
        with emu._lock:
            last = [r for r in emu.received if r.kind in ("goal", "torque")][-1]
        assert last.kind == "torque" and last.value == 0
        sent = len(emu.of_kind("goal"))
    log = servo.ServoLog.load(out)  # the samples sent before the signal were saved
    assert 10 <= len(log) <= sent and log.error is not None


@pytest.mark.parametrize("sigs", [(signal.SIGTERM, signal.SIGINT, signal.SIGQUIT),
                                  (signal.SIGUSR1, signal.SIGALRM, signal.SIGUSR2),
                                  (signal.SIGINT, signal.SIGINT, signal.SIGINT)])
def test_three_signals_at_once_end_play_once_with_torque_off(tmp_path, sigs):
    sim = tmp_path / "sim.json"
    sim.write_text(json.dumps({"schema": "hopper.sim/1", "policy": [0.5] * 4}))
    with DynamixelEmulator(position=2503) as emu:
        p = subprocess.Popen(
            [sys.executable, "-m", "hopper.servo", "play", str(sim), "--protocol", "dynamixel", "--port", emu.port,
             "--timeout-s", "0.2"],
            stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=ENV, preexec_fn=default_sigint,
        )
        try:
            wait_for(lambda: len(emu.of_kind("goal")) > 10, "streaming")
            for sig in sigs:
                p.send_signal(sig)
            _, err = p.communicate(timeout=30)
        finally:
            p.kill()
        # Python runs the handlers of signals pending together lowest number first: that one ends it.
        first = min(sigs)
        assert p.returncode == (130 if first == signal.SIGINT else 128 + first), err
        assert "Traceback" not in err and "Panic" not in err and "race condition" not in err, err
        assert len([ln for ln in err.splitlines() if "the servo was made safe" in ln]) == 1, err
        wait_for(lambda: emu.of_kind("torque")[-1].value == 0, "torque off", 5)
        assert [r.value for r in emu.of_kind("torque")] == [1, 0]


@pytest.mark.parametrize("flag, value, words", [
    ("--baudrate", "-1", "--baudrate = -1: must be in 1..=10000000"),
    ("--baudrate", "fast", "--baudrate = 'fast': expected a whole number"),
    ("--id", "300", "--id = 300: must be in 0..=252"),
    ("--retries", "-2", "--retries = -2: must be in 0..=100"),
    ("--timeout-s", "nan", "--timeout-s = nan: must be a finite positive number"),
    ("--max-rate-deg-s", "0", "--max-rate-deg-s = 0: must be a finite positive number"),
    ("--cycles", "0", "--cycles = 0: must be in 1..=1000000"),
    ("--rate-hz", "-200", "--rate-hz = -200: must be a finite positive number"),
])
def test_bad_servo_flags_name_the_flag(tmp_path, flag, value, words):
    sim = tmp_path / "sim.json"
    sim.write_text(json.dumps({"schema": "hopper.sim/1", "policy": [2.0]}))
    proc = subprocess.run(
        [sys.executable, "-m", "hopper.servo", "play", str(sim), "--protocol", "dynamixel", "--dry-run",
         str(tmp_path / "s.txt"), f"{flag}={value}"],
        capture_output=True, text=True, timeout=60, env=ENV,
    )
    assert proc.returncode == 2
    assert words in proc.stderr and "Traceback" not in proc.stderr, proc.stderr
    assert not (tmp_path / "s.txt").exists()


def test_bad_baudrate_from_python_is_a_value_error(tmp_path):
    with pytest.raises(ValueError, match="baudrate = -1"):
        servo.open("dynamixel", dry_run=tmp_path / "s.txt", baudrate=-1)
    with pytest.raises(ValueError, match="baudrate = 99999999999"):
        servo.open("dynamixel", dry_run=tmp_path / "s.txt", baudrate=99_999_999_999)
    with pytest.raises(TypeError, match="baudrate: expected an int"):
        servo.open("dynamixel", dry_run=tmp_path / "s.txt", baudrate=1e6)
