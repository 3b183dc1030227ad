"""One servo on its port: :func:`open` checks the settings against the protocol registry of
``hopper-servo`` and opens the port; :class:`Servo` plays policies on it."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .. import _hopper
from ._log import PathLike, ServoLog

#: The protocols :func:`open` speaks: the names of ``hopper-servo``'s registry, in its order.
PROTOCOLS = tuple(p["name"] for p in _hopper.SERVO_PROTOCOLS)
#: Baud rate used when none is given, bit/s, per protocol (the registry's). Dynamixel X servos
#: ship at 57600; set them to 1 Mbps (Baud Rate = 3) for 200 Hz with read-back. The Maestro's
#: USB command port ignores it.
DEFAULT_BAUDRATE = {p["name"]: p["default_baudrate"] for p in _hopper.SERVO_PROTOCOLS}
#: Highest baud rate :func:`open` accepts, bit/s (Dynamixel X tops out at 4.5 Mbps).
MAX_BAUDRATE = 10_000_000
# Per protocol: whether read-back is on by default (the position it reads is the shaft's), and
# which keyword of open() is its address on the bus.
_READ_BACK = {p["name"]: p["read_back"] for p in _hopper.SERVO_PROTOCOLS}
_ADDRESS = {p["name"]: p["address"] for p in _hopper.SERVO_PROTOCOLS}

def _read_json_arg(name: str, value: Any) -> Any:
    """A dict as is; a path: its JSON contents."""
    if value is None or isinstance(value, Mapping):
        return value
    if isinstance(value, (str, os.PathLike)):
        path = Path(value)
        try:
            return json.loads(path.read_text())
        except json.JSONDecodeError as e:
            raise ValueError(f"{name}: {path}: not JSON: {e}") from None
    raise TypeError(f"{name}: expected a dict or a path to a JSON file, got {type(value).__name__}")


def _frequencies(policy: Any) -> list[float]:
    """The frequencies (Hz) of a sequence, or of an object with a ``policy`` attribute."""
    if hasattr(policy, "policy") and not isinstance(policy, (list, tuple, np.ndarray)):
        policy = policy.policy
    if isinstance(policy, (str, bytes, Mapping)):
        raise TypeError(f"policy: expected a sequence of frequencies in Hz, got {type(policy).__name__}")
    values = np.asarray(policy, dtype=float).ravel()
    return [float(w) for w in values]


class Servo:
    """One servo on a serial port (or a dry-run file). Make it with :func:`open`; use it as a
    context manager, which closes the port on exit."""

    def __init__(self, port: Any, protocol: str, limits: dict[str, float]):
        self._port = port
        self.protocol = protocol
        self.limits = limits

    def __enter__(self) -> "Servo":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "closed" if self.closed else "open"
        return f"<hopper.servo.Servo {self._port.description} ({state})>"

    @property
    def description(self) -> str:
        """The servo and its port, e.g. ``Dynamixel id 1 on /dev/ttyUSB0 at 1000000 baud``."""
        return self._port.description

    @property
    def closed(self) -> bool:
        """True once :meth:`close` was called."""
        return self._port.closed

    def play(
        self,
        policy: Any,
        amplitude_deg: float = 35.0,
        offset_deg: float = 40.0,
        phase_deg: float = 180.0,
        rate_hz: float = 200.0,
    ) -> ServoLog:
        """Streams eq. 5 through ``policy`` — frequencies in Hz, one per motor cycle, or an
        object with a ``policy`` attribute — with amplitude A, offset B and phase φ0 (degrees,
        defaults as in the paper and MODEL.md) at ``rate_hz`` set-points per second.

        The rate limit starts from the position read from the servo (Maestro: its neutral pulse;
        dry run: the first target). The servo is enabled before the first sample and made safe
        after the last, or on any fault or KeyboardInterrupt; the exception then carries the
        :class:`ServoLog` of the samples sent as ``log``.
        """
        freqs = _frequencies(policy)
        extra = {
            "amplitude_rad": math.radians(float(amplitude_deg)),
            "offset_rad": math.radians(float(offset_deg)),
            "phase_rad": math.radians(float(phase_deg)),
        }
        try:
            raw = self._port.play(
                freqs,
                extra["amplitude_rad"],
                extra["offset_rad"],
                extra["phase_rad"],
                float(rate_hz),
                math.radians(self.limits["min_angle_deg"]),
                math.radians(self.limits["max_angle_deg"]),
                math.radians(self.limits["max_rate_deg_s"]),
            )
        except BaseException as e:
            raw_log = getattr(e, "log", None)
            if isinstance(raw_log, dict):
                e.log = ServoLog._from_raw(raw_log, extra)
            raise
        return ServoLog._from_raw(raw, extra)

    def read_position(self) -> tuple[int, float] | None:
        """The present position as ``(raw, theta1_deg)``, or None where it cannot be read (dry
        run; a Maestro channel sending no pulses). Does not move or power the servo."""
        reading = self._port.read_position()
        return None if reading is None else (reading[0], math.degrees(reading[1]))

    def release(self) -> None:
        """Makes the servo safe now: Dynamixel torque off, Maestro neutral pulse."""
        self._port.release()

    def close(self) -> None:
        """Closes the port; the servo was already made safe at the end of every run."""
        self._port.close()


def open(  # noqa: A001 - the module's verb, as in hopper.servo.open
    protocol: str,
    port: str | None = None,
    *,
    dry_run: PathLike | None = None,
    baudrate: int | None = None,
    servo_id: int = 1,
    channel: int = 0,
    calibration: Mapping[str, Any] | PathLike | None = None,
    min_angle_deg: float = 0.0,
    max_angle_deg: float = 80.0,
    max_rate_deg_s: float = 900.0,
    timeout_s: float = 0.05,
    retries: int = 2,
    read_back: bool | None = None,
    status_return: str = "all",
) -> Servo:
    """Opens a servo on serial ``port`` (e.g. ``/dev/ttyUSB0``), or records to the dry-run file
    ``dry_run`` instead, and checks that it answers (Dynamixel PING, Maestro Get Errors).

    - ``protocol``: ``"dynamixel"`` (servo ``servo_id``, 0–252) or ``"maestro"`` (``channel``,
      0–23). ``baudrate`` in bit/s (default :data:`DEFAULT_BAUDRATE`).
    - ``calibration``: a dict, or a path to a JSON file, of the protocol's calibration fields —
      Dynamixel ``zero_offset_deg`` (servo angle at θ1 = 0, default 180), ``direction`` (±1),
      ``min_position``, ``max_position`` (position units); Maestro ``angle_deg_a``,
      ``pulse_us_a``, ``angle_deg_b``, ``pulse_us_b`` (two measured points), ``min_pulse_us``,
      ``max_pulse_us``, ``neutral_pulse_us``.
    - Safety: ``min_angle_deg``..``max_angle_deg`` bound θ1 and ``max_rate_deg_s`` (deg/s) the
      change between set-points; the defaults admit the paper's B ± A = 5°..75° at 3.5 Hz.
    - ``timeout_s``: longest wait for one reply, s; ``retries``: requests repeated after a late,
      damaged or malformed reply before :class:`ServoTimeoutError` or
      :class:`ServoProtocolError`.
    - ``read_back``: read the position after every sample (default: the registry's, Dynamixel
      yes, Maestro no).
    - ``status_return``: ``"all"`` when the Dynamixel answers every instruction (Status Return
      Level 2, the factory setting), ``"read"`` when it answers only READ and PING (level 1).

    Raises ``ValueError`` for bad settings, :class:`ServoError` when the port cannot be opened,
    :class:`ServoTimeoutError` when the servo does not answer.
    """
    if protocol not in PROTOCOLS:
        raise ValueError(f"protocol = {protocol!r}: expected one of {', '.join(PROTOCOLS)}")
    if status_return not in ("all", "read"):
        raise ValueError(f"status_return = {status_return!r}: expected 'all' or 'read'")
    for name, value in (("servo_id", servo_id), ("channel", channel), ("retries", retries)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            raise TypeError(f"{name}: expected an int, got {type(value).__name__}")
    address_key = _ADDRESS[protocol]
    address = int({"servo_id": servo_id, "channel": channel}[address_key])
    if not 0 <= address <= 255:
        raise ValueError(f"{address_key} = {address}: out of range")
    if retries < 0:
        raise ValueError(f"retries = {retries}: must be at least 0")
    if baudrate is not None:
        if isinstance(baudrate, bool) or not isinstance(baudrate, (int, np.integer)):
            raise TypeError(f"baudrate: expected an int, got {type(baudrate).__name__}")
        if not 1 <= baudrate <= MAX_BAUDRATE:
            raise ValueError(f"baudrate = {baudrate}: must be in 1..={MAX_BAUDRATE} bit/s")
    limits = {
        "min_angle_deg": float(min_angle_deg),
        "max_angle_deg": float(max_angle_deg),
        "max_rate_deg_s": float(max_rate_deg_s),
    }
    for name, value in limits.items():
        if not math.isfinite(value):
            raise ValueError(f"{name} = {value}: must be finite")
    if not limits["min_angle_deg"] < limits["max_angle_deg"]:
        raise ValueError(f"max_angle_deg = {max_angle_deg}: must be above min_angle_deg = {min_angle_deg}")
    if not limits["max_rate_deg_s"] > 0:
        raise ValueError(f"max_rate_deg_s = {max_rate_deg_s}: must be positive")
    cal = _read_json_arg("calibration", calibration)
    if read_back is None:
        read_back = _READ_BACK[protocol]
    raw = _hopper.ServoPort(
        protocol,
        None if port is None else str(port),
        None if dry_run is None else os.fspath(dry_run),
        int(DEFAULT_BAUDRATE[protocol] if baudrate is None else baudrate),
        address,
        None if cal is None else json.dumps(cal),
        float(timeout_s),
        int(retries),
        bool(read_back),
        status_return == "all",
    )
    return Servo(raw, protocol, limits)
