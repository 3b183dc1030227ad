"""Body-dynamics analyses of the paper's §III (Fig. 3), as numpy arrays.

Each function runs its grid in parallel threads with the GIL released and returns an object
whose ``to_json()`` is byte-identical to the matching CLI command's ``--out`` file:
:func:`return_map` ↔ ``hopper return-map``, :func:`sweep` ↔ ``hopper sweep``,
:func:`fixed_points` ↔ ``hopper fixed-points``.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from typing import Any, Iterator, Optional, Sequence, Union

import numpy as np

from . import _hopper
from ._hopper import Robot, Terrain

#: A number, or a sequence (list, tuple, numpy array) of numbers.
Values = Union[float, Sequence[float], np.ndarray]


def _values(name: str, values: Values) -> list[float]:
    """``values`` as a flat list of floats; a ``TypeError`` naming ``name`` if it is not numbers."""
    if values is None or isinstance(values, (str, bytes, dict)):
        raise TypeError(f"{name}: expected a number or a sequence of numbers, got {type(values).__name__}")
    try:
        return np.asarray(values, dtype=float).ravel().tolist()
    except (TypeError, ValueError):
        raise TypeError(f"{name}: expected a number or a sequence of numbers, got {values!r}") from None


def _column(rows: list[dict[str, Any]], key: str, dtype: Any = np.float64, missing: Any = np.nan) -> np.ndarray:
    return np.asarray([missing if r[key] is None else r[key] for r in rows], dtype=dtype)


class _Document:
    """The document behind a result: ``to_json`` and ``save``."""

    _raw: _hopper.Document

    def to_json(self) -> str:
        """The document, byte-identical to the CLI's ``--out`` file for the same request."""
        return self._raw.to_json()

    def save(self, path: Union[str, "os.PathLike[str]"], force: bool = False) -> None:
        """Writes :meth:`to_json` to ``path`` atomically (a temporary file renamed over it), under
        the lock every hopper writer takes. ``FileExistsError`` if ``path`` holds a file of
        another kind (another document, a file hopper did not write), unless ``force``."""
        self._raw.save(path, force)


@dataclass(frozen=True, eq=False)
class ReturnMap(_Document):
    """The one-cycle return map (``hopper.return-map/2``), one entry per grid point.

    Numpy arrays: start apex ``y0`` (foot clearance, m), ``xdot0`` (m/s) and ``omega`` (Hz); next
    apex ``y1`` (m) and ``xdot1`` (m/s), NaN where the cycle did not reach one; ``gait`` of the
    touchdown (1 or 2; 0 where none). ``outcome``: ``"ok"``, ``"no_apex"`` or the failure reason,
    per point. ``grid``: the axes ``{"y0", "xdot0", "omega"}``; points run ``y0`` outermost and
    ``omega`` innermost.
    """

    _raw: _hopper.Document
    grid: dict[str, np.ndarray]
    y0: np.ndarray
    xdot0: np.ndarray
    omega: np.ndarray
    y1: np.ndarray
    xdot1: np.ndarray
    gait: np.ndarray
    outcome: list[str]


@dataclass(frozen=True, eq=False)
class Sweep(_Document):
    """Fixed-frequency runs (``hopper.sweep/2``), one entry per frequency.

    Numpy arrays: ``omega`` (Hz), ``cycles_completed``, ``distance`` (m; negative when it hopped
    backward), ``speed`` (m/s), ``apex_mean`` and ``apex_std`` of the cycles' apex heights (m; NaN
    without an apex), ``gait1_fraction`` and ``gait2_fraction``. ``status``: ``"completed"`` or
    the failure reason, per frequency. ``best``: ``{"omega", "speed", "distance"}`` of the fastest
    frequency that completed every cycle moving forward, or None. ``cycles``: cycles per
    frequency; ``start``: ``{"y0", "xdot0"}``.
    """

    _raw: _hopper.Document
    omega: np.ndarray
    status: list[str]
    cycles_completed: np.ndarray
    distance: np.ndarray
    speed: np.ndarray
    apex_mean: np.ndarray
    apex_std: np.ndarray
    gait1_fraction: np.ndarray
    gait2_fraction: np.ndarray
    best: Optional[dict[str, float]]
    cycles: int
    start: dict[str, float]


