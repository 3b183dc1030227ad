"""The model-predictive controller as an expert: `HopEnv.expert_action` and the batch labeller
`_hopper.label_states` give the controller's choices, whichever way and thread count it runs."""

import hopper
import pytest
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
