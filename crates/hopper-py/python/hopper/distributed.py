"""Campaigns spread over processes or machines, through any ``concurrent.futures`` executor.

:func:`optimize` takes the arguments of :func:`hopper.optimize` and an ``executor``; it submits
each learning run (seed index) as one task, ``_run_one(config, index)``, a picklable
module-level function that runs the run in Rust and returns it as JSON (``config``, a
:class:`hopper._hopper.CampaignConfig`, pickles as its JSON and is checked again on the worker). The runs are merged in
index order into the same :class:`hopper.Campaign` a local run gives: a run depends only on the
configuration, the campaign seed and its index, so the file is byte-identical to
``hopper.optimize(...)`` and to ``hopper optimize``'s, whichever worker ran what.

Every worker needs the same ``hopper`` wheel installed (the same version: the configuration
records it, and the numbers must come from the same code).

Local processes::

    from concurrent.futures import ProcessPoolExecutor
    import multiprocessing
    with ProcessPoolExecutor(4, mp_context=multiprocessing.get_context("spawn")) as ex:
        campaign = hopper.distributed.optimize(runs=100, episodes=100, executor=ex)

A Dask cluster: start ``dask scheduler`` on one machine and ``dask worker tcp://scheduler:8786
--nthreads 1`` on each of the others (one thread per worker process; each run is one core's
work), then::

    from dask.distributed import Client
    with Client("tcp://scheduler:8786") as client:
        campaign = hopper.distributed.optimize(runs=100, executor=client.get_executor())

Ray, through its multiprocessing pool (``ray.util.multiprocessing.Pool``; tested with Ray 2.61, which
has no ``concurrent.futures`` executor)::

    import ray
    from ray.util.multiprocessing import Pool
    ray.init(address="auto")                  # or "ray://head:10001"; ray.init() starts a local Ray
    with Pool() as pool:
        campaign = hopper.distributed.optimize(runs=100, executor=pool)

Anything with ``submit(fn, *args)`` returning futures with ``result()`` and ``cancel()`` works, and so
does a pool with ``apply_async(fn, args)`` (``multiprocessing.Pool`` and the pools that copy it).
"""

from __future__ import annotations

import multiprocessing
from concurrent.futures import Executor, ProcessPoolExecutor
from typing import Any, Optional

from . import _hopper
from ._campaign import Campaign, LearnerConfig, run_count
from ._hopper import Robot, Terrain

__all__ = ["optimize"]


def _run_one(config: _hopper.CampaignConfig, index: int) -> str:
    """Runs learning run ``index`` of the campaign ``config``; the run as JSON (a task)."""
    return _hopper.run_one(config, index)


def optimize(
    terrain: Optional[Terrain] = None,
    robot: Optional[Robot] = None,
    runs: Optional[int] = None,
    episodes: int = 100,
    config: LearnerConfig = None,
    seed: int = 0,
    y0: float = 0.03,
    xdot0: float = 0.0,
    executor: Optional[Executor] = None,
    *,
    seeds: Optional[int] = None,
) -> Campaign:
    """Runs a campaign as :func:`hopper.optimize` does, one task per run on ``executor``.

    The arguments mean what they mean for :func:`hopper.optimize` (``runs``, alias ``seeds``; robot, terrain, learner
    ``config``, campaign ``seed``, start apex ``y0`` m and ``xdot0`` m/s). ``executor``: any
    ``concurrent.futures.Executor`` (see the module's text for Dask and Ray); None makes a
    ``ProcessPoolExecutor`` of one process per core (spawned) for this call. The configuration is
    checked here before anything is submitted. If a task fails the rest are cancelled and its
    exception is raised. The result is byte-identical to the local run's.
    """
    count = run_count(runs, seeds)
    campaign = _hopper.campaign_config(terrain, robot, count, episodes, config, seed, y0, xdot0)
    if executor is None:
        with ProcessPoolExecutor(mp_context=multiprocessing.get_context("spawn")) as own:
            return _gather(own, campaign, count)
    if not callable(getattr(executor, "submit", None)):
        if not callable(getattr(executor, "apply_async", None)):
            raise TypeError(f"executor: expected a concurrent.futures.Executor, got {type(executor).__name__}")
        executor = _PoolTasks(executor)
    return _gather(executor, campaign, count)


class _PoolTasks:
    """``submit`` over a pool's ``apply_async`` (``multiprocessing.Pool``, ``ray.util.multiprocessing.Pool``)."""

    def __init__(self, pool: Any) -> None:
        self._pool = pool

    def submit(self, fn: Any, *args: Any) -> "_Pending":
        return _Pending(self._pool.apply_async(fn, args))


class _Pending:
    """A pool task seen as a future. A pool cannot withdraw a task: ``cancel`` does nothing, and
    the tasks left run to their end unless the pool's owner terminates it."""

    def __init__(self, task: Any) -> None:
        self._task = task

    def result(self) -> str:
        return self._task.get()

    def cancel(self) -> bool:
        return False


def _gather(executor: Any, config: _hopper.CampaignConfig, runs: int) -> Campaign:
    """Submits every run, waits for them in index order, merges them."""
    futures = [executor.submit(_run_one, config, i) for i in range(runs)]
    runs = []
    try:
        for f in futures:
            runs.append(f.result())
    except BaseException:
        for f in futures:
            f.cancel()
        raise
    return Campaign._from_raw(_hopper.Campaign.from_runs(config, runs))
