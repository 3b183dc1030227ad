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

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Union

import numpy as np

from .. import _hopper
from .._hopper import ServoError, ServoFaultError, ServoProtocolError, ServoTimeoutError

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

#: The protocols :func:`open` speaks.
PROTOCOLS = ("dynamixel", "maestro")
#: Baud rate used when none is given, bit/s. Dynamixel X servos ship at 57600; set them to
#: 1 Mbps (Baud Rate = 3) for 200 Hz with read-back. The Maestro's USB command port ignores it.
DEFAULT_BAUDRATE = {"dynamixel": 1_000_000, "maestro": 115_200}
#: Highest baud rate :func:`open` accepts, bit/s (Dynamixel X tops out at 4.5 Mbps).
MAX_BAUDRATE = 10_000_000
#: ``schema`` of a saved :class:`ServoLog`.
LOG_SCHEMA = "hopper.servo-log/1"

PathLike = Union[str, "os.PathLike[str]"]

_ARRAYS = ("sample", "t", "requested", "target", "target_raw", "measured", "measured_raw", "late", "cycle", "clipped")
_DTYPES = {"sample": np.int64, "target_raw": np.int64, "cycle": np.int64, "clipped": bool}


@dataclass
class ServoLog:
    """Every sample of one :meth:`Servo.play` run (numpy arrays, one entry per sample sent).

    - ``sample``: sample index ``n``. A sample whose successor was already due when its turn
      came is skipped rather than sent late (``skipped`` counts them), so indices can jump.
    - ``t``: scheduled time ``n / rate_hz`` since the first sample, s.
    - ``requested``: θd of eq. 5 before clipping, rad.
    - ``target``: hip angle of the set-point actually sent (after the safety limits, the
      calibration's raw limits and rounding to a raw unit), rad.
    - ``target_raw``: the raw set-point (Dynamixel position units, Maestro quarter-µs).
    - ``measured``, ``measured_raw``: position read back right after the send, rad and raw
      (NaN where not read).
    - ``late``: how far past its deadline the send began, s.
    - ``cycle``: motor cycle ``k`` (index into ``frequencies_hz``); ``clipped``: bool per sample.

    ``settings`` holds the run's protocol, device, rate, policy, A/B/φ0 and limits;
    ``clipped_count``, ``skipped`` (stale samples dropped) and ``retries`` (requests repeated
    after a late or damaged reply) count; ``start_rad`` is where the rate limit started
    (``start_from``: "measured", "rest pose" or "first target"). ``error`` is the message of the
    fault that ended the run (None when it completed); ``release_error`` says why making the
    servo safe failed, if it did.
    """

    sample: np.ndarray
    t: np.ndarray
    requested: np.ndarray
    target: np.ndarray
    target_raw: np.ndarray
    measured: np.ndarray
    measured_raw: np.ndarray
    late: np.ndarray
    cycle: np.ndarray
    clipped: np.ndarray
    settings: dict[str, Any] = field(default_factory=dict)
    clipped_count: int = 0
    skipped: int = 0
    retries: int = 0
    start_rad: float = math.nan
    start_from: str = ""
    error: str | None = None
    release_error: str | None = None

    def __len__(self) -> int:
        return len(self.t)

    @classmethod
    def _from_raw(cls, raw: Mapping[str, Any], extra: Mapping[str, Any]) -> "ServoLog":
        settings = {
            "protocol": raw["protocol"],
            "device": raw["device"],
            "rate_hz": raw["rate_hz"],
            "frequencies_hz": list(raw["frequencies_hz"]),
            "min_angle_rad": raw["min_angle_rad"],
            "max_angle_rad": raw["max_angle_rad"],
            "max_rate_rad_s": raw["max_rate_rad_s"],
            **extra,
        }
        return cls(
            **{name: np.asarray(raw[name]) for name in _ARRAYS},
            settings=settings,
            clipped_count=int(raw["clipped_count"]),
            skipped=int(raw["skipped"]),
            retries=int(raw["retries"]),
            start_rad=float(raw["start_rad"]),
            start_from=str(raw["start_from"]),
            error=raw.get("error"),
            release_error=raw.get("release_error"),
        )

    @property
    def sent(self) -> np.ndarray:
        """When each send began, s since the first deadline (``t + late``)."""
        return self.t + self.late

    def cadence(self) -> dict[str, float]:
        """Timing of the run, s: ``mean_period_s`` (least-squares slope of send time against
        sample index, insensitive to a few late sends), ``jitter_s`` (standard deviation of the
        interval between consecutive samples), and the mean, 99th percentile and largest
        lateness; with the sample count and the skipped count."""
        sent, n = self.sent, self.sample.astype(float)
        consecutive = np.diff(self.sample) == 1
        periods = np.diff(sent)[consecutive]
        stat = lambda a, f: float(f(a)) if len(a) else math.nan  # noqa: E731
        slope = float(np.polyfit(n, sent, 1)[0]) if len(n) >= 2 else math.nan
        return {
            "samples": float(len(sent)),
            "skipped": float(self.skipped),
            "rate_hz": float(self.settings.get("rate_hz", math.nan)),
            "mean_period_s": slope,
            "jitter_s": stat(periods, np.std),
            "late_mean_s": stat(self.late, np.mean),
            "late_p99_s": stat(self.late, lambda a: np.percentile(a, 99)),
            "late_max_s": stat(self.late, np.max),
        }

    def to_dict(self) -> dict[str, Any]:
        """The log as a JSON-ready dict (``schema`` = :data:`LOG_SCHEMA`; NaN becomes None)."""

        def plain(a: np.ndarray) -> list[Any]:
            if a.dtype.kind == "f":
                return [None if math.isnan(x) else float(x) for x in a.tolist()]
            return a.tolist()

        def scalar(x: Any) -> Any:
            return None if isinstance(x, float) and math.isnan(x) else x

        return {
            "schema": LOG_SCHEMA,
            "settings": {k: scalar(v) for k, v in self.settings.items()},
            "clipped_count": self.clipped_count,
            "skipped": self.skipped,
            "retries": self.retries,
            "start_rad": scalar(self.start_rad),
            "start_from": self.start_from,
            "error": self.error,
            "release_error": self.release_error,
            "cadence": {k: scalar(v) for k, v in self.cadence().items()},
            "samples": {name: plain(getattr(self, name)) for name in _ARRAYS},
        }

    @classmethod
    def from_dict(cls, doc: Mapping[str, Any]) -> "ServoLog":
        """The inverse of :meth:`to_dict`. ``ValueError`` naming the field for anything that is
        not a log: another JSON value, a missing or ragged sample array, a non-number in one."""
        if not isinstance(doc, Mapping):
            raise ValueError(f"a {type(doc).__name__}, not a JSON object: expected a {LOG_SCHEMA} log")
        if doc.get("schema") != LOG_SCHEMA:
            raise ValueError(f"schema = {doc.get('schema')!r}: expected {LOG_SCHEMA!r}")
        samples = doc.get("samples")
        if not isinstance(samples, Mapping):
            raise ValueError("samples: expected an object of sample arrays")
        arrays = {}
        for name in _ARRAYS:
            values = samples.get(name)
            if not isinstance(values, list):
                raise ValueError(f"samples.{name}: expected a list, found {type(values).__name__}")
            dtype = _DTYPES.get(name, float)
            if dtype is float:
                values = [math.nan if v is None else v for v in values]
            try:
                arrays[name] = np.asarray(values, dtype=dtype)
            except (TypeError, ValueError, OverflowError) as e:
                raise ValueError(f"samples.{name}: {e}") from None
            if arrays[name].ndim != 1 or len(arrays[name]) != len(samples["t"]):
                raise ValueError(f"samples.{name}: expected {len(samples['t'])} numbers, one per sample (as samples.t)")
        settings = doc.get("settings", {})
        if not isinstance(settings, Mapping):
            raise ValueError("settings: expected an object")
        try:
            start = doc.get("start_rad")
            return cls(
                **arrays,
                settings=dict(settings),
                clipped_count=int(doc.get("clipped_count", 0)),
                skipped=int(doc.get("skipped", 0)),
                retries=int(doc.get("retries", 0)),
                start_rad=math.nan if start is None else float(start),
                start_from=str(doc.get("start_from", "")),
                error=doc.get("error"),
                release_error=doc.get("release_error"),
            )
        except (TypeError, ValueError, OverflowError) as e:
            raise ValueError(f"a count or start_rad of the log: {e}") from None

    def save(self, path: PathLike) -> None:
        """Writes :meth:`to_dict` as JSON to ``path`` atomically, as every hopper output is
        written (:func:`hopper._hopper.write_atomic`)."""
        _hopper.write_atomic(os.fspath(path), json.dumps(self.to_dict()) + "\n")

    @classmethod
    def load(cls, path: PathLike) -> "ServoLog":
        """Reads a log written by :meth:`save`; ``ValueError`` naming the file if it is not one."""
        try:
            return cls.from_dict(json.loads(Path(path).read_text()))
        except (ValueError, RecursionError) as e:
            raise ValueError(f"{path}: {e}") from None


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
    - ``read_back``: read the position after every sample (default: Dynamixel yes, Maestro no).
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
    address = int(servo_id if protocol == "dynamixel" else channel)
    if not 0 <= address <= 255:
        raise ValueError(f"{'servo_id' if protocol == 'dynamixel' else 'channel'} = {address}: out of range")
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
        read_back = protocol == "dynamixel"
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


