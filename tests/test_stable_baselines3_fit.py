"""Stable-Baselines3 on the benchmark: the registered env as it is, the batched ``BatchVecEnv``
(SB3's autoreset conventions) under SAC and PPO, and SB3 models loaded by ``qcsac.load_policy``."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from helpers import ENV_ID
from qcsac.sim import BatchSim, Outcome

pytestmark = pytest.mark.sb3
sb3 = pytest.importorskip("stable_baselines3")
torch = pytest.importorskip("torch")

from qcsac.envs.sb3 import BatchVecEnv  # noqa: E402


@pytest.fixture(autouse=True)
def one_thread() -> None:
    torch.set_num_threads(1)


def test_sac_runs_a_few_hundred_steps() -> None:
    env_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = gym.make(ENV_ID)
    env_checker.check_env(env.unwrapped, warn=True)
    model = sb3.SAC("MlpPolicy", env, learning_starts=100, batch_size=64, buffer_size=1000, seed=0, device="cpu")
    model.learn(total_timesteps=300)
    assert model.num_timesteps == 300
    obs, _ = env.reset(seed=0)
    action, _ = model.predict(obs, deterministic=True)
    assert env.action_space.contains(action)


def test_batch_vec_env_follows_sb3_conventions() -> None:
    venv = BatchVecEnv(3, seed=11)
    reference = BatchSim(3, seed=11)
    np.testing.assert_array_equal(venv.reset(), reference.reset(seed=11))
    zeros = np.zeros((3, 2), dtype=np.float32)
    ended = 0
    for _ in range(200):
        obs, reward, done, infos = venv.step(zeros)
        ref_obs, ref_reward, terminated, truncated, info = reference.step(zeros)
        np.testing.assert_array_equal(obs, ref_obs)
        np.testing.assert_array_equal(reward, ref_reward)
        np.testing.assert_array_equal(done, terminated | truncated)
        for i, item in enumerate(infos):
            assert item["outcome"] == Outcome(int(info["outcome"][i])).label
            if done[i]:
                ended += 1
                np.testing.assert_array_equal(item["terminal_observation"], info["final_obs"][i])
                assert item["TimeLimit.truncated"] == bool(truncated[i] and not terminated[i])
            else:
                assert "terminal_observation" not in item
    assert ended > 0


def test_seed_seeds_the_next_reset() -> None:
    venv = BatchVecEnv(2)
    venv.seed(5)
    np.testing.assert_array_equal(venv.reset(), BatchSim(2, seed=5).reset(seed=5))


@pytest.mark.parametrize("algorithm", ["SAC", "PPO"])
def test_sb3_learns_on_the_batch_and_load_policy_reads_its_zip(algorithm: str, tmp_path: Path) -> None:
    from stable_baselines3.common.vec_env import VecMonitor

    import qcsac

    venv = VecMonitor(BatchVecEnv(4, seed=0))
    if algorithm == "SAC":
        model = sb3.SAC("MlpPolicy", venv, learning_starts=64, batch_size=64, buffer_size=1000, seed=0, device="cpu")
    else:
        model = sb3.PPO("MlpPolicy", venv, n_steps=64, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=256)
    assert model.num_timesteps >= 256
    model.save(tmp_path / "model.zip")
    policy = qcsac.load_policy(tmp_path / "model.zip")
    obs = BatchSim(5, seed=3).reset(seed=3)
    actions = policy(obs)
    assert actions.shape == (5, 2) and actions.dtype == np.float32
    np.testing.assert_allclose(actions, model.predict(obs, deterministic=True)[0], atol=1e-6)
    np.testing.assert_array_equal(policy(obs), actions)  # deterministic
    with pytest.raises(ValueError, match=r"shape \(N, 98\)"):
        policy(obs[:, :10])


@pytest.mark.sb3
def test_batch_vec_env_fills_sb3s_episode_info_without_a_wrapper() -> None:
    venv = BatchVecEnv(4, seed=0)
    model = sb3.SAC("MlpPolicy", venv, learning_starts=64, batch_size=64, buffer_size=1000, seed=0, device="cpu")
    model.learn(300)
    assert len(model.ep_info_buffer) > 0
    info = model.ep_info_buffer[0]
    assert set(info) == {"r", "l", "t"} and info["l"] >= 1
    logged = model.logger.name_to_value
    assert "rollout/ep_rew_mean" in logged or len(model.ep_info_buffer) > 0


@pytest.mark.sb3
def test_evaluate_applies_vecnormalize_statistics_beside_the_zip(tmp_path: Path) -> None:
    from stable_baselines3.common.vec_env import VecNormalize

    from qcsac.policy import load_policy

    venv = VecNormalize(BatchVecEnv(2, seed=0), norm_reward=False)
    model = sb3.SAC("MlpPolicy", venv, learning_starts=64, batch_size=64, buffer_size=1000, seed=0, device="cpu")
    model.learn(200)
    model.save(tmp_path / "m.zip")
    obs = BatchVecEnv(3, seed=1).reset()
    raw = load_policy(tmp_path / "m.zip")(obs)
    venv.save(str(tmp_path / "vecnormalize.pkl"))
    normed = load_policy(tmp_path / "m.zip")(obs)
    expected, _ = model.predict(venv.normalize_obs(obs), deterministic=True)
    np.testing.assert_allclose(normed, np.clip(expected, -1, 1), atol=1e-6)
    assert not np.allclose(raw, normed)


@pytest.mark.sb3
def test_scaled_observation_is_the_benchmarks_scale() -> None:
    from qcsac.envs.sb3 import ScaledObservation
    from qcsac.envs.spaces import observation_scale

    venv = BatchVecEnv(1, seed=0)
    extractor = ScaledObservation(venv.observation_space)
    obs = torch.as_tensor(venv.reset())
    torch.testing.assert_close(extractor(obs), obs / torch.as_tensor(observation_scale(98)))


def test_the_sb3_baseline_runs_at_train_sacs_settings(tmp_path: Path) -> None:
    # python -m qcsac.bench.sb3_sac: SB3's SAC with the values qcsac.train --method sac
    # --no-fer trains with (TrainSettings'), its model scored like a run, its metrics per episode.
    from qcsac.bench import sb3_sac
    from qcsac.learn.settings import TrainSettings

    out = tmp_path / "sb3"
    assert sb3_sac.main(["--episodes", "1", "--hidden", "8", "--out", str(out)]) == 0
    model = sb3.SAC.load(out / "model.zip", device="cpu")
    ours = TrainSettings(method="sac", fer=False, hidden=8, episodes=1)
    assert (model.learning_rate, model.buffer_size, model.learning_starts, model.batch_size) == (
        ours.lr, ours.buffer_size, ours.learning_starts, ours.batch_size
    )  # fmt: skip
    assert (model.tau, model.gamma, model.target_entropy) == (ours.tau, ours.gamma, ours.target_entropy)
    assert model.ent_coef == f"auto_{ours.initial_alpha}" and model.policy.net_arch == [8, 8]
    assert (out / "metrics.csv").read_text().count("\n") == 2
    assert sb3_sac.main(["--episodes", "1", "--out", str(out)]) == 2  # never written over
