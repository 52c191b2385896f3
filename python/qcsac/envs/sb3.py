"""``BatchVecEnv``: Stable-Baselines3's ``VecEnv`` over one ``BatchSim`` (needs stable-baselines3).

SB3's own ``DummyVecEnv`` would step N gymnasium envs one after another in Python; this
steps them together in Rust. It follows SB3's conventions: ``step_wait`` returns
(obs, rewards, dones, infos) with ``dones = terminated | truncated``, an ended env is
already reset (its next episode's first observation is in ``obs``), and its info holds
``terminal_observation`` (the observation it ended in) and ``TimeLimit.truncated``
(True for a timeout), so off-policy learners bootstrap through timeouts correctly.
Every info also carries ``outcome`` (a ``qcsac.sim.Outcome`` label).

    from stable_baselines3 import SAC
    from qcsac.envs.sb3 import BatchVecEnv
    model = SAC("MlpPolicy", BatchVecEnv(16, seed=0)).learn(100_000)

``seed(s)`` (or ``seed=`` here) seeds the next reset: env i draws its scenarios from
(s, i), as everywhere in this package (not from s + i, SB3's habit for separate envs).
An ended env's info also holds ``episode`` (``{"r": return, "l": length, "t": seconds}``,
``Monitor``'s format), so SB3's logger shows ``ep_rew_mean`` and ``ep_len_mean`` with no
wrapper. ``ScaledObservation`` is the benchmark's fixed observation scale as SB3's
features extractor (``policy_kwargs=dict(features_extractor_class=ScaledObservation)``),
the scaling qcsac's learners use, carried inside the saved model.
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from numpy.typing import NDArray
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvStepReturn

from qcsac.envs.spaces import action_space, observation_scale, observation_space
from qcsac.sim import DEFAULT_BENCHMARK, OUTCOME_LABELS, BatchSim
from qcsac.topdown import Hud, draw_scene


class ScaledObservation(BaseFeaturesExtractor):
    """Observations divided by the benchmark's fixed scale (``qcsac.envs.spaces.observation_scale``): rays
    up to 100 m and angles in radians on one footing, as qcsac's learners see them."""

    scale: torch.Tensor

    def __init__(self, observation_space: gym.Space[Any]) -> None:
        assert observation_space.shape is not None
        size = int(observation_space.shape[0])
        super().__init__(observation_space, features_dim=size)
        self.register_buffer("scale", torch.as_tensor(observation_scale(size)))

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        """The scaled observations."""
        scaled: torch.Tensor = observations / self.scale
        return scaled


class BatchVecEnv(VecEnv):
    """``num_envs`` benchmark envs as one SB3 ``VecEnv``; ``config`` holds simulator overrides,
    ``benchmark`` the rules' version."""

    def __init__(
        self,
        num_envs: int,
        *,
        seed: int | None = None,
        config: dict[str, Any] | None = None,
        threads: int | None = None,
        render_mode: str | None = None,
        benchmark: str = DEFAULT_BENCHMARK,
    ) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.sim = BatchSim(num_envs, seed=seed, config=config, threads=threads, benchmark=benchmark)
        self.render_mode = render_mode
        self._actions = np.zeros((num_envs, self.sim.action_size), dtype=np.float32)
        self._steps = np.zeros(num_envs, dtype=np.int64)
        self._returns = np.zeros(num_envs, dtype=np.float64)
        self._t0 = time.perf_counter()
        super().__init__(num_envs, observation_space(self.sim), action_space())
        if seed is not None:
            self._seeds = [seed] * num_envs

    def reset(self) -> NDArray[np.float32]:
        """Resets every env (seeded by the last ``seed`` call, if any) and returns the observations."""
        seed = self._seeds[0]
        obs = self.sim.reset(seed=seed)
        self._reset_seeds()
        self._steps[:] = 0
        self._returns[:] = 0.0
        self._actions[:] = 0.0
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return obs

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """Seeds the next reset; env i draws from (seed, i)."""
        self._seeds = [seed] * self.num_envs
        return self._seeds

    def step_async(self, actions: NDArray[Any]) -> None:
        """Stores the actions for ``step_wait``, cast to float32 and shaped (num_envs, 2)."""
        self._actions = np.asarray(actions, dtype=np.float32).reshape(self.num_envs, -1)

    def step_wait(self) -> VecEnvStepReturn:
        """Steps every env; ended envs are reset at once (their last observation in ``terminal_observation``)."""
        obs, reward, terminated, truncated, info = self.sim.step(self._actions)
        done = terminated | truncated
        self._steps += 1
        self._returns += reward
        outcomes = info["outcome"]
        infos: list[dict[str, Any]] = [{"outcome": OUTCOME_LABELS[o]} for o in outcomes.tolist()]
        elapsed = round(time.perf_counter() - self._t0, 6)
        for i in np.flatnonzero(done):
            infos[i]["terminal_observation"] = info["final_obs"][i]
            infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            infos[i]["episode"] = {"r": float(self._returns[i]), "l": int(self._steps[i]), "t": elapsed}
        self._steps[done] = 0
        self._returns[done] = 0.0
        return obs, reward, done, infos

    def close(self) -> None:
        """Nothing to release: the batch lives in this process."""

    def get_images(self) -> Sequence[NDArray[np.uint8] | None]:
        """Each env's current frame, with its HUD."""
        if self.render_mode != "rgb_array":
            return [None] * self.num_envs
        return [
            draw_scene(
                self.sim.scene(i),
                hud=Hud.from_vehicle(self.sim.vehicle(i), step=int(self._steps[i]), action=self._actions[i]),
            )
            for i in range(self.num_envs)
        ]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """The attribute of this env (one batch serves every index)."""
        return [getattr(self, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Sets the attribute on this env (shared by every index)."""
        setattr(self, attr_name, value)

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any
    ) -> list[Any]:
        """Calls a method of this env once per index."""
        return [getattr(self, method_name)(*method_args, **method_kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper[Any, Any, Any, Any]], indices: VecEnvIndices = None
    ) -> list[bool]:
        """No env here is a wrapped gymnasium env."""
        return [False for _ in self._get_indices(indices)]

    def _get_indices(self, indices: VecEnvIndices) -> Iterable[int]:
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return indices
