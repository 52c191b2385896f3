//! A plain counter-steer controller that reads only the observation and ignores the
//! obstacles. It is the calibration's proof that the kick can be caught (the task is
//! feasible) and a reference for tests; it is not a benchmark baseline.
//!
//! It steers the front wheels along the car's velocity (δ ≈ β, the textbook
//! counter-steer), damps the yaw rate, and once the slide is caught steers back to the
//! starting lane; the steering-wheel rate tracks that target with a proportional gain.

use crate::observation::index;
use crate::steering::SteeringParams;

/// Gains of the counter-steer controller.
#[derive(Clone, Debug, PartialEq)]
pub struct CounterSteer {
    /// Road-wheel angle per radian of side slip [-].
    pub side_slip_gain: f64,
    /// Road-wheel angle per rad/s of yaw rate [s].
    pub yaw_rate_gain: f64,
    /// Road-wheel angle per radian of heading error [-].
    pub heading_gain: f64,
    /// Road-wheel angle per metre of cross-track error [rad/m].
    pub cross_track_gain: f64,
    /// Steering-wheel rate per radian of steering-wheel angle error [1/s].
    pub tracking_gain: f64,
    /// Constant pedal [−1, 1].
    pub pedal: f64,
}

impl Default for CounterSteer {
    fn default() -> Self {
        Self {
            side_slip_gain: 1.0,
            yaw_rate_gain: 0.12,
            heading_gain: 0.5,
            cross_track_gain: 0.02,
            tracking_gain: 20.0,
            pedal: 0.0,
        }
    }
}

impl CounterSteer {
    /// The action [pedal, steering-wheel rate] for an observation.
    pub fn act(&self, obs: &[f32], steering: &SteeringParams) -> [f32; 2] {
        let get = |i: usize| f64::from(obs[i]);
        let road_wheel = self.side_slip_gain * get(index::SIDE_SLIP)
            - self.yaw_rate_gain * get(index::YAW_RATE)
            - self.heading_gain * get(index::HEADING)
            - self.cross_track_gain * get(index::CROSS_TRACK);
        let target = (road_wheel * steering.ratio).clamp(-steering.max_wheel_angle, steering.max_wheel_angle);
        let rate = self.tracking_gain * (target - get(index::STEER_WHEEL_ANGLE)) / steering.max_rate;
        [self.pedal as f32, rate.clamp(-1.0, 1.0) as f32]
    }
}
