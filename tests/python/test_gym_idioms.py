"""hopper.gym the way Gymnasium 1.x users write it: ``register_envs``, the registered spec,
``make`` against a directly built env (``check_environments_match``), ``RecordVideo``."""

from __future__ import annotations

from pathlib import Path

import pytest

gymnasium = pytest.importorskip("gymnasium")

import hopper
import hopper.gym
from gymnasium.utils.env_match import check_environments_match


def test_register_envs_registers_hop_v0_at_spec_version_0() -> None:
    gymnasium.register_envs(hopper.gym)
    spec = gymnasium.spec("hopper/Hop-v0")
    assert (spec.namespace, spec.name, spec.version) == ("hopper", "Hop", 0)
    assert spec.entry_point == "hopper.gym:HopEnv" and spec.vector_entry_point == "hopper.gym:HopVectorEnv"
    env = gymnasium.make("hopper/Hop-v0")
    assert isinstance(env.unwrapped, hopper.gym.HopEnv) and env.spec.id == "hopper/Hop-v0"
    # No other version exists yet: -v1 would be a change of what an episode means (the module doc).
    assert [s for s in gymnasium.registry if s.startswith("hopper/")] == ["hopper/Hop-v0"]


@pytest.mark.parametrize("kwargs", [{}, {"continuous": True}, {"terrain": "random"}])
def test_make_matches_a_directly_built_env(kwargs: dict) -> None:
    made = gymnasium.make("hopper/Hop-v0", **kwargs)
    direct = hopper.gym.HopEnv(**kwargs)
    # Same seed, same sampled actions: observations, rewards, ends and infos equal step for step.
    check_environments_match(made, direct, num_steps=60, seed=3, skip_render=True)


def test_make_with_other_settings_does_not_match() -> None:
    """The check above can fail: two envs differing in one default are told apart."""
    with pytest.raises(AssertionError):
        check_environments_match(
            gymnasium.make("hopper/Hop-v0"), hopper.gym.HopEnv(y0=0.04), num_steps=5, seed=3, skip_render=True
        )


def test_record_video_writes_an_episode(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    pytest.importorskip("moviepy")
    from gymnasium.wrappers import RecordVideo

    env = gymnasium.make("hopper/Hop-v0", render_mode="rgb_array", max_steps=4)
    env = RecordVideo(env, video_folder=str(tmp_path / "videos"), episode_trigger=lambda _: True, disable_logger=True)
    env.reset(seed=0)
    frames = 1
    for _ in range(10):
        frames += 1
        _, _, terminated, truncated, _ = env.step(6)
        if terminated or truncated:
            break
    env.close()
    (video,) = (tmp_path / "videos").glob("*.mp4")
    assert video.stat().st_size > 1000
    import imageio.v3 as iio

    read = list(iio.imiter(video))
    assert len(read) == frames, "one frame per reset and per step"
    direct = hopper.gym.HopEnv(render_mode="rgb_array")
    direct.reset(seed=0)
    assert read[0].shape == direct.render().shape
