//! Contract: with no kick, no input and no obstacles the car keeps its lane centre —
//! it drifts less than 1 cm across the road over 10 s and keeps its heading — and
//! the same holds in every lane.

mod common;
use vehicle_sim::SimConfig;

#[test]
fn no_kick_no_input_drives_straight_for_10_s() {
    for lane in 0..3 {
        let mut p = common::pin(0.0, &[]);
        p.ego_lane = Some(lane);
        let mut env = common::env_with(SimConfig::default(), &p);
        let y0 = env.vehicle().y;
        for _ in 0..200 {
            env.step([0.0, 0.0]).unwrap();
            let s = env.vehicle();
            assert!((s.y - y0).abs() < 0.01, "lane {lane}: drifted {} m at t = {}", s.y - y0, env.time());
            assert!(s.yaw.abs() < 1e-4, "lane {lane}: heading {}", s.yaw);
        }
        let s = env.vehicle();
        // It coasts: drag and rolling resistance slow it, but only a little in 10 s.
        let v0 = SimConfig::default().scenario.initial_speed;
        assert!(s.vx < v0 && s.vx > 0.8 * v0, "speed {} after 10 s", s.vx);
    }
}
