"""Reference policies with the batched signature of ``qcsac.load_policy``:
observations (N, obs_size) float32 -> actions (N, 2) float32.

The zero-input driver is the calibration's "no driver input"; the uniform random driver
is what an untrained agent explores with. Both are baselines every learner should beat.
The demonstrator (``qcsac.demos``) is the human-like driver of the built-in
demonstrations; it keeps per-episode state, so it is an ``EpisodicPolicy``: whoever runs
it calls ``start`` when episodes begin.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from qcsac.sim import ACTION_SIZE, BatchSim, Policy

POLICY_NAMES = ("zero", "random")
"""The reference drivers (``qcsac.rollout`` tabulates these)."""
DEMONSTRATOR = "demonstrator"
"""Name of the built-in demonstrator for ``named_policy``."""


@runtime_checkable
class EpisodicPolicy(Protocol):
    """A policy with state per episode: ``start(episodes, obs)`` when rows begin their episodes."""

    def start(self, episodes: NDArray[np.int64], obs: NDArray[np.float32]) -> None:
        """Rows 0 … len(episodes) − 1 begin episodes ``episodes`` with first observations ``obs``."""

    def __call__(self, observations: NDArray[np.float32]) -> NDArray[np.float32]:
        """The actions of every row."""


def zero_policy(observations: NDArray[np.float32]) -> NDArray[np.float32]:
    """Pedal 0 and steering-wheel rate 0: the car left to itself."""
    return np.zeros((observations.shape[0], ACTION_SIZE), dtype=np.float32)


def random_policy(seed: int) -> Policy:
    """Uniform actions in [-1, 1], from a stream fixed by ``seed``."""
    rng = np.random.default_rng(seed)

    def act(observations: NDArray[np.float32]) -> NDArray[np.float32]:
        return rng.uniform(-1.0, 1.0, size=(observations.shape[0], ACTION_SIZE)).astype(np.float32)

    return act


class DemonstratorPolicy:
    """The built-in demonstrator: episode k of seed s drives as episode k of ``qcsac.demos.generate(…, s)``."""

    def __init__(self, seed: int, config: dict[str, Any] | None = None) -> None:
        from qcsac.demos.settings import DemonstratorSettings

        self.seed = seed
        self.settings = DemonstratorSettings()
        self.config = BatchSim(1, seed=0, config=config, threads=1).config()
        self._driver: Any = None

    def start(self, episodes: NDArray[np.int64], obs: NDArray[np.float32]) -> None:
        """Begins episodes ``episodes`` in rows 0 … len(episodes) − 1, each with its own random stream."""
        from qcsac.demos.demonstrator import Demonstrator, draw_episode
        from qcsac.demos.generate import episode_rng

        self._driver = Demonstrator(self.settings, self.config, len(episodes))
        draws = [draw_episode(self.settings, episode_rng(self.seed, int(k)), self._driver.max_steps) for k in episodes]
        self._driver.start(np.arange(len(episodes)), obs, draws)

    def __call__(self, observations: NDArray[np.float32]) -> NDArray[np.float32]:
        if self._driver is None:
            raise RuntimeError("the demonstrator drives episodes: call start(episodes, obs) first")
        actions: NDArray[np.float32] = np.clip(self._driver.act(observations), -1.0, 1.0).astype(np.float32)
        return actions


def named_policy(name: str, seed: int, config: dict[str, Any] | None = None) -> Policy:
    """The policy called ``name``: "zero", "random" (seeded) or "demonstrator"."""
    if name == "zero":
        return zero_policy
    if name == "random":
        return random_policy(seed)
    if name == DEMONSTRATOR:
        return DemonstratorPolicy(seed, config)
    raise ValueError(f"policy must be one of {[*POLICY_NAMES, DEMONSTRATOR]}, got {name!r}")
