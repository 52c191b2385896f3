//! Contract: the reward is the paper's, term by term, against hand-computed values:
//! r(x; x̄) = 2·0.5^(|x|/x̄) − 1 and R_tot = −0.8·R_safe + 0.2·R_prog + 0.2·R_aux + R_term.

mod common;
use vehicle_sim::reward::{shaped, RewardInputs, RewardParams, RewardTerms};
use vehicle_sim::SimConfig;

#[test]
fn shaping_function_values() {
    assert_eq!(shaped(0.0, 5.0), 1.0);
    assert!(shaped(5.0, 5.0).abs() < 1e-15);
    assert!((shaped(-10.0, 5.0) + 0.5).abs() < 1e-15);
    assert!(shaped(1e6, 1.0) >= -1.0 && shaped(20.0, 5.0) > -1.0);
}

#[test]
fn total_reward_by_hand() {
    let p = RewardParams::default();
    let m = RewardInputs {
        min_ray_distance: 10.0,
        progress: 1.0,
        cross_track: 3.5,
        acceleration: 0.0,
        side_slip: -20f64.to_radians(),
        mean_steer_rate: 0.0,
        terminal: 0.0,
    };
    let t = RewardTerms::new(&p, &m);
    assert!((t.safe - (-0.5)).abs() < 1e-12);
    // aux = mean(0, 1, 0, 1) = 0.5
    assert!((t.aux - 0.5).abs() < 1e-12);
    let total = -0.8 * -0.5 + 0.2 * 1.0 + 0.2 * 0.5;
    assert!((t.total(&p) - total).abs() < 1e-12);
}

#[test]
fn step_reward_matches_its_terms() {
    let config = SimConfig::default();
    let mut env = common::env_with(config.clone(), &common::pin(0.0, &[]));
    let x0 = env.vehicle().x;
    let step = env.step([0.0, 0.0]).unwrap();
    // Progress is the distance along the lane; rays at ±44.5° meet the edges first.
    assert!((step.terms.progress - (env.vehicle().x - x0)).abs() < 1e-12);
    let min_ray = env.observation()[8..].iter().fold(f32::INFINITY, |m, &d| m.min(d));
    assert!((step.terms.safe - shaped(f64::from(min_ray), 5.0)).abs() < 1e-12);
    assert!((step.reward - step.terms.total(&config.reward)).abs() < 1e-12);
}