@dataclass(frozen=True, eq=False)
class FixedPoints(_Document):
    """Fixed points of the one-cycle map (``hopper.fixed-points/2``); a sequence of dicts.

    Each point: ``omega`` (Hz), apex ``y`` (m) and ``xdot`` (m/s), ``gait`` (1, 2 or None),
    ``jacobian`` of (y, ẋ) → (y1, ẋ1) (2×2 numpy array), its ``eigenvalues`` (complex numpy array),
    ``stable`` (both inside the unit circle) and ``residual`` (|map(p) − p|). ``starts``: the Newton
    starts ``[y0, xdot0]`` (n × 2 array, m and m/s).
    """

    _raw: _hopper.Document
    points: list[dict[str, Any]]
    starts: np.ndarray

    def __len__(self) -> int:
        return len(self.points)

    def __iter__(self) -> Iterator[dict[str, Any]]:
        return iter(self.points)

    def __getitem__(self, i: int) -> dict[str, Any]:
        return self.points[i]


def return_map(
    y0: Values,
    xdot0: Values,
    omega: Values,
    robot: Optional[Robot] = None,
    jobs: Optional[int] = None,
) -> ReturnMap:
    """The return map of §III over the grid ``y0`` (m) × ``xdot0`` (m/s) × ``omega`` (Hz): one
    motor cycle on flat ground from each start apex to the next apex.

    Runs on ``jobs`` threads (None: one per core) with the GIL released. Same grid, same bytes
    as ``hopper return-map --y0 … --xdot … --omega … --out``.
    """
    raw = _hopper.return_map(_values("y0", y0), _values("xdot0", xdot0), _values("omega", omega), robot, jobs)
    doc = json.loads(raw.to_json())
    rows = doc["rows"]
    grid = {k: np.asarray(v, dtype=np.float64) for k, v in doc["grid"].items()}
    return ReturnMap(
        raw,
        grid,
        _column(rows, "y0"),
        _column(rows, "xdot0"),
        _column(rows, "omega"),
        _column(rows, "y1"),
        _column(rows, "xdot1"),
        _column(rows, "gait", np.uint8, 0),
        [r["outcome"] for r in rows],
    )


def sweep(
    omega: Values,
    cycles: int = 50,
    robot: Optional[Robot] = None,
    terrain: Optional[Terrain] = None,
    y0: float = 0.03,
    xdot0: float = 0.0,
    jobs: Optional[int] = None,
) -> Sweep:
    """Runs ``cycles`` motor cycles at each fixed frequency ``omega`` (Hz) on ``terrain`` (flat
    if None) from an apex ``y0`` m above the ground moving at ``xdot0`` m/s.

    Runs on ``jobs`` threads (None: one per core) with the GIL released. Same inputs, same bytes
    as ``hopper sweep --omega … --cycles … --out``.
    """
    raw = _hopper.sweep(_values("omega", omega), cycles, robot, terrain, y0, xdot0, jobs)
    doc = json.loads(raw.to_json())
    rows = doc["rows"]
    return Sweep(
        raw,
        _column(rows, "omega"),
        [r["status"] for r in rows],
        _column(rows, "cycles_completed", np.int64),
        _column(rows, "distance"),
        _column(rows, "speed"),
        _column(rows, "apex_mean"),
        _column(rows, "apex_std"),
        _column(rows, "gait1_fraction"),
        _column(rows, "gait2_fraction"),
        doc["best"],
        doc["cycles"],
        doc["start"],
    )


def fixed_points(
    omega: Values,
    y0_starts: Values,
    xdot_starts: Values,
    robot: Optional[Robot] = None,
    jobs: Optional[int] = None,
) -> FixedPoints:
    """Fixed points of the one-cycle return map at each ``omega`` (Hz), found by Newton's method
    from every start ``y0_starts`` (m) × ``xdot_starts`` (m/s), with their stability.

    Runs the frequencies on ``jobs`` threads (None: one per core) with the GIL released. Same
    inputs, same bytes as ``hopper fixed-points --omega … --y0 … --xdot … --out``.
    """
    raw = _hopper.fixed_points(
        _values("omega", omega), _values("y0_starts", y0_starts), _values("xdot_starts", xdot_starts), robot, jobs
    )
    doc = json.loads(raw.to_json())
    points = []
    for r in doc["rows"]:
        p = dict(r)
        p["jacobian"] = np.asarray(r["jacobian"], dtype=np.float64)
        p["eigenvalues"] = np.asarray([complex(re, im) for re, im in r["eigenvalues"]])
        points.append(p)
    return FixedPoints(raw, points, np.asarray(doc["starts"], dtype=np.float64).reshape(-1, 2))
