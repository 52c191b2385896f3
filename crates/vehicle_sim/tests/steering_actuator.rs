//! Contract: the steering actuator obeys its limits. The steering-wheel rate never
//! exceeds 700°/s whatever the action, the angle stops at ±450° (road wheels ±37°),
//! and out-of-range actions are clipped, not rejected.

mod common;
use vehicle_sim::SimConfig;

#[test]
fn steering_rate_and_angle_are_bounded() {
    let config = SimConfig::default();
    let st = &config.vehicle.steering;
    assert!((st.max_wheel_angle.to_degrees() - 450.0).abs() < 1e-9);
    assert!((st.road_wheel_angle(st.max_wheel_angle).to_degrees() - 37.0).abs() < 1e-9);
    let mut env = common::env_with(config.clone(), &common::pin(0.0, &[]));
    let dt = config.timing.control_dt;
    let mut prev = env.vehicle().steer_wheel_angle;
    // Full rate left for 1 s: 700°/s × 0.05 s per step until the stop at 450°.
    for i in 0..20 {
        env.step([0.0, 5.0]).unwrap(); // clipped to 1
        let angle = env.vehicle().steer_wheel_angle;
        let rate = (angle - prev) / dt;
        assert!(rate <= st.max_rate * (1.0 + 1e-12), "rate {} °/s", rate.to_degrees());
        let expected = (st.max_rate * dt * f64::from(i + 1)).min(st.max_wheel_angle);
        assert!((angle - expected).abs() < 1e-9, "step {i}: {} vs {}", angle.to_degrees(), expected.to_degrees());
        prev = angle;
    }
    assert!((env.vehicle().steer_wheel_angle - st.max_wheel_angle).abs() < 1e-12);
    // Half rate right: 350°/s.
    env.step([0.0, -0.5]).unwrap();
    let angle = env.vehicle().steer_wheel_angle;
    assert!(((prev - angle) / dt - 0.5 * st.max_rate).abs() < 1e-9);
    for _ in 0..40 {
        env.step([0.0, -1.0]).unwrap();
        assert!(env.vehicle().steer_wheel_angle >= -st.max_wheel_angle);
    }
    assert!((env.vehicle().steer_wheel_angle + st.max_wheel_angle).abs() < 1e-12);
    // The observation reports the steering-wheel angle in radians.
    assert!((f64::from(env.observation()[7]) + st.max_wheel_angle).abs() < 1e-6);
}
