//! One configuration for the whole benchmark, its validation, and nested overrides.
//!
//! `SimConfig::default()` is the benchmark. Overrides are a JSON object shaped like
//! [`SimConfig::to_json`]'s output, merged key by key into the defaults; an unknown
//! key or a value of the wrong kind is an error naming its dotted path.

use crate::benchmark::Benchmark;
use crate::error::{invalid, Result, SimError};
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
        let config: Self = serde_path_to_error::deserialize(merged)
            .map_err(|e| SimError::InvalidConfig { field: e.path().to_string(), reason: e.inner().to_string() })?;
        config.validate()?;
        Ok(Self { benchmark, ..config })
    }

    /// Checks every setting: each against its range (`crate::ranges`), then the relations
    /// between them; the error names the first bad one.
    pub fn validate(&self) -> Result<()> {
        crate::ranges::check_settings(&self.to_json())?;
        let c = &self.vehicle.chassis;
        if c.length < c.wheelbase() {
            return Err(invalid("vehicle.chassis.length", "must be at least the wheelbase"));
        }
        if c.width >= self.road.lane_width * self.road.lanes as f64 {
            return Err(invalid("road.lane_width", "the road must be wider than the car"));
        }
        self.scenario.validate(&self.road)?;
        self.sensor.validate()?;
        self.termination.validate()?;
        let ratio = self.timing.control_dt / self.timing.physics_dt;
        if ratio < 1.0 || (ratio - ratio.round()).abs() > 1e-6 {
            return Err(invalid("timing.control_dt", "must be a whole multiple of timing.physics_dt"));
        }
        Ok(())
    }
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
