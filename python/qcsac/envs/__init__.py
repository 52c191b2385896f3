"""Gymnasium registration of the benchmark: ``qcsac/OversteerAvoidance-v2`` and ``-v3``.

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

The id's version is the benchmark's (``qcsac.sim.BENCHMARKS``), as gymnasium's
convention asks: a new version whenever results stop being comparable. ``-v2`` is the
paper's rule (Table I, Fig. 7); ``-v3`` adds the grip window and is the one for new work
(:data:`ENV_ID`). Each id fixes its version: its entry points make the env of that
version, and a ``benchmark=`` that names another is refused (the id would then misname
the env). ``-v0`` (which served benchmark v1) is gone, so
gymnasium names the current ids when asked for it.
"""

from __future__ import annotations

import re
import warnings
from collections.abc import Callable
from typing import Any, TypeVar

import gymnasium as gym

from qcsac.sim import BENCHMARKS, DEFAULT_BENCHMARK, episode_steps

E = TypeVar("E")


def env_id(benchmark: str) -> str:
    """The gymnasium id of benchmark version ``benchmark``."""
    return f"qcsac/OversteerAvoidance-{benchmark}"


ENV_ID = env_id(DEFAULT_BENCHMARK)
"""The id for new work: the default version's."""
ENV_IDS: tuple[str, ...] = tuple(env_id(b) for b in BENCHMARKS)
"""Every registered id, oldest version first."""


def of_version(env: Callable[..., E], benchmark: str) -> Callable[..., E]:
    """An entry point that makes ``env`` of version ``benchmark`` alone."""

    def make(**kwargs: Any) -> E:
        asked = kwargs.pop("benchmark", benchmark)
        if asked != benchmark:
            raise ValueError(f"{env_id(benchmark)} is benchmark {benchmark}; for {asked}, make {env_id(asked)}")
        return env(benchmark=benchmark, **kwargs)

    return make


def quiet_version_warnings() -> None:
    """Hides gymnasium's "is out of date, consider upgrading" for the older ids: each version
    is a benchmark of its own (v2 is the paper's rule), chosen on purpose."""
    for id_ in ENV_IDS[:-1]:
        warnings.filterwarnings("ignore", message=rf".*The environment {re.escape(id_)} is out of date")


def register_envs() -> None:
    """Registers the env ids once (a second call is a no-op)."""
    quiet_version_warnings()
    for benchmark, id_ in zip(BENCHMARKS, ENV_IDS):
        if id_ in gym.registry:
            continue
        gym.register(
            id=id_,
            entry_point=f"qcsac.envs.single:make_{benchmark}",
            vector_entry_point=f"qcsac.envs.vector:make_{benchmark}",
            max_episode_steps=episode_steps(),
            disable_env_checker=False,
            kwargs={"benchmark": benchmark},
        )
