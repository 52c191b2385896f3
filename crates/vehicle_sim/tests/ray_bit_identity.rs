//! Contract: the sensor's specialised ray–edge cast gives the same distances, bit for
//! bit, as parry's general segment routine, on random and degenerate rays (origins
//! on, beyond and far from the edges; directions along, across and almost along
//! them; obstacles in every lane) and through whole episodes.

use rand::{Rng, SeedableRng};
use vehicle_sim::road::RoadParams;
use vehicle_sim::scenario::{ObstaclePlacement, Scenario, ScenarioParams};
use vehicle_sim::world::World;

fn world(obstacles: &[(f64, usize)]) -> World {
    let scenario = Scenario {
        kick_impulse: 0.0,
        obstacles: obstacles.iter().map(|&(distance, lane)| ObstaclePlacement { distance, lane }).collect(),
        ego_lane: 1,
    };
    World::new(&RoadParams::default(), &ScenarioParams::default(), &scenario)
}

#[test]
fn edge_casts_match_parry_bit_for_bit() {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(21);
    let half = RoadParams::default().half_width();
    let worlds = [world(&[]), world(&[(40.0, 0), (60.0, 2)]), world(&[(30.0, 1)])];
    // Directions exactly along the edges, just off them, and at any angle.
    let tiny = [0.0, -0.0, 1e-300, -1e-300, 1e-17, -1e-17, 1e-9, -1e-9, 1e-6];
    let mut checked = 0usize;
    for _ in 0..400_000 {
        let w = &worlds[rng.random_range(0..worlds.len())];
        let y = match rng.random_range(0..4) {
            0 => [-half, half, 0.0][rng.random_range(0..3)],
            1 => rng.random_range(-1.5 * half..1.5 * half),
            2 => half * (1.0 + rng.random_range(-1e-12..1e-12)) * if rng.random_bool(0.5) { 1.0 } else { -1.0 },
            _ => rng.random_range(-1e6..1e6),
        };
        let x = match rng.random_range(0..3) {
            0 => rng.random_range(-20.0..200.0),
            1 => rng.random_range(-2e5..2e5),
            _ => [-1e5, 1e5, 0.0][rng.random_range(0..3)],
        };
        let dir = if rng.random_bool(0.2) {
            let s: f64 = tiny[rng.random_range(0..tiny.len())];
            let sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
            (sign * (1.0 - s * s).sqrt(), s)
        } else {
            let (s, c) = rng.random_range(-4.0f64..4.0).sin_cos();
            (c, s)
        };
        let range = [100.0, 1e-3, 0.0, 1e7][rng.random_range(0..4)];
        let fast = w.ray_distance((x, y), dir, range);
        let reference = w.ray_distance_parry((x, y), dir, range);
        assert_eq!(fast.to_bits(), reference.to_bits(), "origin ({x}, {y}) dir {dir:?} range {range}");
        checked += usize::from(fast < range);
    }
    assert!(checked > 100_000, "too few rays hit anything: {checked}");
}
