"""hopper.Learner, hopper.Rng and hopper.run_episode: a learning loop in Python reproduces the
campaign's Rust run exactly; the pieces check their arguments."""

from __future__ import annotations

import hopper
import numpy as np
import pytest

CFG = {"max_steps": 10, "epsilon": 0.7}


def test_python_loop_reproduces_the_rust_run() -> None:
    seed, episodes = 11, 5
    campaign = hopper.optimize(seeds=2, episodes=episodes, config=CFG, seed=seed, jobs=1)
    run = campaign.runs[1]
    learner, rng = hopper.Learner(**CFG), hopper.Rng(seed, 1)
    distances, steps = [], []
    for e in range(episodes):
        actions = learner.propose(rng)
        assert actions.dtype == np.int64 and actions.shape == (10,)
        n, failed, distance = hopper.run_episode(learner.omegas(actions))
        executed = min(n + int(failed), len(actions))
        np.testing.assert_array_equal(actions[:executed], run.actions[e])
        learner.update(actions, n, failed, distance)
        distances.append(distance)
        steps.append(n)
    assert distances == run.distance.tolist()
    assert steps == run.steps.tolist()
    np.testing.assert_array_equal(learner.q, run.q)


def test_rng_streams_and_one_off_seeds() -> None:
    learner = hopper.Learner(max_steps=12)
    rng = hopper.Rng(3, 2)
    assert (rng.seed, rng.run) == (3, 2)
    twin = rng.copy()
    first = learner.propose(rng)
    np.testing.assert_array_equal(first, learner.propose(twin))
    # An int seed draws from the start of the stream, every time.
    np.testing.assert_array_equal(learner.propose(3, run=2), first)
    np.testing.assert_array_equal(learner.propose(3, run=2), first)
    # The Rng moved on.
    assert not np.array_equal(learner.propose(rng), first)
    assert not np.array_equal(learner.propose(3, run=1), first)
    with pytest.raises(TypeError, match="run"):
        learner.propose(rng, run=1)
    with pytest.raises(TypeError, match="rng"):
        learner.propose("seed")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="seed = -1"):
        hopper.Rng(-1)
    with pytest.raises(ValueError, match="run = -2"):
        hopper.Rng(0, -2)


def test_learner_state_and_errors() -> None:
    learner = hopper.Learner(
        actions_hz=[2.0, 2.5, 3.0], max_steps=4, q_init=1.0, rule="epsilon_greedy", epsilon=0.3, alpha=0.5, gamma=0.9
    )
    assert learner.n_actions == 3 and learner.max_steps == 4 and learner.actions_hz == [2.0, 2.5, 3.0]
    assert learner.config["rule"] == "epsilon_greedy"
    q = learner.q
    assert q.shape == (4, 3) and not q.flags.writeable and np.all(q == 1.0)
    with pytest.raises(ValueError):
        q[0, 0] = 5.0
    np.testing.assert_allclose(learner.probabilities(3), [0.8, 0.1, 0.1])
    with pytest.raises(IndexError, match="step = 4"):
        learner.probabilities(4)
    with pytest.raises(IndexError, match="step = -1"):
        learner.probabilities(-1)
    np.testing.assert_array_equal(learner.omegas([2, 0]), [3.0, 2.0])
    with pytest.raises(IndexError, match=r"actions\[1\] = 3"):
        learner.omegas([0, 3])
    # Two completed steps and a failure at the third: eq. 7 gives it fail_reward.
    before = learner.copy()
    learner.update([1, 2, 0, 0], 2, True, 0.5)
    # Eq. 8 with α = 0.5, γ = 0.9 and the next row's mean Q^t = 1.
    assert learner.q[2, 0] == pytest.approx(0.5 * 1.0 + 0.5 * (-5.0 + 0.9 * 1.0))
    assert learner.q[0, 1] == pytest.approx(0.5 * 1.0 + 0.5 * (0.5 + 0.9 * 1.0))
    np.testing.assert_array_equal(before.q, np.ones((4, 3)))
    with pytest.raises(ValueError, match="max_cycles = 4"):
        learner.update([0, 0, 0, 0], 4, True, 1.0)
    with pytest.raises(ValueError, match="distance_m = NaN"):
        learner.update([0], 1, False, float("nan"))
    with pytest.raises(ValueError, match="steps_completed = -1"):
        learner.update([0], -1, False, 1.0)
    # Resuming from a saved Q.
    again = hopper.Learner(**learner.config, q=learner.q)
    np.testing.assert_array_equal(again.q, learner.q)
    with pytest.raises(ValueError, match="row 0"):
        hopper.Learner(max_steps=1, q=[[0.0, 1.0]])


def test_learner_config_errors_name_the_field() -> None:
    with pytest.raises(ValueError, match="alpha = 1.5"):
        hopper.Learner(alpha=1.5)
    with pytest.raises(ValueError, match=r"actions_hz\[1\] = -2"):
        hopper.Learner(actions_hz=[1.5, -2.0])
    with pytest.raises(ValueError, match="max_cycles = -3"):
        hopper.Learner(max_cycles=-3)
    with pytest.raises(TypeError, match="max_cycles"):
        hopper.Learner(max_cycles=2.5)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="rule"):
        hopper.Learner(rule=1)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="max_cycles = True"):
        hopper.Learner(max_cycles=True)  # type: ignore[arg-type]
    # max_steps, the old name of max_cycles, is still read (the dict form too), not with it.
    assert hopper.Learner(max_steps=7).max_cycles == 7 == hopper.Learner(max_steps=7).max_steps
    assert hopper.optimize(runs=1, episodes=1, config={"max_steps": 3}).config["learner"]["max_cycles"] == 3
    with pytest.raises(TypeError, match="old name of max_cycles"):
        hopper.Learner(max_steps=7, max_cycles=7)
    with pytest.raises(ValueError, match="softmax"):
        hopper.Learner(rule="boltzmann")
    # numpy scalars and arrays are numbers like any other.
    learner = hopper.Learner(max_cycles=np.int64(3), alpha=np.float32(0.25), actions_hz=np.array([2.0, 3.0]))
    assert learner.config["max_cycles"] == 3 and learner.config["alpha"] == 0.25 and learner.n_actions == 2


def test_run_episode_reports_failures_and_checks_arguments() -> None:
    steps = hopper.Terrain.edges([(0.05, 0.2)])
    n, failed, distance = hopper.run_episode([2.5] * 10, terrain=steps)
    assert failed and n < 10 and np.isfinite(distance)
    r = hopper.run_episode([2.5] * 3, robot=hopper.Robot.preset("paper").replace(mb=0.6), y0=0.04)
    assert r.steps_completed == 3 and not r.failed and r.distance > 0
    with pytest.raises(TypeError):
        hopper.run_episode("2.5")
    with pytest.raises(ValueError, match="y0"):
        hopper.run_episode([2.5], y0=-1.0)
