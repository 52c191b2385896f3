"""The scripted-manoeuvre bank: counter-steer through the slide while changing to a
target lane from a start time, at a gain and a pedal profile.

Every combination is one candidate; all candidates of many scenarios run in one
batch. The bank is the oracle's cheap first pass (most scenarios are solved by one of
these); the cross-entropy search (:mod:`qcsac.oracle.cem`) takes the rest.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from qcsac.oracle.replay import Controller
from qcsac.oracle.steering import Steering, counter_steer, sliding

START_TIMES = (0.0, 0.3, 0.6, 1.0)
"""When the lane change begins [s after reset]."""
WAVES = ((0.0, 0.3), (0.6, 1.0))
"""Start times by wave: the second wave runs only for scenarios the first did not solve
(early lane changes solve most, and near obstacles need them)."""
CROSS_TRACK_GAINS = (0.02, 0.04, 0.08)
"""Road-wheel angle per metre of lane error [rad/m]: gentle to brisk lane changes."""
PEDAL_PROFILES = ((0.0, 0.0), (-0.3, -0.3), (0.0, -0.3), (-0.3, 0.0), (0.2, 0.2))
"""(pedal while sliding, pedal once caught)."""


@dataclass(frozen=True)
class Manoeuvre:
    """One scripted candidate."""

    lane: int
    """Target lane."""
    start: float
    """When the lane change begins [s]."""
    cross_track_gain: float
    """Lane-change gain [rad/m]."""
    pedal_sliding: float
    """Pedal while the car slides."""
    pedal_caught: float
    """Pedal once it grips."""


def bank(scenario: dict[str, Any], lanes: int, starts: tuple[float, ...] = START_TIMES) -> list[Manoeuvre]:
    """The manoeuvres for one scenario: each lane other than the ego's, each start time of
    ``starts``, each gain and pedal profile."""
    targets = [lane for lane in range(lanes) if lane != scenario["ego_lane"]]
    return [
        Manoeuvre(lane, start, gain, *pedal)
        for lane, start, gain, pedal in itertools.product(targets, starts, CROSS_TRACK_GAINS, PEDAL_PROFILES)
    ]


def controller(manoeuvres: list[Manoeuvre], ego_lanes: NDArray[np.int64], config: dict[str, Any]) -> Controller:
    """The vectorised controller playing ``manoeuvres[i]`` in row i (ego in ``ego_lanes[i]``)."""
    steering = Steering.of(config)
    dt = float(config["timing"]["control_dt"])
    lane_width = float(config["road"]["lane_width"])
    offset = (np.array([m.lane for m in manoeuvres]) - ego_lanes) * lane_width
    start = np.array([m.start for m in manoeuvres])
    gain = np.array([m.cross_track_gain for m in manoeuvres])
    pedal_sliding = np.array([m.pedal_sliding for m in manoeuvres])
    pedal_caught = np.array([m.pedal_caught for m in manoeuvres])

    def act(obs: NDArray[np.float32], t: int) -> NDArray[np.float32]:
        target = np.where(t * dt >= start, offset, 0.0)
        road_wheel = counter_steer(obs, target, gain)
        pedal = np.where(sliding(obs), pedal_sliding, pedal_caught)
        return np.stack([pedal, steering.rate_toward(road_wheel, obs)], axis=1).astype(np.float32)

    return act
