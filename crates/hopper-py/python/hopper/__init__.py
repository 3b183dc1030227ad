"""hopper: simulate, analyse and optimise Iida & Tedrake's compliant one-legged hopper.

The compiled core (:mod:`hopper._hopper`) does the work with the GIL released; this package
turns its results into numpy arrays and Python dicts. Units are SI throughout (m, s, rad, N),
frequencies in Hz, and robot angles given in degrees where the parameter name ends in ``_deg``.

- :func:`simulate`: one run of a frequency policy, with trajectories.
- :func:`return_map`, :func:`sweep`, :func:`fixed_points`: the body-dynamics analyses (§III).
- :func:`optimize`: a campaign of learning runs (§IV) → :class:`Campaign`;
  :func:`hopper.distributed.optimize` spreads one over any ``concurrent.futures`` executor.
- :func:`scorecard`: the paper's claims measured on a robot, with continuous margins and
  bootstrap confidence (docs/fidelity.md).
- :func:`study_step_heights`: the paper's Fig. 7/8 study, a campaign on three steps of each height.
- :func:`study_robustness`: policies on robots that differ from their model (docs/robustness.md).
- :func:`benchmark_protocol`: the generalisation benchmark's terrains and perturbed starts
  (docs/generalization.md), for trainers and evaluators of your own.
- :func:`study_generalization`: the generalisation benchmark, any policy files as rows, each a
  share of the model-predictive controller (docs/generalization.md).
- :class:`Learner`, :class:`Rng`, :func:`run_episode`: the steps of one learning run, for a loop
  written in Python.

Every document's ``to_json()`` is byte-identical to the matching CLI command's output file.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from . import _hopper, _notebook, distributed
from ._analysis import FixedPoints, ReturnMap, Sweep, fixed_points, return_map, sweep
from ._campaign import BestEpisode, Campaign, EpisodeResult, Run, Summary, optimize, run_episode, study_step_heights
from ._hopper import Learner, Rng, Robot, RobotDistribution, SimulationError, Terrain

__all__ = [
    "Robot",
    "RobotDistribution",
    "Terrain",
    "SimResult",
    "SimulationError",
    "simulate",
    "return_map",
    "ReturnMap",
    "sweep",
    "Sweep",
    "fixed_points",
    "FixedPoints",
    "optimize",
    "Campaign",
    "Run",
    "Summary",
    "BestEpisode",
    "Learner",
    "Rng",
    "run_episode",
    "EpisodeResult",
    "distributed",
    "scorecard",
    "study_robustness",
    "benchmark_protocol",
    "study_generalization",
    "study_step_heights",
    "__version__",
]
__version__: str = _hopper.__version__

_TRAJECTORY = ("t", "x", "y", "theta1", "theta2", "xdot", "ydot", "theta1dot", "theta2dot", "foot_x", "foot_y", "mode")


def _robot_to_dict(self: Robot) -> dict[str, Any]:
    """Every parameter, grouped in sections as in ``robot.toml``."""
    d: dict[str, Any] = json.loads(self.to_json())
    return d


def _terrain_to_dict(self: Terrain) -> dict[str, Any]:
    """The terrain: its name and edges."""
    d: dict[str, Any] = json.loads(self.to_json())
    return d


# The stub declares these methods on the compiled classes; they are added here.
Robot.to_dict = _robot_to_dict  # type: ignore[method-assign]
Terrain.to_dict = _terrain_to_dict  # type: ignore[method-assign]


@dataclass(frozen=True)
class SimResult:
    """One simulation.

    Trajectory arrays (numpy, one entry per sample): ``t`` (s), ``x``, ``y`` (hip, m),
    ``theta1``, ``theta2`` (rad), ``xdot``, ``ydot`` (m/s), ``theta1dot``, ``theta2dot``
    (rad/s), ``foot_x``, ``foot_y`` (m) and ``mode`` (0 flight, 1 slide forward, 2 slide
    backward, 3 stick). ``events``, ``cycles``: lists of dicts; ``outcome``, ``counters``: dicts.
    """

    _raw: _hopper.SimResult = field(repr=False)
    events: list[dict[str, Any]]
    cycles: list[dict[str, Any]]
    outcome: dict[str, Any]
    counters: dict[str, int]
    t: np.ndarray | None = None
    x: np.ndarray | None = None
    y: np.ndarray | None = None
    theta1: np.ndarray | None = None
    theta2: np.ndarray | None = None
    xdot: np.ndarray | None = None
    ydot: np.ndarray | None = None
    theta1dot: np.ndarray | None = None
    theta2dot: np.ndarray | None = None
    foot_x: np.ndarray | None = None
    foot_y: np.ndarray | None = None
    mode: np.ndarray | None = None

    def to_json(self) -> str:
        """The ``hopper.sim/2`` document, byte-identical to ``hopper simulate --out``."""
        return self._raw.to_json()

    def to_pandas(self) -> Any:
        """The cycle records as a ``pandas.DataFrame``, one row per cycle (a value a cycle
        lacks, None, reads NaN or None). Needs pandas (the ``notebook`` extra); without it an
        ImportError says so."""
        return _notebook.cycles_frame(self)

    def _repr_html_(self) -> str:
        """Jupyter's view: the outcome, the cycle count and a small SVG of the hip's and foot's paths."""
        return _notebook.sim_html(self)


