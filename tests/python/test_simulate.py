"""hopper.simulate, Robot and Terrain: results, errors, byte equality with the CLI, the GIL."""

from __future__ import annotations

import json
import sys
import threading
import time
from pathlib import Path

import hopper
import numpy as np
import pytest
from conftest import ROOT, default_sigint, run_cli


def test_simulate_returns_numpy_arrays_and_records() -> None:
    r = hopper.simulate([2.5] * 10, robot=hopper.Robot.preset("paper"), sample_rate=200.0)
    assert r.outcome["status"] == "completed"
    assert r.outcome["cycles_completed"] == 10
    assert isinstance(r.t, np.ndarray) and r.t.dtype == np.float64
    assert r.t.shape == r.x.shape == r.foot_y.shape == r.mode.shape
    assert len(r.t) == 4 * 200 + 1
    np.testing.assert_allclose(np.diff(r.t), 1 / 200.0, atol=1e-12)
    assert r.mode.dtype == np.uint8 and set(np.unique(r.mode)) <= {0, 1, 2, 3}
    assert len(r.cycles) == 10 and r.cycles[0]["omega_hz"] == 2.5
    kinds = {e["kind"] for e in r.events}
    assert {"touchdown", "liftoff", "cycle_end"} <= kinds
    assert r.counters["rhs_evals"] > r.counters["accepted"] > 0
    # The foot is on or below the ground exactly when the mode says contact.
    contact = r.mode > 0
    assert np.all(r.foot_y[~contact] > -1e-9)
    assert np.all(r.foot_y[contact] < 1e-9)


