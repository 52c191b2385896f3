"""Runs the demonstrator on the benchmark and records its episodes as a ``DemoDataset``.

Episode e of ``generate(episodes, seed)`` is the scenario env e of ``BatchSim(episodes,
seed)`` starts with (its stream is fixed by (seed, e) alone), driven by a driver whose
random choices come from ``numpy`` seeded with (seed, e). The episodes run in waves of
up to ``num_envs`` pinned scenarios on one batch, so the data does not depend on the
batch size or thread count.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from qcsac._version import __version__
from qcsac.demos.dataset import DemoDataset, Episode, from_episodes
from qcsac.demos.demonstrator import Demonstrator, draw_episode
from qcsac.demos.settings import DemonstratorSettings
from qcsac.sim import DEFAULT_BENCHMARK, OUTCOME_LABELS, Act, BatchSim, FirstEpisodes, benchmark_entry


def episode_rng(seed: int, episode: int) -> np.random.Generator:
    """The driver's random stream for one episode, fixed by (seed, episode) alone."""
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence([seed, episode])))


def versions() -> dict[str, str]:
    """Versions of what made the data, for a dataset's settings."""
    return {"qcsac": __version__, "numpy": np.__version__}


def generate(
    episodes: int,
    seed: int,
    settings: DemonstratorSettings | None = None,
    config: dict[str, Any] | None = None,
    *,
    num_envs: int = 256,
    threads: int | None = None,
    benchmark: str = DEFAULT_BENCHMARK,
) -> DemoDataset:
    """``episodes`` demonstrator episodes of the benchmark (version ``benchmark``, with ``config``
    overrides), seeded by ``seed``."""
    if episodes < 0:
        raise ValueError(f"episodes must be >= 0, got {episodes}")
    if seed < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    if num_envs < 1:
        raise ValueError(f"num_envs must be >= 1, got {num_envs}")
    settings = settings or DemonstratorSettings()
    sampler = BatchSim(max(episodes, 1), seed=seed, config=config, threads=1)
    scenarios, full_config = sampler.scenarios()[:episodes], sampler.config()
    recorded: list[Episode] = []
    for first in range(0, episodes, num_envs):
        wave = scenarios[first : first + num_envs]
        draws = [episode_rng(seed, first + k) for k in range(len(wave))]
        recorded += _run_wave(wave, draws, settings, config, threads, benchmark)
    provenance = {
        "source": "demonstrator",
        **benchmark_entry(benchmark),
        "seed": seed,
        "episodes": episodes,
        "demonstrator": settings.to_dict(),
        "config_overrides": config or {},
        "config": full_config,
        "versions": versions(),
    }
    return from_episodes(recorded, provenance, observation_size=sampler.observation_size)


def _run_wave(
    scenarios: list[dict[str, Any]],
    rngs: list[np.random.Generator],
    settings: DemonstratorSettings,
    config: dict[str, Any] | None,
    threads: int | None,
    benchmark: str,
) -> list[Episode]:
    """Drives one batch of pinned scenarios with the demonstrator until each has ended once."""

    def drive(sim: BatchSim, obs: NDArray[np.float32]) -> Act:
        driver = Demonstrator(settings, sim.config(), len(scenarios))
        driver.start(np.arange(len(scenarios)), obs, [draw_episode(settings, rng, driver.max_steps) for rng in rngs])
        return lambda o, _: np.clip(driver.act(o), -1.0, 1.0)

    return record_first_episodes(scenarios, drive, config, threads, benchmark=benchmark)


def record_first_episodes(
    scenarios: list[dict[str, Any]],
    driver: Callable[[BatchSim, NDArray[np.float32]], Act],
    config: dict[str, Any] | None = None,
    threads: int | None = None,
    *,
    benchmark: str,
) -> list[Episode]:
    """Plays each pinned scenario once on one batch (of version ``benchmark``) and records its episode.

    ``driver(sim, obs)``, called once on the reset batch, gives the actions of every step.
    An ended env restarts its pinned scenario at once; only its first run is kept. The
    demonstrator's waves and the oracle's demonstrations (its succeeding action sequences
    played back) are both recorded here."""
    sim = BatchSim(len(scenarios), seed=0, config=config, threads=threads, benchmark=benchmark)
    obs = sim.reset(scenarios=scenarios)
    played = FirstEpisodes(sim, obs, driver(sim, obs))
    observations, actions, rewards = [], [], []
    for step in played:
        observations.append(step.obs)
        actions.append(step.actions)
        rewards.append(step.reward)
    lengths, outcomes, final = played.steps, played.outcome, played.final_obs
    obs_steps, action_steps, reward_steps = np.stack(observations), np.stack(actions), np.stack(rewards)
    return [
        Episode(
            observations=np.concatenate([obs_steps[: lengths[k], k], final[k][None]]),
            actions=action_steps[: lengths[k], k],
            rewards=reward_steps[: lengths[k], k],
            outcome=OUTCOME_LABELS[outcomes[k]],
        )
        for k in range(len(scenarios))
    ]
