"""The demonstrator's settings: its driving skill and, one field each, its imperfections.

The defaults are the calibrated "untrained human" of the built-in demonstration set
(see docs/demonstrations.md for the measured numbers). ``competent()`` switches every
imperfection off and leaves the skill, which gives the driver whose success rate shows
the headroom the demonstrations leave.

Every random choice is drawn per episode from that episode's own stream, in a fixed
order and whether or not the imperfection is switched on, so changing one probability
changes only what that imperfection does (raising ``panic_brake_probability`` adds
panicking episodes and leaves the others' noise, delays and lane choices as they were).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

_DEG = math.pi / 180.0


@dataclass(frozen=True)
class DemonstratorSettings:
    """How the demonstrator drives. Angles are road-wheel angles unless named otherwise."""

    # --- skill: what the driver does when nothing goes wrong ---------------------------
    side_slip_gain: float = 1.0
    """Road-wheel angle per radian of side slip [-]: steering into the slide (δ ≈ β)."""
    yaw_rate_gain: float = 0.12
    """Road-wheel angle per rad/s of yaw rate [s]; damps the yaw. Raise it if the recovery overshoots."""
    steady_side_slip_speed: float = 12.0
    """Speed at which cornering without a slide gives no side slip [m/s]. Below it, steering alone
    makes a side slip (l_r/L·δ at a crawl) that the driver does not counter-steer; without this the
    δ ≈ β law feeds back on itself at low speed and the car weaves."""
    heading_gain: float = 3.5
    """Wanted yaw rate per radian of heading error against the wanted heading [1/s]; steered
    kinematically (road-wheel angle = wanted yaw rate × wheelbase / speed), so the heading settles
    equally fast at any speed. 3.5 is the reference counter-steer's 0.5 rad/rad at 70 km/h."""
    lane_gain: float = 1.5
    """Wanted lateral speed per metre between the car and the chosen lane's centre [1/s]; keep it
    well below ``heading_gain`` or the car weaves."""
    lane_change_speed: float = 5.0
    """Largest wanted lateral speed when changing lanes [m/s]; raise it for sharper lane changes.
    Held as a speed, not a heading, so a slow car turns more to change lanes in the same time."""
    steer_tracking_gain: float = 20.0
    """Steering-wheel rate per radian of steering-wheel angle error [1/s] (the hands' speed of aim)."""
    max_steer_rate: float = 1.0
    """Fastest steering-wheel rate the driver uses, as a fraction of the actuator's 700°/s [-]."""
    cruise_pedal: float = 0.0
    """Pedal held when not braking [-1, 1]; 0 lets the car coast."""
    speed_hold_gain: float = 0.1
    """Throttle per m/s below a cautious driver's chosen speed [1/(m/s)], capped at 0.2; keeps a slowed
    car moving on rather than coasting to a crawl."""
    slide_side_slip: float = 1.5 * _DEG
    """Side slip at which the driver notices the slide [rad]; starts the wrong-way and panic windows."""
    slide_yaw_rate: float = 0.15
    """Yaw rate at which the driver notices the slide [rad/s]."""

    # --- imperfections: each 0 (or its neutral value) in ``competent()`` --------------
    perception_delay_steps: tuple[int, int] = (0, 1)
    """Range (inclusive) of the per-episode perception delay [control steps of 50 ms]: the driver
    acts on the observation this many steps old throughout. (0, 0) is none."""
    reaction_delay_steps: tuple[int, int] = (1, 3)
    """Range (inclusive) of the per-episode reaction time to the slide [control steps]: from
    noticing it the driver's hands hold the wheel still this long before responding. (0, 0) is none."""
    gain_bias: float = 0.1
    """Log of the median per-episode multiplier on the counter-steer gains (side slip and yaw rate)
    [-]; > 0 over-corrects, < 0 under-corrects, 0 is the skilled gains."""
    gain_spread: float = 0.2
    """Standard deviation of the log of that multiplier across episodes [-]; 0 gives every episode
    the same gains."""
    steer_lag: float = 0.12
    """Time constant of a first-order lag between the driver's intention and the wheel target [s];
    0 is no lag."""
    steer_noise: float = 0.6 * _DEG
    """Standard deviation of the driver's steering error [rad of road-wheel angle]; 0 is none."""
    steer_noise_time: float = 0.4
    """Correlation time of that error (AR(1)) [s]: a slow wander rather than white jitter."""
    wrong_way_probability: float = 0.2
    """Chance per episode that the first reaction to the slide steers the wrong way [-]."""
    wrong_way_duration: float = 0.3
    """How long the wrong-way reaction lasts once the slide is noticed [s]."""
    panic_brake_probability: float = 0.3
    """Chance per episode that the driver stamps on the brake when the slide is noticed [-]."""
    panic_brake_pedal: float = -0.8
    """Pedal of a panic brake [-1, 0]; the car has no ABS, so this locks the wheels on the half-grip road."""
    panic_brake_duration: float = 1.0
    """How long a panic brake is held [s]."""
    caution_probability: float = 1.0
    """Chance per episode that, once the slide is noticed, the driver brakes gently until the car
    is slow (a scared driver giving up progress) [-]."""
    caution_pedal: float = -0.4
    """Pedal of that gentle braking [-1, 0]; small enough not to lock the wheels."""
    caution_speed: tuple[float, float] = (0.5, 3.0)
    """Range of the per-episode speed the cautious driver brakes down to and then holds [m/s]."""
    notice_time: tuple[float, float] = (2.0, 4.0)
    """Range of the per-episode time to reach an obstacle at which the driver notices it [s];
    obstacles farther away (distance over speed) are ignored when choosing a lane. A time, not a
    distance, because a driver looks as far ahead as the speed calls for; 1000 s sees all the rays see."""
    wrong_lane_probability: float = 0.3
    """Chance per episode that the driver picks the lane to swerve into from the nearest obstacle
    alone, missing a farther one in that lane, and has to swerve again when it gets close [-]."""
    fixation_probability: float = 0.1
    """Chance per episode that the driver steers for the nearest obstacle it notices instead of away
    from it (target fixation: a driver goes where it looks) [-]."""
    swerve_gain: float = 1.2
    """Multiplier on ``lane_gain`` and ``lane_change_speed`` [-]: a novice yanks the wheel to change
    lanes, which on the half-grip road can start a second slide. 1 is the skilled driver."""
    lane_misjudge_probability: float = 0.1
    """Chance per episode that the driver places every obstacle one lane off (to a random side, the
    same all episode), so it may swerve for an obstacle that is not in its way or into one that is [-]."""

    def __post_init__(self) -> None:
        lo, hi = self.reaction_delay_steps
        if not 0 <= lo <= hi:
            raise ValueError(f"reaction_delay_steps must be 0 <= low <= high, got {self.reaction_delay_steps}")
        for name in ("caution_speed", "notice_time"):
            lo, hi = getattr(self, name)
            if not 0.0 <= lo <= hi:
                raise ValueError(f"{name} must be 0 <= low <= high, got {getattr(self, name)}")
        for name in (
            "wrong_way_probability",
            "panic_brake_probability",
            "caution_probability",
            "wrong_lane_probability",
            "lane_misjudge_probability",
            "fixation_probability",
        ):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{name} must be within [0, 1], got {value}")
        for name in ("steer_lag", "steer_noise", "gain_spread", "wrong_way_duration", "panic_brake_duration"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if self.steer_noise_time <= 0.0:
            raise ValueError(f"steer_noise_time must be > 0, got {self.steer_noise_time}")
        if self.swerve_gain <= 0.0:
            raise ValueError(f"swerve_gain must be > 0, got {self.swerve_gain}")
        if not 0.0 < self.max_steer_rate <= 1.0:
            raise ValueError(f"max_steer_rate must be within (0, 1], got {self.max_steer_rate}")

    def competent(self) -> DemonstratorSettings:
        """These settings with every imperfection switched off: a skilled, attentive driver."""
        return dataclasses.replace(
            self,
            perception_delay_steps=(0, 0),
            reaction_delay_steps=(0, 0),
            gain_bias=0.0,
            gain_spread=0.0,
            steer_lag=0.0,
            steer_noise=0.0,
            wrong_way_probability=0.0,
            panic_brake_probability=0.0,
            caution_probability=0.0,
            notice_time=(1000.0, 1000.0),
            wrong_lane_probability=0.0,
            fixation_probability=0.0,
            swerve_gain=1.0,
            lane_misjudge_probability=0.0,
        )

    def to_dict(self) -> dict[str, Any]:
        """The settings as JSON-ready values (tuples become lists)."""
        return {f.name: _plain(getattr(self, f.name)) for f in dataclasses.fields(self)}

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> DemonstratorSettings:
        """Settings from ``to_dict`` output; unknown names are an error."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(values) - names)
        if unknown:
            raise ValueError(f"unknown demonstrator settings: {unknown}")
        typed: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in values.items()}
        return cls(**typed)


def _plain(value: Any) -> Any:
    return list(value) if isinstance(value, tuple) else value