def test_to_json_equals_the_cli_bytes(tmp_path: Path, hopper_bin: Path) -> None:
    steps = ROOT / "examples" / "terrains" / "steps.toml"
    p = run_cli(hopper_bin, "simulate", "--terrain", str(steps), "--omegas", "2.5,2.7,3.1,1.9", "--y0", "0.04",
                "--out", "a.json", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    r = hopper.simulate([2.5, 2.7, 3.1, 1.9], terrain=hopper.Terrain.from_toml(steps), y0=0.04)
    assert r.to_json().encode() == (tmp_path / "a.json").read_bytes()
    assert json.loads(r.to_json())["schema"] == "hopper.sim/2"


def test_robot_overrides_presets_and_errors() -> None:
    r = hopper.Robot(mb=0.6, flex_stop_deg=115.0)
    d = r.to_dict()
    assert d["mass"]["mb"] == 0.6 and d["knee"]["flex_stop_deg"] == 115.0
    assert d["mass"]["c1"] == pytest.approx(0.06)
    # The default robot is the preset that reproduces more of the paper (docs/fidelity.md).
    assert hopper.Robot.preset("calibrated").to_dict() == hopper.Robot().to_dict()
    assert hopper.Robot.preset("paper").to_dict()["knee"]["flex_stop_deg"] == 118.0
    with pytest.raises(ValueError, match="mass.mb = -1"):
        hopper.Robot(mb=-1)
    with pytest.raises(ValueError, match="stiffness"):
        hopper.Robot(stiffness=3.0)
    with pytest.raises(ValueError, match="mu_stick"):
        hopper.Robot(mu_slide=0.9)
    with pytest.raises(TypeError):
        hopper.Robot(kp=[1, 2])
    with pytest.raises(ValueError, match="preset"):
        hopper.Robot.preset("nope")
    with pytest.raises(OSError, match="missing.toml"):
        hopper.Robot.from_toml("missing.toml")


def test_terrain_constructors_and_errors(tmp_path: Path) -> None:
    t = hopper.Terrain.edges([(0.5, 0.02), (1.0, -0.03)])
    assert t.height(0.4) == 0.0 and t.height(0.7) == 0.02 and t.height(2.0) == -0.03
    assert repr(t) == 'Terrain(name="edges", edges=2)'
    old = hopper.Terrain.steps([(0.5, 0.02), (1.0, -0.03)])  # the older name, its older default name
    assert old.to_dict() == {**t.to_dict(), "name": "steps"}
    assert hopper.Terrain.three_steps(0.01).height(1.9) == pytest.approx(0.03)
    assert hopper.Terrain.flat().to_dict()["edge"] == []
    with pytest.raises(ValueError, match="edge 2: x = 0.4"):
        hopper.Terrain.edges([(0.5, 0.0), (0.4, 0.1)])
    bad = tmp_path / "t.toml"
    bad.write_text("[[step]]\nx = 1.0\n")
    with pytest.raises(ValueError, match="height"):
        hopper.Terrain.from_toml(bad)
    with pytest.raises(TypeError):
        hopper.Terrain.edges("flat")  # type: ignore[arg-type]


def test_simulate_argument_errors() -> None:
    with pytest.raises(ValueError, match="omegas"):
        hopper.simulate([])
    with pytest.raises(ValueError, match="omega\\[2\\]"):
        hopper.simulate([2.0, float("nan")])
    with pytest.raises(ValueError, match="y0"):
        hopper.simulate([2.0], y0=-0.1)
    with pytest.raises(TypeError):
        hopper.simulate("2.0")
    with pytest.raises(TypeError):
        hopper.simulate([2.0], robot="paper")  # type: ignore[arg-type]
    assert hopper.simulate([2.0], sample_rate=None).t is None


def test_simulation_error_is_a_runtime_error() -> None:
    assert issubclass(hopper.SimulationError, RuntimeError)


def test_long_simulation_releases_the_gil() -> None:
    """The main thread runs while a long simulation is inside Rust: a profile hook on the worker
    thread marks entering and leaving the compiled call, and the main thread counts in between.
    Held for the whole call, the GIL would let the main thread run only after the call had left
    (no clock involved, so a loaded machine cannot make it fail)."""
    entered, left = threading.Event(), threading.Event()

    def hook(frame: object, event: str, arg: object) -> None:
        if getattr(arg, "__module__", None) == "hopper._hopper" and getattr(arg, "__name__", None) == "simulate":
            if event == "c_call":
                entered.set()
            elif event in ("c_return", "c_exception"):
                left.set()

    def work() -> None:
        sys.setprofile(hook)
        try:
            hopper.simulate([2.5] * 400, robot=hopper.Robot.preset("paper"), sample_rate=None, record_events=False)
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
    assert ticks > 0, "the main thread never ran while the simulation was in Rust"


def test_a_robot_file_overrides_the_preset_in_use(tmp_path: Path, hopper_bin: Path) -> None:
    """A file that repeats a value of both presets changes nothing, in Python as in the CLI."""
    f = tmp_path / "f.toml"
    f.write_text("[mass]\nmb = 0.58\n")
    assert hopper.Robot.from_toml(f).to_dict() == hopper.Robot().to_dict()
    paper = hopper.Robot.from_toml(f, preset="paper").to_dict()
    assert paper == hopper.Robot.preset("paper").to_dict() and paper["preset"] == "paper"
    assert hopper.Robot.from_toml_str("preset = 'paper'").to_dict() == paper
    with pytest.raises(ValueError, match="preset"):
        hopper.Robot.from_toml_str("preset = 'paper'", preset="calibrated")
    for flags, robot in (([], hopper.Robot.from_toml(f)), (["--preset", "paper"], hopper.Robot.from_toml(f, "paper"))):
        p = run_cli(hopper_bin, "simulate", "--robot", str(f), *flags, "--omega", "2.7", "--cycles", "27",
                    "--out", "s.json", cwd=tmp_path)
        assert p.returncode == 0, p.stderr
        ours = hopper.simulate([2.7] * 27, robot=robot).to_json()
        assert (tmp_path / "s.json").read_text() == ours
    default = hopper.simulate([2.7] * 27).outcome["distance"]
    assert json.loads(ours)["outcome"]["distance"] != default, "the two presets differ on this policy"


def test_requests_too_large_raise_memory_error_and_too_many_threads_value_error() -> None:
    with pytest.raises(MemoryError, match="samples"):
        hopper.simulate([2.7] * 100_000, sample_rate=1e5)
    with pytest.raises(MemoryError, match="motor cycles"):
        hopper.simulate([2.7] * 10_000_000, sample_rate=None)
    grid = list(np.linspace(0.01, 0.1, 1000))
    with pytest.raises(MemoryError, match="points"):
        hopper.return_map(grid, list(np.linspace(0, 1, 1000)), list(np.linspace(1.5, 3.5, 1000)))
    with pytest.raises(MemoryError, match="motor cycles"):
        hopper.sweep([2.0 + i * 1e-4 for i in range(2000)], cycles=100_000)
    with pytest.raises(MemoryError, match="episodes"):
        hopper.optimize(seeds=1_000_000, episodes=1_000_000)
    with pytest.raises(ValueError, match="jobs"):
        hopper.sweep([2.5], cycles=2, jobs=10_000)


def test_a_long_simulation_answers_ctrl_c() -> None:
    """Minutes of simulation: only Ctrl-C, seen within the call, ends it within the timeout."""
    import signal
    import subprocess
    import sys

    code = "import hopper\nprint('go', flush=True)\nhopper.simulate([2.0] * 200_000, sample_rate=None)\n"
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=default_sigint)
    try:
        assert proc.stdout.readline().strip() == "go"
        time.sleep(0.5)  # into the call
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        pytest.fail("Ctrl-C was ignored by a long simulate()")
    assert proc.returncode != 0 and "KeyboardInterrupt" in err, err


@pytest.mark.parametrize("kwargs, error, words", [
    ({"seed": -1}, ValueError, "seed = -1: must be an int in 0..="),
    ({"seed": 2**64}, ValueError, "seed = 18446744073709551616"),
    ({"seed": 1.5}, TypeError, "seed: expected an int"),
    ({"count": -1}, ValueError, "count = -1: must not be negative"),
])
def test_a_bad_random_terrain_setting_is_named(kwargs, error, words) -> None:
    with pytest.raises(error, match=words):
        hopper.Terrain.random(**kwargs)


def test_robots_and_terrains_pickle_and_copy() -> None:
    import copy
    import pickle

    robot = hopper.Robot.preset("paper").replace(mb=0.6)
    terrain = hopper.Terrain.random(seed=5, kind="mixed")
    for twin in (pickle.loads(pickle.dumps(robot)), copy.deepcopy(robot)):
        assert twin.to_json() == robot.to_json()
    for twin in (pickle.loads(pickle.dumps(terrain)), copy.deepcopy(terrain)):
        assert twin.to_toml() == terrain.to_toml()
    with pytest.raises(ValueError, match="mass.mb = -1"):
        hopper.Robot._from_json('{"mass": {"mb": -1}}')
