//! The valid range of every setting and of every pinned scenario value: one table, checked
//! once at the boundary (making a simulator, resetting with pins), so that nothing a user
//! passes can panic, hang or poison the state later.
//!
//! A range is where the simulator is meant to work: a car, a road and a benchmark of this
//! kind, with room around the defaults for studies (a heavier car, more grip, a longer
//! episode). Every setting of [`SimConfig::to_json`](crate::SimConfig::to_json) has one
//! (a test checks the table covers them all); relations between settings (a minimum below
//! its maximum, the control step a whole number of physics steps, the car narrower than the
//! road) are checked where the settings live. `docs/benchmark.md` lists the table.

use crate::error::{Result, SimError};
use serde_json::Value;

/// A setting's valid values: finite and within `[lo, hi]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    /// Dotted path of the setting (`timing.control_dt`), or the pinned scenario field.
    pub field: &'static str,
    /// Smallest valid value.
    pub lo: f64,
    /// Largest valid value.
    pub hi: f64,
}

const fn r(field: &'static str, lo: f64, hi: f64) -> Range {
    Range { field, lo, hi }
}

const PI: f64 = std::f64::consts::PI;

/// Every setting's range. The tire's Magic Formula coefficients are dimensionless shape
/// factors, ranged wide around CommonRoad's set. Positions (the plate, the obstacles) stay
/// within 10 km and an episode within 1,000 s, inside the road edges' reach
/// (`world::EDGE_REACH`, 100 km), so the rays always see the edges.
pub const SETTINGS: &[Range] = &[
    r("reward.acceleration", 0.01, 100.0),
    r("reward.aux_weight", 0.0, 100.0),
    r("reward.cross_track", 0.01, 100.0),
    r("reward.progress_weight", 0.0, 100.0),
    r("reward.safe_distance", 0.01, 100.0),
    r("reward.safe_weight", 0.0, 100.0),
    r("reward.side_slip", 0.001, PI),
    r("reward.steer_rate", 0.01, 1000.0),
    r("reward.terminal_reward", 0.0, 10_000.0),
    r("road.friction", 0.05, 1.5),
    r("road.lane_width", 2.0, 6.0),
    r("road.lanes", 2.0, 101.0),
    r("scenario.initial_speed", 0.1, 40.0),
    r("scenario.kick_duration", 0.01, 1.0),
    r("scenario.kick_impulse_max", 0.0, 5000.0),
    r("scenario.kick_impulse_min", 0.0, 5000.0),
    r("scenario.kick_plate_x", 0.0, 1e4),
    r("scenario.obstacle_distance_max", 0.0, 1e4),
    r("scenario.obstacle_distance_min", 0.0, 1e4),
    r("scenario.obstacle_length", 0.5, 20.0),
    r("scenario.obstacle_width", 0.5, 6.0),
    r("scenario.second_obstacle_probability", 0.0, 1.0),
    r("sensor.max_range", 1.0, 1000.0),
    r("sensor.num_rays", 1.0, 1000.0),
    r("sensor.ray_spacing", 1e-4, 0.1),
    r("termination.grip_side_slip", 0.0, 0.5),
    r("termination.grip_steps", 1.0, 1e7),
    r("termination.spin_side_slip", 0.05, PI),
    r("termination.stall_speed", 0.01, 10.0),
    r("termination.stall_time", 0.05, 1000.0),
    r("termination.timeout", 0.05, 1000.0),
    r("timing.control_dt", 1e-4, 0.2),
    r("timing.physics_dt", 1e-4, 0.005),
    r("vehicle.aero.air_density", 0.0, 5.0),
    r("vehicle.aero.drag_area", 0.0, 5.0),
    r("vehicle.chassis.cg_height", 0.1, 2.0),
    r("vehicle.chassis.cg_to_front_axle", 0.3, 3.0),
    r("vehicle.chassis.cg_to_rear_axle", 0.3, 3.0),
    r("vehicle.chassis.length", 1.0, 10.0),
    r("vehicle.chassis.mass", 200.0, 5000.0),
    r("vehicle.chassis.roll_stiffness_front_share", 0.0, 1.0),
    r("vehicle.chassis.track_front", 0.5, 3.0),
    r("vehicle.chassis.track_rear", 0.5, 3.0),
    r("vehicle.chassis.width", 0.5, 3.0),
    r("vehicle.chassis.yaw_inertia", 100.0, 20_000.0),
    r("vehicle.powertrain.brake_front_share", 0.0, 1.0),
    r("vehicle.powertrain.max_brake_torque", 0.0, 20_000.0),
    r("vehicle.powertrain.max_drive_power", 0.0, 1e6),
    r("vehicle.powertrain.max_drive_torque", 0.0, 20_000.0),
    r("vehicle.powertrain.rolling_resistance", 0.0, 0.1),
    r("vehicle.slip.rest_speed", 0.0, 0.5),
    r("vehicle.slip.speed_floor", 0.1, 10.0),
    r("vehicle.steering.max_rate", 0.1, 50.0),
    r("vehicle.steering.max_wheel_angle", 0.1, 20.0),
    r("vehicle.steering.ratio", 1.0, 50.0),
    r("vehicle.tire.p_cx1", 0.1, 2.0),
    r("vehicle.tire.p_cy1", 0.1, 2.0),
    r("vehicle.tire.p_dx1", 0.1, 3.0),
    r("vehicle.tire.p_dx3", -10.0, 10.0),
    r("vehicle.tire.p_dy1", 0.1, 3.0),
    r("vehicle.tire.p_dy3", -10.0, 10.0),
    r("vehicle.tire.p_ex1", -10.0, 1.0),
    r("vehicle.tire.p_ey1", -10.0, 1.0),
    r("vehicle.tire.p_hx1", -0.1, 0.1),
    r("vehicle.tire.p_hy1", -0.1, 0.1),
    r("vehicle.tire.p_hy3", -1.0, 1.0),
    r("vehicle.tire.p_kx1", 1.0, 100.0),
    r("vehicle.tire.p_ky1", -100.0, -1.0),
    r("vehicle.tire.p_vx1", -0.5, 0.5),
    r("vehicle.tire.p_vy1", -0.5, 0.5),
    r("vehicle.tire.p_vy3", -5.0, 5.0),
    r("vehicle.tire.r_bx1", 0.0, 50.0),
    r("vehicle.tire.r_bx2", -50.0, 50.0),
    r("vehicle.tire.r_by1", 0.0, 50.0),
    r("vehicle.tire.r_by2", -50.0, 50.0),
    r("vehicle.tire.r_by3", -1.0, 1.0),
    r("vehicle.tire.r_cx1", 0.1, 2.0),
    r("vehicle.tire.r_cy1", 0.1, 2.0),
    r("vehicle.tire.r_ex1", -10.0, 1.0),
    r("vehicle.tire.r_ey1", -10.0, 1.0),
    r("vehicle.tire.r_hx1", -0.1, 0.1),
    r("vehicle.tire.r_hy1", -0.1, 0.1),
    r("vehicle.tire.r_vy1", -1.0, 1.0),
    r("vehicle.tire.r_vy3", -5.0, 5.0),
    r("vehicle.tire.r_vy4", 0.0, 100.0),
    r("vehicle.tire.r_vy5", -10.0, 10.0),
    r("vehicle.tire.r_vy6", -50.0, 50.0),
    r("vehicle.wheel.radius", 0.1, 1.0),
    r("vehicle.wheel.spin_inertia", 0.1, 20.0),
];