def simulate(
    omegas: Sequence[float],
    robot: Robot | None = None,
    terrain: Terrain | None = None,
    y0: float = 0.03,
    xdot0: float = 0.0,
    sample_rate: float | None = 500.0,
    record_events: bool = True,
) -> SimResult:
    """Simulate a policy: one hip frequency (Hz) per motor cycle.

    Starts at an apex with the foot ``y0`` m above the ground, moving at ``xdot0`` m/s, and
    samples the trajectory at ``sample_rate`` Hz (``None``: no trajectory). Raises
    ``ValueError`` for bad input and :class:`SimulationError` if the integrator fails.
    """
    if isinstance(omegas, (str, bytes)):
        raise TypeError("omegas: expected a sequence of frequencies in Hz, got str")
    raw = _hopper.simulate(
        [float(w) for w in np.asarray(omegas, dtype=float).ravel()],
        robot,
        terrain,
        float(y0),
        float(xdot0),
        None if sample_rate is None else float(sample_rate),
        bool(record_events),
    )
    rec = json.loads(raw.records_json())
    arrays = {name: raw.array(name) for name in _TRAJECTORY} if sample_rate is not None else {}
    return SimResult(raw, rec["events"], rec["cycles"], rec["outcome"], rec["counters"], **arrays)


def scorecard(
    robot: Robot | None = None,
    random: int = 1000,
    first: int = 0,
    return_map: bool = True,
    resamples: int = 0,
    seed: int = 0,
    jobs: int | None = None,
) -> dict[str, Any]:
    """The paper's claims measured on ``robot`` (``hopper scorecard``), as a dict.

    ``random`` random sequences per claim, numbered from ``first`` (the same numbers give the
    same sequences for every robot; another ``first`` an independent set). ``return_map=False``
    skips the return map (claims 2 and 3 then read as not met). The dict holds ``scorecard``
    (as in ``hopper scorecard --out``), ``margins`` (each claim's distance from its threshold,
    ≥ 0 when met, ``step_limit`` > 0) and ``confidence`` (per claim, the 95% bootstrap interval
    of its value and the share of ``resamples`` resamples meeting it; empty for 0).
    """
    for name, v in (("random", random), ("first", first), ("resamples", resamples), ("seed", seed)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
            raise TypeError(f"{name}: expected an int, got {type(v).__name__}")
        if v < 0:
            raise ValueError(f"{name} = {v}: must be >= 0")
    text = _hopper.scorecard(robot, int(random), int(first), bool(return_map), int(resamples), int(seed), jobs)
    return json.loads(text)


def _old_name(name: str, value: Any, default: Any, old: str, old_value: Any) -> Any:
    """``value`` of keyword ``name``, or ``old_value`` where the caller used its old name ``old``
    (TypeError where both were given)."""
    if old_value is None:
        return value
    if value != default:
        raise TypeError(f"{old} is the old name of {name}: give one of them")
    return old_value


def study_robustness(
    robot: Robot | None = None,
    variants: str | os.PathLike[str] | None = None,
    policies: Sequence[str | os.PathLike[str]] = (),
    mpc: bool = True,
    mpc_settings: str | os.PathLike[str] | None = None,
    test_seeds: tuple[int, int] = (1000, 1099),
    max_height: float = 0.05,
    max_cycles: int = 50,
    jobs: int | None = None,
    adapt: bool | str | os.PathLike[str] = False,
    *,
    max_steps: int | None = None,
    shielded: Sequence[str | os.PathLike[str]] = (),
    adapt_shielded: Sequence[str | os.PathLike[str]] = (),
) -> dict[str, Any]:
    """``hopper study robustness`` (docs/robustness.md): the ``hopper.robustness/2`` document as a dict.

    The policy files ``policies`` (any kind ``hopper simulate --policy`` reads, labelled by
    their file names), the fixed 2.7 Hz floor and, with ``mpc``, the model-predictive
    controller (settings from the TOML file ``mpc_settings``) planning on ``robot``, each on
    every variant of the TOML file ``variants`` (default: the embedded set), on the test
    terrains of seeds ``test_seeds`` (both included) and the benchmark's perturbed starts,
    ``max_cycles`` cycles each (``max_steps``, its old name, still works). ``adapt`` adds the
    adapting controller (``--adapt``): ``True`` with the default adaptation settings, a path
    for an adapt.toml (``--adapt FILE``). ``shielded`` are policy files played under the
    controller's shield (``--shielded``, the controller's settings, after the ``policies``
    rows), ``adapt_shielded`` under the adapting controller's (``--adapt-shielded``, the
    adaptation settings of ``adapt`` where it is a path). The same inputs give the CLI's
    ``--out`` file.
    """
    max_cycles = _old_name("max_cycles", max_cycles, 50, "max_steps", max_steps)
    def text(p: str | os.PathLike[str]) -> str:
        return Path(p).read_text(encoding="utf-8")

    for arg, paths in (("policies", policies), ("shielded", shielded), ("adapt_shielded", adapt_shielded)):
        if isinstance(paths, (str, os.PathLike)):
            raise TypeError(f"{arg}: expected a sequence of paths, got one path")
    files = [(Path(p).name, text(p)) for p in policies]
    shielded_files = [(Path(p).name, text(p)) for p in shielded]
    adapt_shielded_files = [(Path(p).name, text(p)) for p in adapt_shielded]
    if not isinstance(adapt, (bool, str, os.PathLike)):
        raise TypeError(f"adapt: expected a bool or a path, got {type(adapt).__name__}")
    adapt_toml = None if isinstance(adapt, bool) else text(adapt)
    a, b = test_seeds
    for name, v in (("test_seeds", a), ("test_seeds", b), ("max_cycles", max_cycles)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
            raise TypeError(f"{name}: expected an int, got {type(v).__name__}")
        if v < 0:
            raise ValueError(f"{name} = {v}: must be >= 0")
    raw = _hopper.study_robustness(
        robot,
        None if variants is None else text(variants),
        files,
        bool(mpc),
        None if mpc_settings is None else text(mpc_settings),
        adapt is not False,
        adapt_toml,
        (int(a), int(b)),
        float(max_height),
        int(max_cycles),
        jobs,
        shielded_files,
        adapt_shielded_files,
    )
    d: dict[str, Any] = json.loads(raw)
    return d


def benchmark_protocol(
    train_seeds: tuple[int, int] = (0, 99),
    test_seeds: tuple[int, int] = (1000, 1099),
    max_height_m: float = 0.05,
    max_cycles: int = 50,
) -> dict[str, Any]:
    """The generalisation benchmark's protocol (``hopper study generalization``,
    docs/generalization.md), made by the core, so Python trains and scores on its very terrains.

    ``train_seeds`` and ``test_seeds`` are ``(first, last)`` generator seeds, both included, and
    must not overlap; seed ``s`` gets ``mixed`` obstacles up to ``(s mod 5 + 1) / 5 ×
    max_height_m`` m; episodes run ``max_cycles`` motor cycles at most. Returns a dict of:

    - ``train_seeds``, ``test_seeds``: lists of int;
    - ``train_terrains``, ``test_terrains``: lists of :class:`Terrain`, in seed order;
    - ``test_records``: per test terrain a dict of ``seed``, ``largest_obstacle_m`` (its
      height bin) and ``last_edge_m`` (a hip past it crossed every obstacle);
    - ``start``: the terrain episodes' start, a dict of ``y0`` (m) and ``xdot0`` (m/s);
    - ``starts``: the perturbed starts on flat ground, a list of ``(y0, xdot0)``, ``y0`` outermost;
    - ``height_bins``: the benchmark's bins of the largest obstacle, ``(label_cm, lo_m, hi_m)``
      (a terrain falls in ``[lo, hi)``; ``"0–3"`` pools the first three);
    - ``max_height_m``, ``max_cycles``; ``protocol``: the core's protocol as a dict (the keys of
      the benchmark document's ``protocol``).

    TypeError for a non-integer seed or count, ValueError naming the field for a bad protocol.
    """
    def seeds(name: str, v: Any) -> tuple[int, int]:
        if isinstance(v, (str, bytes)) or not hasattr(v, "__len__") or len(v) != 2:
            raise TypeError(f"{name}: expected (first, last), got {v!r}")
        for x in v:
            if isinstance(x, bool) or not isinstance(x, (int, np.integer)):
                raise TypeError(f"{name}: expected ints, got {type(x).__name__}")
            if not 0 <= x < 2**64:
                raise ValueError(f"{name} = {v!r}: seeds must be in 0..2^64")
        return int(v[0]), int(v[1])

    if isinstance(max_cycles, bool) or not isinstance(max_cycles, (int, np.integer)):
        raise TypeError(f"max_cycles: expected an int, got {type(max_cycles).__name__}")
    if not 1 <= max_cycles <= 100_000:
        raise ValueError(f"max_cycles = {max_cycles}: must be in 1..=100000")
    if isinstance(max_height_m, bool) or not isinstance(max_height_m, (int, float, np.floating, np.integer)):
        raise TypeError(f"max_height_m: expected a number, got {type(max_height_m).__name__}")
    d: dict[str, Any] = _hopper.benchmark_protocol(
        seeds("train_seeds", train_seeds), seeds("test_seeds", test_seeds), float(max_height_m), int(max_cycles)
    )
    d["protocol"] = json.loads(d["protocol"])
    return d


def study_generalization(
    robot: Robot | None = None,
    policies: Sequence[str | os.PathLike[str]] = (),
    *,
    train_seeds: tuple[int, int] = (0, 99),
    test_seeds: tuple[int, int] = (1000, 1099),
    max_height: float = 0.05,
    max_cycles: int = 50,
    runs: int = 10,
    episodes: int = 100,
    feedback_episodes: int = 2000,
    retrain_terrains: int = 100,
    seed: int = 0,
    config: str | os.PathLike[str] | None = None,
    mpc: bool = True,
    mpc_settings: str | os.PathLike[str] | None = None,
    reuse: str | os.PathLike[str] | None = None,
    jobs: int | None = None,
    max_steps: int | None = None,
    shielded: Sequence[str | os.PathLike[str]] = (),
) -> dict[str, Any]:
    """``hopper study generalization`` (docs/generalization.md): the ``hopper.generalization/5``
    document as a dict, the same as the CLI's ``--out`` file for the same arguments.

    ``policies`` are policy files (any kind ``hopper simulate --policy`` reads), each a row
    named by its stem or given as ``"NAME=PATH"``; ``shielded`` the same, each played under the
    controller's shield (``--shielded``: the controller overrides the file only where its
    lookahead finds no way on; the row reports its work); ``config`` the feedback learner's TOML file,
    ``mpc_settings`` the controller's (``mpc=False`` leaves it out), and ``reuse`` a previous
    document of the same study whose rows are copied instead of recomputed. The other
    arguments are the protocol's, with the CLI flags' defaults (``max_steps`` is the old name
    of ``max_cycles``, still accepted).
    """
    max_cycles = _old_name("max_cycles", max_cycles, 50, "max_steps", max_steps)
    def text(p: str | os.PathLike[str]) -> str:
        return Path(p).read_text(encoding="utf-8")

    def rows(arg: str, paths: Sequence[str | os.PathLike[str]]) -> list[tuple[str, str]]:
        if isinstance(paths, (str, os.PathLike)):
            raise TypeError(f"{arg}: expected a sequence of paths, got one path")
        out = []
        for p in paths:
            name, sep, path = str(p).partition("=")
            out.append((name, text(path)) if sep else (Path(p).stem, text(p)))
        return out

    files, shielded_files = rows("policies", policies), rows("shielded", shielded)
    if shielded_files and not mpc:
        raise ValueError("shielded: needs the controller; mpc = False leaves it out")
    ints = {"train_seeds": train_seeds, "test_seeds": test_seeds}
    for name, pair in ints.items():
        if len(pair) != 2:
            raise ValueError(f"{name} = {pair!r}: expected (first, last)")
    counts = {"max_cycles": max_cycles, "runs": runs, "episodes": episodes, "feedback_episodes": feedback_episodes,
              "retrain_terrains": retrain_terrains, "seed": seed, **{f"{k}[{i}]": v[i] for k, v in ints.items()
                                                                     for i in range(2)}}
    for name, v in counts.items():
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
            raise TypeError(f"{name}: expected an int, got {type(v).__name__}")
        if v < 0:
            raise ValueError(f"{name} = {v}: must be >= 0")
    raw = _hopper.study_generalization(
        robot,
        (int(train_seeds[0]), int(train_seeds[1])),
        (int(test_seeds[0]), int(test_seeds[1])),
        float(max_height),
        int(max_cycles),
        int(runs),
        int(episodes),
        int(feedback_episodes),
        int(retrain_terrains),
        int(seed),
        None if config is None else text(config),
        files,
        bool(mpc),
        None if mpc_settings is None else text(mpc_settings),
        None if reuse is None else text(reuse),
        jobs,
        shielded_files,
    )
    d: dict[str, Any] = json.loads(raw)
    return d