@dataclass(frozen=True)
class Comparison:
    """A servo log next to the simulated hip angle of the same policy, on the log's time base.

    ``t`` (s), ``target``, ``measured`` (rad) come from the log; ``simulated`` is the
    simulation's θ1 interpolated at ``t`` (rad; NaN outside the simulated time span).
    ``rms_target_rad`` and ``rms_measured_rad`` are the RMS differences from ``simulated`` over
    the samples where both are known (NaN if none).
    """

    t: np.ndarray
    target: np.ndarray
    measured: np.ndarray
    simulated: np.ndarray
    rms_target_rad: float
    rms_measured_rad: float


def _sim_arrays(sim: Any) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(sim, Mapping):
        traj = sim.get("trajectory", sim)
        if traj is None:
            raise ValueError("the simulation has no trajectory (it was run with sample_rate=None)")
        t, theta1 = traj.get("t"), traj.get("theta1")
    else:
        t, theta1 = getattr(sim, "t", None), getattr(sim, "theta1", None)
    if t is None or theta1 is None:
        raise ValueError("the simulation has no trajectory: it needs t and theta1 arrays")
    t, theta1 = np.asarray(t, dtype=float), np.asarray(theta1, dtype=float)
    if t.shape != theta1.shape or t.ndim != 1:
        raise ValueError(f"simulation t and theta1 differ in shape: {t.shape} vs {theta1.shape}")
    return t, theta1


