"""hopper.distributed.optimize: runs on worker processes (a process pool, a real Dask cluster on
loopback) merge into the same bytes as `hopper optimize` and the local run."""

from __future__ import annotations

import json
import multiprocessing
import pickle
from concurrent.futures import Future, ProcessPoolExecutor, ThreadPoolExecutor
from pathlib import Path
from typing import Any

import hopper
import hopper.distributed
import pytest
from conftest import run_cli

SMALL = {"max_steps": 10}


def test_process_pool_equals_the_local_run() -> None:
    local = hopper.optimize(seeds=3, episodes=3, config=SMALL, seed=4)
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as ex:
        spread = hopper.distributed.optimize(seeds=3, episodes=3, config=SMALL, seed=4, executor=ex)
    assert spread.to_json() == local.to_json()


def test_a_local_ray_pool_equals_the_local_run() -> None:
    ray = pytest.importorskip("ray")
    from ray.util.multiprocessing import Pool

    local = hopper.optimize(seeds=3, episodes=3, config=SMALL, seed=4)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        with Pool(processes=2) as pool:
            spread = hopper.distributed.optimize(seeds=3, episodes=3, config=SMALL, seed=4, executor=pool)
    finally:
        ray.shutdown()
    assert spread.to_json() == local.to_json()


def test_a_multiprocessing_pool_is_driven_through_apply_async() -> None:
    local = hopper.optimize(seeds=2, episodes=3, config=SMALL, seed=5)
    with multiprocessing.get_context("spawn").Pool(2) as pool:
        spread = hopper.distributed.optimize(seeds=2, episodes=3, config=SMALL, seed=5, executor=pool)
    assert spread.to_json() == local.to_json()


def test_dask_local_cluster_equals_the_cli_bytes(tmp_path: Path, hopper_bin: Path) -> None:
    distributed = pytest.importorskip("dask.distributed")
    (tmp_path / "learn.toml").write_text("max_steps = 10\n")
    p = run_cli(hopper_bin, "optimize", "--seeds", "3", "--episodes", "3", "--config", "learn.toml", "--out", "c.json",
                cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None,
                                  host="127.0.0.1") as cluster, distributed.Client(cluster) as client:
        campaign = hopper.distributed.optimize(seeds=3, episodes=3, config=SMALL, executor=client.get_executor())
        # Both workers took part, each in its own process.
        assert len(client.scheduler_info()["workers"]) == 2
    assert campaign.to_json().encode() == (tmp_path / "c.json").read_bytes()


class _Failing:
    """An executor whose third task fails; records what was cancelled."""

    def __init__(self) -> None:
        self.inner = ThreadPoolExecutor(1)
        self.futures: list[Future[Any]] = []

    def submit(self, fn: Any, *args: Any) -> Future[Any]:
        if len(self.futures) == 2:
            f: Future[Any] = Future()
            f.set_exception(RuntimeError("worker lost"))
        else:
            f = self.inner.submit(fn, *args)
        self.futures.append(f)
        return f


def test_a_failed_task_is_raised_and_config_errors_come_first() -> None:
    ex = _Failing()
    with pytest.raises(RuntimeError, match="worker lost"):
        hopper.distributed.optimize(seeds=4, episodes=1, config=SMALL, executor=ex)
    ex.inner.shutdown()
    # The configuration is checked before anything is submitted.
    with pytest.raises(ValueError, match="runs = 0"):
        hopper.distributed.optimize(runs=0, executor=ex)
    assert len(ex.futures) == 4
    with pytest.raises(TypeError, match="executor"):
        hopper.distributed.optimize(seeds=1, episodes=1, config=SMALL, executor=object())  # type: ignore[arg-type]


def test_merging_refuses_runs_of_another_campaign() -> None:
    from hopper import _hopper

    cfg = _hopper.campaign_config(runs=2, episodes=2, config=SMALL)
    run0 = _hopper.run_one(cfg, 0)
    with pytest.raises(ValueError, match="twice"):
        _hopper.Campaign.from_runs(cfg, [run0, run0])
    other = _hopper.campaign_config(runs=2, episodes=3, config=SMALL)
    with pytest.raises(ValueError, match="episodes = 3"):
        _hopper.Campaign.from_runs(other, [run0])
    with pytest.raises(ValueError, match="index = 2"):
        _hopper.run_one(cfg, 2)
    partial = hopper.Campaign._from_raw(_hopper.Campaign.from_runs(cfg, [run0]))
    assert partial.partial and [r.index for r in partial.runs] == [0]


def test_a_campaign_config_pickles_as_its_checked_json() -> None:
    from hopper import _hopper

    robot = hopper.Robot.preset("paper").replace(mb=0.6)
    cfg = _hopper.campaign_config(robot=robot, runs=2, episodes=3, config=SMALL, seed=9, y0=0.04)
    back = pickle.loads(pickle.dumps(cfg))
    assert back == cfg and back.to_json() == cfg.to_json()
    assert (back.runs, back.episodes) == (2, 3)
    doc = json.loads(cfg.to_json())
    assert doc["seed"] == 9 and doc["start"]["y0"] == 0.04 and doc["robot"]["mass"]["mb"] == 0.6
    assert _hopper.campaign_config(runs=2, episodes=4, config=SMALL) != cfg
    # The campaign keeps the configuration it ran; the runs of either are the same bytes.
    campaign = _hopper.Campaign.from_runs(cfg, [_hopper.run_one(back, 1)])
    assert campaign.config() == cfg
    # Unpickling checks again: a tampered configuration is refused, naming the field.
    doc["episodes"] = 0
    with pytest.raises(ValueError, match="episodes = 0"):
        _hopper.CampaignConfig(json.dumps(doc))
    with pytest.raises(TypeError):
        _hopper.run_one(cfg.to_json(), 0)  # type: ignore[arg-type]
