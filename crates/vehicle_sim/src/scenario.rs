//! The benchmark's random scenario: the kick plate's impulse and direction, and the
//! static obstacles beyond it, sampled per episode from the env's own RNG stream.
//!
//! Sampling always draws the same numbers in the same order, whatever is pinned, so
//! pinning one element (say the kick) leaves the others as they would have been.

use crate::error::{invalid, Result, SimError};
use crate::ranges::PINS;
use crate::road::RoadParams;
use rand::Rng;
use serde::{Deserialize, Serialize};

/// How scenarios are drawn. Defaults are benchmark v1's (`docs/benchmark.md`): the
/// plate at the start, one obstacle always in the ego's lane, a second in another
/// lane with probability one half; the distance and kick ranges are calibrated
/// (`CALIBRATION.md`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ScenarioParams {
    /// Ego speed at reset [m/s] (70 km/h).
    pub initial_speed: f64,
    /// Lane the ego starts in; `None` is the centre lane.
    pub ego_lane: Option<usize>,
    /// Position of the kick plate along the road [m]; the ego's centre of gravity
    /// starts at x = 0, so the rear axle (1.42 m behind it) reaches a plate at 1.5 m
    /// after 0.15 s: the slide starts before a lane change can.
    pub kick_plate_x: f64,
    /// Duration of the kick's lateral force pulse [s].
    pub kick_duration: f64,
    /// Smallest kick impulse magnitude [N·s].
    pub kick_impulse_min: f64,
    /// Largest kick impulse magnitude [N·s]. Raising it makes more kicks
    /// unrecoverable.
    pub kick_impulse_max: f64,
    /// Probability of a second obstacle, in a lane other than the ego's.
    pub second_obstacle_probability: f64,
    /// Nearest obstacle face beyond the kick plate [m].
    pub obstacle_distance_min: f64,
    /// Farthest obstacle face beyond the kick plate [m]. Below a braking distance
    /// from 70 km/h (about 40 m here) an obstacle cannot be stopped for.
    pub obstacle_distance_max: f64,
    /// Obstacle length along the road [m].
    pub obstacle_length: f64,
    /// Obstacle width across the road [m].
    pub obstacle_width: f64,
}

impl Default for ScenarioParams {
    fn default() -> Self {
        Self {
            initial_speed: 70.0 / 3.6,
            ego_lane: None,
            kick_plate_x: 1.5,
            kick_duration: 0.1,
            kick_impulse_min: 500.0,
            kick_impulse_max: 1400.0,
            second_obstacle_probability: 0.5,
            obstacle_distance_min: 13.0,
            obstacle_distance_max: 43.0,
            obstacle_length: 4.5,
            obstacle_width: 1.8,
        }
    }
}

/// One obstacle: its face toward the ego `distance` [m] beyond the kick plate,
/// centred in `lane`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstaclePlacement {
    /// Distance of the near face beyond the kick plate [m].
    pub distance: f64,
    /// Lane index (0 = rightmost).
    pub lane: usize,
}

/// A drawn scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scenario {
    /// Signed kick impulse [N·s]: positive pushes the rear to the left (the car yaws
    /// clockwise); 0 is no kick.
    pub kick_impulse: f64,
    /// The obstacles.
    pub obstacles: Vec<ObstaclePlacement>,
    /// The ego's starting lane.
    pub ego_lane: usize,
}

/// Elements of a scenario fixed for one reset; `None` elements are drawn.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ScenarioPin {
    /// Signed kick impulse [N·s] (0 = no kick).
    pub kick_impulse: Option<f64>,
    /// The obstacle list (may be empty).
    pub obstacles: Option<Vec<ObstaclePlacement>>,
    /// The ego's starting lane.
    pub ego_lane: Option<usize>,
}