/// The pinned scenario values' ranges (`ScenarioPin`); lanes are checked against the road.
pub const PINS: &[Range] = &[r("kick_impulse", -5000.0, 5000.0), r("obstacles[].distance", 0.0, 1e4)];

/// The range of `field` in `table`.
pub fn range(table: &[Range], field: &str) -> Option<Range> {
    table.iter().copied().find(|r| r.field == field)
}

impl Range {
    /// Why `value` is not valid here, or `None` where it is.
    pub fn violation(&self, value: f64) -> Option<String> {
        if value.is_finite() && (self.lo..=self.hi).contains(&value) {
            None
        } else {
            Some(format!("must be within [{}, {}], got {value}", self.lo, self.hi))
        }
    }
}

/// Checks every numeric leaf of a full settings object (`SimConfig::to_json`) against
/// [`SETTINGS`]; the error names the first setting out of its range (the table's order).
pub fn check_settings(settings: &Value) -> Result<()> {
    for range in SETTINGS {
        let value = range.field.split('.').try_fold(settings, |v, key| v.get(key)).and_then(Value::as_f64);
        let Some(value) = value else {
            return Err(SimError::InvalidConfig { field: range.field.into(), reason: "is missing".into() });
        };
        if let Some(reason) = range.violation(value) {
            return Err(SimError::InvalidConfig { field: range.field.into(), reason });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::SimConfig;

    fn leaves(v: &Value, path: &str, out: &mut Vec<String>) {
        match v {
            Value::Object(map) => {
                for (k, v) in map {
                    leaves(v, &if path.is_empty() { k.clone() } else { format!("{path}.{k}") }, out)
                }
            }
            Value::Number(_) => out.push(path.to_string()),
            _ => {}
        }
    }

    #[test]
    fn every_numeric_setting_has_a_range_and_every_range_a_setting() {
        let mut found = Vec::new();
        leaves(&SimConfig::default().to_json(), "", &mut found);
        let table: Vec<String> = SETTINGS.iter().map(|r| r.field.to_string()).collect();
        found.sort();
        let mut sorted = table.clone();
        sorted.sort();
        assert_eq!(found, sorted);
        assert_eq!(table, sorted, "the table is in alphabetical order");
    }

    #[test]
    fn the_defaults_lie_inside_their_ranges() {
        check_settings(&SimConfig::default().to_json()).unwrap();
    }

    #[test]
    fn an_out_of_range_value_names_the_setting_its_value_and_its_range() {
        let mut json = SimConfig::default().to_json();
        json["timing"]["control_dt"] = 1e9.into();
        let e = check_settings(&json).unwrap_err().to_string();
        assert_eq!(e, "invalid setting `timing.control_dt`: must be within [0.0001, 0.2], got 1000000000");
    }
}
