"""Seeded resets and steps repeat exactly, for the single env and the vector env."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from helpers import ENV_ID


def rollout(env: gym.Env[Any, Any], seed: int, actions: np.ndarray) -> list[tuple[Any, ...]]:
    obs, info = env.reset(seed=seed)
    trace: list[tuple[Any, ...]] = [(obs.copy(), info["scenario"])]
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        trace.append((obs.copy(), reward, terminated, truncated, info["outcome"], info["reward_terms"]))
        if terminated or truncated:
            obs, info = env.reset()
            trace.append((obs.copy(), info["scenario"]))
    return trace


def assert_same(a: list[tuple[Any, ...]], b: list[tuple[Any, ...]]) -> None:
    assert len(a) == len(b)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x[0], y[0])
        assert x[1:] == y[1:]


def test_single_env_seeded_reset_and_step_repeat() -> None:
    actions = np.random.default_rng(0).uniform(-1, 1, (300, 2)).astype(np.float32)
    env = gym.make(ENV_ID)
    first = rollout(env, 42, actions)
    second = rollout(gym.make(ENV_ID), 42, actions)
    again = rollout(env, 42, actions)
    assert_same(first, second)
    assert_same(first, again)
    other = rollout(env, 43, actions)
    assert not np.array_equal(first[0][0], other[0][0]) or first[0][1] != other[0][1]


def test_vector_env_seeded_reset_and_step_repeat() -> None:
    actions = np.random.default_rng(1).uniform(-1, 1, (150, 3, 2)).astype(np.float32)
    runs = []
    for _ in range(2):
        envs = gym.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point")
        obs, _ = envs.reset(seed=9)
        trace = [obs]
        for a in actions:
            obs, reward, terminated, truncated, _ = envs.step(a)
            trace += [obs, reward, terminated, truncated]
        runs.append(trace)
    for x, y in zip(*runs):
        np.testing.assert_array_equal(x, y)
