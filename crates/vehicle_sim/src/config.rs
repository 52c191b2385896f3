//! One configuration for the whole benchmark, its validation, and nested overrides.
//!
//! `SimConfig::default()` is the benchmark. Overrides are a JSON object shaped like
//! [`SimConfig::to_json`]'s output, merged key by key into the defaults; an unknown
//! key or a value of the wrong kind is an error naming its dotted path.

use crate::benchmark::Benchmark;
use crate::error::{invalid, non_negative, positive, within, Result, SimError};
use crate::outcome::TerminationParams;
use crate::reward::RewardParams;
use crate::road::RoadParams;
use crate::scenario::ScenarioParams;
use crate::sensor::SensorParams;
use crate::vehicle::VehicleParams;
use serde::{Deserialize, Serialize};
use serde_json::Value;

/// Observation entries before the rays: β, v_long, a_long, a_lat, d, ψ, yaw rate, δ_sw.
pub const VEHICLE_STATE_SIZE: usize = 8;
/// Action entries: pedal, steering-wheel rate.
pub const ACTION_SIZE: usize = 2;

/// Time steps.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TimingParams {
    /// Physics sub-step [s]. Lowering it costs time proportionally; 1 ms is converged
    /// (see the sub-step convergence test).
    pub physics_dt: f64,
    /// Control period, one env step [s] (20 Hz); a whole number of sub-steps.
    pub control_dt: f64,
}

impl Default for TimingParams {
    fn default() -> Self {
        Self { physics_dt: 1e-3, control_dt: 0.05 }
    }
}

/// The whole benchmark configuration: the rules' version and the settings.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimConfig {
    /// The rules (v3 by default). Not a setting: it is not in [`SimConfig::to_json`]
    /// and no override reaches it; whoever makes a simulator names it.
    #[serde(skip)]
    pub benchmark: Benchmark,
    /// The car.
    pub vehicle: VehicleParams,
    /// The road.
    pub road: RoadParams,
    /// Scenario sampling.
    pub scenario: ScenarioParams,
    /// The ray sensor.
    pub sensor: SensorParams,
    /// Reward weights and requirements.
    pub reward: RewardParams,
    /// Termination thresholds.
    pub termination: TerminationParams,
    /// Time steps.
    pub timing: TimingParams,
}

impl SimConfig {
    /// Physics sub-steps per control step.
    pub fn substeps(&self) -> u32 {
        (self.timing.control_dt / self.timing.physics_dt).round() as u32
    }

    /// Length of the observation vector.
    pub fn observation_size(&self) -> usize {
        VEHICLE_STATE_SIZE + self.sensor.num_rays
    }

    /// The default settings under `benchmark`'s rules.
    pub fn of(benchmark: Benchmark) -> Self {
        Self { benchmark, ..Self::default() }
    }

    /// The settings as a JSON object (the override schema; the version is not in it).
    pub fn to_json(&self) -> Value {
        serde_json::to_value(self).expect("plain data serialises")
    }

    /// The default settings with `overrides` merged in, validated, under `benchmark`'s rules.
    pub fn from_overrides(benchmark: Benchmark, overrides: &Value) -> Result<Self> {
        if overrides.get("benchmark").is_some() {
            return Err(invalid(
                "benchmark",
                "is the rules' version, not a setting: choose it where the simulator is made",
            ));
        }
        let mut merged = Self::default().to_json();
        merge(&mut merged, overrides, "")?;
        let config: Self = serde_json::from_value(merged)
            .map_err(|e| SimError::InvalidConfig { field: "config".into(), reason: e.to_string() })?;
        config.validate()?;
        Ok(Self { benchmark, ..config })
    }

    /// Checks every setting; the error names the first bad one.
    pub fn validate(&self) -> Result<()> {
        validate_vehicle(&self.vehicle)?;
        if self.road.lanes < 2 {
            return Err(invalid("road.lanes", format!("must be at least 2, got {}", self.road.lanes)));
        }
        positive("road.lane_width", self.road.lane_width)?;
        if self.vehicle.chassis.width >= self.road.lane_width * self.road.lanes as f64 {
            return Err(invalid("road.lane_width", "the road must be wider than the car"));
        }
        positive("road.friction", self.road.friction)?;
        self.scenario.validate(&self.road)?;
        self.sensor.validate()?;
        self.reward.validate()?;
        self.termination.validate()?;
        positive("timing.physics_dt", self.timing.physics_dt)?;
        positive("timing.control_dt", self.timing.control_dt)?;
        if self.timing.physics_dt > 0.005 {
            return Err(invalid("timing.physics_dt", "must be <= 5 ms for the tire dynamics to stay resolved"));
        }
        let ratio = self.timing.control_dt / self.timing.physics_dt;
        if ratio < 1.0 || (ratio - ratio.round()).abs() > 1e-6 {
            return Err(invalid("timing.control_dt", "must be a whole multiple of timing.physics_dt"));
        }
        Ok(())
    }
}

