"""The vector env of ``qcsac/OversteerAvoidance-v2`` and ``-v3``: N episodes on one ``BatchSim``.

Made by ``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``. Two
autoreset modes (``metadata["autoreset_mode"]``, chosen with ``autoreset_mode=``):

- ``NEXT_STEP`` (the default, gymnasium's own, the one its vector wrappers —
  ``NormalizeObservation``, ``FlattenObservation``, ``RecordEpisodeStatistics``,
  ``DictInfoToList`` — and ``SyncVectorEnv`` use): an ended env returns the observation
  it ended in; its next ``step`` ignores its action and returns the first observation of
  the new episode with reward 0, ``terminated`` and ``truncated`` False and outcome
  ``running``. The batch still steps every env at once: the waiting envs sit out one
  masked step in Rust (``BatchSim.step(..., active=)``), with no copy of any state.
- ``SAME_STEP`` (the simulator's own): an env whose episode ended returns the first
  observation of its next episode, with the last one in ``info["final_obs"]``
  (gymnasium's layout: an object array, filled where ``info["_final_obs"]`` is True).

``outcome``, ``reward_terms`` and ``vehicle`` describe the step each env just took, so
an ended env reports how and where it ended. The env pickles (and deep-copies): the
copy is rebuilt from the config and the batch's saved state, and steps on exactly as the
original would.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from qcsac.envs import of_version
from qcsac.envs.options import scenario_option
from qcsac.envs.spaces import action_space, observation_space
from qcsac.sim import (
    DEFAULT_BENCHMARK,
    OUTCOME_LABELS,
    REWARD_TERMS,
    UNNAMED_BENCHMARK,
    BatchSim,
    Outcome,
    episode_steps,
)
from qcsac.topdown import RENDER_FPS, Hud, draw_scene

Observations = NDArray[np.float32]
Actions = NDArray[np.float32]

_OUTCOME_LABELS = np.array(OUTCOME_LABELS, dtype=object)


def object_array(items: list[Any]) -> NDArray[np.object_]:
    """A 1-D object array of ``items`` (dicts stay dicts), as gymnasium's info layout wants."""
    array = np.empty(len(items), dtype=object)
    array[:] = items
    return array


