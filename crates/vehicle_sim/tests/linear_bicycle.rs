//! Contract: in the linear range the double-track car agrees with the textbook linear
//! single-track (bicycle) model built from the same parameters: with axle cornering
//! stiffnesses C = |p_ky1|·F_z,axle the steady yaw rate is r = u·δ / (L + K·u²) and the
//! side slip β = l_r·r/u − m·u·r·l_f/(L·C_r), with K = m/L·(l_r/C_f − l_f/C_r) (zero
//! here: load-proportional cornering stiffness makes the linear car neutral).

use vehicle_sim::chassis::GRAVITY;
use vehicle_sim::vehicle::{DriverInput, VehicleState};
use vehicle_sim::SimConfig;

#[test]
fn steady_cornering_matches_the_linear_bicycle_model() {
    let mut config = SimConfig::default();
    // No drag or rolling resistance: the car holds its speed through the corner.
    config.vehicle.aero.drag_area = 0.0;
    config.vehicle.powertrain.rolling_resistance = 0.0;
    let v = &config.vehicle;
    let c = &v.chassis;
    let l = c.wheelbase();
    let c_f = v.tire.p_ky1.abs() * c.mass * GRAVITY * c.cg_to_rear_axle / l;
    let c_r = v.tire.p_ky1.abs() * c.mass * GRAVITY * c.cg_to_front_axle / l;
    let k_us = c.mass / l * (c.cg_to_rear_axle / c_f - c.cg_to_front_axle / c_r);
    for (speed, delta_deg) in [(10.0, 1.0), (20.0, 0.3), (30.0, 0.15)] {
        let delta = f64::to_radians(delta_deg);
        let mut s = VehicleState::rolling(0.0, 0.0, speed, v.wheel.radius);
        s.steer_wheel_angle = delta * v.steering.ratio;
        for _ in 0..4000 {
            s.substep(v, DriverInput::default(), 0.0, config.road.friction, config.timing.physics_dt);
        }
        let (u, lat) = s.body_velocity();
        let r_model = u * delta / (l + k_us * u * u);
        let beta_model = c.cg_to_rear_axle * r_model / u - c.mass * u * r_model * c.cg_to_front_axle / (l * c_r);
        let beta = lat.atan2(u);
        eprintln!("{speed} m/s: r {:.5} vs {r_model:.5}, β {beta:.6} vs {beta_model:.6}", s.yaw_rate);
        assert!((s.yaw_rate - r_model).abs() < 0.03 * r_model, "{speed} m/s: r {} vs model {r_model}", s.yaw_rate);
        assert!(
            (beta - beta_model).abs() < 0.05 * beta_model.abs() + 2e-4,
            "{speed} m/s: β {beta} vs model {beta_model}"
        );
        // Lateral acceleration a_y = u·r, as the accelerometer reads it.
        assert!((s.a_lat - u * s.yaw_rate).abs() < 0.02 * s.a_lat.abs(), "{speed} m/s: a_lat {}", s.a_lat);
    }
}
