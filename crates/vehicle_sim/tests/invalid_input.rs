//! Contract: invalid settings, scenarios and actions are errors that name what is
//! wrong; nothing panics on user input and a rejected step changes nothing.

use serde_json::json;
use vehicle_sim::{BatchSim, Benchmark, Env, ObstaclePlacement, ScenarioPin, SimConfig, SimError, StepBuffers};

fn field_of(overrides: serde_json::Value) -> String {
    match SimConfig::from_overrides(Benchmark::DEFAULT, &overrides) {
        Err(SimError::InvalidConfig { field, .. }) | Err(SimError::UnknownSetting { field }) => field,
        other => panic!("{overrides} was accepted: {other:?}"),
    }
}

#[test]
fn invalid_settings_name_their_field() {
    assert_eq!(field_of(json!({"road": {"lanes": 1}})), "road.lanes");
    assert_eq!(
        field_of(json!({"scenario": {"second_obstacle_probability": 1.5}})),
        "scenario.second_obstacle_probability"
    );
    assert_eq!(field_of(json!({"road": {"friction": 0.0}})), "road.friction");
    assert_eq!(field_of(json!({"road": {"friction": -1.0}})), "road.friction");
    assert_eq!(field_of(json!({"timing": {"physics_dt": 0.0}})), "timing.physics_dt");
    assert_eq!(field_of(json!({"timing": {"control_dt": 0.0505}})), "timing.control_dt");
    assert_eq!(field_of(json!({"scenario": {"initial_speed": -3.0}})), "scenario.initial_speed");
    assert_eq!(field_of(json!({"scenario": {"kick_impulse_min": 2000.0}})), "scenario.kick_impulse_min");
    assert_eq!(field_of(json!({"vehicle": {"chassis": {"mass": 0.0}}})), "vehicle.chassis.mass");
    assert_eq!(field_of(json!({"road": {"frction": 0.5}})), "road.frction");
    assert_eq!(field_of(json!({"road": {"lanes": "three"}})), "road.lanes");
    assert_eq!(field_of(json!({"road": {"lanes": 2.5}})), "road.lanes");
    assert_eq!(field_of(json!({"road": 3})), "road");
    let message =
        SimConfig::from_overrides(Benchmark::DEFAULT, &json!({"road": {"lanes": 1}})).unwrap_err().to_string();
    assert_eq!(message, "invalid setting `road.lanes`: must be within [2, 101], got 1");
    // The version is a rule set, not a setting: no override reaches it.
    assert_eq!(field_of(json!({"benchmark": "v2"})), "benchmark");
    let message = Benchmark::parse("v9").unwrap_err().to_string();
    assert!(message.contains("v2, v3"), "{message}");
}

#[test]
fn valid_overrides_merge_into_the_defaults() {
    let c =
        SimConfig::from_overrides(Benchmark::DEFAULT, &json!({"road": {"friction": 1.0}, "scenario": {"ego_lane": 0}}))
            .unwrap();
    assert_eq!(c.road.friction, 1.0);
    assert_eq!(c.scenario.ego_lane, Some(0));
    assert_eq!(c.road.lanes, 3);
    assert_eq!(c.vehicle, SimConfig::default().vehicle);
    // The JSON form round-trips: it is the override schema.
    assert_eq!(
        SimConfig::from_overrides(Benchmark::DEFAULT, &SimConfig::default().to_json()).unwrap(),
        SimConfig::default()
    );
}

#[test]
fn invalid_pins_name_the_env_and_element() {
    let mut sim = BatchSim::new(2, 0, SimConfig::default()).unwrap();
    let mut obs = vec![0.0; 2 * 98];
    let bad = |obstacles: Vec<ObstaclePlacement>| ScenarioPin { obstacles: Some(obstacles), ..Default::default() };
    let cases = [
        (bad(vec![ObstaclePlacement { distance: 40.0, lane: 3 }]), "obstacles[0].lane"),
        (
            bad(vec![ObstaclePlacement { distance: 40.0, lane: 0 }, ObstaclePlacement { distance: 50.0, lane: 0 }]),
            "obstacles[1].lane",
        ),
        (bad(vec![ObstaclePlacement { distance: f64::NAN, lane: 0 }]), "obstacles[0].distance"),
        (bad((0..3).map(|lane| ObstaclePlacement { distance: 40.0, lane }).collect()), "obstacles"),
        (ScenarioPin { kick_impulse: Some(f64::INFINITY), ..Default::default() }, "kick_impulse"),
        (ScenarioPin { ego_lane: Some(7), ..Default::default() }, "ego_lane"),
    ];
    for (pin, expected) in cases {
        match sim.reset(None, Some(vec![None, Some(pin)]), &mut obs) {
            Err(SimError::InvalidScenario { env: Some(1), field, .. }) => assert_eq!(field, expected),
            other => panic!("expected an error on {expected}: {other:?}"),
        }
    }
    assert!(matches!(
        sim.reset(None, Some(vec![None]), &mut obs),
        Err(SimError::ShapeMismatch { what: "scenarios", .. })
    ));
}

#[test]
fn non_finite_actions_are_refused_before_anything_moves() {
    let mut sim = BatchSim::new(3, 0, SimConfig::default()).unwrap();
    let mut buf = StepBuffers::new(3, 98);
    let before = sim.snapshot();
    let err = sim.step(&[0.0, 0.0, 0.0, 0.0, 0.0, f32::NAN], &mut buf.outputs()).unwrap_err();
    assert_eq!(err, SimError::NonFiniteAction { env: 2, component: 1 });
    assert!(err.to_string().contains("env 2"));
    let err = sim.step(&[f32::INFINITY, 0.0, 0.0, 0.0, 0.0, 0.0], &mut buf.outputs()).unwrap_err();
    assert_eq!(err, SimError::NonFiniteAction { env: 0, component: 0 });
    assert!(matches!(sim.step(&[0.0; 4], &mut buf.outputs()), Err(SimError::ShapeMismatch { what: "actions", .. })));
    // Nothing moved: stepping both on gives the same.
    let mut fresh = BatchSim::new(3, 0, SimConfig::default()).unwrap();
    fresh.restore(&before).unwrap();
    let mut b2 = StepBuffers::new(3, 98);
    sim.step(&[0.5; 6], &mut buf.outputs()).unwrap();
    fresh.step(&[0.5; 6], &mut b2.outputs()).unwrap();
    assert_eq!(buf, b2);
    let mut env = Env::new(SimConfig::default(), 0, 4).unwrap();
    assert_eq!(env.step([f32::NAN, 0.0]).unwrap_err(), SimError::NonFiniteAction { env: 4, component: 0 });
}

#[test]
fn zero_envs_or_threads_are_errors() {
    assert!(matches!(BatchSim::new(0, 0, SimConfig::default()), Err(SimError::InvalidConfig { .. })));
    assert!(BatchSim::new(1, 0, SimConfig::default()).unwrap().with_threads(0).is_err());
}
