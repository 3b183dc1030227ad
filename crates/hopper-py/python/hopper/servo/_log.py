"""The log of one servo run (:class:`ServoLog`: every sample sent, its timing, saved as
``hopper.servo-log/1``) and its comparison with the simulated hip (:func:`compare_with_simulation`)."""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Union

import numpy as np

from .. import _hopper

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
    ``t`` and ``theta1`` arrays, or a ``hopper.sim/2`` document (dict) — with ``log``.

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
