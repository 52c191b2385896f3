"""Gymnasium registration of the benchmark: ``qcsac/OversteerAvoidance-v0``.

``import qcsac`` registers it; ``gymnasium.make`` gives the single env and
``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")`` the ``BatchSim``-
backed vector env. The episode limit (30 s) is the simulator's own truncation, so no
``TimeLimit`` wrapper is added.
"""

from __future__ import annotations

import gymnasium as gym

ENV_ID = "qcsac/OversteerAvoidance-v0"


def register_envs() -> None:
    """Registers the env ids once (a second call is a no-op)."""
    if ENV_ID in gym.registry:
        return
    gym.register(
        id=ENV_ID,
        entry_point="qcsac.envs.single:OversteerAvoidanceEnv",
        vector_entry_point="qcsac.envs.vector:OversteerAvoidanceVectorEnv",
        disable_env_checker=False,
    )
