//! Calibration of the benchmark defaults (SPEC §3): over N seeded default scenarios
//! (env indices 0..N of seed 0), the share of each outcome
//! - with zero input (pedal 0, steering rate 0): must fail in ≥ 80%;
//! - with the counter-steer controller on the same scenarios without obstacles: must
//!   regain grip in a clear majority (the kick is catchable);
//! - with the counter-steer controller on the full scenarios (for reference: it
//!   ignores the obstacles).
//!
//! `cargo run --release --example calibrate -- [--episodes N] [--kick-min J] [--kick-max J]`

use rayon::prelude::*;
use vehicle_sim::controller::CounterSteer;
use vehicle_sim::{Env, Outcome, ScenarioPin, SimConfig};

fn run(config: &SimConfig, episodes: usize, policy: Option<&CounterSteer>, no_obstacles: bool) -> [usize; 6] {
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
                let action = policy.map_or([0.0, 0.0], |p| p.act(env.observation(), &config.vehicle.steering));
                let step = env.step(action).expect("finite action");
                if step.outcome != Outcome::Running {
                    return step.outcome;
                }
            }
        })
        .collect();
    let mut table = [0usize; 6];
    for o in counts {
        table[o as usize] += 1;
    }
    table
}

fn print_row(name: &str, table: &[usize; 6], episodes: usize) {
    let pct = |o: Outcome| 100.0 * table[o as usize] as f64 / episodes as f64;
    println!(
        "| {name:<34} | {:>7.1} | {:>9.1} | {:>7.1} | {:>5.1} | {:>7.1} |",
        pct(Outcome::Success),
        pct(Outcome::Collision),
        pct(Outcome::Offroad),
        pct(Outcome::Spin),
        pct(Outcome::Timeout)
    );
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let flag = |name: &str| {
        args.iter().position(|a| a == name).and_then(|i| args.get(i + 1)).and_then(|v| v.parse::<f64>().ok())
    };
    let episodes = flag("--episodes").map_or(1000, |v| v as usize);
    let mut config = SimConfig::default();
    if let Some(j) = flag("--kick-min") {
        config.scenario.kick_impulse_min = j;
    }
    if let Some(j) = flag("--kick-max") {
        config.scenario.kick_impulse_max = j;
    }
    config.validate().expect("valid config");
    let s = &config.scenario;
    println!(
        "{episodes} scenarios, seed 0; kick impulse U({}, {}) N·s, random sign, {} ms pulse",
        s.kick_impulse_min,
        s.kick_impulse_max,
        s.kick_duration * 1e3
    );
    println!("| {:<34} | success | collision | offroad | spin  | timeout |", "driver (% of episodes)");
    println!("|{:-<36}|---------|-----------|---------|-------|---------|", "");
    let cs = CounterSteer::default();
    print_row("zero input", &run(&config, episodes, None, false), episodes);
    print_row("zero input, no obstacles", &run(&config, episodes, None, true), episodes);
    print_row("counter-steer, no obstacles", &run(&config, episodes, Some(&cs), true), episodes);
    print_row("counter-steer (ignores obstacles)", &run(&config, episodes, Some(&cs), false), episodes);
}
