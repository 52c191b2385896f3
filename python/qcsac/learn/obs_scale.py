"""Fixed observation scaling shared by demonstrations and online data.

No running statistics: the demonstration set and the replay buffer must be seen on one
scale from the first update, and a checkpoint's policy must not depend on data seen.
Each entry is divided by a typical magnitude of its quantity (in the order of the observation vector).
"""

from __future__ import annotations

import math

import numpy as np
import torch

VEHICLE_STATE_SCALE = (
    math.radians(37.0),  # side slip β: the spin threshold
    20.0,  # v_long [m/s]: about the 70 km/h entry speed
    5.0,  # a_long [m/s²]: about the grip limit on μ = 0.5
    5.0,  # a_lat [m/s²]
    5.25,  # cross-track error d [m]: the road's half width
    math.pi,  # heading error ψ [rad]
    1.0,  # yaw rate [rad/s]
    math.radians(450.0),  # steering-wheel angle [rad]: the end stop
)
RAY_SCALE = 100.0
"""Ray distances [m]: the sensor's range."""


def observation_scale(observation_size: int) -> np.ndarray:
    """The divisor of every observation entry, float32."""
    rays = observation_size - len(VEHICLE_STATE_SCALE)
    if rays < 1:
        raise ValueError(f"observation_size {observation_size} leaves no rays")
    return np.array(list(VEHICLE_STATE_SCALE) + [RAY_SCALE] * rays, dtype=np.float32)


class ObservationScaler(torch.nn.Module):
    """Divides observations by a fixed scale; part of the networks so policies carry it."""

    scale: torch.Tensor

    def __init__(self, scale: np.ndarray) -> None:
        super().__init__()
        self.register_buffer("scale", torch.as_tensor(np.asarray(scale, dtype=np.float32)))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """Scaled observations."""
        return obs / self.scale
