//! Calibration of the benchmark defaults (`CALIBRATION.md`): over N seeded default
//! scenarios (env indices 0..N of seed 0), the share of each outcome for
//! - no input (pedal 0, steering rate 0): must fail, spin or off-road, in ≥ 80%;
//! - the counter-steer controller without obstacles: the kick can be caught;
//! - the shortcuts that won benchmark v0, each of which must now succeed in ≤ 5%:
//!   counter-steer that keeps its lane (ignores the obstacles), brake to a stop from
//!   the start (softer while sliding), and brake once the slide is caught.
//!
//! `cargo run --release --example calibrate -p vehicle_sim -- [--episodes N]
//!  [--kick-min J] [--kick-max J] [--distance-min M] [--distance-max M]`

use rayon::prelude::*;
use vehicle_sim::controller::CounterSteer;
use vehicle_sim::observation::index;
use vehicle_sim::{Benchmark, Env, Outcome, ScenarioPin, SimConfig};

/// A driver that reads only the observation.
type Driver = dyn Fn(&[f32], &SimConfig) -> [f32; 2] + Sync;

/// Sliding, by the observation: side slip or yaw rate beyond what a caught car shows.
fn sliding(obs: &[f32]) -> bool {
    obs[index::SIDE_SLIP].abs() > 2f32.to_radians() || obs[index::YAW_RATE].abs() > 0.15
}

fn counter_steer(obs: &[f32], c: &SimConfig) -> [f32; 2] {
    CounterSteer::default().act(obs, &c.vehicle.steering)
}

/// v0's winning rule: threshold-brake from the start, soften while sliding, stop.
fn brake_to_stop(obs: &[f32], c: &SimConfig) -> [f32; 2] {
    let [_, steer] = counter_steer(obs, c);
    [if sliding(obs) { -0.2 } else { -0.54 }, steer]
}

/// Counter-steer through the slide, then threshold-brake to a stop.
fn brake_after_catch(obs: &[f32], c: &SimConfig) -> [f32; 2] {
    let [_, steer] = counter_steer(obs, c);
    let caught = !sliding(obs) && obs[index::YAW_RATE].abs() < 0.05;
    [if caught { -0.54 } else { 0.0 }, steer]
}

fn run(
    config: &SimConfig,
    episodes: usize,
    driver: Option<&Driver>,
    no_obstacles: bool,
) -> [usize; Outcome::ALL.len()] {
    let counts: Vec<Outcome> = (0..episodes)
        .into_par_iter()
        .map(|i| {
            let mut env = Env::new(config.clone(), 0, i).expect("valid config");
            if no_obstacles {
                let drawn = env.scenario().clone();
                let pin =
                    ScenarioPin { kick_impulse: Some(drawn.kick_impulse), obstacles: Some(Vec::new()), ego_lane: None };
                env.reseed(0);
                env.reset(Some(&pin)).expect("valid pin");
            }
            loop {
                let action = driver.map_or([0.0, 0.0], |d| d(env.observation(), config));
                let step = env.step(action).expect("finite action");
                if step.outcome != Outcome::Running {
                    return step.outcome;
                }
            }
        })
        .collect();
    let mut table = [0usize; Outcome::ALL.len()];
    for o in counts {
        table[o as usize] += 1;
    }
    table
}

const COLUMNS: [Outcome; 6] =
    [Outcome::Success, Outcome::Collision, Outcome::Offroad, Outcome::Spin, Outcome::Stalled, Outcome::Timeout];

fn print_row(name: &str, table: &[usize; Outcome::ALL.len()], episodes: usize) {
    let cells: Vec<String> =
        COLUMNS.iter().map(|&o| format!("{:>7.1}", 100.0 * table[o as usize] as f64 / episodes as f64)).collect();
    println!("| {name:<36} | {} |", cells.join(" | "));
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let flag = |name: &str| {
        args.iter().position(|a| a == name).and_then(|i| args.get(i + 1)).and_then(|v| v.parse::<f64>().ok())
    };
    let episodes = flag("--episodes").map_or(1000, |v| v as usize);
    // CALIBRATION.md is benchmark v2's (no grip window: the obstacle-free rows run on).
    let mut config = SimConfig::of(Benchmark::V2);
    let s = &mut config.scenario;
    for (name, slot) in [
        ("--kick-min", &mut s.kick_impulse_min),
        ("--kick-max", &mut s.kick_impulse_max),
        ("--distance-min", &mut s.obstacle_distance_min),
        ("--distance-max", &mut s.obstacle_distance_max),
    ] {
        if let Some(v) = flag(name) {
            *slot = v;
        }
    }
    config.validate().expect("valid config");
    let s = &config.scenario;
    println!(
        "{episodes} scenarios, seed 0; kick impulse U({}, {}) N·s, random sign, {} ms pulse; plate at {} m; \
         obstacles at U({}, {}) m beyond it",
        s.kick_impulse_min,
        s.kick_impulse_max,
        s.kick_duration * 1e3,
        s.kick_plate_x,
        s.obstacle_distance_min,
        s.obstacle_distance_max
    );
    let header: Vec<String> = COLUMNS.iter().map(|o| format!("{:>7}", o.name())).collect();
    println!("| {:<36} | {} |", "driver (% of episodes)", header.join(" | "));
    println!("|{:-<38}|{}", "", "---------|".repeat(COLUMNS.len()));
    let rows: [(&str, Option<&Driver>, bool); 6] = [
        ("zero input", None, false),
        ("zero input, no obstacles", None, true),
        ("counter-steer, no obstacles", Some(&counter_steer), true),
        ("counter-steer, keeps its lane", Some(&counter_steer), false),
        ("brake to a stop (softer while sliding)", Some(&brake_to_stop), false),
        ("counter-steer, then brake to a stop", Some(&brake_after_catch), false),
    ];
    for (name, driver, no_obstacles) in rows {
        print_row(name, &run(&config, episodes, driver, no_obstacles), episodes);
    }
}
