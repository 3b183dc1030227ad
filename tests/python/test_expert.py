"""The model-predictive controller as an expert: `HopEnv.expert_action` and the batch labeller
`_hopper.label_states` give the controller's choices, whichever way and thread count it runs."""

import json

import hopper
import pytest
from conftest import run_cli
from hopper import _hopper

gym = pytest.importorskip("hopper.gym")


def _expert_episode(steps: int):
    env = gym.HopEnv(max_steps=steps, terrain=hopper.Terrain.three_steps(0.02), y0=0.035, xdot0=0.1)
    env.reset(seed=0)
    states, actions = [], []
    for _ in range(steps):
        cycle, state = env._episodes.state(0)
        assert cycle == len(actions)
        states.append(state.tolist())
        a = env.expert_action()
        actions.append(a)
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            break
    return env, states, actions


def test_expert_actions_are_the_controllers_in_the_env_and_in_the_batch_labeller():
    env, states, actions = _expert_episode(5)
    assert len(actions) == 5
    robot, terrain = env._episode["robot"], env._episode["terrain"]
    # The batch labeller, one controller over the episode's states, on one or two threads.
    for jobs in (1, 2):
        labels, work = _hopper.label_states(robot, [terrain], [(0, 0, states)], jobs=jobs)
        assert labels[0].tolist() == actions
        assert work["decisions"] == 5 and work["cycles_simulated"] > 5
    # A controller played by hand on the same robot, terrain and start: each state is the one
    # simulate reaches with the frequencies chosen so far, and the choice from it is the env's.
    mpc = _hopper.ModelPredictive(robot, terrain)
    omegas = []
    for k, state in enumerate(states):
        if k:
            res = hopper.simulate(omegas, robot=robot, terrain=terrain, y0=0.035, xdot0=0.1)
            assert res.cycles[-1]["x_end"] == state[0]
        a = mpc.decide(k, state)
        assert a == actions[k]
        omegas.append(mpc.actions_hz[a])
    assert env.frequencies == omegas


def test_bad_label_requests_are_refused_by_field():
    robot, terrain = hopper.Robot(), hopper.Terrain.flat()
    with pytest.raises(ValueError, match=r"episodes\[0\]: terrain_index = 3"):
        _hopper.label_states(robot, [terrain], [(3, 0, [[0.0] * 8])])
    with pytest.raises(ValueError, match=r"episodes\[0\]: states\[1\]: not finite"):
        _hopper.label_states(robot, [terrain], [(0, 0, [[0.0, 0.3] + [0.0] * 6, [float("nan")] * 8])])
    with pytest.raises(ValueError, match="depth"):
        _hopper.ModelPredictive(robot, terrain, "depth = 9\n")
    env = gym.HopEnv(continuous=True)
    env.reset(seed=0)
    with pytest.raises(TypeError, match="discrete"):
        env.expert_action()


def test_a_filtered_controller_plans_from_nearer_the_truth_than_it_observes():
    """Noise drawn here, the sensor's spread told in ``[filter.sensor]``: the state each decision
    plans from (`planned_from`) is nearer the simulated truth than the noisy observation, while
    without a filter it is the observation itself."""
    import numpy as np

    env = gym.HopEnv(max_steps=14, terrain=hopper.Terrain.flat(), y0=0.03, xdot0=0.1)
    env.reset(seed=0)
    robot, terrain = env._episode["robot"], env._episode["terrain"]
    sigma = np.array([0.002, 0.002, 0.0175, 0.0175, 0.02, 0.02, 0.175, 0.175])
    told = "[filter.sensor]\nposition_m = 0.002\nvelocity_mps = 0.02\nangle_rad = 0.0175\nrate_radps = 0.175\n"
    plain, filtered = _hopper.ModelPredictive(robot, terrain), _hopper.ModelPredictive(robot, terrain, told)
    assert filtered.planned_from is None
    rng = np.random.default_rng(3)
    observed_err, filtered_err = [], []
    for k in range(14):
        cycle, truth = env._episodes.state(0)
        assert cycle == k
        observed = truth + rng.normal(0.0, sigma)
        a = filtered.decide(k, observed.tolist())
        plain.decide(k, observed.tolist())
        assert plain.planned_from == observed.tolist()
        if k >= 4:
            observed_err.append(np.sqrt(np.mean(((observed - truth) / sigma) ** 2)))
            filtered_err.append(np.sqrt(np.mean(((np.array(filtered.planned_from) - truth) / sigma) ** 2)))
        _, _, terminated, truncated, _ = env.step(a)
        assert not terminated, f"fell at cycle {k}"
    assert np.mean(filtered_err) < 0.7 * np.mean(observed_err), (filtered_err, observed_err)
    with pytest.raises(ValueError, match=r"mpc.filter.gate = -1"):
        _hopper.ModelPredictive(robot, terrain, "[filter]\ngate = -1.0\n")
    with pytest.raises(ValueError, match="omega_hz"):
        filtered.played_elsewhere(float("nan"))


def test_the_shield_plays_in_python_what_hopper_simulate_shield_played(hopper_bin, tmp_path):
    """``hopper simulate --omega 3.3 --shield`` over the 2 cm course, and the same proposals
    shielded by hand through ``ModelPredictive.shield`` in the env: the same frequencies, the
    same overrides (the fastest action alone trips at the first step) and the same work."""
    run = [("terrain", "random", "--kind", "paper-steps", "--height", "0.02", "--out", "t.toml"),
           ("simulate", "--omega", "3.3", "--cycles", "12", "--shield", "--terrain", "t.toml", "--y0", "0.035",
            "--xdot", "0.1", "--out", "s.json")]
    for args in run:
        proc = run_cli(hopper_bin, *args, cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
    doc = json.loads((tmp_path / "s.json").read_text())
    terrain = hopper.Terrain.from_toml(tmp_path / "t.toml")
    env = gym.HopEnv(max_steps=12, terrain=terrain, y0=0.035, xdot0=0.1)
    env.reset(seed=0)
    mpc = _hopper.ModelPredictive(env._episode["robot"], terrain)
    fastest = mpc.actions_hz.index(3.3)
    overridden = []
    for k in range(12):
        cycle, state = env._episodes.state(0)
        assert cycle == k
        a, over = mpc.shield(k, state.tolist(), fastest)
        assert over == (a != fastest)
        if over:
            overridden.append(k)
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            break
    assert env.frequencies == [c["omega_hz"] for c in doc["cycles"]]
    assert overridden and overridden == doc["shield"]["overridden"]
    work = doc["shield"]["controller"]["work"]
    assert mpc.work()["cycles_simulated"] == work["cycles_simulated"]
    assert mpc.work()["decisions"] == doc["shield"]["controller"]["decisions"] == 12
    with pytest.raises(ValueError, match="proposed = 10"):
        mpc.shield(12, state.tolist(), 10)
