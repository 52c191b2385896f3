"""The vector env of ``qcsac/OversteerAvoidance-v0``: N episodes on one ``BatchSim``.

Made by ``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``. Autoreset
is same-step (``metadata["autoreset_mode"]``): an env whose episode ended returns the
first observation of its next episode, with the last one in ``info["final_obs"]``
(gymnasium's layout: an object array, filled where ``info["_final_obs"]`` is True).
``outcome``, ``reward_terms`` and ``vehicle`` describe the step each env just took, so
an ended env reports how and where it ended.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from qcsac.drawing import RENDER_FPS, draw_scene
from qcsac.envs.options import scenario_option
from qcsac.envs.spaces import action_space, observation_space
from qcsac.sim import REWARD_TERMS, BatchSim, Outcome

Observations = NDArray[np.float32]
Actions = NDArray[np.float32]

_OUTCOME_LABELS = np.array([o.label for o in sorted(Outcome)], dtype=object)


class OversteerAvoidanceVectorEnv(VectorEnv[Observations, Actions, NDArray[Any]]):
    """``num_envs`` benchmark episodes stepped in parallel in Rust.

    ``reset(seed=s)`` starts env i's stream from (s, i). ``options={"scenario": pin}``
    pins every env's scenario, or ``{"scenario": [pin_or_None, ...]}`` one per env; pins
    hold through autoresets until the next ``reset``. Actions of shape (num_envs, 2),
    any real dtype, are cast to float32.
    """

    metadata: dict[str, Any] = {  # noqa: RUF012
        "autoreset_mode": AutoresetMode.SAME_STEP,
        "render_modes": ["rgb_array"],
        "render_fps": RENDER_FPS,
    }

    def __init__(
        self,
        num_envs: int,
        config: dict[str, Any] | None = None,
        render_mode: str | None = None,
        threads: int | None = None,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.render_mode = render_mode
        self._sim = BatchSim(num_envs, config=config, threads=threads)
        self.num_envs = num_envs
        self.single_observation_space = observation_space(self._sim)
        self.single_action_space = action_space()
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)

    @property
    def sim(self) -> BatchSim:
        """The simulator underneath, for inspection and snapshots."""
        return self._sim

    def reset(
        self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Observations, dict[str, Any]]:
        """Resets every env; env i's stream restarts from (seed, i) when a seed is given."""
        if isinstance(seed, list):
            raise ValueError("a list of seeds is not supported: env i always draws from (seed, i); pass one int")
        super().reset(seed=seed)
        scenario = scenario_option(options)
        pins = [scenario] * self.num_envs if isinstance(scenario, dict) else scenario
        obs = self._sim.reset(seed=seed, scenarios=pins)
        info = {"vehicle": self._sim.vehicle_state(), "scenario": self._sim.scenarios()}
        return obs, info

    def step(
        self, actions: Actions
    ) -> tuple[Observations, NDArray[np.float32], NDArray[np.bool_], NDArray[np.bool_], dict[str, Any]]:
        """Steps every env with its row of ``actions`` (pedal, steering-wheel rate)."""
        array = np.asarray(actions)
        if array.dtype.kind not in "biuf":
            raise TypeError(f"actions must be a real-valued array, got dtype {array.dtype}")
        obs, reward, terminated, truncated, sim_info = self._sim.step(array.astype(np.float32, copy=False))
        terms = sim_info["reward_terms"]
        info: dict[str, Any] = {
            "outcome": _OUTCOME_LABELS[sim_info["outcome"]],
            "reward_terms": {name: terms[:, k] for k, name in enumerate(REWARD_TERMS)},
            "vehicle": self._sim.vehicle_state(last_step=True),
        }
        ended = terminated | truncated
        if ended.any():
            final_obs = np.full(self.num_envs, None, dtype=object)
            for i in np.flatnonzero(ended):
                final_obs[i] = sim_info["final_obs"][i]
            info["final_obs"], info["_final_obs"] = final_obs, ended
        return obs, reward, terminated, truncated, info

    def render(self) -> tuple[NDArray[np.uint8], ...] | None:
        """One top-down frame per env of its current state (rgb_array), or None."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' to make_vec()")
            return None
        return tuple(draw_scene(self._sim.scene(i)) for i in range(self.num_envs))
