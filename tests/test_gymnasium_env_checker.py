"""gymnasium's own checker passes on the registered env, with every warning an error but one:
the checker's note that five observation entries are unbounded, which they are."""

from __future__ import annotations

import warnings

import gymnasium as gym
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode

from helpers import ENV_ID


@pytest.mark.parametrize("render_mode", [None, "rgb_array"])
def test_check_env_without_warnings(render_mode: str | None) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message=r".*observation space (minimum|maximum) value is -?infinity")
        env = gym.make(ENV_ID, render_mode=render_mode)
        check_env(env.unwrapped)
        env.close()


def test_spaces() -> None:
    env = gym.make(ENV_ID)
    assert isinstance(env.action_space, gym.spaces.Box)
    assert env.observation_space.shape == (98,)
    assert env.observation_space.dtype == "float32"
    assert env.action_space.shape == (2,)
    assert env.action_space.dtype == "float32"
    assert (env.action_space.low == -1).all() and (env.action_space.high == 1).all()


def test_make_vec_is_one_batch_with_gymnasiums_next_step_autoreset() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        envs = gym.make_vec(ENV_ID, num_envs=4, vectorization_mode="vector_entry_point")
    assert envs.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert envs.unwrapped.sim.num_envs == 4  # type: ignore[attr-defined]
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (4, 98)
    assert envs.observation_space.shape == (4, 98)
    assert envs.action_space.shape == (4, 2)
    envs.close()
