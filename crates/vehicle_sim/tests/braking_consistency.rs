//! Contract: straight braking at a constant, non-locking pedal is consistent in the
//! current state. The wheel update sees the slip at the body velocity the same
//! sub-step reaches, so the 1 ms sub-step's stopping distance is within 0.3% of the
//! dt → 0 limit, and the deceleration holds at the rigid-wheel value
//! T_brake / (R·(m + ΣI_w/R²)) down to walking pace instead of sagging near rest.

use vehicle_sim::vehicle::{DriverInput, VehicleState};
use vehicle_sim::SimConfig;

/// Drag and rolling resistance off: the brake torque alone decelerates the car.
fn brake_only() -> SimConfig {
    let mut c = SimConfig::default();
    c.vehicle.aero.drag_area = 0.0;
    c.vehicle.powertrain.rolling_resistance = 0.0;
    c
}

/// Stopping distance [m] from 70 km/h at `pedal` on the benchmark road, and the
/// deceleration [m/s²] measured between 2.0 and 1.0 m/s.
fn stop(config: &SimConfig, pedal: f64, dt: f64) -> (f64, f64) {
    let v = &config.vehicle;
    let mut s = VehicleState::rolling(0.0, 0.0, 70.0 / 3.6, v.wheel.radius);
    let input = DriverInput { pedal, steer_rate: 0.0 };
    let (mut t, mut t2, mut t1) = (0.0, None, None);
    while s.vx > 0.0 && t < 20.0 {
        s.substep(v, input, 0.0, config.road.friction, dt);
        t += dt;
        if t2.is_none() && s.vx < 2.0 {
            t2 = Some(t);
        }
        if t1.is_none() && s.vx < 1.0 {
            t1 = Some(t);
        }
    }
    assert_eq!(s.vx, 0.0, "the car comes exactly to rest");
    (s.x, 1.0 / (t1.unwrap() - t2.unwrap()))
}

#[test]
fn stopping_distance_at_1_ms_is_within_0_3_percent_of_the_limit() {
    let c = brake_only();
    let (limit, _) = stop(&c, -0.45, 1e-4);
    let (coarse, _) = stop(&c, -0.45, 1e-3);
    let error = (coarse - limit) / limit;
    println!("stopping distance: 1 ms {coarse:.3} m, 0.1 ms {limit:.3} m ({:+.3}%)", 100.0 * error);
    assert!(error.abs() < 3e-3, "1 ms: {coarse} m, limit {limit} m");
}

#[test]
fn deceleration_holds_near_rest() {
    let c = brake_only();
    let v = &c.vehicle;
    let torque = 0.45 * v.powertrain.max_brake_torque;
    let m_eff = v.chassis.mass + 4.0 * v.wheel.spin_inertia / v.wheel.radius.powi(2);
    let theory = torque / v.wheel.radius / m_eff;
    let (_, near_rest) = stop(&c, -0.45, 1e-3);
    println!("deceleration 2→1 m/s: {near_rest:.3} m/s², rigid-wheel theory {theory:.3}");
    assert!((near_rest - theory).abs() / theory < 0.02, "{near_rest} vs {theory}");
}
