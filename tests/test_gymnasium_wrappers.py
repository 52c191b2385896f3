"""The vector env fits gymnasium's tools: NEXT_STEP autoreset by default, as gymnasium's (the
same episodes as SAME_STEP, one reset step apart), gymnasium's vector wrappers on the default
env, and honest bounds."""

from __future__ import annotations

import math
import warnings
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode
from gymnasium.wrappers import vector as vector_wrappers

from helpers import ENV_ID

N = 3


def make(mode: Any, **kwargs: Any) -> Any:
    return gym.make_vec(ENV_ID, num_envs=N, vectorization_mode="vector_entry_point", autoreset_mode=mode, **kwargs)


def policy(t: int) -> np.ndarray:
    """Deterministic actions that vary with time only, so both modes can replay them per env."""
    return np.tile(np.array([0.3 * math.sin(0.1 * t), 0.6 * math.cos(0.07 * t)], dtype=np.float32), (N, 1))


def episodes(mode: AutoresetMode, count: int) -> list[list[tuple[np.ndarray, float, str]]]:
    """Per env, its first ``count`` episodes as (observations, return, outcome); env-local time drives actions."""
    envs = make(mode)
    obs, _ = envs.reset(seed=7)
    local_t = np.zeros(N, dtype=np.int64)
    current = [[obs[i].copy()] for i in range(N)]
    returns = np.zeros(N)
    done: list[list[tuple[np.ndarray, float, str]]] = [[] for _ in range(N)]
    waiting = np.zeros(N, dtype=bool)
    while min(len(d) for d in done) < count:
        actions = np.stack([policy(int(local_t[i]))[i] for i in range(N)])
        obs, reward, terminated, truncated, info = envs.step(actions)
        for i in range(N):
            if waiting[i]:  # NEXT_STEP's reset step
                assert reward[i] == 0.0 and not terminated[i] and not truncated[i]
                assert info["outcome"][i] == "running"
                current[i], returns[i], local_t[i], waiting[i] = [obs[i].copy()], 0.0, 0, False
                continue
            local_t[i] += 1
            returns[i] += reward[i]
            if terminated[i] or truncated[i]:
                final = obs[i] if mode is AutoresetMode.NEXT_STEP else info["final_obs"][i]
                done[i].append((np.stack([*current[i], final]), float(returns[i]), str(info["outcome"][i])))
                if mode is AutoresetMode.NEXT_STEP:
                    waiting[i] = True
                else:
                    current[i], returns[i], local_t[i] = [obs[i].copy()], 0.0, 0
            else:
                current[i].append(obs[i].copy())
    return [d[:count] for d in done]


def test_next_step_plays_the_same_episodes_as_same_step() -> None:
    same, nxt = episodes(AutoresetMode.SAME_STEP, 2), episodes(AutoresetMode.NEXT_STEP, 2)
    for a, b in zip(same, nxt):
        for (obs_a, ret_a, out_a), (obs_b, ret_b, out_b) in zip(a, b):
            np.testing.assert_array_equal(obs_a, obs_b)
            assert ret_a == pytest.approx(ret_b, abs=1e-4) and out_a == out_b


def test_metadata_and_bad_mode() -> None:
    assert make(AutoresetMode.NEXT_STEP).metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    assert make(AutoresetMode.SAME_STEP).metadata["autoreset_mode"] is AutoresetMode.SAME_STEP
    assert gym.make_vec(ENV_ID, 2, vectorization_mode="vector_entry_point").metadata["autoreset_mode"] == (
        AutoresetMode.NEXT_STEP
    )
    with pytest.raises(ValueError, match="autoreset_mode"):
        make("Disabled")


def test_gymnasium_vector_wrappers_run_on_the_default_env() -> None:
    default = gym.make_vec(ENV_ID, num_envs=N, vectorization_mode="vector_entry_point")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        envs = vector_wrappers.DictInfoToList(
            vector_wrappers.RecordEpisodeStatistics(
                vector_wrappers.FlattenObservation(vector_wrappers.NormalizeObservation(default))
            )
        )
        obs, infos = envs.reset(seed=0)
        assert obs.shape == (N, 98) and isinstance(infos, list) and "scenario" in infos[0]
        lengths: dict[int, int] = {}
        t = np.zeros(N, dtype=np.int64)
        for _ in range(120):
            obs, _, terminated, truncated, infos = envs.step(np.zeros((N, 2), dtype=np.float32))
            t += 1
            for i in np.flatnonzero(terminated | truncated):
                lengths.setdefault(int(i), int(t[i]))
                assert infos[i]["episode"]["l"] == t[i]
                assert infos[i]["outcome"] != "running"
                t[i] = -1  # the reset step comes next and starts the count again
    assert lengths, "some episode ended within 120 steps"
    # NormalizeObservation has seen the episodes: the output is standardised, the input was not.
    assert np.abs(obs[:, 1]).max() < 10.0


