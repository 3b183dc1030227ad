"""Drive the hopper's hip servo: stream the hip target of MODEL.md §3 to a real servo.

During motor cycle ``k`` of a policy the target is ``θd(t) = B + A·sin(2π·ω_k·(t − t_k) + φ0)``
(eq. 5). :meth:`Servo.play` samples it at a fixed rate (default 200 Hz), sends each sample as a
position set-point on an absolute deadline (``t0 + n/rate``: no drift), reads the position back
where the protocol allows, and returns a :class:`ServoLog` of every sample::

    from hopper import servo
    with servo.open("dynamixel", port="/dev/ttyUSB0", baudrate=1_000_000, servo_id=1,
                    calibration="hip-calibration.json") as hip:
        log = hip.play([2.7] * 10, amplitude_deg=35, offset_deg=40, rate_hz=200)
    log.t, log.target, log.measured, log.late   # numpy arrays (s, rad, rad, s)

Protocols: ``"dynamixel"`` (ROBOTIS Protocol 2.0, X series, Goal Position; reads Present
Position back) and ``"maestro"`` (Pololu Maestro compact protocol, Set Target; its Get Position is
the pulse it outputs, not a measured angle, so read-back is off by default). ``dry_run=PATH``
instead of ``port`` writes the byte stream and its timing to a text file.

Safety: every set-point passes the angle limits and the largest rate given to :func:`open`
(clipped samples are counted), then the calibration's raw limits. However a run ends — normally,
on a fault, or on KeyboardInterrupt — the servo is made safe: Dynamixel torque off, Maestro
neutral pulse. Faults raise :class:`ServoError` (an ``OSError``) or one of its subclasses, with
the samples sent so far as the exception's ``log`` attribute.

The streaming loop runs in Rust with the GIL released. Angles are radians in the log and
degrees where a parameter's name ends in ``_deg``; times are seconds.
"""

from __future__ import annotations

from .._hopper import ServoError, ServoFaultError, ServoProtocolError, ServoTimeoutError
from ._log import LOG_SCHEMA, Comparison, ServoLog, compare_with_simulation
from ._policy import load_policy
from ._port import DEFAULT_BAUDRATE, MAX_BAUDRATE, PROTOCOLS, Servo, open

__all__ = [
    "open",
    "Servo",
    "ServoLog",
    "Comparison",
    "compare_with_simulation",
    "load_policy",
    "ServoError",
    "ServoTimeoutError",
    "ServoProtocolError",
    "ServoFaultError",
    "PROTOCOLS",
    "DEFAULT_BAUDRATE",
    "MAX_BAUDRATE",
    "LOG_SCHEMA",
    "learn",
    "identify",
]

from .identification import identify  # noqa: E402  (they use the names above)
from .learning import learn  # noqa: E402

for _exc in (ServoError, ServoTimeoutError, ServoProtocolError, ServoFaultError):
    _exc.__module__ = __name__
del _exc
