//! Contract: the ray sensor measures the drivable distance exactly. Rays start at the
//! front-bumper centre; a car centred in the middle lane and heading along the road
//! reads the analytic distance to an obstacle dead ahead, (half-width − y)/sin θ to
//! the road edges, and the 100 m cap where nothing is in range.

mod common;
use vehicle_sim::{Env, SimConfig};

fn ray(env: &Env, k: usize) -> f64 {
    f64::from(env.observation()[8 + k])
}

#[test]
fn obstacle_dead_ahead_reads_its_distance() {
    let config = SimConfig::default();
    let env = common::env_with(config.clone(), &common::pin(0.0, &[(40.0, 1)]));
    let bumper = config.vehicle.chassis.cg_to_front_bumper();
    let expected = config.scenario.kick_plate_x + 40.0 - bumper;
    // The two central rays are at ±0.5°; the obstacle face is perpendicular to them.
    for k in [44, 45] {
        let az = config.sensor.azimuth(k);
        let d = ray(&env, k);
        assert!((d - expected / az.cos()).abs() < 1e-4, "ray {k}: {d} vs {}", expected / az.cos());
    }
}

#[test]
fn road_edges_read_analytic_distances_and_far_rays_are_capped() {
    let config = SimConfig::default();
    let env = common::env_with(config.clone(), &common::pin(0.0, &[]));
    let h = config.road.half_width();
    let y = env.vehicle().y;
    assert_eq!(env.observation().len(), 98);
    for k in 0..90 {
        let az = config.sensor.azimuth(k);
        let to_edge = if az > 0.0 { (h - y) / az.sin() } else { (h + y) / (-az).sin() };
        let expected = to_edge.min(config.sensor.max_range);
        assert!(
            (ray(&env, k) - expected).abs() < 1e-3,
            "ray {k} at {}°: {} vs {expected}",
            az.to_degrees(),
            ray(&env, k)
        );
    }
    assert!((config.sensor.azimuth(0).to_degrees() + 44.5).abs() < 1e-9);
    assert!((config.sensor.azimuth(89).to_degrees() - 44.5).abs() < 1e-9);
    // The most central rays see nothing within 100 m.
    assert_eq!(ray(&env, 44), 100.0);
}

#[test]
fn obstacle_in_the_next_lane_is_seen_by_the_rays_that_cross_it() {
    let config = SimConfig::default();
    let env = common::env_with(config.clone(), &common::pin(0.0, &[(30.0, 2)]));
    let bumper = config.vehicle.chassis.cg_to_front_bumper();
    let face_x = config.scenario.kick_plate_x + 30.0 - bumper;
    let near_y = config.road.lane_centre(2) - 0.5 * config.scenario.obstacle_width;
    // Any left ray through the obstacle's near face reads its distance to that face.
    for k in 45..90 {
        let az = config.sensor.azimuth(k);
        let y_at_face = face_x * az.tan();
        if y_at_face > near_y + 0.05 && y_at_face < config.road.lane_centre(2) + 0.85 {
            assert!((ray(&env, k) - face_x / az.cos()).abs() < 1e-4, "ray {k}");
        }
    }
}