def test_dict_info_to_list_on_same_step() -> None:
    envs = vector_wrappers.DictInfoToList(make(AutoresetMode.SAME_STEP))
    _, infos = envs.reset(seed=0)
    assert infos[1]["scenario"]["ego_lane"] in (0, 1, 2)
    _, _, _, _, infos = envs.step(np.zeros((N, 2), dtype=np.float32))
    assert set(infos[0]) == {"outcome", "reward_terms", "vehicle"}
    assert set(infos[0]["reward_terms"]) == {"safe", "prog", "aux", "term"}


def test_observation_bounds_are_honest() -> None:
    env = gym.make(ENV_ID)
    space = env.observation_space
    assert isinstance(space, gym.spaces.Box)
    assert not space.is_bounded()
    assert np.isinf(space.high[[1, 2, 3, 4, 6]]).all() and np.isinf(space.low[[1, 2, 3, 4, 6]]).all()
    np.testing.assert_allclose(space.high[[0, 5]], math.pi, rtol=1e-6)
    assert space.high[7] == pytest.approx(math.radians(450.0), rel=1e-6)
    assert (space.low[8:] == 0).all() and (space.high[8:] == 100.0).all()
    with pytest.raises(ValueError, match="unbounded"):
        gym.wrappers.RescaleObservation(
            env, np.float32(-1.0), np.float32(1.0)
        )  # refuses, rather than squashing β … to a constant


FAR = {"kick_impulse": 0.0, "obstacles": [{"distance": 2000.0, "lane": 0}], "ego_lane": 1}
"""No kick and the only obstacle out of reach: the car runs straight until the episode times out."""


def test_the_episode_limit_is_the_specs_and_the_time_limit_agrees_with_the_simulator() -> None:
    from qcsac.sim import episode_steps

    assert gym.spec(ENV_ID).max_episode_steps == episode_steps() == 600
    env = gym.make(ENV_ID)
    assert isinstance(env, gym.wrappers.TimeLimit) and env.spec is not None and env.spec.max_episode_steps == 600
    for _ in range(2):  # the wrapper's count restarts with each episode, as the simulator's does
        env.reset(seed=0, options={"scenario": FAR})
        steps, terminated, truncated = 0, False, False
        while not (terminated or truncated) and steps < 601:
            _, _, terminated, truncated, info = env.step(np.zeros(2, dtype=np.float32))
            steps += 1
        assert (steps, terminated, truncated, info["outcome"]) == (600, False, True, "timeout")
    # A config with another limit: the number to give gymnasium, and both truncate together.
    short = {"termination": {"timeout": 1.0}}
    env = gym.make(ENV_ID, config=short, max_episode_steps=episode_steps(short))
    env.reset(seed=0, options={"scenario": FAR})
    ends = [env.step(np.zeros(2, dtype=np.float32))[2:] for _ in range(20)]
    assert [t for t, _, _ in ends] == [False] * 20 and [u for _, u, _ in ends] == [False] * 19 + [True]
    assert ends[-1][2]["outcome"] == "timeout"


def test_the_vector_env_takes_the_specs_limit_and_refuses_another() -> None:
    envs = make(AutoresetMode.SAME_STEP)
    assert envs.spec is not None and envs.spec.max_episode_steps == 600 and envs.unwrapped.max_episode_steps == 600
    envs.reset(seed=0, options={"scenario": FAR})
    steps, terminated, truncated = 0, np.zeros(N, bool), np.zeros(N, bool)
    while not (truncated.any() or terminated.any()) and steps < 601:
        _, _, terminated, truncated, info = envs.step(np.zeros((N, 2), dtype=np.float32))
        steps += 1
    assert steps == 600 and truncated.all() and not terminated.any() and list(info["outcome"]) == ["timeout"] * N
    with pytest.raises(ValueError, match="max_episode_steps 100: this env's episodes end at step 600"):
        make(AutoresetMode.NEXT_STEP, max_episode_steps=100)


def test_making_the_papers_version_says_nothing_of_upgrading() -> None:
    """gymnasium warns that an id with a higher version is "out of date"; v2 is the paper's
    rule, chosen on purpose, so the package hides that one warning (and nothing else)."""
    from qcsac.envs import ENV_IDS, quiet_version_warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")  # as `python -W always` or a test runner would
        quiet_version_warnings()  # what importing qcsac does, after the interpreter's filters
        for id_ in ENV_IDS:
            gym.make(id_).close()
        warnings.warn("another warning still shows", UserWarning, stacklevel=1)
    messages = [str(w.message) for w in caught]
    assert not any("out of date" in m for m in messages), messages
    assert "another warning still shows" in messages
