//! Contract: the default 1 ms sub-step is converged. Over 3 s of a kicked scenario
//! caught by the counter-steer controller (with a throttle blip and a brake stab, so
//! slides, load transfer and wheel slip all take part), 1 ms and 0.5 ms sub-steps
//! agree to 2 cm in position and half a degree in heading. The scheme is first order:
//! halving the step halves these; at 1 ms they are far below what the rays and the
//! reward resolve.

mod common;
use vehicle_sim::controller::CounterSteer;
use vehicle_sim::SimConfig;

fn trajectory(physics_dt: f64, kick: f64) -> Vec<(f64, f64, f64, f64)> {
    let mut config = SimConfig::default();
    config.timing.physics_dt = physics_dt;
    let mut env = common::env_with(config.clone(), &common::pin(kick, &[]));
    let controller = CounterSteer::default();
    (0..60)
        .map(|i| {
            let steer = controller.act(env.observation(), &config.vehicle.steering)[1];
            let pedal = match i {
                30..=36 => 0.5,
                45..=48 => -0.6,
                _ => 0.0,
            };
            env.step([pedal, steer]).unwrap();
            let s = env.vehicle();
            (s.x, s.y, s.yaw, f64::from(env.observation()[0]))
        })
        .collect()
}

#[test]
fn half_and_one_millisecond_substeps_agree_over_3_s() {
    for kick in [900.0, -1300.0] {
        let fine = trajectory(5e-4, kick);
        let coarse = trajectory(1e-3, kick);
        let (mut dp, mut dyaw): (f64, f64) = (0.0, 0.0);
        for (f, c) in fine.iter().zip(&coarse) {
            dp = dp.max((f.0 - c.0).hypot(f.1 - c.1));
            dyaw = dyaw.max((f.2 - c.2).abs());
        }
        eprintln!("kick {kick}: largest position difference {dp:.4} m, heading {:.3}°", dyaw.to_degrees());
        assert!(dp < 0.02, "kick {kick}: positions differ by {dp} m");
        assert!(dyaw < 0.5f64.to_radians(), "kick {kick}: headings differ by {}°", dyaw.to_degrees());
        // The run is a real slide, not a straight line.
        let slip = fine.iter().fold(0.0f64, |m, f| m.max(f.3.abs()));
        assert!(slip > 3f64.to_radians(), "kick {kick}: side slip peaked at only {}°", slip.to_degrees());
    }
}
