//! Contract: a full brake from 70 km/h stops the car within the friction bound —
//! no shorter than v²/(2·μ_peak·g), no longer than twice that — its wheels never
//! turn backwards, and once stopped with the brake held it stays still, without
//! chatter and without NaN.

mod common;
use vehicle_sim::chassis::GRAVITY;
use vehicle_sim::SimConfig;

#[test]
fn full_brake_stops_within_friction_bounds_and_stays_still() {
    let config = SimConfig::default();
    let v0 = config.scenario.initial_speed;
    let peak = config.vehicle.tire.peak_friction(config.road.friction);
    let bound = v0 * v0 / (2.0 * peak * GRAVITY);
    let mut env = common::env_with(config.clone(), &common::pin(0.0, &[]));
    let x0 = env.vehicle().x;
    let mut stop_x = None;
    for _ in 0..400 {
        env.step([-1.0, 0.0]).unwrap();
        let s = env.vehicle();
        assert!(s.wheel_speed.iter().all(|w| *w >= 0.0), "a wheel turned backwards: {:?}", s.wheel_speed);
        assert!(s.vx >= -1e-9, "the car reversed: {}", s.vx);
        assert!(s.x.is_finite() && s.speed().is_finite());
        if stop_x.is_none() && s.speed() < 1e-3 {
            stop_x = Some(s.x);
        }
    }
    let stop_x = stop_x.expect("the car stopped within 20 s");
    let distance = stop_x - x0;
    assert!(distance >= bound && distance <= 2.0 * bound, "stopped in {distance} m, bounds [{bound}, {}]", 2.0 * bound);
    // Held still: no creep, no chatter.
    let s = env.vehicle();
    assert!((s.x - stop_x).abs() < 1e-3, "crept {} m after stopping", s.x - stop_x);
    assert!(s.speed() < 1e-6 && s.wheel_speed.iter().all(|w| *w == 0.0), "moving at rest: {s:?}");
    assert!(s.yaw.abs() < 1e-9);
}
