//! Contract: each outcome is detected in a scripted scenario, with the paper's
//! terminal reward: collision (−50), off-road (−50), spin (−50), stalled (−50),
//! success (+50) and the 30 s timeout (truncation, no terminal reward). Benchmark v2:
//! a car standing past every obstacle is in grip and succeeds; one standing before an
//! obstacle stalls.

mod common;
use vehicle_sim::controller::CounterSteer;
use vehicle_sim::{Benchmark, Outcome, SimConfig};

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
    // Success needs 100 grip steps after the kick (the rear axle reaches the plate
    // at 1.5 m in the fourth step) and the obstacle passed.
    assert!(env.steps() >= 100 + 4);
    let c = env.config();
    let rear = env.vehicle().x - 0.5 * c.vehicle.chassis.length;
    assert!(rear > c.scenario.kick_plate_x + 40.0 + c.scenario.obstacle_length);
}

#[test]
fn braking_to_a_stop_before_the_obstacle_stalls() {
    let config = SimConfig::default();
    let mut env = common::env_with(config.clone(), &common::pin(0.0, &[(60.0, 1)]));
    let mut stopped_at = None;
    let last = common::run(&mut env, 600, |e| {
        if stopped_at.is_none() && e.vehicle().speed() < config.termination.stall_speed {
            stopped_at = Some(e.steps());
        }
        [-1.0, 0.0]
    });
    assert_eq!(last.outcome, Outcome::Stalled);
    assert_eq!(last.terms.terminal, -50.0);
    assert!(last.outcome.is_terminal());
    // 2 s (40 steps, the first the one that ended below 1 m/s) then the end, at rest
    // exactly: no speed decaying through subnormals.
    assert_eq!(env.steps() - stopped_at.unwrap() + 1, 40);
    let s = env.vehicle();
    assert_eq!((s.vx, s.vy, s.yaw_rate), (0.0, 0.0, 0.0));
    assert!(s.wheel_speed.iter().all(|&w| w == 0.0));
}

#[test]
fn a_car_at_rest_past_every_obstacle_succeeds() {
    // No kick, an obstacle in the next lane 13 m beyond the plate, full brake from the
    // start: the car passes it while braking (a stop takes about 42 m) and comes to
    // rest. With a grip streak of 150 steps asked for, it stands for dozens of steps
    // before the streak is complete, then succeeds standing, with the +50.
    let mut config = SimConfig::default();
    config.termination.grip_steps = 150;
    let mut env = common::env_with(config.clone(), &common::pin(0.0, &[(13.0, 2)]));
    let mut rest_at = None;
    let last = common::run(&mut env, 700, |e| {
        if rest_at.is_none() && e.vehicle().speed() == 0.0 {
            rest_at = Some(e.steps());
        }
        [-1.0, 0.0]
    });
    assert_eq!(last.outcome, Outcome::Success);
    assert_eq!(last.terms.terminal, 50.0);
    assert_eq!(env.vehicle().speed(), 0.0);
    let rest_at = rest_at.expect("the car came to rest");
    assert!(rest_at + 20 < env.steps() && env.steps() <= 154, "rest at step {rest_at}, success at {}", env.steps());
    // Braking to rest with the obstacle in the car's own lane 45 m ahead stalls
    // before it: standing before an obstacle is never a success.
    let mut env = common::env_with(config, &common::pin(0.0, &[(45.0, 1)]));
    let last = common::run(&mut env, 600, |_| [-0.5, 0.0]);
    assert_eq!(last.outcome, Outcome::Stalled);
}

#[test]
fn the_time_limit_truncates_without_terminal_reward() {
    // Under v2: v3's grip window would end this car (past the no obstacles from the
    // start, never in grip) long before the limit (tests/grip_window.rs).
    let mut config = SimConfig::of(Benchmark::V2);
    // Grip never counts: every step is a slide by this threshold.
    config.termination.grip_side_slip = 0.0;
    let mut env = common::env_with(config, &common::pin(0.0, &[]));
    let last = common::run(&mut env, 700, |_| [0.0, 0.0]);
    assert_eq!(last.outcome, Outcome::Timeout);
    assert_eq!(last.terms.terminal, 0.0);
    assert_eq!(env.steps(), 600);
    assert!(!last.outcome.is_terminal());
}
