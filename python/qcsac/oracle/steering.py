"""The oracle's steering laws, vectorised over candidates.

The action commands the steering-wheel rate; the oracle thinks in road-wheel angles
and tracks a target with a proportional rate, saturated at the actuator's ±1. The
feedback law is the textbook counter-steer (front wheels along the velocity, yaw rate
damped) plus a lane target: δ* = k_β·β − k_r·r − k_ψ·ψ − k_y·(d − d*).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from qcsac.sim import Obs, rate_command

TRACKING_GAIN = 20.0
"""Steering-wheel rate per radian of steering-wheel angle error [1/s]."""
LANE_GAIN = 0.04
"""Road-wheel angle per metre of lane error of the lane-holding law [rad/m]."""
BRAKE = -0.3
"""Hardest pedal of the speed law: a firm stop that keeps the car straight (from 70 km/h,
kicked, its rear stops at 54.5–56.1 m; −0.4, about threshold braking here, stops it at
42.2–42.6 m, and −0.5 or harder spins a third or more of the kicked cars: measured over the
500 test kicks with no obstacles, results/study-v3/audit/README.md)."""
SPEED_GAIN = 0.3
"""Pedal per m/s of speed error of the speed law."""
THROTTLE = 0.4
"""Most throttle of the speed law."""


@dataclass(frozen=True)
class Steering:
    """The actuator's numbers, from the simulator's config."""

    ratio: float
    max_wheel_angle: float
    max_rate: float

    @classmethod
    def of(cls, config: dict[str, Any]) -> Steering:
        """The steering of a full simulator config."""
        s = config["vehicle"]["steering"]
        return cls(float(s["ratio"]), float(s["max_wheel_angle"]), float(s["max_rate"]))

    def rate_toward(self, road_wheel: NDArray[np.float64], obs: NDArray[np.float32]) -> NDArray[np.float64]:
        """The rate action [−1, 1] that turns the steering wheel toward a road-wheel angle target."""
        target = np.clip(road_wheel * self.ratio, -self.max_wheel_angle, self.max_wheel_angle)
        rate: NDArray[np.float64] = rate_command(target, obs[:, Obs.STEER_WHEEL_ANGLE], self.max_rate, TRACKING_GAIN)
        return rate


def sliding(obs: NDArray[np.float32]) -> NDArray[np.bool_]:
    """Rows whose side slip or yaw rate is beyond a caught car's."""
    slide: NDArray[np.bool_] = (np.abs(obs[:, Obs.SIDE_SLIP]) > np.radians(2.0)) | (np.abs(obs[:, Obs.YAW_RATE]) > 0.15)
    return slide


def counter_steer(
    obs: NDArray[np.float32],
    lane_offset: NDArray[np.float64],
    cross_track_gain: NDArray[np.float64] | float,
    side_slip_gain: float = 1.0,
    yaw_rate_gain: float = 0.12,
    heading_gain: float = 0.5,
) -> NDArray[np.float64]:
    """The road-wheel angle target [rad] that catches the slide and heads for ``lane_offset`` [m]."""
    o = obs.astype(np.float64)
    return (
        side_slip_gain * o[:, Obs.SIDE_SLIP]
        - yaw_rate_gain * o[:, Obs.YAW_RATE]
        - heading_gain * o[:, Obs.HEADING]
        - cross_track_gain * (o[:, Obs.CROSS_TRACK] - lane_offset)
    )
