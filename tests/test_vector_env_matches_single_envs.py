"""envpool's align test: the vector env (one BatchSim of N envs) against N single envs,
step by step, bit-identical, across episode ends and same-step autoresets.

Env i of a batch draws its scenarios from a stream fixed by (seed, i); a single env is
env 0 of its own batch. So the unpinned comparison holds env 0 of the vector env
against a single env with the same seed, over several episodes; and the N-env
comparison pins every scenario element (kick, obstacles, ego lane), which takes the
random streams out, so that each vector slot is held against its own single env with
the same pin, over several episodes each.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from helpers import ENV_ID

STEPS = 400


def pins(n: int) -> list[dict[str, Any]]:
    return [
        {
            "kick_impulse": (-1.0) ** i * (700.0 + 150.0 * i),
            "obstacles": [{"distance": 35.0 + 6.0 * i, "lane": i % 3}],
            "ego_lane": 1,
        }
        for i in range(n)
    ]


def compare_step(vector: tuple[Any, ...], i: int, single: tuple[Any, ...]) -> None:
    obs, reward, terminated, truncated, info = vector
    s_obs, s_reward, s_terminated, s_truncated, s_info = single
    assert (bool(terminated[i]), bool(truncated[i])) == (s_terminated, s_truncated)
    assert reward[i] == np.float32(s_reward)
    assert info["outcome"][i] == s_info["outcome"]
    assert {k: v[i] for k, v in info["reward_terms"].items()} == s_info["reward_terms"]
    assert {k: float(v[i]) for k, v in info["vehicle"].items() if k != "wheel_speed"} == {
        k: v for k, v in s_info["vehicle"].items() if k != "wheel_speed"
    }
    ended_obs = info["final_obs"][i] if s_terminated or s_truncated else obs[i]
    np.testing.assert_array_equal(ended_obs, s_obs)


def test_vector_env_matches_single_envs_with_pinned_scenarios() -> None:
    n = 4
    scenarios = pins(n)
    actions = np.random.default_rng(3).uniform(-1, 1, (STEPS, n, 2)).astype(np.float32)
    envs = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", autoreset_mode="SameStep")
    singles = [gym.make(ENV_ID) for _ in range(n)]
    obs, _ = envs.reset(seed=0, options={"scenario": scenarios})
    for i, env in enumerate(singles):
        s_obs, _ = env.reset(seed=100 + i, options={"scenario": scenarios[i]})
        np.testing.assert_array_equal(obs[i], s_obs)
    endings = 0
    for a in actions:
        vector = envs.step(a)
        for i, env in enumerate(singles):
            single = env.step(a[i])
            compare_step(vector, i, single)
            if single[2] or single[3]:
                endings += 1
                s_obs, _ = env.reset(options={"scenario": scenarios[i]})
                np.testing.assert_array_equal(vector[0][i], s_obs)
    assert endings >= n, "every env should have ended at least one episode"


def test_vector_env_zero_matches_single_env_unpinned() -> None:
    actions = np.random.default_rng(4).uniform(-1, 1, (STEPS, 3, 2)).astype(np.float32)
    envs = gym.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", autoreset_mode="SameStep")
    single = gym.make(ENV_ID)
    obs, _ = envs.reset(seed=21)
    s_obs, _ = single.reset(seed=21)
    np.testing.assert_array_equal(obs[0], s_obs)
    endings = 0
    for a in actions:
        vector = envs.step(a)
        step = single.step(a[0])
        compare_step(vector, 0, step)
        if step[2] or step[3]:
            endings += 1
            s_obs, s_info = single.reset()
            np.testing.assert_array_equal(vector[0][0], s_obs)
            assert s_info["vehicle"]["time"] == 0.0, "reset reports the fresh episode, not the ended one"
            assert envs.unwrapped.sim.scenarios()[0] == s_info["scenario"]  # type: ignore[attr-defined]
    assert endings >= 2, "the comparison should cross at least two autoresets"
