"""hopper.optimize and Campaign: byte equality with `hopper optimize`, the document's contents,
load/save, argument errors, and the GIL released while the runs go."""

from __future__ import annotations

import json
import sys
import threading
import time
from pathlib import Path

import hopper
import numpy as np
import pytest
from conftest import ROOT, run_cli

SMALL = {"max_steps": 10}


def _cli_campaign(hopper_bin: Path, tmp_path: Path, *flags: str) -> bytes:
    (tmp_path / "learn.toml").write_text("max_steps = 10\n")
    p = run_cli(hopper_bin, "optimize", "--seeds", "3", "--episodes", "3", "--config", "learn.toml", *flags,
                "--out", "c.json", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    return (tmp_path / "c.json").read_bytes()


def test_to_json_equals_the_cli_bytes(tmp_path: Path, hopper_bin: Path) -> None:
    expected = _cli_campaign(hopper_bin, tmp_path)
    c = hopper.optimize(seeds=3, episodes=3, config=SMALL)
    assert c.to_json().encode() == expected
    # The same learner given as the TOML file the CLI read, on one thread.
    assert hopper.optimize(seeds=3, episodes=3, config=tmp_path / "learn.toml", jobs=1).to_json().encode() == expected


def test_terrain_seed_and_start_reach_the_document_as_in_the_cli(tmp_path: Path, hopper_bin: Path) -> None:
    steps = ROOT / "examples" / "terrains" / "steps.toml"
    expected = _cli_campaign(hopper_bin, tmp_path, "--terrain", str(steps), "--seed", "7", "--y0", "0.04",
                             "--xdot", "0.1")
    c = hopper.optimize(terrain=hopper.Terrain.from_toml(steps), seeds=3, episodes=3, config=SMALL, seed=7,
                        y0=0.04, xdot0=0.1, jobs=2)
    assert c.to_json().encode() == expected


def test_campaign_attributes_are_numpy_and_consistent() -> None:
    c = hopper.optimize(seeds=3, episodes=4, config=SMALL, jobs=2)
    assert not c.partial
    assert c.config["seeds"] == 3 and c.config["learner"]["max_cycles"] == 10
    assert [r.index for r in c.runs] == [0, 1, 2]
    r = c.runs[1]
    assert r.distance.dtype == np.float64 and r.distance.shape == (4,)
    assert r.cycles.dtype == np.int64 and r.q.shape == (10, 10)
    assert r.steps is r.cycles and r.best.steps == r.best.cycles  # the older names still work
    assert len(r.outcome) == 4 and all(a.dtype == np.uint8 for a in r.actions)
    assert r.best.run == 1 and r.best.distance == r.distance.max()
    s = c.summary
    assert s is not None
    np.testing.assert_allclose(s.distance_mean, np.mean([x.distance for x in c.runs], axis=0), rtol=1e-12)
    np.testing.assert_array_equal(s.cycles_max, np.max([x.cycles for x in c.runs], axis=0))
    assert s.steps_max is s.cycles_max and s.steps_mean is s.cycles_mean
    best = c.best
    assert best is not None and best.run == s.best_run
    assert best.distance == max(x.best.distance for x in c.runs)
    assert all(isinstance(w, float) for w in best.policy) and best.speed > 0
    # The best policy replays to the recorded distance.
    replay = hopper.simulate(best.policy, sample_rate=None, record_events=False)
    assert replay.outcome["distance"] == best.distance
    # The number of threads does not change the result.
    assert hopper.optimize(seeds=3, episodes=4, config=SMALL, jobs=1).to_json() == c.to_json()


def test_load_and_save_round_trip(tmp_path: Path) -> None:
    c = hopper.optimize(seeds=2, episodes=2, config=SMALL)
    path = tmp_path / "c.json"
    c.save(path)
    assert path.read_text() == c.to_json()
    assert not list(tmp_path.glob(".*tmp*")), "the temporary file was left behind"
    back = hopper.Campaign.load(path)
    assert back.to_json() == c.to_json()
    assert back.config == c.config and back.best == c.best
    assert hopper.Campaign.from_json(c.to_json()).to_json() == c.to_json()


def test_load_errors(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="missing.json"):
        hopper.Campaign.load(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"schema": "hopper.sweep/1"}))
    with pytest.raises(ValueError, match="bad.json"):
        hopper.Campaign.load(bad)
    with pytest.raises(OSError):
        hopper.optimize(seeds=1, episodes=1, config=SMALL).save(tmp_path / "no" / "such" / "dir.json")


def test_load_refuses_what_the_cli_refuses(tmp_path: Path) -> None:
    """Campaign.load checks a file as `hopper simulate --policy` does (one core function): the
    config's digest, each run's, no run twice; an older hopper.campaign/1 file still loads."""
    path = tmp_path / "c.json"
    hopper.optimize(seeds=2, episodes=2, config=SMALL).save(path)
    doc = json.loads(path.read_text())
    edits = {
        "config_digest": lambda d: d["config"]["robot"]["mass"].update(mb=5.0),
        "twice": lambda d: d["runs"].append(d["runs"][0]),
        "digest": lambda d: d["runs"][1]["q"][0].__setitem__(0, 99.0),
    }
    for needle, edit in edits.items():
        bad = json.loads(json.dumps(doc))
        edit(bad)
        (tmp_path / "bad.json").write_text(json.dumps(bad))
        with pytest.raises(ValueError, match=needle):
            hopper.Campaign.load(tmp_path / "bad.json")
        with pytest.raises(ValueError, match=needle):
            hopper.Campaign.from_json(json.dumps(bad))
    old = hopper.Campaign.load(ROOT / "crates" / "hopper-cli" / "tests" / "e2e" / "fixtures" / "campaign.json")
    assert json.loads(old.to_json())["schema"] == "hopper.campaign/1"


