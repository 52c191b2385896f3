//! Contract: each outcome is detected in a scripted scenario, with the paper's
//! terminal reward: collision (−50), off-road (−50), spin (−50), success (+50) and
//! the 30 s timeout (truncation, no terminal reward).

mod common;
use vehicle_sim::controller::CounterSteer;
use vehicle_sim::{Outcome, SimConfig};

#[test]
fn driving_straight_into_an_obstacle_is_a_collision() {
    let mut env = common::env_with(SimConfig::default(), &common::pin(0.0, &[(40.0, 1)]));
    let last = common::run(&mut env, 600, |_| [0.0, 0.0]);
    assert_eq!(last.outcome, Outcome::Collision);
    assert_eq!(last.terms.terminal, -50.0);
    // It ends at the obstacle's face: the front bumper reached x_kick + 40 m.
    let c = env.config();
    let front = env.vehicle().x + c.vehicle.chassis.cg_to_front_bumper();
    let face = c.scenario.kick_plate_x + 40.0;
    assert!(front >= face && front < face + 1.1, "front bumper at {front}, face at {face}");
}

#[test]
fn steering_off_the_road_is_offroad() {
    let mut env = common::env_with(SimConfig::default(), &common::pin(0.0, &[]));
    let last = common::run(&mut env, 600, |e| [0.0, if e.steps() < 3 { 0.6 } else { 0.0 }]);
    assert_eq!(last.outcome, Outcome::Offroad);
    assert_eq!(last.terms.terminal, -50.0);
    assert!(env.vehicle().y > 0.0);
}

#[test]
fn an_uncorrected_kick_is_a_spin() {
    let mut env = common::env_with(SimConfig::default(), &common::pin(1400.0, &[]));
    let last = common::run(&mut env, 600, |_| [0.0, 0.0]);
    assert_eq!(last.outcome, Outcome::Spin);
    assert!(f64::from(env.observation()[0]).abs() > 37f64.to_radians());
    assert_eq!(last.reward, last.terms.total(&env.config().reward));
}

#[test]
fn a_caught_kick_with_obstacles_passed_is_a_success() {
    let config = SimConfig::default();
    let mut env = common::env_with(config.clone(), &common::pin(900.0, &[(40.0, 2)]));
    let controller = CounterSteer::default();
    let last = common::run(&mut env, 600, |e| controller.act(e.observation(), &config.vehicle.steering));
    assert_eq!(last.outcome, Outcome::Success);
    assert_eq!(last.terms.terminal, 50.0);
    // Success needs 100 grip steps after the kick and the obstacle passed.
    assert!(env.steps() >= 100 + 17);
}

#[test]
fn a_car_that_stops_in_grip_succeeds_without_passing_obstacles() {
    let mut env = common::env_with(SimConfig::default(), &common::pin(0.0, &[(60.0, 0)]));
    let last = common::run(&mut env, 600, |_| [-1.0, 0.0]);
    assert_eq!(last.outcome, Outcome::Success);
    assert!(env.vehicle().speed() < 0.1);
}

#[test]
fn the_time_limit_truncates_without_terminal_reward() {
    let mut config = SimConfig::default();
    // Grip never counts: every step is a slide by this threshold.
    config.termination.grip_side_slip = 0.0;
    let mut env = common::env_with(config, &common::pin(0.0, &[]));
    let last = common::run(&mut env, 700, |_| [0.0, 0.0]);
    assert_eq!(last.outcome, Outcome::Timeout);
    assert_eq!(last.terms.terminal, 0.0);
    assert_eq!(env.steps(), 600);
    assert!(!last.outcome.is_terminal());
}
