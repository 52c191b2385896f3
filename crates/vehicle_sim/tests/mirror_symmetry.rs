//! Contract: the car and the benchmark are left/right symmetric. Mirroring the kick,
//! the obstacles (lane k ↔ lane n−1−k) and the steering gives the mirrored path:
//! y → −y, yaw → −yaw, yaw rate → −yaw rate, with identical x, speed and outcome.

mod common;
use vehicle_sim::controller::CounterSteer;
use vehicle_sim::{Outcome, SimConfig};

fn mirrored_runs(kick: f64, obstacles: &[(f64, usize)], steps: usize) {
    let config = SimConfig::default();
    let lanes = config.road.lanes;
    let mirror: Vec<(f64, usize)> = obstacles.iter().map(|&(d, l)| (d, lanes - 1 - l)).collect();
    let mut a = common::env_with(config.clone(), &common::pin(kick, obstacles));
    let mut b = common::env_with(config.clone(), &common::pin(-kick, &mirror));
    let controller = CounterSteer::default();
    for i in 0..steps {
        let act = controller.act(a.observation(), &config.vehicle.steering);
        // A throttle blip and a brake stab make the drive and brakes part of the test.
        let pedal = match i % 40 {
            0..=4 => 0.6,
            20..=22 => -0.8,
            _ => 0.0,
        };
        let sa = a.step([pedal, act[1]]).unwrap();
        let sb = b.step([pedal, -act[1]]).unwrap();
        let (p, q) = (a.vehicle(), b.vehicle());
        let tol = 1e-6;
        assert!((p.x - q.x).abs() < tol, "step {i}: x {} vs {}", p.x, q.x);
        assert!((p.y + q.y).abs() < tol, "step {i}: y {} vs {}", p.y, q.y);
        assert!((p.yaw + q.yaw).abs() < tol, "step {i}: yaw {} vs {}", p.yaw, q.yaw);
        assert!((p.yaw_rate + q.yaw_rate).abs() < tol, "step {i}: yaw rate {} vs {}", p.yaw_rate, q.yaw_rate);
        assert!((p.speed() - q.speed()).abs() < tol);
        let (oa, ob) = (a.observation(), b.observation());
        let rays = oa.len() - 8;
        for k in 0..rays {
            assert!(
                (oa[8 + k] - ob[8 + rays - 1 - k]).abs() < 1e-3,
                "step {i}: ray {k} {} vs mirrored {}",
                oa[8 + k],
                ob[8 + rays - 1 - k]
            );
        }
        assert_eq!(sa.outcome, sb.outcome, "step {i}");
        if sa.outcome != Outcome::Running {
            break;
        }
    }
}

#[test]
fn mirrored_kick_obstacles_and_steering_give_the_mirrored_path() {
    mirrored_runs(1000.0, &[(45.0, 0), (60.0, 1)], 300);
    mirrored_runs(-1400.0, &[(35.0, 2)], 300);
}

#[test]
fn zero_input_spin_is_mirrored() {
    let config = SimConfig::default();
    let mut a = common::env_with(config.clone(), &common::pin(1200.0, &[]));
    let mut b = common::env_with(config, &common::pin(-1200.0, &[]));
    let ea = common::run(&mut a, 600, |_| [0.0, 0.0]);
    let eb = common::run(&mut b, 600, |_| [0.0, 0.0]);
    assert_eq!(ea.outcome, eb.outcome);
    assert!((a.vehicle().y + b.vehicle().y).abs() < 1e-6);
    // A positive impulse pushes the rear left: the car yaws clockwise.
    assert!(a.vehicle().yaw < 0.0 && b.vehicle().yaw > 0.0);
}
