//! Contract: friction bounds every force the road gives the car.
//! - No tire force exceeds its load times the tire's peak friction coefficient
//!   (road friction × max(p_dx1, p_dy1)), over the whole (κ, α) plane and in driving.
//! - The whole car's planar acceleration never exceeds peak friction × g plus drag/m,
//!   whatever the driver does (no kick: the kick plate is an external force).

mod common;
use rand::{Rng, SeedableRng};
use vehicle_sim::chassis::GRAVITY;
use vehicle_sim::tire::{combined_force, TireParams};
use vehicle_sim::vehicle::DriverInput;
use vehicle_sim::SimConfig;

#[test]
fn tire_force_never_exceeds_load_times_peak_friction() {
    let p = TireParams::default();
    for &mu in &[0.5, 1.0] {
        let peak = p.peak_friction(mu);
        for i in 0..=200 {
            let kappa = -1.0 + 2.5 * f64::from(i) / 200.0;
            for j in 0..=200 {
                let alpha = -1.4 + 2.8 * f64::from(j) / 200.0;
                for &fz in &[500.0, 3000.0, 6000.0] {
                    let f = combined_force(&p, kappa, alpha, fz, mu);
                    let total = f.fx.hypot(f.fy);
                    assert!(total <= peak * fz * (1.0 + 1e-12), "μ {mu} κ {kappa} α {alpha}: {total} > {}", peak * fz);
                }
            }
        }
    }
}

#[test]
fn car_acceleration_bounded_by_friction_under_bang_bang_driving() {
    let config = SimConfig::default();
    let v = config.vehicle.clone();
    let mu = config.road.friction;
    let peak = v.tire.peak_friction(mu);
    let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
    let env = common::env_with(config.clone(), &common::pin(0.0, &[]));
    let mut state = env.vehicle().clone();
    let mut worst_tire: f64 = 0.0;
    for _ in 0..40_000 {
        if rng.random::<f64>() < 0.001 {
            state = env.vehicle().clone();
        }
        let input = DriverInput {
            pedal: if rng.random::<bool>() { 1.0 } else { -1.0 } * rng.random::<f64>().round(),
            steer_rate: if rng.random::<bool>() { 1.0 } else { -1.0 } * v.steering.max_rate,
        };
        let forces = state.substep(&v, input, 0.0, mu, config.timing.physics_dt);
        for (f, fz) in forces.tires.iter().zip(forces.loads) {
            if fz > 0.0 {
                worst_tire = worst_tire.max(f.fx.hypot(f.fy) / fz);
            }
        }
        let (dx, dy) = v.aero.drag(state.vx, state.vy);
        let bound = peak * GRAVITY + dx.hypot(dy) / v.chassis.mass;
        let a = state.a_long.hypot(state.a_lat);
        assert!(a <= bound * (1.0 + 1e-9), "|a| {a} > {bound}");
        assert!(state.speed().is_finite());
        if state.speed() < 2.0 {
            state = vehicle_sim::vehicle::VehicleState::rolling(0.0, 0.0, 20.0, v.wheel.radius);
        }
    }
    assert!(worst_tire <= peak * (1.0 + 1e-12), "tire friction {worst_tire} > {peak}");
    // The driving reached the limit, so the bound was actually tested.
    assert!(worst_tire > 0.9 * peak, "driving never neared the limit: {worst_tire}");
}
