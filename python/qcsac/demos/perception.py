"""What the demonstrator makes of the 90 rays: where the road is and which lanes are blocked.

A driver knows how many lanes a road has and how wide they are (the paint says so);
where the road lies relative to the car and where the obstacles stand it must see.
Both come from the ray hits alone, put into the starting lane's frame (x along the
road from the car's centre of gravity, y to the left of the lane's centre line) with
the observation's cross-track and heading errors.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from qcsac.sim import Obs

FloatArray = NDArray[np.float64]

_EDGE_MARGIN = 0.3
"""Hits this close to a road edge [m] are taken for the edge, not an obstacle."""


@dataclass(frozen=True)
class RoadGeometry:
    """The sensor and road layout the driver knows from the car and the paint."""

    ray_azimuths: FloatArray
    """(num_rays,) ray directions from the heading, left positive [rad]."""
    max_range: float
    """Range at which a ray reports nothing [m]."""
    bumper_offset: float
    """Distance from the centre of gravity forward to the rays' origin [m]."""
    lanes: int
    """Number of lanes."""
    lane_width: float
    """Width of one lane [m]."""

    @property
    def observation_size(self) -> int:
        """Length of an observation: the vehicle state and one distance per ray."""
        return Obs.RAYS + int(self.ray_azimuths.shape[0])

    @classmethod
    def from_config(cls, config: dict[str, Any]) -> RoadGeometry:
        """The geometry of a simulator's full config (``BatchSim.config()``)."""
        sensor, road, chassis = config["sensor"], config["road"], config["vehicle"]["chassis"]
        n, spacing = int(sensor["num_rays"]), float(sensor["ray_spacing"])
        azimuths = ((np.arange(n) - 0.5 * (n - 1)) * spacing).astype(np.float64)
        # The body is centred on the wheelbase midpoint (vehicle_sim/README.md).
        midpoint = 0.5 * (float(chassis["cg_to_front_axle"]) - float(chassis["cg_to_rear_axle"]))
        return cls(
            ray_azimuths=azimuths,
            max_range=float(sensor["max_range"]),
            bumper_offset=midpoint + 0.5 * float(chassis["length"]),
            lanes=int(road["lanes"]),
            lane_width=float(road["lane_width"]),
        )

    def ray_hits(self, obs: NDArray[np.float32]) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
        """Hit points (x, y), each (N, num_rays), in the starting lane's frame, and which rays hit."""
        distance = obs[:, Obs.RAYS :].astype(np.float64)
        heading = obs[:, Obs.HEADING : Obs.HEADING + 1].astype(np.float64)
        y_car = obs[:, Obs.CROSS_TRACK : Obs.CROSS_TRACK + 1].astype(np.float64)
        direction = heading + self.ray_azimuths
        x = self.bumper_offset * np.cos(heading) + distance * np.cos(direction)
        y = y_car + self.bumper_offset * np.sin(heading) + distance * np.sin(direction)
        return x, y, distance < self.max_range

    def right_edge(self, obs: NDArray[np.float32]) -> FloatArray:
        """(N,) the right road edge's y [m], from a car heading along the road (an episode's start).

        The outermost rays hit the edges a few metres ahead and obstacles stand inside
        the road, so the lowest and highest hits are the edges. Where the rays miss an
        edge the road is taken to be centred on the starting lane.
        """
        _, y, hit = self.ray_hits(obs)
        left = np.where(hit, y, -np.inf).max(axis=1)
        right = np.where(hit, y, np.inf).min(axis=1)
        centre = np.where(np.isfinite(left) & np.isfinite(right), 0.5 * (left + right), 0.0)
        return centre - 0.5 * self.lanes * self.lane_width

    def lane_centres(self, right_edge: FloatArray) -> FloatArray:
        """(N, lanes) each lane's centre line y [m]."""
        return right_edge[:, None] + (np.arange(self.lanes) + 0.5) * self.lane_width

    def lane_of(self, y: FloatArray, right_edge: FloatArray) -> NDArray[np.int64]:
        """Lane index of lateral positions ``y`` (N, ...) [m], clipped to the road."""
        shape = (-1,) + (1,) * (y.ndim - 1)
        lane = np.floor((y - right_edge.reshape(shape)) / self.lane_width)
        return np.clip(lane, 0, self.lanes - 1).astype(np.int64)

    def obstacle_distances(self, obs: NDArray[np.float32], right_edge: FloatArray) -> FloatArray:
        """(N, lanes) distance ahead of the centre of gravity to the nearest obstacle hit in each lane
        [m], inf where the rays see none.
        """
        x, y, hit = self.ray_hits(obs)
        offset = y - right_edge[:, None]
        inside = hit & (offset > _EDGE_MARGIN) & (offset < self.lanes * self.lane_width - _EDGE_MARGIN) & (x > 0.0)
        lane = self.lane_of(y, right_edge)
        out = np.full((obs.shape[0], self.lanes), np.inf)
        for k in range(self.lanes):
            out[:, k] = np.where(inside & (lane == k), x, np.inf).min(axis=1)
        return out
