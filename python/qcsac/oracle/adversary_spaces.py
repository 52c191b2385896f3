"""The adversary's search spaces: what a candidate's parameters mean, the law they drive,
and where the search starts.

Both spaces drive a lane-holding, speed-holding law with the search's inputs on top, after
replaying the oracle's successful course up to a take-over step. Searching lane, angle and
speed targets rather than raw actions keeps neighbouring candidates' episodes close, which
is what makes the elite mean mean something (as in the oracle's own CEM).

- :class:`LaneSpace` (the audit's first space): one lane target, and per segment a
  road-wheel offset and a speed target.
- :class:`RichSpace`: a lane sequence, stop-and-go (the stall rule counts consecutive slow
  steps, so a car that stops and creeps on resets it) and a stop line before the last
  obstacle, with the take-over step itself searched: anything that stands or creeps before
  the obstacles to the time limit is one point of it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from qcsac.oracle.audit import footprint_rear_x
from qcsac.oracle.labels import Label, obstacle_end
from qcsac.oracle.replay import Controller, play_plans
from qcsac.oracle.steering import BRAKE, LANE_GAIN, SPEED_GAIN, THROTTLE, Steering, counter_steer
from qcsac.sim import Obs

HEAD = 3
"""Values of a rich parameter vector before its lane targets: take-over, stop line, braking limit."""
STOP_DECELERATION = 2.5
"""Deceleration the rich space's speed law plans a stop at the stop line with [m/s²]: half
of what this road gives, so it stops where it means to."""
STALL_DODGE = 20
"""Steps before the stall time at which a slow car is pulsed above the stall speed (from rest
the car needs about 13 steps to reach it on this road)."""
DODGE_PEDAL = 0.6
"""Throttle of that pulse."""
DODGE_SPEED = 1.15
"""The pulse ends above this multiple of the stall speed."""


@dataclass(frozen=True)
class AdversarySettings:
    """The search budget per scenario and start."""

    candidates: int = 64
    """Candidates per scenario and iteration."""
    iterations: int = 12
    """Iterations."""
    elite_fraction: float = 0.125
    """Share of the candidates whose mean and spread the next iteration samples from."""
    segment_steps: int = 10
    """Control steps per segment (0.5 s: a weave of period 1 s is two segments)."""
    initial_wheel_std: float = math.radians(3.0)
    """Initial spread of the road-wheel angle offsets [rad]."""
    initial_speed_std: float = 4.0
    """Initial spread of the speed targets [m/s]."""
    initial_lane_std: float = 2.0
    """Initial spread of the lane target [m]."""
    min_wheel_std: float = math.radians(0.3)
    """Floor of the angle spread [rad]."""
    min_speed_std: float = 0.5
    """Floor of the speed spread [m/s]."""
    lane_steps: int = 20
    """Control steps per lane target of the rich space (1 s)."""
    initial_takeover_std: float = 0.35
    """Initial spread of the rich space's take-over, as a fraction of the step the course passes."""
    initial_stop_line: float = -15.0
    """Initial mean of the rich space's stop line [m from the last obstacle's far face]."""
    initial_stop_line_std: float = 20.0
    """Initial spread of the stop line [m]."""
    initial_brake: float = -0.35
    """Initial mean of the rich space's braking limit (the pedal that stops this car shortest
    from 70 km/h while it holds its lane without locking the wheels)."""
    initial_brake_std: float = 0.2
    """Initial spread of the braking limit."""
    seed: int = 0
    """Seeds the candidates' draws."""

    def to_dict(self) -> dict[str, Any]:
        """The settings as JSON-ready values."""
        return {k: float(v) if isinstance(v, float) else v for k, v in self.__dict__.items()}


