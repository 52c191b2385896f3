"""The human-like demonstrator: a counter-steering driver with a human's imperfections.

It reads only the 98-float observation. Its skill is the vehicle_sim reference
counter-steer (road wheels along the slide, δ = k_β·β − k_r·r), steering of the
heading ψ to a wanted ψ_ref (kinematic, so it works at any speed) and a lane choice
from the rays; ψ_ref steers towards the chosen lane's centre. Its imperfections
(``DemonstratorSettings``) act on that loop the way a person's do: it sees late (a
perception delay), freezes before reacting to the slide, aims the wheel with mis-tuned
gains, a lag and a wandering error, can steer the wrong way first, stamp on the brake
or brake to a crawl, notices obstacles late, can pick the swerve lane from the nearest
obstacle alone, fix on an obstacle and steer for it, misplace obstacles by a lane, and
yanks the wheel when it changes lanes.

The policy runs N envs at once with numpy; each row's randomness comes from its
episode's ``EpisodeDraw``, so a row's actions never depend on the other rows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from qcsac.demos.perception import RoadGeometry
from qcsac.demos.settings import DemonstratorSettings
from qcsac.sim import Obs, episode_steps, rate_command

FloatArray = NDArray[np.float64]

_MIN_KINEMATIC_SPEED = 5.0
"""Speed below which heading steering stops growing [m/s]: at a crawl a kinematic law wants full lock."""

_MAX_HOLD_THROTTLE = 0.2
"""Most throttle a cautious driver uses to hold its speed: a gentle foot on a half-grip road."""


@dataclass(frozen=True)
class EpisodeDraw:
    """The random choices of one episode's driver, drawn before it starts."""

    perception_delay: int
    """Age of the observation the driver acts on [control steps]."""
    reaction_delay: int
    """Steps the hands hold still after the slide is noticed [control steps]."""
    gain: float
    """Multiplier on the counter-steer gains [-]."""
    wrong_way: bool
    """Whether the first reaction to the slide steers the wrong way."""
    panic: bool
    """Whether the driver panic-brakes when the slide starts."""
    caution_speed: float
    """Speed the driver brakes down to once the slide is noticed [m/s]; 0 for a driver who does not."""
    notice_time: float
    """Time to reach an obstacle at which it is noticed [s]."""
    wrong_lane: bool
    """Whether the swerve lane is picked from the nearest obstacle alone."""
    fixated: bool
    """Whether the driver steers for the nearest obstacle it notices."""
    lane_shift: int
    """Lanes by which the driver misplaces every obstacle (0: none, +1: to the left, -1: right)."""
    side: int
    """+1 prefers swerving left, -1 right, when two free lanes are equally near."""
    noise: FloatArray
    """(max_steps,) standard normal innovations of the steering error."""


def draw_episode(settings: DemonstratorSettings, rng: np.random.Generator, max_steps: int) -> EpisodeDraw:
    """One episode's choices; every variate is drawn, in this order, whatever the settings."""
    (
        u_perception,
        u_reaction,
        u_wrong_way,
        u_panic,
        u_caution,
        u_caution_speed,
        u_notice,
        u_wrong_lane,
        u_misjudge,
        u_misjudge_side,
        u_fixation,
        u_side,
    ) = rng.random(12)
    z_gain = rng.standard_normal()
    noise = rng.standard_normal(max_steps)
    return EpisodeDraw(
        perception_delay=_uniform_int(u_perception, settings.perception_delay_steps),
        reaction_delay=_uniform_int(u_reaction, settings.reaction_delay_steps),
        gain=math.exp(settings.gain_bias + settings.gain_spread * z_gain),
        wrong_way=u_wrong_way < settings.wrong_way_probability,
        panic=u_panic < settings.panic_brake_probability,
        caution_speed=_uniform(u_caution_speed, settings.caution_speed)
        if u_caution < settings.caution_probability
        else 0.0,
        notice_time=_uniform(u_notice, settings.notice_time),
        wrong_lane=u_wrong_lane < settings.wrong_lane_probability,
        fixated=u_fixation < settings.fixation_probability,
        lane_shift=(1 if u_misjudge_side < 0.5 else -1) if u_misjudge < settings.lane_misjudge_probability else 0,
        side=1 if u_side < 0.5 else -1,
        noise=noise,
    )


def _uniform(u: float, bounds: tuple[float, float]) -> float:
    """The value of [low, high] that a uniform variate ``u`` in [0, 1) picks."""
    lo, hi = bounds
    return lo + u * (hi - lo)


def _uniform_int(u: float, bounds: tuple[int, int]) -> int:
    """The integer of [low, high] that a uniform variate ``u`` in [0, 1) picks."""
    lo, hi = bounds
    return min(lo + int(u * (hi - lo + 1)), hi)


