//! Contract: the integrator is stable over the whole speed range. Full throttle from
//! standstill to 40 m/s spins the rear wheels without chatter or NaN: the car speeds
//! up monotonically, the driven wheels turn faster than the road (positive slip) and
//! the traction stays within the rear tires' friction.

use vehicle_sim::chassis::GRAVITY;
use vehicle_sim::vehicle::{DriverInput, VehicleState};
use vehicle_sim::SimConfig;

#[test]
fn full_throttle_from_standstill_to_40_m_per_s() {
    let config = SimConfig::default();
    let v = &config.vehicle;
    let dt = config.timing.physics_dt;
    let mut s = VehicleState::rolling(0.0, 0.0, 0.0, v.wheel.radius);
    let input = DriverInput { pedal: 1.0, steer_rate: 0.0 };
    let peak = v.tire.peak_friction(config.road.friction);
    let mut t = 0.0;
    let mut prev = 0.0;
    while s.vx < 40.0 {
        s.substep(v, input, 0.0, config.road.friction, dt);
        t += dt;
        assert!(s.vx.is_finite() && s.wheel_speed.iter().all(|w| w.is_finite()));
        assert!(s.vx >= prev - 1e-12, "slowed at t = {t}: {} -> {}", prev, s.vx);
        assert!(s.a_long <= peak * GRAVITY * 1.0001, "a_long {} beyond friction", s.a_long);
        if s.vx > 1.0 {
            let rear = 0.5 * (s.wheel_speed[2] + s.wheel_speed[3]) * v.wheel.radius;
            assert!(rear > s.vx, "driven wheels not slipping forward at {} m/s", s.vx);
        }
        assert!(s.y.abs() < 1e-9 && s.yaw.abs() < 1e-9, "a straight launch turned");
        prev = s.vx;
        assert!(t < 60.0, "never reached 40 m/s (at {} m/s)", s.vx);
    }
    // The front wheels roll freely, close to road speed.
    let front = s.wheel_speed[0] * v.wheel.radius;
    assert!((front - s.vx).abs() < 0.01 * s.vx, "front wheel {front} vs road {}", s.vx);
}