def test_save_does_not_replace_another_kind_or_campaign(tmp_path: Path) -> None:
    """Campaign.save keeps hopper optimize's rule and lock: not over a file of another kind or
    another campaign unless force; the same campaign is saved again; no lock file is left."""
    c = hopper.optimize(seeds=2, episodes=2, config=SMALL)
    notes, other = tmp_path / "notes.json", tmp_path / "other.json"
    notes.write_text("my notes\n")
    hopper.optimize(seeds=1, episodes=2, config=SMALL).save(other)
    before = other.read_bytes()
    with pytest.raises(FileExistsError, match="notes.json.*hopper did not write"):
        c.save(notes)
    with pytest.raises(FileExistsError, match="other.json.*another campaign"):
        c.save(other)
    assert notes.read_text() == "my notes\n" and other.read_bytes() == before
    c.save(other, force=True)
    c.save(other)
    assert other.read_text() == c.to_json()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.json", "other.json"]


def test_argument_errors_name_the_parameter(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="runs = 0"):
        hopper.optimize(runs=0)
    with pytest.raises(ValueError, match="runs = 0"):
        hopper.optimize(seeds=0)  # the old name of runs
    with pytest.raises(TypeError, match="not both"):
        hopper.optimize(runs=2, seeds=2)
    with pytest.raises(ValueError, match="episodes = -1"):
        hopper.optimize(episodes=-1)
    with pytest.raises(ValueError, match="jobs = 0"):
        hopper.optimize(seeds=1, episodes=1, config=SMALL, jobs=0)
    with pytest.raises(ValueError, match="seed = -3"):
        hopper.optimize(seed=-3)
    with pytest.raises(ValueError, match=r'"alpah".*"bogus"|"bogus".*"alpah"'):
        hopper.optimize(config={"alpah": 0.2, "bogus": 1})
    with pytest.raises(ValueError, match="alpha = 0"):
        hopper.optimize(config={"alpha": 0.0})
    with pytest.raises(ValueError, match="epsilon_greedy"):
        hopper.optimize(config={"rule": "greedy"})
    with pytest.raises(ValueError, match="y0"):
        hopper.optimize(seeds=1, episodes=1, config=SMALL, y0=-0.5)
    with pytest.raises(TypeError, match="max_cycles"):
        hopper.optimize(config={"max_steps": "ten"})  # the old name, read as max_cycles
    with pytest.raises(TypeError, match="actions_hz"):
        hopper.optimize(config={"actions_hz": "fast"})
    with pytest.raises(TypeError, match="config"):
        hopper.optimize(config=42)  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        hopper.optimize(seeds=2.5)  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        hopper.optimize(terrain="flat")  # type: ignore[arg-type]
    with pytest.raises(FileNotFoundError, match="nope.toml"):
        hopper.optimize(config=tmp_path / "nope.toml")
    bad = tmp_path / "learn.toml"
    bad.write_text("alpah = 0.3\n")
    with pytest.raises(ValueError, match="(?s)learn.toml.*alpah"):
        hopper.optimize(config=bad)


def test_optimize_releases_the_gil() -> None:
    """The main thread runs while the campaign is inside Rust: a profile hook on the worker thread
    marks entering and leaving the compiled call, and the main thread counts in between. Held for
    the whole call, the GIL would let the main thread run only after the call had left."""
    entered, left = threading.Event(), threading.Event()

    def hook(frame: object, event: str, arg: object) -> None:
        if getattr(arg, "__name__", None) == "run_campaign":
            if event == "c_call":
                out["entered"] = True
                entered.set()
            elif event in ("c_return", "c_exception"):
                left.set()

    out: dict[str, object] = {}

    def work() -> None:
        sys.setprofile(hook)
        try:
            out["campaign"] = hopper.optimize(seeds=2, episodes=15, config={"max_steps": 20}, jobs=1)
        finally:
            sys.setprofile(None)
            left.set()
            entered.set()

    worker = threading.Thread(target=work)
    worker.start()
    entered.wait()
    ticks = 0
    while not left.is_set():
        ticks += 1
        time.sleep(0.001)
    worker.join()
    assert out.get("entered") and "campaign" in out
    assert ticks > 0, "the main thread never ran while the campaign was in Rust"


def test_ctrl_c_stops_a_campaign(sigint_raises) -> None:
    """KeyboardInterrupt (here simulated) stops the runs at their next episode and is raised."""
    import _thread

    timer = threading.Timer(0.3, _thread.interrupt_main)
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            # Minutes of work on two cores: only the interrupt ends it within the test.
            hopper.optimize(seeds=200, episodes=100, jobs=2)
    finally:
        timer.cancel()


def test_runs_and_its_old_name_seeds_make_the_same_campaign() -> None:
    a = hopper.optimize(runs=2, episodes=2, config=SMALL, seed=5, jobs=1)
    b = hopper.optimize(seeds=2, episodes=2, config=SMALL, seed=5, jobs=1)
    assert a.to_json() == b.to_json()
    assert len(a.runs) == 2 and a.config["seeds"] == 2, "files keep the key seeds"
    assert len(hopper.optimize(episodes=1, config={"max_steps": 2}, jobs=2).runs) == 100
