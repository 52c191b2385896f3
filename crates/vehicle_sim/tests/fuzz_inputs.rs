//! Contract: no input panics, hangs or poisons the simulator. A seeded fuzz loop draws
//! settings overrides (one to four at a time, each across and beyond its range in
//! `vehicle_sim::ranges`: inside, at the ends, just outside, far outside, ±∞, NaN) and
//! pinned scenarios (kick impulses and obstacle distances likewise), mixed with random
//! actions: every draw is either refused with an error naming the field, or runs 600 steps
//! with every observation, reward and state finite.

use rand::{Rng, SeedableRng};
use serde_json::{json, Value};
use vehicle_sim::ranges::{Range, PINS, SETTINGS};
use vehicle_sim::{BatchSim, Benchmark, ObstaclePlacement, ScenarioPin, SimConfig, SimError, StepBuffers};

/// A value for `range`: inside it (`inside`), else anywhere: inside, at, near or far beyond its ends.
fn draw(range: &Range, inside: bool, rng: &mut impl Rng) -> f64 {
    let (lo, hi) = (range.lo, range.hi);
    let span = (hi - lo).max(1.0);
    match if inside { 0 } else { rng.random_range(0..10) } {
        1 => lo,
        5 => hi,
        2 => lo - 1e-3 * span,
        3 => hi + 1e-3 * span,
        4 => [1e30, -1e30, 1e12, -1e12, f64::INFINITY, f64::NEG_INFINITY, f64::NAN][rng.random_range(0..7)],
        _ => lo + (hi - lo) * rng.random::<f64>(),
    }
}

fn set(overrides: &mut Value, field: &str, value: Value) {
    let mut at = overrides;
    let keys: Vec<&str> = field.split('.').collect();
    for key in &keys[..keys.len() - 1] {
        at = at.as_object_mut().unwrap().entry(key.to_string()).or_insert_with(|| json!({}));
    }
    at[keys[keys.len() - 1]] = value;
}

/// The value as JSON takes it: whole-number settings as integers, non-finite ones (which
/// JSON cannot hold) as the largest float, so that they still reach the range check.
fn as_json(field: &str, value: f64) -> Value {
    let integer = matches!(field, "road.lanes" | "sensor.num_rays" | "termination.grip_steps");
    if integer && (0.0..1e15).contains(&value) {
        json!(value.round() as u64)
    } else if value.is_finite() {
        json!(value)
    } else {
        json!(f64::MAX.copysign(if value.is_nan() { 1.0 } else { value }))
    }
}

fn runs_finite(mut sim: BatchSim, pins: Vec<Option<ScenarioPin>>, rng: &mut impl Rng) -> Result<(), SimError> {
    let n = sim.num_envs();
    let mut buf = StepBuffers::new(n, sim.observation_size());
    sim.reset(Some(7), Some(pins), &mut buf.obs)?;
    for _ in 0..600 {
        let actions: Vec<f32> = (0..2 * n).map(|_| rng.random_range(-1.2..1.2)).collect();
        sim.step(&actions, &mut buf.outputs()).unwrap();
        let numbers = buf.obs.iter().chain(&buf.final_obs).chain(&buf.reward).chain(&buf.reward_terms);
        assert!(numbers.into_iter().all(|x| x.is_finite()), "a non-finite output");
        for e in sim.envs() {
            let s = e.vehicle();
            assert!(s.x.is_finite() && s.y.is_finite() && s.yaw.is_finite() && s.vx.is_finite());
            assert!(s.wheel_speed.iter().all(|w| w.is_finite()));
        }
    }
    Ok(())
}

#[test]
fn every_setting_and_pin_is_refused_by_name_or_runs_600_finite_steps() {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(2026);
    let (mut refused, mut ran) = (0, 0);
    for round in 0..400 {
        // Every other draw keeps each value inside its range: those must all run.
        let inside = round % 2 == 0;
        let mut overrides = json!({});
        let mut named = Vec::new();
        for _ in 0..rng.random_range(1..=4) {
            let range = &SETTINGS[rng.random_range(0..SETTINGS.len())];
            set(&mut overrides, range.field, as_json(range.field, draw(range, inside, &mut rng)));
            named.push(range.field);
        }
        let config = match SimConfig::from_overrides(Benchmark::V3, &overrides) {
            Ok(config) => config,
            Err(SimError::InvalidConfig { field, reason }) if !inside || !reason.contains("within") => {
                // A value out of its range names itself; a relation may name its partner.
                assert!(!reason.is_empty());
                assert!(!reason.contains("within") || named.contains(&field.as_str()), "{field}: {reason}");
                refused += 1;
                continue;
            }
            Err(other) => panic!("{overrides}: {other}"),
        };
        let sim = BatchSim::new(4, rng.random(), config).unwrap();
        let lanes = sim.config().road.lanes;
        let [kick, distance] = PINS else { unreachable!() };
        let pins = (0..4)
            .map(|i| {
                Some(ScenarioPin {
                    kick_impulse: Some(draw(kick, inside, &mut rng)),
                    obstacles: Some(vec![ObstaclePlacement {
                        distance: draw(distance, inside, &mut rng),
                        lane: i % lanes,
                    }]),
                    ego_lane: None,
                })
            })
            .collect();
        match runs_finite(sim, pins, &mut rng) {
            Ok(()) => ran += 1,
            Err(SimError::InvalidScenario { field, .. }) => {
                assert!(field == "kick_impulse" || field.starts_with("obstacles["), "{field}");
                refused += 1;
            }
            Err(other) => panic!("{overrides}: {other}"),
        }
    }
    assert!(ran > 60 && refused > 60, "{ran} ran, {refused} refused");
}
