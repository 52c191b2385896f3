"""The envs pickle and deep-copy: the copy is rebuilt from the config and the simulator's saved
state and steps on bit for bit as the original does, so AsyncVectorEnv with ``spawn`` works."""

from __future__ import annotations

import copy
import pickle
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from helpers import ENV_ID

CONFIG = {"road": {"friction": 0.6}}


def actions(t: int, shape: tuple[int, ...]) -> np.ndarray:
    return np.full(shape, [0.4 * np.sin(0.2 * t), 0.8 * np.cos(0.1 * t)], dtype=np.float32)


def assert_same_steps(a: Any, b: Any, shape: tuple[int, ...]) -> None:
    """80 steps of both (a single env is reset when its episode ends) give equal results."""
    for t in range(80):
        x, y = a.step(actions(t, shape)), b.step(actions(t, shape))
        for u, v in zip(x[:4], y[:4]):
            np.testing.assert_array_equal(u, v)
        np.testing.assert_array_equal(np.asarray(x[4]["outcome"]), np.asarray(y[4]["outcome"]))
        if isinstance(a, gym.Env) and (x[2] or x[3]):
            np.testing.assert_array_equal(a.reset()[0], b.reset()[0])


@pytest.mark.parametrize("clone", [lambda e: pickle.loads(pickle.dumps(e)), copy.deepcopy])
def test_single_env_copy_steps_on_identically(clone: object) -> None:
    env = gym.make(ENV_ID, config=CONFIG, render_mode="rgb_array")
    env.reset(seed=4)
    for t in range(15):
        env.step(actions(t, (2,)))
    twin = clone(env)  # type: ignore[operator]
    assert twin.unwrapped.sim is not env.unwrapped.sim  # type: ignore[attr-defined]
    assert twin.unwrapped.sim.config() == env.unwrapped.sim.config()  # type: ignore[attr-defined]
    np.testing.assert_array_equal(twin.render(), env.render())
    assert_same_steps(env, twin, (2,))
    np.testing.assert_array_equal(twin.render(), env.render())


def test_single_env_copy_of_an_ended_episode_shows_its_end() -> None:
    env = gym.make(ENV_ID, render_mode="rgb_array")
    env.reset(seed=0, options={"scenario": {"kick_impulse": 1500.0}})
    ended = False
    while not ended:
        _, _, terminated, truncated, _ = env.step(np.zeros(2, dtype=np.float32))
        ended = terminated or truncated
    twin = pickle.loads(pickle.dumps(env))
    np.testing.assert_array_equal(twin.render(), env.render())
    np.testing.assert_array_equal(twin.reset()[0], env.reset()[0])


@pytest.mark.parametrize("mode", [AutoresetMode.SAME_STEP, AutoresetMode.NEXT_STEP])
def test_vector_env_copy_steps_on_identically(mode: AutoresetMode) -> None:
    envs = gym.make_vec(ENV_ID, 3, vectorization_mode="vector_entry_point", config=CONFIG, autoreset_mode=mode)
    envs.reset(seed=2)
    for t in range(25):
        envs.step(actions(t, (3, 2)))
    twin = pickle.loads(pickle.dumps(envs))
    assert twin.metadata["autoreset_mode"] is mode
    assert_same_steps(envs, twin, (3, 2))


def test_async_vector_env_with_spawn() -> None:
    envs = gym.make_vec(ENV_ID, 2, vectorization_mode="async", vector_kwargs={"context": "spawn"})
    reference = gym.make_vec(ENV_ID, 2, vectorization_mode="sync")
    try:
        np.testing.assert_array_equal(envs.reset(seed=3)[0], reference.reset(seed=3)[0])
        for t in range(10):
            np.testing.assert_array_equal(envs.step(actions(t, (2, 2)))[0], reference.step(actions(t, (2, 2)))[0])
    finally:
        envs.close()