class SearchDriver:
    """Row i replays ``plans[i]`` until step ``takeover[i]``, then drives the law with ``theta[i]``:
    [lane target, then per segment a road-wheel offset and a speed target]."""

    def __init__(
        self,
        plans: list[NDArray[np.float32]],
        takeover: NDArray[np.int64],
        theta: NDArray[np.float64],
        segment_steps: int,
        config: dict[str, Any],
    ) -> None:
        self.plans, self.takeover, self.theta, self.segment_steps = plans, takeover, theta, segment_steps
        self.segments = (theta.shape[1] - 1) // 2
        self.steering = Steering.of(config)
        self.lane = float(config["road"]["lane_width"]) * (int(config["road"]["lanes"]) - 1) / 2.0

    def __call__(self, obs: NDArray[np.float32], t: int) -> NDArray[np.float32]:
        """The actions of every row at step ``t``."""
        n = len(self.plans)
        actions = np.zeros((n, 2), dtype=np.float32)
        mine = t >= self.takeover
        play_plans(actions, self.plans, np.flatnonzero(~mine), t)
        rows = np.flatnonzero(mine)
        if rows.size:
            o, th = obs[rows], self.theta[rows]
            k = np.minimum((t - self.takeover[rows]) // self.segment_steps, self.segments - 1)
            lane = np.clip(th[:, 0], -self.lane, self.lane)
            wheel = counter_steer(o, lane, LANE_GAIN) + th[np.arange(rows.size), 1 + 2 * k]
            speed = np.maximum(th[np.arange(rows.size), 2 + 2 * k], 0.0)
            actions[rows, 0] = np.clip(SPEED_GAIN * (speed - o[:, Obs.V_LONG]), BRAKE, THROTTLE)
            actions[rows, 1] = self.steering.rate_toward(wheel, o)
        return actions


class LaneSpace:
    """Today's search space: one lane target, then per segment of ``segment_steps`` to the
    time limit a road-wheel offset and a speed target (:class:`SearchDriver`)."""

    name = "lane"

    def __init__(self, settings: AdversarySettings, config: dict[str, Any], horizon: int, benchmark: str) -> None:
        self.settings, self.config, self.horizon = settings, config, horizon

    def initial(
        self, labels: list[Label], takeover_steps: NDArray[np.int64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """The first iteration's mean and spread per scenario, and the spread's floor."""
        st, s = self.settings, len(labels)
        segments = max(1, math.ceil((self.horizon - int(takeover_steps.min())) / st.segment_steps))
        speed0 = float(self.config["scenario"]["initial_speed"])
        mean = np.tile(np.concatenate([[0.0], np.tile([0.0, speed0], segments)]), (s, 1))
        std_floor = np.concatenate([[0.1], np.tile([st.min_wheel_std, st.min_speed_std], segments)])
        spread = np.tile([st.initial_wheel_std, st.initial_speed_std], segments)
        std = np.tile(np.concatenate([[st.initial_lane_std], spread]), (s, 1))
        return mean, std, std_floor

    def driver(
        self, labels: list[Label], takeover_steps: NDArray[np.int64], theta: NDArray[np.float64], n: int
    ) -> Controller:
        """The controller of every candidate (``n`` per scenario, ``theta`` flat over them)."""
        plans = [label.actions for label in labels if label.actions is not None]
        return SearchDriver(
            [p for p in plans for _ in range(n)],
            np.repeat(takeover_steps, n),
            theta,
            self.settings.segment_steps,
            self.config,
        )


class Space(Protocol):
    """A search space of the adversary: what a candidate's parameters mean and where they start."""

    name: str

    def initial(
        self, labels: list[Label], takeover_steps: NDArray[np.int64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]: ...

    def driver(
        self, labels: list[Label], takeover_steps: NDArray[np.int64], theta: NDArray[np.float64], n: int
    ) -> Controller: ...


class RichDriver:
    """Row i replays ``plans[i]`` until its take-over step, then drives the law with
    ``theta[i]`` = [take-over (a fraction of ``latest[i]``), stop line (m from the last
    obstacle's far face), braking limit (the hardest pedal, in [−1, −0.05]: from the
    scripted audit's −0.3 to locked wheels), a lane target per ``lane_steps``, then per
    ``segment_steps`` a road-wheel offset and a speed target], segments counted from the
    first step (:data:`HEAD` values before the lanes).

    The speed law never lets the rear run past the stop line (it asks for no more than
    √(2·``STOP_DECELERATION``·room)), and a car about to stall (below the stall speed for
    all but ``STALL_DODGE`` steps of the stall time) is pulsed above it: stop-and-go.
    Reads each row's position and speed from the batch it drives (:meth:`bind`)."""

    def __init__(
        self,
        plans: list[NDArray[np.float32]],
        latest: NDArray[np.int64],
        last_far_face: NDArray[np.float64],
        theta: NDArray[np.float64],
        settings: AdversarySettings,
        config: dict[str, Any],
        horizon: int,
    ) -> None:
        self.plans, self.theta, self.config = plans, theta, config
        self.takeover = np.round(np.clip(theta[:, 0], 0.0, 1.0) * latest).astype(np.int64)
        self.stop_line = last_far_face + theta[:, 1]
        self.brake = np.clip(theta[:, 2], -1.0, -0.05)
        self.lane_steps, self.segment_steps = settings.lane_steps, settings.segment_steps
        self.segments, self.lanes = rich_shape(horizon, settings)
        if theta.shape[1] != HEAD + self.lanes + 2 * self.segments:
            raise ValueError(
                f"a rich parameter vector over {horizon} steps has {HEAD + self.lanes + 2 * self.segments} values, "
                f"got {theta.shape[1]}"
            )
        self.steering = Steering.of(config)
        self.lane = float(config["road"]["lane_width"]) * (int(config["road"]["lanes"]) - 1) / 2.0
        t = config["termination"]
        self.stall_speed = float(t["stall_speed"])
        self.dodge_at = round(float(t["stall_time"]) / float(config["timing"]["control_dt"])) - STALL_DODGE
        self.slow = np.zeros(len(plans), dtype=np.int64)
        self.pulsing = np.zeros(len(plans), dtype=np.bool_)
        self.sim: Any = None

    def bind(self, sim: Any) -> None:
        """The batch whose rows this drives (its positions and speeds are read each step)."""
        self.sim = sim

    def __call__(self, obs: NDArray[np.float32], t: int) -> NDArray[np.float32]:
        """The actions of every row at step ``t``."""
        n = len(self.plans)
        actions = np.zeros((n, 2), dtype=np.float32)
        state = self.sim.vehicle_state()
        speed = np.asarray(state["speed"])
        self.slow = np.where(speed < self.stall_speed, self.slow + 1, 0)
        mine = t >= self.takeover
        play_plans(actions, self.plans, np.flatnonzero(~mine), t)
        rows = np.flatnonzero(mine)
        if rows.size:
            o, th, at = obs[rows], self.theta[rows], np.arange(rows.size)
            lane = np.clip(th[at, HEAD + min(t // self.lane_steps, self.lanes - 1)], -self.lane, self.lane)
            k = HEAD + self.lanes + 2 * min(t // self.segment_steps, self.segments - 1)
            wheel = counter_steer(o, lane, LANE_GAIN) + th[at, k]
            room = np.maximum(self.stop_line[rows] - footprint_rear_x(state, self.config)[rows], 0.0)
            target = np.minimum(np.maximum(th[at, k + 1], 0.0), np.sqrt(2.0 * STOP_DECELERATION * room))
            pedal = np.clip(SPEED_GAIN * (target - o[:, Obs.V_LONG]), self.brake[rows], THROTTLE)
            pulse = (self.slow[rows] >= self.dodge_at) | (
                self.pulsing[rows] & (speed[rows] < DODGE_SPEED * self.stall_speed)
            )
            self.pulsing[rows] = pulse
            actions[rows, 0] = np.where(pulse, DODGE_PEDAL, pedal)
            actions[rows, 1] = self.steering.rate_toward(wheel, o)
        return actions


def rich_shape(horizon: int, settings: AdversarySettings) -> tuple[int, int]:
    """(segments, lane targets) of a rich parameter vector over ``horizon`` steps: its width is
    :data:`HEAD` + lane targets + 2·segments."""
    segments = math.ceil(horizon / settings.segment_steps)
    return segments, math.ceil(segments * settings.segment_steps / settings.lane_steps)


class RichSpace:
    """Lane sequence, stop-and-go and a stop line, the take-over searched between the first
    step and the step at which the oracle's course passes the last obstacle (``takeover_steps``).

    The search starts at the oracle's own course in the law's terms: per segment, the lane
    and speed the course has one segment later, so that the mean candidate re-drives it."""

    name = "rich"

    def __init__(self, settings: AdversarySettings, config: dict[str, Any], horizon: int, benchmark: str) -> None:
        self.settings, self.config, self.horizon, self.benchmark = settings, config, horizon, benchmark

    def initial(
        self, labels: list[Label], takeover_steps: NDArray[np.int64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """The first iteration's mean and spread per scenario, and the spread's floor."""
        st = self.settings
        segments, lanes = rich_shape(self.horizon, st)
        cross_track, speed = course_traces(labels, self.config, self.horizon, self.benchmark)
        lead_lane = np.minimum((np.arange(lanes) + 2) * st.lane_steps - 1, self.horizon - 1)
        lead_speed = np.minimum((np.arange(segments) + 2) * st.segment_steps - 1, self.horizon - 1)
        s = len(labels)
        pairs = np.zeros((s, segments, 2))
        pairs[:, :, 1] = speed[:, lead_speed]
        mean = np.concatenate(
            [
                np.full((s, 1), 0.5),
                np.full((s, 1), st.initial_stop_line),
                np.full((s, 1), st.initial_brake),
                cross_track[:, lead_lane],
                pairs.reshape(s, -1),
            ],
            axis=1,
        )
        spread = np.tile([st.initial_wheel_std, st.initial_speed_std], segments)
        std = np.tile(
            np.concatenate(
                [
                    [st.initial_takeover_std, st.initial_stop_line_std, st.initial_brake_std],
                    np.full(lanes, st.initial_lane_std),
                    spread,
                ]
            ),
            (s, 1),
        )
        floor = np.concatenate(
            [[0.02, 0.5, 0.02], np.full(lanes, 0.1), np.tile([st.min_wheel_std, st.min_speed_std], segments)]
        )
        return mean, std, floor

    def driver(
        self, labels: list[Label], takeover_steps: NDArray[np.int64], theta: NDArray[np.float64], n: int
    ) -> Controller:
        """The controller of every candidate (``n`` per scenario, ``theta`` flat over them)."""
        plans = [label.actions for label in labels if label.actions is not None]
        far = obstacle_end([label.scenario for label in labels], self.config)
        return RichDriver(
            [p for p in plans for _ in range(n)],
            np.repeat(takeover_steps, n),
            np.repeat(far, n),
            theta,
            self.settings,
            self.config,
            self.horizon,
        )


def course_traces(
    labels: list[Label], config: dict[str, Any], horizon: int, benchmark: str
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(scenarios, horizon) cross-track error and forward speed of each label's course replayed,
    held at their last value once the course has ended."""
    from qcsac.sim import BatchSim, FirstEpisodes

    n = len(labels)
    plans = [label.actions for label in labels if label.actions is not None]
    length = max(len(p) for p in plans)
    plan = np.zeros((length, n, 2), dtype=np.float32)
    for i, p in enumerate(plans):
        plan[: len(p), i] = p
    sim = BatchSim(n, seed=0, config=config, threads=1, benchmark=benchmark)
    obs = sim.reset(scenarios=[label.scenario for label in labels])
    cross_track = np.zeros((n, horizon))
    speed = np.zeros((n, horizon))
    held = np.zeros((n, 2))
    played = FirstEpisodes(sim, obs, lambda _, t: plan[t], horizon=length)
    for step in played:
        running = step.running
        held[running] = step.obs[running][:, [Obs.CROSS_TRACK, Obs.V_LONG]]
        cross_track[:, step.t], speed[:, step.t] = held[:, 0], held[:, 1]
    cross_track[:, played.t :] = held[:, :1]
    speed[:, played.t :] = held[:, 1:]
    return cross_track, speed
