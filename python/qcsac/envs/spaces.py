"""Gymnasium spaces of the benchmark, sized from the simulator's own settings.

Observation (98 float32): 8 vehicle-state entries, then one drivable distance per ray in
[0, sensor.max_range]. The bounds are honest: the side slip β and the heading error ψ
are angles in [−π, π], the steering-wheel angle lies within ±``max_wheel_angle``, and the
other five (v_long, a_long, a_lat, the cross-track error d, the yaw rate) have no bound,
so they are ±inf. ``observation_space(...).is_bounded()`` is therefore False, and a
wrapper such as ``RescaleObservation`` refuses the space instead of squashing those
entries to a constant; normalise them (``NormalizeObservation``) instead.
Action: [pedal, steering-wheel rate] in [-1, 1]; values outside are clipped.

The benchmark's fixed observation scale (:func:`observation_scale`) divides each entry
by a typical magnitude of its quantity, so rays up to 100 m and angles in radians meet
on one footing; qcsac's learners and the SB3 wrapper see observations on it. No running
statistics: the demonstration set and the replay buffer are seen on one scale from the
first update, and a saved policy does not depend on the data it saw.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium import spaces

from qcsac.sim import ACTION_SIZE, BatchSim, Obs

STATE_ENTRIES = tuple(entry.name.lower() for entry in Obs if entry < Obs.RAYS)
"""The vehicle-state entries, in observation order (``qcsac.sim.Obs``, read from Rust)."""

STATE_SCALE = {
    "side_slip": math.radians(37.0),  # β: the spin threshold
    "v_long": 20.0,  # [m/s]: about the 70 km/h entry speed
    "a_long": 5.0,  # [m/s²]: about the grip limit on μ = 0.5
    "a_lat": 5.0,  # [m/s²]
    "cross_track": 5.25,  # d [m]: the road's half width
    "heading": math.pi,  # heading error ψ [rad]
    "yaw_rate": 1.0,  # [rad/s]
    "steer_wheel_angle": math.radians(450.0),  # [rad]: the end stop
}
"""A typical magnitude of each vehicle-state entry, by name (checked against the layout on import)."""
if set(STATE_SCALE) != set(STATE_ENTRIES):
    raise ImportError(f"state scales {sorted(STATE_SCALE)} do not name the state entries {STATE_ENTRIES}")
RAY_SCALE = 100.0
"""Ray distances [m]: the sensor's range."""


def state_bounds(config: dict[str, Any]) -> dict[str, float]:
    """The magnitude bounding each vehicle-state entry (inf where nothing bounds it)."""
    bounds = dict.fromkeys(STATE_ENTRIES, math.inf)
    bounds["side_slip"] = bounds["heading"] = math.pi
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


def observation_scale(observation_size: int) -> np.ndarray:
    """The divisor of every observation entry, float32."""
    rays = observation_size - len(STATE_ENTRIES)
    if rays < 1:
        raise ValueError(f"observation_size {observation_size} leaves no rays")
    return np.array([STATE_SCALE[entry] for entry in STATE_ENTRIES] + [RAY_SCALE] * rays, dtype=np.float32)