def compare_with_simulation(log: ServoLog, sim_result: Any) -> Comparison:
    """Aligns the simulated θ1 of ``sim_result`` — a :class:`hopper.SimResult`, anything with
    ``t`` and ``theta1`` arrays, or a ``hopper.sim/1`` document (dict) — with ``log``.

    Both clocks start at the first motor cycle (the simulation's first apex, the log's first
    sample), so the simulated θ1 is linearly interpolated at ``log.t``.
    """
    t_sim, theta1 = _sim_arrays(sim_result)
    t = np.asarray(log.t, dtype=float)
    if len(t_sim) == 0:
        simulated = np.full_like(t, math.nan)
    else:
        simulated = np.interp(t, t_sim, theta1, left=math.nan, right=math.nan)

    def rms(a: np.ndarray) -> float:
        d = a - simulated
        d = d[np.isfinite(d)]
        return float(np.sqrt(np.mean(d * d))) if len(d) else math.nan

    target = np.asarray(log.target, dtype=float)
    measured = np.asarray(log.measured, dtype=float)
    return Comparison(t, target, measured, simulated, rms(target), rms(measured))


def load_policy(spec: PathLike) -> tuple[list[float], dict[str, Any]]:
    """Frequencies (Hz) of the policy in a results file, and the hip settings found with it.

    ``spec`` is a path to a ``hopper.campaign/2`` (or older ``/1``) file (its best run, the summary's
    ``best_run``), ``PATH#RUN`` for the run with index ``RUN`` (0-based, as ``hopper simulate
    --policy PATH#RUN`` reads it: in a partial campaign holding runs 0 and 4, ``#4`` is the
    second entry), or a ``hopper.sim/1`` file (its ``policy``). The dict holds the hip
    ``amplitude_deg``, ``offset_deg`` and ``phase_deg`` of the robot the policy ran on (a
    campaign's ``config.robot``, a simulation's ``robot``) where the file records them, and
    ``source`` describing what was picked.
    """
    path_text, run = _hopper.split_run_spec(os.fspath(spec))
    path = Path(path_text)
    text = path.read_text()
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}: not JSON: {e}") from None
    if not isinstance(doc, dict):
        raise ValueError(f"{path}: expected a JSON object")
    if doc.get("schema") == _hopper.SIM_SCHEMA:
        if run is not None:
            raise ValueError(f"{path}: a hopper.sim/1 file has one policy; drop '#{run}'")
        policy, source, robot = doc.get("policy"), f"{path} (simulation)", doc.get("robot")
    else:
        try:
            found = _hopper.policy_info(text, run)
        except ValueError as e:
            raise ValueError(f"{path}: {e}") from None
        if not found["open_loop"]:
            kind = found["kind"]
            raise ValueError(
                f"{path}: a {kind} policy chooses each cycle's frequency from the robot's sensed state, "
                "and the servo has no state sensing: it can only play an open-loop frequency list "
                f"(replay the {kind} policy in simulation with `hopper simulate --policy`)"
            )
        how = "best run" if run is None else "run"
        policy, source = found["omegas"], f"{path} {how} {found['run']} (distance {found['distance']})"
        robot = json.loads(found["robot"].to_json())
    if not isinstance(policy, list) or not policy or not all(isinstance(w, (int, float)) for w in policy):
        raise ValueError(f"{path}: the policy must be a non-empty list of frequencies in Hz")
    hip = robot.get("hip") if isinstance(robot, dict) else None
    hip = hip if isinstance(hip, dict) else {}
    info: dict[str, Any] = {"source": source}
    for key in ("amplitude_deg", "offset_deg", "phase_deg"):
        if isinstance(hip.get(key), (int, float)):
            info[key] = float(hip[key])
    return [float(w) for w in policy], info


from .identification import identify  # noqa: E402  (they use the names above)
from .learning import learn  # noqa: E402

for _exc in (ServoError, ServoTimeoutError, ServoProtocolError, ServoFaultError):
    _exc.__module__ = __name__
del _exc