impl ScenarioParams {
    /// Checks the relations of the settings to each other and to the road (prefix
    /// `scenario.`; each value's own range is `crate::ranges`').
    pub fn validate(&self, road: &RoadParams) -> Result<()> {
        if let Some(lane) = self.ego_lane {
            if lane >= road.lanes {
                return Err(invalid(
                    "scenario.ego_lane",
                    format!("lane {lane} does not exist on a {}-lane road", road.lanes),
                ));
            }
        }
        if self.kick_impulse_min > self.kick_impulse_max {
            return Err(invalid("scenario.kick_impulse_min", "must not exceed scenario.kick_impulse_max"));
        }
        if road.lanes < 3 && self.second_obstacle_probability > 0.0 {
            return Err(invalid(
                "scenario.second_obstacle_probability",
                format!("must be 0 on a {}-lane road: two obstacles would leave no lane open", road.lanes),
            ));
        }
        if self.obstacle_distance_min > self.obstacle_distance_max {
            return Err(invalid("scenario.obstacle_distance_min", "must not exceed scenario.obstacle_distance_max"));
        }
        if self.obstacle_width > road.lane_width {
            return Err(invalid("scenario.obstacle_width", "must fit in a lane"));
        }
        Ok(())
    }

    /// Draws a scenario, then applies `pin`. The ego lane comes first (pinned or
    /// not), so the first obstacle stands in the lane the ego actually starts in.
    pub fn sample<R: Rng>(&self, road: &RoadParams, rng: &mut R, pin: Option<&ScenarioPin>) -> Scenario {
        let magnitude = self.kick_impulse_min + (self.kick_impulse_max - self.kick_impulse_min) * rng.random::<f64>();
        let sign = if rng.random::<bool>() { 1.0 } else { -1.0 };
        let ego_lane = pin.and_then(|p| p.ego_lane).or(self.ego_lane).unwrap_or_else(|| road.centre_lane());
        let second = rng.random::<f64>() < self.second_obstacle_probability;
        // A uniform lane among the others: draw from lanes − 1 and skip the ego's.
        let other = rng.random_range(0..road.lanes - 1);
        let other_lane = if other >= ego_lane { other + 1 } else { other };
        let mut distance = || {
            self.obstacle_distance_min + (self.obstacle_distance_max - self.obstacle_distance_min) * rng.random::<f64>()
        };
        let (d_ego, d_other) = (distance(), distance());
        let mut obstacles = vec![ObstaclePlacement { distance: d_ego, lane: ego_lane }];
        if second {
            obstacles.push(ObstaclePlacement { distance: d_other, lane: other_lane });
        }
        let mut scenario = Scenario { kick_impulse: sign * magnitude, obstacles, ego_lane };
        if let Some(pin) = pin {
            if let Some(j) = pin.kick_impulse {
                scenario.kick_impulse = j;
            }
            if let Some(obstacles) = &pin.obstacles {
                scenario.obstacles = obstacles.clone();
            }
        }
        scenario
    }
}

impl ScenarioPin {
    /// Checks the pinned elements against the road; `env` names the env in errors.
    pub fn validate(&self, road: &RoadParams, env: Option<usize>) -> Result<()> {
        let bad = |field: String, reason: String| SimError::InvalidScenario { env, field, reason };
        let [kick, distance] = PINS else { unreachable!("two pinned ranges") };
        if let Some(reason) = self.kick_impulse.and_then(|j| kick.violation(j)) {
            return Err(bad("kick_impulse".into(), reason));
        }
        if let Some(lane) = self.ego_lane {
            if lane >= road.lanes {
                return Err(bad("ego_lane".into(), format!("is {lane}, the road has lanes 0..{}", road.lanes - 1)));
            }
        }
        if let Some(obstacles) = &self.obstacles {
            if obstacles.len() >= road.lanes {
                return Err(bad(
                    "obstacles".into(),
                    format!(
                        "has {} obstacles, at most {} fit a {}-lane road with one lane open",
                        obstacles.len(),
                        road.lanes - 1,
                        road.lanes
                    ),
                ));
            }
            for (i, o) in obstacles.iter().enumerate() {
                if o.lane >= road.lanes {
                    return Err(bad(
                        format!("obstacles[{i}].lane"),
                        format!("is {}, the road has lanes 0..{}", o.lane, road.lanes - 1),
                    ));
                }
                if let Some(reason) = distance.violation(o.distance) {
                    return Err(bad(format!("obstacles[{i}].distance"), reason));
                }
                if obstacles[..i].iter().any(|p| p.lane == o.lane) {
                    return Err(bad(
                        format!("obstacles[{i}].lane"),
                        format!("lane {} already has an obstacle", o.lane),
                    ));
                }
            }
        }
        Ok(())
    }
}
