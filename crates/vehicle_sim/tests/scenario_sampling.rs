//! Contract: the benchmark's scenario (v1's, unchanged since). The kick plate is at the start (the rear axle
//! crosses it 0.15 s in, before any lane change), one obstacle always
//! stands in the ego's lane (pinned or not), a second with probability one half in
//! another lane, every distance within the calibrated range; pins override draws.

use rand::SeedableRng;
use rand_pcg::Pcg64;
use vehicle_sim::road::RoadParams;
use vehicle_sim::{Env, ScenarioPin, SimConfig};

#[test]
fn the_ego_lane_is_always_blocked_and_a_second_obstacle_comes_half_the_time() {
    let c = SimConfig::default();
    let (s, road) = (&c.scenario, &c.road);
    let mut rng = Pcg64::seed_from_u64(7);
    let n = 4000;
    let mut seconds = 0;
    let mut lanes_of_second = [0usize; 3];
    let (mut left_kicks, mut right_kicks) = (0, 0);
    for _ in 0..n {
        let drawn = s.sample(road, &mut rng, None);
        assert_eq!(drawn.ego_lane, road.centre_lane());
        assert_eq!(drawn.obstacles[0].lane, drawn.ego_lane, "{drawn:?}");
        for o in &drawn.obstacles {
            assert!((s.obstacle_distance_min..=s.obstacle_distance_max).contains(&o.distance));
        }
        if let Some(second) = drawn.obstacles.get(1) {
            assert_ne!(second.lane, drawn.ego_lane);
            seconds += 1;
            lanes_of_second[second.lane] += 1;
        }
        assert!(drawn.obstacles.len() <= 2);
        let j = drawn.kick_impulse.abs();
        assert!((s.kick_impulse_min..=s.kick_impulse_max).contains(&j));
        if drawn.kick_impulse > 0.0 {
            left_kicks += 1;
        } else {
            right_kicks += 1;
        }
    }
    // Binomial(4000, 0.5): standard deviation 32; 5 of them either side.
    assert!((seconds as i64 - n / 2).abs() < 160, "{seconds} second obstacles");
    assert!((lanes_of_second[0] as i64 - lanes_of_second[2] as i64).abs() < 200, "{lanes_of_second:?}");
    assert!((left_kicks - right_kicks as i64).abs() < 320, "{left_kicks} vs {right_kicks}");
}

#[test]
fn a_pinned_ego_lane_takes_the_first_obstacle_with_it() {
    let c = SimConfig::default();
    let mut rng = Pcg64::seed_from_u64(3);
    let road = RoadParams::default();
    for lane in 0..road.lanes {
        let pin = ScenarioPin { ego_lane: Some(lane), ..ScenarioPin::default() };
        let drawn = c.scenario.sample(&road, &mut rng, Some(&pin));
        assert_eq!((drawn.ego_lane, drawn.obstacles[0].lane), (lane, lane));
    }
    let pin = ScenarioPin { obstacles: Some(Vec::new()), ..ScenarioPin::default() };
    assert!(c.scenario.sample(&road, &mut rng, Some(&pin)).obstacles.is_empty());
}

#[test]
fn the_kick_comes_in_the_fourth_control_step() {
    let mut env = Env::new(SimConfig::default(), 0, 0).expect("valid config");
    let mut kicked_at = None;
    for step in 1..=10 {
        env.step([0.0, 0.0]).expect("finite action");
        if kicked_at.is_none() && env.kicked() {
            kicked_at = Some(step);
        }
    }
    // The rear axle starts 1.4227 m behind the centre of gravity: 2.9227 m to the plate
    // at 1.5 m, 0.1503 s at 70 km/h, just inside step 4 (0.15-0.20 s).
    assert_eq!(kicked_at, Some(4));
}
