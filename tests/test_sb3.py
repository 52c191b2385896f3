"""Stable-Baselines3's SAC trains on the registered env as it is (no wrappers)."""

from __future__ import annotations

import gymnasium as gym
import pytest

from conftest import ENV_ID

pytestmark = pytest.mark.sb3


def test_sac_runs_a_few_hundred_steps() -> None:
    sb3 = pytest.importorskip("stable_baselines3")
    env_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = gym.make(ENV_ID)
    env_checker.check_env(env.unwrapped, warn=True)
    model = sb3.SAC("MlpPolicy", env, learning_starts=100, batch_size=64, buffer_size=1000, seed=0, device="cpu")
    model.learn(total_timesteps=300)
    assert model.num_timesteps == 300
    obs, _ = env.reset(seed=0)
    action, _ = model.predict(obs, deterministic=True)
    assert env.action_space.contains(action)