class Demonstrator:
    """The demonstrator driving ``num_envs`` cars of one simulator config.

    ``start`` begins episodes in some rows (with their first observations and draws);
    ``act`` maps the current observations of all rows to actions.
    """

    def __init__(self, settings: DemonstratorSettings, config: dict[str, Any], num_envs: int) -> None:
        self.settings = settings
        self.geometry = RoadGeometry.from_config(config)
        steering = config["vehicle"]["steering"]
        self._ratio = float(steering["ratio"])
        self._max_wheel = float(steering["max_wheel_angle"])
        self._max_rate = float(steering["max_rate"])
        self._dt = float(config["timing"]["control_dt"])
        chassis = config["vehicle"]["chassis"]
        self._wheelbase = float(chassis["cg_to_front_axle"]) + float(chassis["cg_to_rear_axle"])
        self._rear_share = float(chassis["cg_to_rear_axle"]) / self._wheelbase
        self.max_steps = episode_steps(config) + 1
        n, lanes = num_envs, self.geometry.lanes
        self._history = np.zeros(
            (n, settings.perception_delay_steps[1] + 1, self.geometry.observation_size), dtype=np.float32
        )
        self._t = np.zeros(n, dtype=np.int64)
        self._delay = np.zeros(n, dtype=np.int64)
        self._reaction = np.zeros(n, dtype=np.int64)
        self._caution_speed = np.zeros(n)
        self._gain = np.ones(n)
        self._wrong_way = np.zeros(n, dtype=bool)
        self._panic = np.zeros(n, dtype=bool)
        self._notice_time = np.zeros(n)
        self._wrong_lane = np.zeros(n, dtype=bool)
        self._side = np.ones(n)
        self._lane_shift = np.zeros(n, dtype=np.int64)
        self._fixated = np.zeros(n, dtype=bool)
        self._innovations = np.zeros((n, self.max_steps))
        self._noise = np.zeros(n)
        self._intent = np.zeros(n)
        self._right_edge = np.zeros(n)
        self._target_lane = np.zeros(n, dtype=np.int64)
        self._noticed_at = np.full(n, -1, dtype=np.int64)
        self._lanes = np.arange(lanes)

    def start(self, rows: NDArray[np.int64], obs: NDArray[np.float32], draws: list[EpisodeDraw]) -> None:
        """Begins an episode in each of ``rows``, whose first observations are ``obs``."""
        self._history[rows] = obs[:, None, :]
        self._t[rows] = 0
        self._delay[rows] = [d.perception_delay for d in draws]
        self._reaction[rows] = [d.reaction_delay for d in draws]
        self._caution_speed[rows] = [d.caution_speed for d in draws]
        self._gain[rows] = [d.gain for d in draws]
        self._wrong_way[rows] = [d.wrong_way for d in draws]
        self._panic[rows] = [d.panic for d in draws]
        self._notice_time[rows] = [d.notice_time for d in draws]
        self._wrong_lane[rows] = [d.wrong_lane for d in draws]
        self._side[rows] = [d.side for d in draws]
        self._lane_shift[rows] = [d.lane_shift for d in draws]
        self._fixated[rows] = [d.fixated for d in draws]
        self._innovations[rows] = np.stack([d.noise for d in draws])
        self._noise[rows] = 0.0
        self._intent[rows] = 0.0
        self._noticed_at[rows] = -1
        # The car starts straight in its lane, so the road is in full view now.
        self._right_edge[rows] = self.geometry.right_edge(obs)
        self._target_lane[rows] = self.geometry.lane_of(
            obs[:, Obs.CROSS_TRACK].astype(np.float64), self._right_edge[rows]
        )

    def act(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        """(N, 2) float32 actions [pedal, steering-wheel rate] for the current observations."""
        s = self.settings
        rows = np.arange(obs.shape[0])
        depth = self._history.shape[1]
        self._history[rows, self._t % depth] = obs
        seen = self._history[rows, (self._t - self._delay) % depth].astype(np.float64)
        side_slip, yaw_rate, speed = seen[:, Obs.SIDE_SLIP], seen[:, Obs.YAW_RATE], seen[:, Obs.V_LONG]
        wheel = obs[:, Obs.STEER_WHEEL_ANGLE].astype(np.float64)

        sliding = (np.abs(side_slip) > s.slide_side_slip) | (np.abs(yaw_rate) > s.slide_yaw_rate)
        self._noticed_at = np.where((self._noticed_at < 0) & sliding, self._t, self._noticed_at)
        noticed = self._noticed_at >= 0
        # Seconds since the driver began to respond to the slide; negative while frozen.
        responding_for = np.where(noticed, (self._t - self._noticed_at - self._reaction) * self._dt, -np.inf)
        frozen = noticed & (responding_for < 0.0)
        wrong_way = self._wrong_way & (responding_for >= 0.0) & (responding_for < s.wrong_way_duration)
        panic = self._panic & (responding_for >= 0.0) & (responding_for < s.panic_brake_duration)
        cautious = (responding_for >= 0.0) & (self._caution_speed > 0.0)
        hold = np.clip(s.speed_hold_gain * (self._caution_speed - speed), 0.0, _MAX_HOLD_THROTTLE)
        caution_pedal = np.where(speed > self._caution_speed, s.caution_pedal, hold)

        lane_y = self._choose_lane(seen.astype(np.float32), np.maximum(speed, 1.0) * self._notice_time)
        cross_track, heading = seen[:, Obs.CROSS_TRACK], seen[:, Obs.HEADING]
        top = s.swerve_gain * s.lane_change_speed
        lateral_speed = np.clip(s.swerve_gain * s.lane_gain * (lane_y - cross_track), -top, top)
        # Never more than 30° off the road, however slow the car.
        wanted_heading = np.arcsin(np.clip(lateral_speed / np.maximum(speed, 1.0), -0.5, 0.5))
        # Steering alone gives the car a side slip, l_r/L·δ at a crawl, falling to 0 near
        # ``steady_side_slip_speed`` as the rear tires take up slip; the slide is the rest.
        road_wheel = seen[:, Obs.STEER_WHEEL_ANGLE] / self._ratio
        fade = np.clip(1.0 - (speed / s.steady_side_slip_speed) ** 2, 0.0, 1.0)
        slide = side_slip - fade * np.arctan(self._rear_share * np.tan(road_wheel))
        counter_steer = self._gain * (s.side_slip_gain * slide - s.yaw_rate_gain * yaw_rate)
        counter_steer = np.where(wrong_way, -counter_steer, counter_steer)

        # The steering error wanders (AR(1) with unit variance) rather than jitters.
        decay = math.exp(-self._dt / s.steer_noise_time)
        step_noise = self._innovations[rows, self._t % self.max_steps]
        self._noise = decay * self._noise + math.sqrt(1.0 - decay * decay) * step_noise
        steer_speed = np.maximum(speed, _MIN_KINEMATIC_SPEED)
        heading_steer = s.heading_gain * self._wheelbase * (wanted_heading - heading) / steer_speed
        intent = counter_steer + heading_steer + s.steer_noise * self._noise
        follow = 1.0 if s.steer_lag == 0.0 else 1.0 - math.exp(-self._dt / s.steer_lag)
        # Frozen hands hold the wheel; the response starts from where it is.
        self._intent = np.where(frozen, wheel / self._ratio, self._intent + follow * (intent - self._intent))

        # The hands feel the wheel now: its angle is read from the current observation.
        wheel_target = np.clip(self._ratio * self._intent, -self._max_wheel, self._max_wheel)
        rate = rate_command(wheel_target, wheel, self._max_rate, s.steer_tracking_gain, s.max_steer_rate)
        rate = np.where(frozen, 0.0, rate)
        pedal = np.where(panic, s.panic_brake_pedal, np.where(cautious, caution_pedal, s.cruise_pedal))
        self._t += 1
        return np.stack([pedal, rate], axis=1).astype(np.float32)

    def _choose_lane(self, seen: NDArray[np.float32], notice_distance: FloatArray) -> FloatArray:
        """Updates each row's target lane from the obstacles it notices (those nearer than
        ``notice_distance`` [m]); returns the target lane's centre y [m]."""
        geometry = self.geometry
        distance = _shift_lanes(geometry.obstacle_distances(seen, self._right_edge), self._lane_shift)
        noticed = distance < notice_distance[:, None]
        rows = np.arange(seen.shape[0])
        # A hasty driver treats only the nearest noticed obstacle's lane as blocked.
        nearest_only = noticed & (distance == distance.min(axis=1, keepdims=True))
        blocked = np.where(self._wrong_lane[:, None], nearest_only, noticed)
        must_change = blocked[rows, self._target_lane]
        car_lane = geometry.lane_of(seen[:, Obs.CROSS_TRACK].astype(np.float64), self._right_edge)
        offset = self._lanes[None, :] - car_lane[:, None]
        # Nearest lane first; between two equally near, the driver's preferred side.
        cost = np.abs(offset) - 0.25 * self._side[:, None] * np.sign(offset)
        cost = np.where(blocked, np.inf, cost)
        choice = cost.argmin(axis=1)
        can_change = np.isfinite(cost[rows, choice])
        self._target_lane = np.where(must_change & can_change, choice, self._target_lane)
        nearest = distance.argmin(axis=1)
        fixating = self._fixated & noticed[rows, nearest]
        self._target_lane = np.where(fixating, nearest, self._target_lane)
        centres = geometry.lane_centres(self._right_edge)
        return centres[rows, self._target_lane]


def _shift_lanes(distance: FloatArray, shift: NDArray[np.int64]) -> FloatArray:
    """Row i's per-lane distances moved ``shift[i]`` lanes up; an obstacle pushed off the road
    is seen in the outermost lane."""
    lanes = distance.shape[1]
    out = np.full_like(distance, np.inf)
    for k in range(lanes):
        target = np.clip(k + shift, 0, lanes - 1)
        rows = np.arange(distance.shape[0])
        out[rows, target] = np.minimum(out[rows, target], distance[:, k])
    return out
