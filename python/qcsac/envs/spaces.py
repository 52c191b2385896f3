"""Gymnasium spaces of the benchmark, sized from the simulator's own settings.

Observation (SPEC §4): 8 vehicle-state entries, then one drivable distance per ray in
[0, sensor.max_range]. The state entries are physical quantities without a hard bound;
they get float32's finite extremes, since gymnasium's checker rejects infinite bounds.
Action (SPEC §5): [pedal, steering-wheel rate] in [-1, 1]; values outside are clipped.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from qcsac.sim import ACTION_SIZE, BatchSim

_FLOAT32_MAX = float(np.finfo(np.float32).max)


def observation_space(sim: BatchSim) -> spaces.Box[np.float32]:
    """The Box of one observation of ``sim``."""
    sensor = sim.config()["sensor"]
    rays = int(sensor["num_rays"])
    state = sim.observation_size - rays
    low = np.concatenate([np.full(state, -_FLOAT32_MAX), np.zeros(rays)]).astype(np.float32)
    high = np.concatenate([np.full(state, _FLOAT32_MAX), np.full(rays, sensor["max_range"])]).astype(np.float32)
    return spaces.Box(low=low, high=high, dtype=np.float32)


def action_space() -> spaces.Box[np.float32]:
    """The Box of one action: pedal and steering-wheel rate, each in [-1, 1]."""
    return spaces.Box(low=-1.0, high=1.0, shape=(ACTION_SIZE,), dtype=np.float32)
