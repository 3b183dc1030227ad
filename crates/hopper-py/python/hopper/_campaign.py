"""Campaigns of learning runs (the paper's §IV) and the pieces of one run, for a loop in Python.

:func:`optimize` runs a campaign in parallel threads and returns a :class:`Campaign`, whose
:meth:`Campaign.to_json` is byte-identical to ``hopper optimize``'s ``results.json`` for the same
inputs. :class:`~hopper.Learner`, :class:`~hopper.Rng` and :func:`run_episode` are the steps of
one run, so a user can write the loop, or put another optimiser in the learner's place.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from typing import Any, Mapping, NamedTuple, Optional, Sequence, Union

import numpy as np

from . import _hopper
from ._hopper import Robot, Terrain

#: What ``config=`` takes: None (the defaults), a mapping of learner fields (``actions_hz`` Hz,
#: ``max_cycles`` (or its old name ``max_steps``), ``q_init``, ``alpha``, ``gamma``, ``epsilon``,
#: ``fail_reward`` m, ``rule``), or the path of a ``learn.toml`` as ``hopper optimize --config``
#: reads it.
LearnerConfig = Union[Mapping[str, Any], str, "os.PathLike[str]", None]


def _either(d: Mapping[str, Any], key: str, older: str) -> Any:
    """``d[key]``, or ``d[older]`` in a document of an older revision (which names it so)."""
    return d[key] if key in d else d[older]


@dataclass(frozen=True)
class BestEpisode:
    """The episode that went farthest (the first of equals).

    ``run``: run index; ``episode``: 0-based episode index; ``distance``: m; ``cycles``: leg cycles
    completed (``steps``, its older name, still works); ``speed``: distance / duration, m/s;
    ``policy``: ω of every executed cycle (the completed ones and the failed one), Hz.
    """

    run: int
    episode: int
    distance: float
    cycles: int
    speed: float
    policy: list[float]

    @property
    def steps(self) -> int:
        """:attr:`cycles` by its older name."""
        return self.cycles

    @classmethod
    def _from_doc(cls, run: int, d: Mapping[str, Any]) -> "BestEpisode":
        return cls(run, d["episode"], d["distance"], _either(d, "cycles", "steps"), d["speed"], list(d["policy"]))


@dataclass(frozen=True, eq=False)
class Run:
    """One learning run.

    ``index``: the run index, i.e. the random stream of the campaign seed (``seed`` in the
    JSON); per episode (numpy arrays, one entry each): ``distance`` (m), ``cycles`` (leg cycles
    completed; ``steps``, its older name, still works); ``outcome``: ``"completed"`` or the
    failure reason, per episode; ``actions``: the action indices of each episode's executed
    cycles (uint8 arrays, Fig. 6); ``best``: the farthest episode; ``q``: Q after the last
    episode (max_cycles × n_actions).
    """

    index: int
    distance: np.ndarray
    cycles: np.ndarray
    outcome: list[str]
    actions: list[np.ndarray]
    best: BestEpisode
    q: np.ndarray

    @property
    def steps(self) -> np.ndarray:
        """:attr:`cycles` by its older name."""
        return self.cycles

    @classmethod
    def _from_doc(cls, d: Mapping[str, Any]) -> "Run":
        i = d["seed"]
        return cls(
            i,
            np.asarray(d["distance"], dtype=np.float64),
            np.asarray(_either(d, "cycles", "steps"), dtype=np.int64),
            list(d["outcome"]),
            [np.asarray(a, dtype=np.uint8) for a in d["actions"]],
            BestEpisode._from_doc(i, d["best"]),
            np.asarray(d["q"], dtype=np.float64),
        )


@dataclass(frozen=True, eq=False)
class Summary:
    """Per-episode statistics over the finished runs: what Figs. 5 and 8 plot.

    ``distance_mean``, ``distance_max`` (m), ``cycles_mean``, ``cycles_max`` (leg cycles;
    ``steps_mean``, ``steps_max``, their older names, still work): numpy arrays, one entry per
    episode; ``best_run``: run index of the campaign's best episode, ``best``.
    """

    distance_mean: np.ndarray
    distance_max: np.ndarray
    cycles_mean: np.ndarray
    cycles_max: np.ndarray
    best_run: int
    best: BestEpisode

    @property
    def steps_mean(self) -> np.ndarray:
        """:attr:`cycles_mean` by its older name."""
        return self.cycles_mean

    @property
    def steps_max(self) -> np.ndarray:
        """:attr:`cycles_max` by its older name."""
        return self.cycles_max

    @classmethod
    def _from_doc(cls, d: Mapping[str, Any]) -> "Summary":
        return cls(
            np.asarray(d["distance_mean"], dtype=np.float64),
            np.asarray(d["distance_max"], dtype=np.float64),
            np.asarray(_either(d, "cycles_mean", "steps_mean"), dtype=np.float64),
            np.asarray(_either(d, "cycles_max", "steps_max"), dtype=np.int64),
            d["best_run"],
            BestEpisode._from_doc(d["best_run"], d["best"]),
        )


@dataclass(frozen=True, eq=False)
class Campaign:
    """A ``hopper.campaign/5`` document: configuration, finished runs, summary.

    ``config``: dict of everything that determines the result (``robot``, ``terrain``,
    ``learner``, ``start``, ``seeds`` (the number of runs), ``episodes``, ``seed``,
    ``hopper_version``); ``partial``:
    whether runs are missing; ``runs``: :class:`Run` list by index; ``summary``: :class:`Summary`
    (None without runs); ``best``: the campaign's farthest episode (None without runs).
    """

    _raw: _hopper.Campaign
    config: dict[str, Any]
    partial: bool
    runs: list[Run]
    summary: Optional[Summary]

    @classmethod
    def _from_raw(cls, raw: _hopper.Campaign) -> "Campaign":
        doc = json.loads(raw.to_json())
        summary = Summary._from_doc(doc["summary"]) if doc["summary"] is not None else None
        return cls(raw, doc["config"], doc["partial"], [Run._from_doc(r) for r in doc["runs"]], summary)

    @property
    def best(self) -> Optional[BestEpisode]:
        """The farthest episode of the campaign (``.run`` says which run), or None."""
        return None if self.summary is None else self.summary.best

    @classmethod
    def load(cls, path: Union[str, "os.PathLike[str]"]) -> "Campaign":
        """Reads a campaign file (``hopper optimize``'s ``results.json``). ``OSError`` if it cannot
        be read, ``ValueError`` naming the path if it is not a campaign document."""
        return cls._from_raw(_hopper.Campaign.load(path))

    @classmethod
    def from_json(cls, text: str) -> "Campaign":
        """Parses a campaign document."""
        return cls._from_raw(_hopper.Campaign.from_json(text))

    def to_json(self) -> str:
        """The document, byte-identical to ``hopper optimize``'s file for the same inputs."""
        return self._raw.to_json()

    def save(self, path: Union[str, "os.PathLike[str]"], force: bool = False) -> None:
        """Writes :meth:`to_json` to ``path`` atomically (a temporary file renamed over it), under
        the lock every hopper writer takes. ``FileExistsError`` if ``path`` holds a file of
        another kind or another campaign's results, unless ``force``."""
        self._raw.save(path, force)

    def __repr__(self) -> str:
        return repr(self._raw)


def run_count(runs: Optional[int], seeds: Optional[int]) -> int:
    """The number of learning runs from ``runs`` or ``seeds`` (its old name, still accepted);
    100 when neither is given. TypeError when both are."""
    if runs is not None and seeds is not None:
        raise TypeError("give runs or seeds (its old name), not both")
    if runs is not None:
        return runs
    return 100 if seeds is None else seeds


def optimize(
    terrain: Union[Terrain, Sequence[Terrain], None] = None,
    robot: Optional[Robot] = None,
    runs: Optional[int] = None,
    episodes: int = 100,
    jobs: Optional[int] = None,
    config: LearnerConfig = None,
    seed: int = 0,
    y0: float = 0.03,
    xdot0: float = 0.0,
    policy: str = "open-loop",
    *,
    seeds: Optional[int] = None,
) -> Campaign:
    """Runs a campaign: ``runs`` independent learning runs (default 100; ``seeds=``, the old
    name, is accepted) of ``episodes`` episodes each.

    ``robot``: default preset if None; ``terrain``: flat if None, or a sequence of training
    terrains, each episode drawn among them, the first the one a replay runs on (``hopper
    optimize --terrain A --terrain B``); ``config``: the learner (None
    for the defaults, a dict of learner fields such as ``{"max_cycles": 10, "epsilon": 0.5}``, or
    the path of a ``learn.toml``; unknown fields are a ``ValueError`` naming them); ``seed``: the
    campaign seed (run ``i`` draws from stream ``i`` of it); every episode starts at an apex
    ``y0`` m above the ground moving at ``xdot0`` m/s. Runs go on a pool of ``jobs`` threads
    (None: one per core) with the GIL released; the result does not depend on ``jobs``.
    Ctrl-C stops the campaign (KeyboardInterrupt). Same inputs, same bytes as
    ``hopper optimize --runs … --episodes … --config learn.toml --seed …``.

    ``policy="feedback"`` learns a table Q(s, a) over the binned observation instead of one
    frequency per leg step (``hopper optimize --policy feedback``): the bins are the config's
    ``bins`` (a list of ``{"quantity": …, "edges": […]}``, in the dict or the ``learn.toml``) or
    the defaults, and the document holds the table of every run.
    """
    cfg = _hopper.campaign_config(terrain, robot, run_count(runs, seeds), episodes, config, seed, y0, xdot0, policy)
    return Campaign._from_raw(_hopper.run_campaign(cfg, jobs))


def study_step_heights(
    heights: Sequence[float],
    robot: Optional[Robot] = None,
    runs: int = 100,
    episodes: int = 100,
    jobs: Optional[int] = None,
    config: LearnerConfig = None,
    seed: int = 0,
    y0: float = 0.03,
    xdot0: float = 0.0,
) -> dict[str, Any]:
    """``hopper study step-heights`` (the paper's Fig. 7/8): the ``hopper.study/4`` document as
    a dict, the same as the CLI's ``--out`` file for the same arguments.

    One open-loop campaign per step height in ``heights`` (m, negative: down-steps; each within
    ±0.2 m) on three steps of that height (edges at 0.6, 1.2 and 1.8 m), with the arguments of
    :func:`optimize` (``runs`` learning runs of ``episodes`` episodes, the learner ``config``,
    the campaign ``seed``, the start ``y0`` m, ``xdot0`` m/s); every run of every height on one
    pool of ``jobs`` threads with the GIL released. ``hopper.figures.step_heights`` draws it.
    """
    if isinstance(heights, (str, bytes)) or not isinstance(heights, Sequence):
        raise TypeError(f"heights: expected a sequence of heights in m, got {type(heights).__name__}")
    cfg = _hopper.campaign_config(None, robot, runs, episodes, config, seed, y0, xdot0)
    d: dict[str, Any] = json.loads(_hopper.study_step_heights([float(h) for h in heights], cfg, jobs))
    return d


class EpisodeResult(NamedTuple):
    """What one episode did: leg steps completed, whether it failed at the next step, and the
    distance travelled, m. Unpacks as ``steps_completed, failed, distance``."""

    steps_completed: int
    failed: bool
    distance: float


def run_episode(
    omegas: Sequence[float],
    robot: Optional[Robot] = None,
    terrain: Optional[Terrain] = None,
    y0: float = 0.03,
    xdot0: float = 0.0,
) -> EpisodeResult:
    """Runs one episode as a campaign does: the hip frequencies ``omegas`` (Hz, one per leg
    step) from an apex ``y0`` m above the ground moving at ``xdot0`` m/s on ``terrain``.

    Returns the :class:`EpisodeResult` :meth:`hopper.Learner.update` takes. One run of a
    campaign, written in Python (it gives the same distances as run ``i`` of
    ``optimize(seed=s, config=cfg)``)::

        learner, rng = hopper.Learner(**cfg), hopper.Rng(s, i)
        for _ in range(episodes):
            actions = learner.propose(rng)
            steps, failed, distance = hopper.run_episode(learner.omegas(actions))
            learner.update(actions, steps, failed, distance)
    """
    if isinstance(omegas, (str, bytes)):
        raise TypeError("omegas: expected a sequence of frequencies in Hz, got str")
    return EpisodeResult(*_hopper.run_episode(omegas, robot, terrain, y0, xdot0))
