"""``qcsac/OversteerAvoidance-v2`` and ``-v3``: one benchmark episode at a time, as a gymnasium Env.

It runs on a ``BatchSim`` of one env, so it shares every line of physics, reward and
autoreset logic with the vector env. The batch resets an ended episode within the step;
a following ``reset()`` without seed or scenario continues with that fresh episode
rather than drawing another, so env 0 of a vector env with the same seed sees exactly
the scenarios this env sees.

The env pickles and deep-copies (for ``AsyncVectorEnv(context="spawn")``, checkpoints,
tree search): the copy is rebuilt from the config and ``BatchSim.save_state()``, and
steps on bit for bit as the original would.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from qcsac.envs import of_version
from qcsac.envs.options import scenario_option
from qcsac.envs.spaces import action_space, observation_space
from qcsac.sim import DEFAULT_BENCHMARK, OUTCOME_LABELS, REWARD_TERMS, UNNAMED_BENCHMARK, BatchSim, Outcome
from qcsac.topdown import RENDER_FPS, Hud, draw_scene

Observation = NDArray[np.float32]
Action = NDArray[np.float32]


class OversteerAvoidanceEnv(gym.Env[Observation, Action]):
    """The car crosses the kick plate at 70 km/h on a half-grip road and must recover and avoid obstacles.

    ``config`` holds nested overrides of ``qcsac.sim.default_config()``; ``benchmark`` is the
    rules' version (the registered id's; ``qcsac.sim.DEFAULT_BENCHMARK`` made directly). ``reset`` takes
    ``options={"scenario": {...}}`` to pin the kick impulse, the obstacles or the ego
    lane for that episode. ``info`` carries ``outcome`` (str), ``reward_terms`` (dict of
    the four unweighted terms) and ``vehicle`` (the car's state as floats; ``vx``, ``vy``
    in the body frame). Actions may be any real-valued array of shape (2,); they are
    cast to float32, clipped to [-1, 1] by the simulator, and NaN or inf is a ValueError.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": RENDER_FPS}  # noqa: RUF012

    def __init__(
        self, config: dict[str, Any] | None = None, render_mode: str | None = None, benchmark: str = DEFAULT_BENCHMARK
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.render_mode = render_mode
        self._config = config
        self.benchmark = benchmark
        self._sim = BatchSim(1, config=config, threads=1, benchmark=benchmark)
        self.observation_space = observation_space(self._sim)
        self.action_space = action_space()
        self._action = np.zeros((1, self._sim.action_size), dtype=np.float32)
        self._pinned = False
        self._continuation: Observation | None = None
        # After a step, the state to show is the one it reached, even if autoreset has
        # already replaced it; after a reset, the fresh episode.
        self._after_step = False
        self._steps = 0
        self._outcome = Outcome.RUNNING.label
        # The HUD's return so far, last reward terms and shown observation.
        self._return = 0.0
        self._terms: list[float] | None = None
        self._shown: Observation | None = None
        # What the last step reached, kept only across a pickle (the saved state holds the fresh episode).
        self._frozen_end: tuple[dict[str, Any], dict[str, Any]] | None = None

    @property
    def sim(self) -> BatchSim:
        """The simulator underneath (one env), for inspection and snapshots."""
        return self._sim

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Observation, dict[str, Any]]:
        """Starts an episode: a seeded one, a pinned one, or the next of the stream."""
        super().reset(seed=seed)
        scenario = scenario_option(options)
        if scenario is not None and not isinstance(scenario, dict):
            raise TypeError(f"options['scenario'] must be a dict, got {type(scenario).__name__}")
        if seed is None and scenario is None and self._continuation is not None:
            obs = self._continuation
        else:
            obs = self._sim.reset(seed=seed, scenarios=None if scenario is None else [scenario])[0]
        self._pinned = scenario is not None
        self._continuation = None
        self._after_step = False
        self._frozen_end = None
        self._steps = 0
        self._outcome = Outcome.RUNNING.label
        self._action[0] = 0.0
        self._return, self._terms, self._shown = 0.0, None, obs
        info = {
            "outcome": Outcome.RUNNING.label,
            "scenario": self._sim.scenarios()[0],
            "vehicle": self._vehicle(),
        }
        return obs, info

    def step(self, action: Action) -> tuple[Observation, float, bool, bool, dict[str, Any]]:
        """Applies ``action`` = [pedal, steering-wheel rate] for one control period (50 ms)."""
        array = np.asarray(action)
        if array.shape != self.action_space.shape:
            raise ValueError(f"action must have shape {self.action_space.shape}, got {array.shape}")
        if array.dtype.kind not in "biuf":
            raise TypeError(f"action must be a real-valued array, got dtype {array.dtype}")
        self._action[0] = array
        obs, reward, terminated, truncated, info = self._sim.step(self._action)
        self._after_step = True
        self._frozen_end = None
        self._steps += 1
        ended = bool(terminated[0] or truncated[0])
        # An unpinned episode that ended was already replaced by a fresh draw.
        self._continuation = obs[0] if ended and not self._pinned else None
        terms = info["reward_terms"][0].tolist()
        self._outcome = OUTCOME_LABELS[info["outcome"][0]]
        self._return += float(reward[0])
        self._terms, self._shown = terms, info["final_obs"][0]
        step_info = {
            "outcome": self._outcome,
            "reward_terms": dict(zip(REWARD_TERMS, terms)),
            "vehicle": self._vehicle(),
        }
        return info["final_obs"][0], float(reward[0]), bool(terminated[0]), bool(truncated[0]), step_info

    def render(self) -> NDArray[np.uint8] | None:
        """A top-down frame of the state the last step reached or reset started (rgb_array), or None.

        Its HUD shows the step, time, speed, β, yaw rate, wheel angle and the last action;
        the frame of the step that ended an episode carries the outcome banner.
        """
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' to make()")
            return None
        hud = Hud.from_vehicle(
            self._vehicle(),
            step=self._steps,
            action=self._action[0],
            outcome=self._outcome,
            episode_return=self._return,
            reward_terms=self._terms,
            observation=self._shown,
        )
        scene = self._sim.scene(0, last_step=self._after_step) if self._frozen_end is None else self._frozen_end[0]
        return draw_scene(scene, hud=hud)

    def _vehicle(self) -> dict[str, Any]:
        """The car as the last step or reset left it, as floats (wheel_speed as a (4,) array)."""
        if self._frozen_end is not None:
            return dict(self._frozen_end[1])
        return self._sim.vehicle(0, last_step=self._after_step)

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        sim = state.pop("_sim")
        if self._after_step and self._frozen_end is None:
            state["_frozen_end"] = (sim.scene(0, last_step=True), sim.vehicle(0, last_step=True))
        state["_sim_rebuild"] = (sim.seed, sim.save_state())
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        seed, saved = state.pop("_sim_rebuild")
        self.__dict__.update({"benchmark": UNNAMED_BENCHMARK} | state)  # pickled before v3: v2's
        self._sim = BatchSim(1, seed=seed, config=self._config, threads=1, benchmark=self.benchmark)
        self._sim.load_state(saved)


make_v2 = of_version(OversteerAvoidanceEnv, "v2")
"""The entry point of ``qcsac/OversteerAvoidance-v2``."""
make_v3 = of_version(OversteerAvoidanceEnv, "v3")
"""The entry point of ``qcsac/OversteerAvoidance-v3``."""