class OversteerAvoidanceVectorEnv(VectorEnv[Observations, Actions, NDArray[Any]]):
    """``num_envs`` benchmark episodes stepped in parallel in Rust.

    ``reset(seed=s)`` starts env i's stream from (s, i). ``options={"scenario": pin}``
    pins every env's scenario, or ``{"scenario": [pin_or_None, ...]}`` one per env; pins
    hold through autoresets until the next ``reset``. Actions of shape (num_envs, 2),
    any real dtype, are cast to float32. ``autoreset_mode`` is ``AutoresetMode.NEXT_STEP``
    (default, gymnasium's) or ``AutoresetMode.SAME_STEP`` (or their string values).
    """

    metadata: dict[str, Any] = {  # noqa: RUF012
        "autoreset_mode": AutoresetMode.NEXT_STEP,
        "render_modes": ["rgb_array"],
        "render_fps": RENDER_FPS,
    }

    def __init__(
        self,
        num_envs: int,
        config: dict[str, Any] | None = None,
        render_mode: str | None = None,
        threads: int | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        max_episode_steps: int | None = None,
        benchmark: str = DEFAULT_BENCHMARK,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        modes = (AutoresetMode.SAME_STEP, AutoresetMode.NEXT_STEP)
        if autoreset_mode not in modes and autoreset_mode not in [m.value for m in modes]:
            raise ValueError(f"autoreset_mode must be one of {[m.value for m in modes]}, got {autoreset_mode!r}")
        self.autoreset_mode = AutoresetMode(autoreset_mode)
        self.metadata = {**type(self).metadata, "autoreset_mode": self.autoreset_mode}
        self.render_mode = render_mode
        self._config = config
        self.benchmark = benchmark
        self._sim = BatchSim(num_envs, config=config, threads=threads, benchmark=benchmark)
        # make_vec passes the spec's max_episode_steps; the simulator truncates on its own,
        # so any other number would be a limit this env silently ignores.
        limit = episode_steps(self._sim.config())
        if max_episode_steps is not None and max_episode_steps != limit:
            raise ValueError(
                f"max_episode_steps {max_episode_steps}: this env's episodes end at step {limit} "
                "(termination.timeout / timing.control_dt); change that in config instead"
            )
        self.max_episode_steps = limit
        self.num_envs = num_envs
        self.single_observation_space = observation_space(self._sim)
        self.single_action_space = action_space()
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._steps = np.zeros(num_envs, dtype=np.int64)
        self._last_actions = np.zeros((num_envs, self._sim.action_size), dtype=np.float32)
        self._last_outcome = np.zeros(num_envs, dtype=np.int8)
        # NEXT_STEP: envs whose episode ended in the last step (their reset step comes next).
        self._waiting = np.zeros(num_envs, dtype=bool)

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
        self._steps[:] = 0
        self._last_actions[:] = 0.0
        self._last_outcome[:] = Outcome.RUNNING
        self._waiting[:] = False
        info = {"vehicle": self._sim.vehicle_state(), "scenario": object_array(self._sim.scenarios())}
        return obs, info

    def step(
        self, actions: Actions
    ) -> tuple[Observations, NDArray[np.float32], NDArray[np.bool_], NDArray[np.bool_], dict[str, Any]]:
        """Steps every env with its row of ``actions`` (pedal, steering-wheel rate)."""
        array = np.asarray(actions)
        if array.dtype.kind not in "biuf":
            raise TypeError(f"actions must be a real-valued array, got dtype {array.dtype}")
        array = array.astype(np.float32, copy=False)
        waiting = np.flatnonzero(self._waiting)
        # Envs waiting for their reset step sit this step out: they report their new
        # episode's first observation, reward 0 and running (the simulator's masked step).
        active = None if not waiting.size else ~self._waiting
        obs, reward, terminated, truncated, sim_info = self._sim.step(array, active=active)
        outcome, terms = sim_info["outcome"], sim_info["reward_terms"]
        vehicle = self._sim.vehicle_state(last_step=True)
        ended = terminated | truncated
        info: dict[str, Any] = {
            "outcome": _OUTCOME_LABELS[outcome],
            "reward_terms": {name: terms[:, k] for k, name in enumerate(REWARD_TERMS)},
            "vehicle": vehicle,
        }
        if self.autoreset_mode is AutoresetMode.NEXT_STEP:
            obs[ended] = sim_info["final_obs"][ended]
            self._waiting = ended
        elif ended.any():
            final_obs = np.full(self.num_envs, None, dtype=object)
            for i in np.flatnonzero(ended):
                final_obs[i] = sim_info["final_obs"][i]
            info["final_obs"], info["_final_obs"] = final_obs, ended
        self._steps = np.where(self._last_outcome == Outcome.RUNNING, self._steps + 1, 1)
        self._steps[waiting] = 0
        self._last_actions[:] = array
        self._last_actions[waiting] = 0.0
        self._last_outcome = outcome.copy()
        return obs, reward, terminated, truncated, info

    def render(self) -> tuple[NDArray[np.uint8], ...] | None:
        """One top-down frame per env, with its HUD (rgb_array), or None.

        Under SAME_STEP it shows each env's current episode; under NEXT_STEP an env that
        just ended still shows where it ended, with the outcome banner.
        """
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' to make_vec()")
            return None
        next_step = self.autoreset_mode is AutoresetMode.NEXT_STEP
        frames = []
        for i in range(self.num_envs):
            shows_end = next_step and bool(self._waiting[i])
            outcome = int(self._last_outcome[i]) if shows_end else int(Outcome.RUNNING)
            steps = int(self._steps[i]) if shows_end or self._last_outcome[i] == Outcome.RUNNING else 0
            hud = Hud.from_vehicle(
                self._sim.vehicle(i, last_step=shows_end),
                step=steps,
                action=self._last_actions[i],
                outcome=str(_OUTCOME_LABELS[outcome]),
                title=f"env {i}",
            )
            frames.append(draw_scene(self._sim.scene(i, last_step=shows_end), hud=hud))
        return tuple(frames)

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        sim = state.pop("_sim")
        state["_sim_rebuild"] = (sim.num_envs, sim.seed, sim.threads, sim.save_state())
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        num_envs, seed, threads, saved = state.pop("_sim_rebuild")
        self.__dict__.update({"benchmark": UNNAMED_BENCHMARK} | state)  # pickled before v3: v2's
        self._sim = BatchSim(num_envs, seed=seed, config=self._config, threads=threads, benchmark=self.benchmark)
        self._sim.load_state(saved)


make_v2 = of_version(OversteerAvoidanceVectorEnv, "v2")
"""The vector entry point of ``qcsac/OversteerAvoidance-v2``."""
make_v3 = of_version(OversteerAvoidanceVectorEnv, "v3")
"""The vector entry point of ``qcsac/OversteerAvoidance-v3``."""
