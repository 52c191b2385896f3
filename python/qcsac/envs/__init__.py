"""Gymnasium registration of the benchmark: ``qcsac/OversteerAvoidance-v2``.

``import qcsac`` registers it; ``gymnasium.make`` gives the single env and
``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")`` the ``BatchSim``-
backed vector env. The episode limit (30 s: 600 steps) is the simulator's own
truncation, which reports the outcome ``timeout``; the spec's ``max_episode_steps`` says
the same number, as gymnasium's and SB3's tools expect. ``gymnasium.make`` therefore
wraps the env in a ``TimeLimit`` of 600, which truncates at the very step the simulator
does (so ``info["outcome"]`` is unchanged); the vector env takes ``max_episode_steps``
and refuses any other number. A ``config`` that changes ``termination.timeout`` or
``timing.control_dt`` changes the limit: pass ``max_episode_steps=episode_steps(config)``
(``qcsac.sim.episode_steps``) with it, or gymnasium's ``TimeLimit`` keeps 600.

The id's version is the benchmark's (``qcsac.sim.BENCHMARK_VERSION``), as gymnasium's
convention asks: a new version whenever results stop being comparable. ``-v0`` (which
served benchmark v1) is gone, so gymnasium names the current id when asked for it.
"""

from __future__ import annotations

import gymnasium as gym

from qcsac.sim import BENCHMARK_VERSION, episode_steps

ENV_ID = f"qcsac/OversteerAvoidance-{BENCHMARK_VERSION}"


def register_envs() -> None:
    """Registers the env ids once (a second call is a no-op)."""
    if ENV_ID in gym.registry:
        return
    gym.register(
        id=ENV_ID,
        entry_point="qcsac.envs.single:OversteerAvoidanceEnv",
        vector_entry_point="qcsac.envs.vector:OversteerAvoidanceVectorEnv",
        max_episode_steps=episode_steps(),
        disable_env_checker=False,
    )
