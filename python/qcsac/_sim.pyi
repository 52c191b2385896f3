"""Stub for the Rust extension ``qcsac._sim`` (crates/py_bindings), kept honest by stubtest."""

from collections.abc import Mapping, Sequence
from typing import Any, Final, final

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "ACTION_SIZE",
    "DEFAULT_BENCHMARK",
    "GRIP_WINDOW",
    "OBSERVATION_FIELDS",
    "REWARD_TERMS",
    "BatchSim",
    "BatchSnapshot",
    "benchmark_outcomes",
    "benchmarks",
    "outcome_names",
    "value_ranges",
]

ACTION_SIZE: Final[int]
DEFAULT_BENCHMARK: Final[str]
GRIP_WINDOW: Final[int]
OBSERVATION_FIELDS: Final[list[str]]
REWARD_TERMS: Final[list[str]]

def outcome_names() -> list[str]:
    """The outcome names in code order: ``outcome_names()[code]``."""

def benchmark_outcomes(benchmark: str) -> list[str]:
    """The names of the outcomes an episode of ``benchmark`` can have, in code order."""

def benchmarks() -> list[str]:
    """The benchmark versions this build runs, oldest first."""

def value_ranges() -> dict[str, dict[str, tuple[float, float]]]:
    """The valid range (lo, hi) of every setting (``"settings"``, by dotted path) and of every
    pinned scenario value (``"scenario"``): finite and within it, or refused by name."""

@final
class BatchSnapshot:
    """An exact copy of a ``BatchSim``'s state, for ``BatchSim.restore``."""

@final
class BatchSim:
    """N benchmark envs of one configuration, stepped in parallel with same-step autoreset.

    ``seed=None`` draws a seed from the operating system (read it back from ``seed``);
    env i draws its scenarios from a stream fixed by (seed, i) alone. ``config`` holds
    nested overrides of ``default_config()``. ``threads`` defaults to the machine's cores
    (at most ``num_envs``); results are bit-identical for any thread count. ``benchmark``
    names the rules' version (``"v2"`` or ``"v3"``, default ``DEFAULT_BENCHMARK``): a rule
    set, not a setting, so no override changes it.
    """

    def __new__(
        cls,
        num_envs: int,
        seed: int | None = None,
        config: Mapping[str, Any] | None = None,
        *,
        threads: int | None = None,
        benchmark: str | None = None,
    ) -> BatchSim: ...
    @staticmethod
    def default_config() -> dict[str, Any]:
        """The benchmark's full default settings, read from Rust."""
    def config(self) -> dict[str, Any]:
        """This batch's full settings (the defaults with its overrides merged in)."""
    @property
    def benchmark(self) -> str:
        """The benchmark version whose rules this batch plays by (``"v3"``)."""
    @property
    def num_envs(self) -> int: ...
    @property
    def observation_size(self) -> int: ...
    @property
    def action_size(self) -> int: ...
    @property
    def threads(self) -> int: ...
    @property
    def seed(self) -> int: ...
    def reset(
        self, seed: int | None = None, scenarios: Sequence[Mapping[str, Any] | None] | None = None
    ) -> NDArray[np.float32]:
        """Resets every env and returns the observations, (N, obs_size) float32.

        ``seed`` restarts each env's stream from (seed, index); ``scenarios`` pins, per
        env, any of ``kick_impulse`` [N·s, signed, 0 = no kick], ``obstacles``
        (``[{"distance": m beyond the kick plate, "lane": int}]``) and ``ego_lane``;
        pins hold through autoresets until the next ``reset``.
        """
    def step(
        self, actions: NDArray[np.float32], *, active: NDArray[np.bool_] | None = None
    ) -> tuple[NDArray[np.float32], NDArray[np.float32], NDArray[np.bool_], NDArray[np.bool_], dict[str, Any]]:
        """Steps every env with its row of ``actions``, (N, 2) float32 [pedal, steering-wheel rate].

        With ``active`` ((N,) bool), only those envs step; the others hold still and report
        their current observation (as obs and final_obs), reward 0 and outcome running (the
        reset step of gymnasium's next-step autoreset).

        Returns obs (N, obs_size) float32 (after autoreset), reward (N,) float32,
        terminated (N,) bool, truncated (N,) bool and info with ``outcome`` (N,) int8,
        ``final_obs`` (N, obs_size) float32 (the observation the step reached, before any
        autoreset) and ``reward_terms`` (N, 4) float32 [safe, prog, aux, term].
        Raises TypeError unless ``actions`` is a float32 ndarray, ValueError for a wrong
        shape or a NaN/inf entry (naming the env); nothing moves on error.
        """
    def vehicle_state(self, last_step: bool = False) -> dict[str, NDArray[np.float64]]:
        """The cars' state: x, y, yaw, vx, vy, yaw_rate, side_slip, steer_wheel_angle, speed,
        a_long, a_lat, time as (N,) float64 and wheel_speed (N, 4).

        ``vx``, ``vy`` are body-frame (v_long, v_lat) [m/s]; x, y, yaw are road-frame.
        With ``last_step``, an env that ended in the last step reports the state it ended
        in rather than the fresh episode that autoreset started.
        """
    def vehicle(self, env: int, last_step: bool = False) -> dict[str, Any]:
        """One env's entry of ``vehicle_state`` as floats (wheel_speed a (4,) float64 array)."""
    def scenarios(self, last_step: bool = False) -> list[dict[str, Any]]:
        """Each env's current scenario, in the form ``reset`` pins."""
    def scene(self, env: int, last_step: bool = False) -> dict[str, Any]:
        """Drawing geometry of one env in road coordinates [m].

        Keys: car (4, 2) footprint corners (front-left, front-right, rear-right,
        rear-left), position (2,), yaw, velocity (2,) road-frame, ray_origin (2,),
        ray_ends (num_rays, 2), obstacles (k, 4) [x_min, y_min, x_max, y_max],
        kick_plate_x, kicked, lanes, lane_width, road_half_width, time.
        """
    def snapshot(self) -> BatchSnapshot:
        """An exact copy of the state: restoring it and stepping on repeats the results."""
    def restore(self, snapshot: BatchSnapshot) -> None:
        """Returns to ``snapshot``, taken from a batch of the same size, settings and benchmark version."""
    def save_state(self) -> str:
        """The whole dynamic state as JSON text, for checkpoints that must resume exactly."""
    def load_state(self, text: str) -> None:
        """Loads a ``save_state`` text from a batch of the same size, settings and benchmark version
        (ValueError otherwise; a text saved before versions were named is v2's)."""
