//! Contract: without drive torque the car's kinetic energy (body translation, yaw and
//! the four wheel spins) never rises, whatever the steering and brakes do — the tires,
//! brakes, rolling resistance and drag only take energy out. (The kick plate is an
//! external force; it is off here.)

mod common;
use rand::{Rng, SeedableRng};
use vehicle_sim::vehicle::{DriverInput, VehicleState};
use vehicle_sim::SimConfig;

#[test]
fn kinetic_energy_never_rises_without_drive() {
    let config = SimConfig::default();
    let v = &config.vehicle;
    let dt = config.timing.physics_dt;
    let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
    for episode in 0..20 {
        let mut state = VehicleState::rolling(0.0, 0.0, 10.0 + f64::from(episode), v.wheel.radius);
        // Start some episodes sliding and spinning, so every slip regime is visited.
        if episode % 2 == 1 {
            state.vy = rng.random_range(-4.0..4.0);
            state.yaw_rate = rng.random_range(-1.5..1.5);
        }
        let mut input = DriverInput::default();
        let mut energy = state.kinetic_energy(v);
        for step in 0..20_000 {
            if step % 100 == 0 {
                input = DriverInput {
                    pedal: -rng.random::<f64>() * f64::from(rng.random::<bool>()),
                    steer_rate: rng.random_range(-1.0..1.0) * v.steering.max_rate,
                };
            }
            state.substep(v, input, 0.0, config.road.friction, dt);
            let now = state.kinetic_energy(v);
            assert!(
                now <= energy * (1.0 + 1e-12) + 1e-9,
                "episode {episode} step {step}: energy rose {energy} -> {now}"
            );
            energy = now;
        }
    }
}
