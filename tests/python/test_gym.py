"""hopper.gym: Gymnasium's own checks, the env against hopper.simulate, the native vector env
against SyncVectorEnv, reset options, bad actions; the terrain generator against the CLI."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

import hopper
import hopper.gym  # registers hopper/Hop-v0
from conftest import ROOT, run_cli
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import SyncVectorEnv

STEPS = ROOT / "examples" / "terrains" / "steps.toml"
ACTIONS = [6, 5, 7, 2, 8, 6, 6, 4, 6, 7, 6, 5]  # 2.7, 2.5, 2.9, 1.9, 3.1, ... Hz


@pytest.mark.parametrize("kwargs", [{}, {"continuous": True}, {"terrain": "random"}])
def test_gymnasium_check_env_passes_with_warnings_as_errors(kwargs: dict) -> None:
    env = gymnasium.make("hopper/Hop-v0", **kwargs)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)


def test_make_with_the_module_prefix_and_make_vec() -> None:
    assert isinstance(gymnasium.make("hopper.gym:hopper/Hop-v0").unwrapped, hopper.gym.HopEnv)
    vec = gymnasium.make_vec("hopper/Hop-v0", num_envs=3, vectorization_mode="vector_entry_point")
    assert isinstance(vec, hopper.gym.HopVectorEnv) and vec.num_envs == 3
    obs, _ = vec.reset(seed=0)
    assert obs.shape == (3, 12)


def test_summed_reward_is_hopper_simulate_s_distance() -> None:
    """The env is the simulator: every cycle record and the final distance are simulate's to the
    bit. The per-step rewards are Δx = x_end(k) − x_end(k−1); their float sum telescopes to the
    distance only up to rounding (one ulp-sized error per addition), hence the 1e-12 there."""
    env = hopper.gym.HopEnv(terrain=hopper.Terrain.from_toml(STEPS), y0=0.04)
    env.reset(seed=1)
    rewards, infos = [], []
    for a in ACTIONS:
        _, r, term, trunc, info = env.step(a)
        rewards.append(r)
        infos.append(info)
        if term or trunc:
            break
    omegas = [hopper.gym.PAPER_ACTIONS_HZ[a] for a in ACTIONS[: len(rewards)]]
    assert env.frequencies == omegas
    run = hopper.simulate(omegas, terrain=hopper.Terrain.from_toml(STEPS), y0=0.04, sample_rate=None)
    assert infos[-1]["distance"] == run.outcome["distance"]
    for info, cycle in zip(infos, run.cycles):
        assert info["t_end"] == cycle["t_end"] and info["cycle"] == cycle["index"]
        for key in ("gait", "apex_height_m", "touchdown_s", "liftoff_s", "t_start"):
            assert info.get(key) == cycle[key], key
    if run.outcome["status"] == "completed":
        assert abs(sum(rewards) - run.outcome["distance"]) < 1e-12
    else:
        assert rewards[-1] == -5.0 and infos[-1]["failure"] == run.outcome["status"]
        assert abs(sum(rewards[:-1]) - run.cycles[-2]["x_end"]) < 1e-12
    assert infos[-1]["rhs_evals"] == run.counters["rhs_evals"]


def test_flat_run_sums_to_the_distance_and_truncates_at_max_steps() -> None:
    env = hopper.gym.HopEnv(max_steps=8)
    env.reset()
    total, steps = 0.0, 0
    while True:
        _, r, term, trunc, info = env.step(6)
        total += r
        steps += 1
        if term or trunc:
            break
    assert (steps, term, trunc) == (8, False, True)
    d = hopper.simulate([2.7] * 8, sample_rate=None).outcome["distance"]
    assert abs(d) > 0.1 and abs(total - d) < 1e-12 and info["distance"] == d


def test_same_seed_same_everything() -> None:
    def episode(seed: int) -> list:
        env = hopper.gym.HopEnv(terrain="random", continuous=True)
        obs, _ = env.reset(seed=seed)
        env.action_space.seed(seed)
        out = [obs.tolist()]
        for _ in range(10):
            obs, r, term, trunc, info = env.step(env.action_space.sample())
            out.append((obs.tolist(), r, term, trunc, sorted(info.items(), key=str)))
            if term or trunc:
                break
        return out

    a, b = episode(3), episode(3)
    assert repr(a) == repr(b)
    assert repr(episode(4)) != repr(a)


def test_vector_env_equals_sync_vector_env_step_for_step() -> None:
    kwargs = {"terrain": "random", "max_steps": 6, "terrain_random": {"kind": "steps", "max_height": 0.04}}
    n = 4
    native = hopper.gym.HopVectorEnv(n, threads=2, **kwargs)
    sync = SyncVectorEnv([lambda: hopper.gym.HopEnv(**kwargs) for _ in range(n)])
    o1, i1 = native.reset(seed=11)
    o2, i2 = sync.reset(seed=11)
    np.testing.assert_array_equal(o1, o2)
    assert i1.keys() == i2.keys()
    rng = np.random.default_rng(5)
    ended = 0
    for _ in range(30):
        actions = rng.integers(0, 10, size=n)
        r1 = native.step(actions)
        r2 = sync.step(actions)
        for a, b in zip(r1[:4], r2[:4]):
            np.testing.assert_array_equal(a, b)
        assert r1[4].keys() == r2[4].keys()
        for key in r1[4]:
            np.testing.assert_array_equal(r1[4][key], r2[4][key], err_msg=key)
        ended += int(np.sum(r1[2] | r1[3]))
    assert ended >= n, "autoreset must have been exercised"


def test_vector_env_gives_the_same_whatever_the_thread_count() -> None:
    def run(threads: int) -> list:
        env = hopper.gym.HopVectorEnv(3, threads=threads, continuous=True, terrain="random")
        obs, _ = env.reset(seed=2)
        out = [obs]
        for k in range(8):
            obs, r, *_ = env.step(np.full((3, 1), np.sin(k), dtype=np.float32))
            out += [obs, r]
        return out

    for a, b in zip(run(1), run(2)):
        np.testing.assert_array_equal(a, b)


def test_reset_options_robot_terrain_and_start(tmp_path: Path) -> None:
    env = hopper.gym.HopEnv()
    names = env.observation_names
    obs, _ = env.reset(options={"y0": 0.05, "xdot0": 0.2})
    assert obs[names.index("foot_clearance")] == pytest.approx(0.05, abs=1e-12)
    assert obs[names.index("xdot")] == 0.2 and obs[names.index("theta1dot")] == 0.0
    # A terrain: the first step of steps.toml shows up ahead once it is within 0.5 m.
    first = hopper.Terrain.from_toml(STEPS).to_dict()["edge"][0]
    t = hopper.Terrain.edges([(0.3, 0.02)])
    obs, _ = env.reset(options={"terrain": t})
    ahead = obs[names.index("ground_ahead_0.1") :]
    assert ahead[-1] - ahead[0] == pytest.approx(0.02) and first["x"] > 0
    obs_path, _ = env.reset(options={"terrain": str(STEPS)})
    obs_obj, _ = env.reset(options={"terrain": hopper.Terrain.from_toml(STEPS)})
    np.testing.assert_array_equal(obs_path, obs_obj)
    # Robots: a preset name, an object, a TOML file; the paper robot hops differently.
    (tmp_path / "r.toml").write_text('[mass]\nmb = 0.6\n')
    results = {}
    robots = [("preset", "paper"), ("object", hopper.Robot.preset("paper")), ("toml", tmp_path / "r.toml"),
              ("default", None)]
    for label, robot in robots:
        env.reset(options={"robot": robot} if robot is not None else None)
        results[label] = env.step(6)[4]["t_end"], env.step(6)[4]["distance"]
    assert results["preset"] == results["object"]
    assert len({results["preset"], results["toml"], results["default"]}) == 3
    # Constructor keywords are the defaults of the same options.
    a = hopper.gym.HopEnv(robot="paper", y0=0.05)
    a.reset()
    b = hopper.gym.HopEnv()
    b.reset(options={"robot": "paper", "y0": 0.05})
    assert a.step(6)[4] == b.step(6)[4]


def test_random_terrain_comes_from_the_env_rng_and_the_generator() -> None:
    env = hopper.gym.HopEnv(terrain="random", terrain_random={"kind": "pits", "count": 3})
    obs1, _ = env.reset(seed=9)
    obs2, _ = env.reset(seed=9)
    np.testing.assert_array_equal(obs1, obs2)
    seed = int(np.random.Generator(np.random.PCG64(np.random.SeedSequence(9))).integers(0, 2**63))
    expected = hopper.Terrain.random(seed=seed, kind="pits", count=3)
    run_env = hopper.gym.HopEnv(terrain=expected)
    run_env.reset()
    run_rand = hopper.gym.HopEnv(terrain="random", terrain_random={"kind": "pits", "count": 3})
    run_rand.reset(seed=9)
    for _ in range(5):
        assert run_env.step(6)[4] == run_rand.step(6)[4]


@pytest.mark.parametrize(
    ("kwargs", "action", "needle"),
    [
        ({}, 10, "action = 10"),
        ({}, -1, "action = -1"),
        ({}, 2.5, "action = 2.5"),
        ({}, True, "action = True"),
        ({"continuous": True}, np.array([1.5], dtype=np.float32), "action = array([1.5]"),
        ({"continuous": True}, np.array([np.nan]), "action = array([nan])"),
        ({"continuous": True}, np.zeros(2), "action = array([0., 0.])"),
    ],
)
def test_bad_actions_raise_value_error_naming_them(kwargs: dict, action: object, needle: str) -> None:
    env = hopper.gym.HopEnv(**kwargs)
    env.reset()
    with pytest.raises(ValueError, match=None) as e:
        env.step(action)
    assert needle in str(e.value)
    env.step(env.action_space.sample())  # the env is still usable


def test_bad_options_and_settings_are_named(tmp_path: Path) -> None:
    env = hopper.gym.HopEnv()
    for options, exc, needle in [
        ({"y0": -0.01}, ValueError, "y0 = -0.01"),
        ({"xdot0": 20.0}, ValueError, "xdot0 = 20"),
        ({"robot": "wobbly"}, OSError, "wobbly"),
        ({"terrain": 3}, TypeError, "terrain"),
        ({"terrain": tmp_path / "none.toml"}, OSError, "none.toml"),
        ({"speed": 1}, ValueError, "speed"),
        ({"y0": "high"}, TypeError, "y0"),
    ]:
        with pytest.raises(exc) as e:
            env.reset(options=options)
        assert needle in str(e.value), (options, str(e.value))
    for kwargs, needle in [
        ({"max_steps": 0}, "max_steps = 0"),
        ({"actions_hz": []}, "actions_hz"),
        ({"ahead": [0.1, -1.0]}, "ahead[1] = -1"),
        ({"terrain_random": {"kind": "hills"}}, 'kind = "hills"'),
        ({"terrain_random": {"seed": 3}}, "seed"),
        ({"render_mode": "human"}, "render_mode"),
    ]:
        with pytest.raises(ValueError) as e:
            hopper.gym.HopEnv(**kwargs)
        assert needle in str(e.value), (kwargs, str(e.value))
    for flag in ["no", 1, None]:  # only a bool says which action space (issue 27, item 6)
        with pytest.raises(TypeError, match=f"continuous = {flag!r}: expected True or False"):
            hopper.gym.HopEnv(continuous=flag)


def test_stepping_after_the_end_or_before_reset_raises() -> None:
    env = hopper.gym.HopEnv(terrain=hopper.Terrain.three_steps(0.08))
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)
    env.reset()
    for _ in range(50):
        _, r, term, _, info = env.step(6)
        if term:
            break
    failures = {"tripped", "knee_touch", "body_touch", "knee_flex_limit", "knee_ext_limit"}
    assert term and r == -5.0 and info["failure"] in failures
    with pytest.raises(RuntimeError, match="has ended"):
        env.step(6)
    env.reset()
    env.step(6)


def test_render_rgb_array_draws_the_last_cycle() -> None:
    pytest.importorskip("matplotlib")
    env = hopper.gym.HopEnv(render_mode="rgb_array", terrain=hopper.Terrain.from_toml(STEPS))
    env.reset()
    start = env.render()
    env.step(6)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.shape == start.shape and not np.array_equal(frame, start)
    assert frame.std() > 5, "the frame must show something"


def test_terrain_random_equals_the_cli_file(tmp_path: Path, hopper_bin: Path) -> None:
    args = {"seed": 21, "kind": "mixed", "count": 7, "max_height": 0.045, "min_gap": 0.25, "max_gap": 0.5, "start": 0.7}
    flags = []
    for k, v in args.items():
        flags += [f"--{k.replace('_', '-')}", str(v)]
    run_cli(hopper_bin, "terrain", "random", *flags, "--out", "t.toml", cwd=tmp_path)
    text = (tmp_path / "t.toml").read_text()
    t = hopper.Terrain.random(**args)
    assert t.to_toml() == text
    assert hopper.Terrain.from_toml(tmp_path / "t.toml").to_json() == t.to_json()
    run_cli(hopper_bin, "terrain", "random", "--kind", "paper-steps", "--height", "0.03", "--out", "p.toml",
            cwd=tmp_path)
    assert (tmp_path / "p.toml").read_text() == hopper.Terrain.random(kind="paper-steps", height=0.03).to_toml()


def test_terrain_random_is_deterministic_and_in_bounds() -> None:
    for kind in ("steps", "stairs", "pits", "mixed"):
        for seed in range(20):
            settings = {"seed": seed, "kind": kind, "count": 6, "max_height": 0.05, "min_gap": 0.2, "max_gap": 0.4}
            t = hopper.Terrain.random(**settings)
            assert t.to_json() == hopper.Terrain.random(**settings).to_json()
            steps = t.to_dict()["edge"]
            xs = [s["x"] for s in steps]
            levels = [0.0] + [s["height"] for s in steps]
            assert xs[0] == 0.5 and bool(np.all((np.diff(xs) >= 0.2 - 1e-9) & (np.diff(xs) <= 0.4 + 1e-9)))
            assert np.all(np.abs(np.diff(levels)) <= 0.05 + 1e-9)
    assert hopper.Terrain.random(seed=1).to_json() != hopper.Terrain.random(seed=2).to_json()
    with pytest.raises(ValueError, match="max_height = 0.5"):
        hopper.Terrain.random(max_height=0.5)
    with pytest.raises(ValueError, match="kind"):
        hopper.Terrain.random(kind="dunes")


def test_the_readme_loop_runs_as_written() -> None:
    text = (ROOT / "README.md").read_text()
    section = text[text.index("### Gymnasium") :]
    code = section[section.index("```python") + len("```python") : section.index("```", section.index("```python") + 3)]
    assert 'gymnasium.make("hopper/Hop-v0"' in code
    scope: dict = {}
    exec(compile(code, "README.md", "exec"), scope)  # noqa: S102 (the README's own code, on purpose)
    assert scope["terminated"] or scope["truncated"] or scope["info"]["cycle"] == 50


def test_vector_env_bad_actions_and_partial_reset() -> None:
    env = hopper.gym.HopVectorEnv(3, threads=1)
    obs, _ = env.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions\[1\] = 12"):
        env.step(np.array([6, 12, 6]))
    with pytest.raises(ValueError, match="expected 3 actions"):
        env.step(np.array([6, 6]))
    moved, *_ = env.step(np.array([6, 6, 6]))
    assert not np.array_equal(moved, obs)
    # Resetting only env 1 puts it back at its start; the others keep their state.
    again, _ = env.reset(options={"reset_mask": np.array([False, True, False])})
    np.testing.assert_array_equal(again[1], obs[1])
    np.testing.assert_array_equal(again[[0, 2]], moved[[0, 2]])
    with pytest.raises(ValueError, match="reset_mask"):
        env.reset(options={"reset_mask": [True, True, True]})


@pytest.mark.parametrize("how", ["pickle", "deepcopy"])
def test_an_env_mid_episode_pickles_and_copies_to_the_same_next_step(how):
    import copy
    import pickle

    env = hopper.gym.HopEnv(terrain="random", terrain_random={"max_height": 0.01}, robot="paper")
    env.reset(seed=3)
    for a in (6, 6, 6):
        assert not env.step(a)[2]
    twin = pickle.loads(pickle.dumps(env)) if how == "pickle" else copy.deepcopy(env)
    assert twin.frequencies == env.frequencies
    mine, theirs = env.step(5), twin.step(5)
    assert np.array_equal(mine[0], theirs[0]) and mine[1:] == theirs[1:]
    # The env's own RNG came along: the next random terrain and start are the same too.
    assert np.array_equal(env.reset()[0], twin.reset()[0])
    assert env.step(2)[1:] == twin.step(2)[1:]


def test_ctrl_c_stops_a_step_within_one_long_cycle() -> None:
    """One cycle of the whole 1e5 s budget (millions of integrator steps): Ctrl-C during the
    step raises KeyboardInterrupt from inside the cycle (issue 27), the slot it stopped is over,
    and a reset slot steps again."""
    import signal
    import subprocess
    import sys
    import time

    from conftest import default_sigint

    code = (
        "import numpy as np\nfrom hopper import _hopper\n"
        "eps = _hopper.Episodes(1, [0.1], threads=1)\n"
        "reset = lambda: eps.reset(0, _hopper.Robot(), _hopper.Terrain.flat(), 0.03, 0.0)\n"
        "reset()\nprint('go', flush=True)\n"
        "try:\n    eps.step(np.array([1e-5]), np.array([True]))\nexcept KeyboardInterrupt:\n"
        "    print('interrupted', flush=True)\n"
        "try:\n    eps.step(np.array([2.7]), np.array([True]))\nexcept ValueError as e:\n    print('over:', e)\n"
        "reset()\nprint('stepped', eps.step(np.array([2.7]), np.array([True]))['cycle'].tolist())\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=default_sigint)
    try:
        assert proc.stdout.readline().strip() == "go"
        time.sleep(0.5)  # into the cycle
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        pytest.fail("Ctrl-C was ignored within one long cycle")
    assert proc.returncode == 0, err
    lines = out.splitlines()
    assert lines[0] == "interrupted", out
    assert lines[1].startswith("over:") and "is over" in lines[1] and "cancel" in lines[1], out
    assert lines[2] == "stepped [1]", out


def test_a_cycle_past_the_episode_budget_is_refused_not_run() -> None:
    """A near-zero frequency is one cycle of 1e300 s: refused with the size and the limit (a
    MemoryError, as every request too large is), never simulated (issue 27, item 8)."""
    env = hopper.gym.HopEnv(actions_hz=[1e-300, 2.7])
    env.reset(seed=0)
    with pytest.raises(MemoryError, match=r"1\.00e300 s of simulated time .* above the limit of 100000 s per episode"):
        env.step(0)


def test_history_holds_the_last_cycles_starts_and_frequencies_newest_first() -> None:
    env = hopper.gym.HopEnv(ahead=[0.1], history=2)
    plain = hopper.gym.HopEnv(ahead=[0.1])
    obs, _ = env.reset(seed=0)
    first, _ = plain.reset(seed=0)
    assert env.observation_space.shape == (8 + 16,)
    assert env.observation_names[8:16] == [f"past1_{n}" for n in env.observation_names[:7]] + ["past1_omega_hz"]
    assert env.observation_names[16] == "past2_foot_clearance"
    assert np.array_equal(obs[:8], first) and not obs[8:].any(), "nothing run yet: zeros"
    seen = [first]
    for k, a in enumerate([6, 5, 7]):  # 2.7, 2.5, 2.9 Hz
        obs, *_ = env.step(a)
        now, *_ = plain.step(a)
        assert np.array_equal(obs[:8], now), "the present part is the env's observation without history"
        assert np.array_equal(obs[8:15], seen[-1][:7]) and obs[15] == hopper.gym.PAPER_ACTIONS_HZ[a]
        if k == 0:
            assert not obs[16:].any()
        else:
            assert np.array_equal(obs[16:23], seen[-2][:7]) and obs[23] == hopper.gym.PAPER_ACTIONS_HZ[[6, 5, 7][k - 1]]
        seen.append(now)
        assert env.observation_space.contains(obs)
    # A copy replays the episode, its history included; a reset forgets it.
    import copy

    twin = copy.deepcopy(env)
    assert np.array_equal(twin.step(6)[0], env.step(6)[0])
    assert not env.reset(seed=1)[0][8:].any()
    # The vector env keeps one history a slot, as the single env does.
    vec = hopper.gym.HopVectorEnv(2, ahead=[0.1], history=2)
    vobs, _ = vec.reset(seed=0)
    single = hopper.gym.HopEnv(ahead=[0.1], history=2)
    sobs, _ = single.reset(seed=0)
    for a in [6, 5, 7]:
        vobs, *_ = vec.step(np.array([a, 6]))
        sobs, *_ = single.step(a)
        assert np.array_equal(vobs[0], sobs)
    for bad in (9, -1, 1.5, True):
        with pytest.raises(ValueError, match=f"history = {bad!r}"):
            hopper.gym.HopEnv(history=bad)
