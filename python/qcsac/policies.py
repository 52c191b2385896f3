"""Reference policies with the batched signature of ``qcsac.load_policy``:
observations (N, obs_size) float32 -> actions (N, 2) float32.

The zero-input driver is the calibration's "no driver input" (SPEC §3); the uniform
random driver is what an untrained agent explores with. Both are baselines every
learner should beat.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from qcsac.sim import ACTION_SIZE

Policy = Callable[[NDArray[np.float32]], NDArray[np.float32]]


def zero_policy(observations: NDArray[np.float32]) -> NDArray[np.float32]:
    """Pedal 0 and steering-wheel rate 0: the car left to itself."""
    return np.zeros((observations.shape[0], ACTION_SIZE), dtype=np.float32)


def random_policy(seed: int) -> Policy:
    """Uniform actions in [-1, 1], from a stream fixed by ``seed``."""
    rng = np.random.default_rng(seed)

    def act(observations: NDArray[np.float32]) -> NDArray[np.float32]:
        return rng.uniform(-1.0, 1.0, size=(observations.shape[0], ACTION_SIZE)).astype(np.float32)

    return act


def named_policy(name: str, seed: int) -> Policy:
    """The reference policy called ``name`` ("zero" or "random")."""
    if name == "zero":
        return zero_policy
    if name == "random":
        return random_policy(seed)
    raise ValueError(f"policy must be 'zero' or 'random', got {name!r}")


POLICY_NAMES = ("zero", "random")
