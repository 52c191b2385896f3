"""Gymnasium spaces of the benchmark, sized from the simulator's own settings.

Observation (98 float32): 8 vehicle-state entries, then one drivable distance per ray in
[0, sensor.max_range]. The bounds are honest: the side slip β and the heading error ψ
are angles in [−π, π], the steering-wheel angle lies within ±``max_wheel_angle``, and the
other five (v_long, a_long, a_lat, the cross-track error d, the yaw rate) have no bound,
so they are ±inf. ``observation_space(...).is_bounded()`` is therefore False, and a
wrapper such as ``RescaleObservation`` refuses the space instead of squashing those
entries to a constant; normalise them (``NormalizeObservation``) instead.
Action: [pedal, steering-wheel rate] in [-1, 1]; values outside are clipped.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium import spaces

from qcsac.sim import ACTION_SIZE, BatchSim

STATE_ENTRIES = (
    "side_slip",
    "v_long",
    "a_long",
    "a_lat",
    "cross_track",
    "heading_error",
    "yaw_rate",
    "steer_wheel_angle",
)
"""The vehicle-state entries, in observation order."""


def state_bounds(config: dict[str, Any]) -> dict[str, float]:
    """The magnitude bounding each vehicle-state entry (inf where nothing bounds it)."""
    bounds = dict.fromkeys(STATE_ENTRIES, math.inf)
    bounds["side_slip"] = bounds["heading_error"] = math.pi
    bounds["steer_wheel_angle"] = float(config["vehicle"]["steering"]["max_wheel_angle"])
    return bounds


def observation_space(sim: BatchSim) -> spaces.Box[np.float32]:
    """The Box of one observation of ``sim``."""
    config = sim.config()
    sensor = config["sensor"]
    rays = int(sensor["num_rays"])
    state = np.array(list(state_bounds(config).values()))
    if state.size != sim.observation_size - rays:
        raise RuntimeError(f"the simulator's observation has {sim.observation_size - rays} state entries")
    low = np.concatenate([-state, np.zeros(rays)]).astype(np.float32)
    high = np.concatenate([state, np.full(rays, sensor["max_range"])]).astype(np.float32)
    return spaces.Box(low=low, high=high, dtype=np.float32)


def action_space() -> spaces.Box[np.float32]:
    """The Box of one action: pedal and steering-wheel rate, each in [-1, 1]."""
    return spaces.Box(low=-1.0, high=1.0, shape=(ACTION_SIZE,), dtype=np.float32)