fn validate_vehicle(v: &VehicleParams) -> Result<()> {
    let c = &v.chassis;
    positive("vehicle.chassis.mass", c.mass)?;
    positive("vehicle.chassis.yaw_inertia", c.yaw_inertia)?;
    positive("vehicle.chassis.cg_to_front_axle", c.cg_to_front_axle)?;
    positive("vehicle.chassis.cg_to_rear_axle", c.cg_to_rear_axle)?;
    positive("vehicle.chassis.cg_height", c.cg_height)?;
    positive("vehicle.chassis.track_front", c.track_front)?;
    positive("vehicle.chassis.track_rear", c.track_rear)?;
    positive("vehicle.chassis.width", c.width)?;
    if c.length < c.wheelbase() {
        return Err(invalid("vehicle.chassis.length", "must be at least the wheelbase"));
    }
    within("vehicle.chassis.roll_stiffness_front_share", c.roll_stiffness_front_share, 0.0, 1.0)?;
    positive("vehicle.wheel.radius", v.wheel.radius)?;
    positive("vehicle.wheel.spin_inertia", v.wheel.spin_inertia)?;
    let t = &v.tire;
    positive("vehicle.tire.p_dx1", t.p_dx1)?;
    positive("vehicle.tire.p_dy1", t.p_dy1)?;
    positive("vehicle.tire.p_kx1", t.p_kx1)?;
    if !(t.p_ky1.is_finite() && t.p_ky1 < 0.0) {
        return Err(invalid("vehicle.tire.p_ky1", "must be negative (the lateral force opposes the slip angle)"));
    }
    within("vehicle.tire.p_cx1", t.p_cx1, 1e-3, 2.0)?;
    within("vehicle.tire.p_cy1", t.p_cy1, 1e-3, 2.0)?;
    within("vehicle.tire.p_ex1", t.p_ex1, -10.0, 1.0)?;
    within("vehicle.tire.p_ey1", t.p_ey1, -10.0, 1.0)?;
    for (name, value) in serde_json::to_value(t).expect("plain data").as_object().expect("struct") {
        if !value.as_f64().is_some_and(f64::is_finite) {
            return Err(invalid(&format!("vehicle.tire.{name}"), "must be finite"));
        }
    }
    let p = &v.powertrain;
    non_negative("vehicle.powertrain.max_drive_torque", p.max_drive_torque)?;
    non_negative("vehicle.powertrain.max_drive_power", p.max_drive_power)?;
    non_negative("vehicle.powertrain.max_brake_torque", p.max_brake_torque)?;
    within("vehicle.powertrain.brake_front_share", p.brake_front_share, 0.0, 1.0)?;
    non_negative("vehicle.powertrain.rolling_resistance", p.rolling_resistance)?;
    positive("vehicle.steering.max_wheel_angle", v.steering.max_wheel_angle)?;
    positive("vehicle.steering.ratio", v.steering.ratio)?;
    positive("vehicle.steering.max_rate", v.steering.max_rate)?;
    non_negative("vehicle.aero.air_density", v.aero.air_density)?;
    non_negative("vehicle.aero.drag_area", v.aero.drag_area)?;
    positive("vehicle.slip.speed_floor", v.slip.speed_floor)?;
    non_negative("vehicle.slip.rest_speed", v.slip.rest_speed)
}

/// Merges `patch` into `base` in place, checking keys and value kinds against it.
fn merge(base: &mut Value, patch: &Value, path: &str) -> Result<()> {
    let here = |key: &str| if path.is_empty() { key.to_string() } else { format!("{path}.{key}") };
    match (base, patch) {
        (Value::Object(b), Value::Object(p)) => {
            for (key, value) in p {
                let slot = b.get_mut(key).ok_or_else(|| SimError::UnknownSetting { field: here(key) })?;
                merge(slot, value, &here(key))?;
            }
            Ok(())
        }
        (Value::Object(_), other) => Err(invalid(path, format!("expected a table of settings, got {other}"))),
        (b, p) => {
            let fits = match &*b {
                Value::Bool(_) => p.is_boolean(),
                Value::Number(n) if n.is_u64() => p.is_u64(),
                Value::Number(_) => p.is_number(),
                // Optional settings (`None` by default) take a whole number or null.
                Value::Null => p.is_null() || p.is_u64(),
                _ => false,
            };
            if !fits {
                return Err(invalid(path, format!("has the wrong kind of value: {p} (default {b})")));
            }
            *b = p.clone();
            Ok(())
        }
    }
}
