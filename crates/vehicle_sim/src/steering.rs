//! Steering actuator: the action commands the steering-wheel rate; the steering-wheel
//! angle is a state, bounded at the rack's end stops, and both front road wheels turn
//! by it divided by the steering ratio (parallel steer, no Ackermann).

use serde::{Deserialize, Serialize};

/// Steering parameters (the paper's: ±450° at the steering wheel, ±37° at the road
/// wheels, a 700°/s steer-by-wire actuator).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SteeringParams {
    /// Steering-wheel angle at the end stops [rad] (450°).
    pub max_wheel_angle: f64,
    /// Steering ratio, steering-wheel angle per road-wheel angle [-] (450/37).
    pub ratio: f64,
    /// Largest steering-wheel rate, the rate action ±1 commands [rad/s] (700°/s).
    /// Raising it makes counter-steer faster and a mistaken input more violent.
    pub max_rate: f64,
}

impl Default for SteeringParams {
    fn default() -> Self {
        Self { max_wheel_angle: 450f64.to_radians(), ratio: 450.0 / 37.0, max_rate: 700f64.to_radians() }
    }
}

impl SteeringParams {
    /// Steering-wheel angle after turning at `rate` [rad/s] for `dt` [s] from `angle`.
    pub fn advance(&self, angle: f64, rate: f64, dt: f64) -> f64 {
        let rate = rate.clamp(-self.max_rate, self.max_rate);
        (angle + rate * dt).clamp(-self.max_wheel_angle, self.max_wheel_angle)
    }

    /// Road-wheel steer angle [rad] for a steering-wheel angle [rad].
    pub fn road_wheel_angle(&self, steering_wheel_angle: f64) -> f64 {
        steering_wheel_angle / self.ratio
    }
}
