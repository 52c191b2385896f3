//! Env-steps per second of `BatchSim` with the benchmark defaults (1 ms sub-step,
//! 50 per step), at 1, 64, 256 and 1,024 envs on 1 and 2 threads, under uniformly
//! random actions (so episodes end and autoreset as in RL exploration).
//!
//! `cargo bench -p vehicle_sim --bench throughput [-- --json PATH] [-- --seconds S]`
//! Targets on a 2-core machine: ≥ 30,000 at 256 envs on 1 thread, ≥ 60,000 on 2.

use rand::{Rng, SeedableRng};
use std::time::{Duration, Instant};
use vehicle_sim::{BatchSim, SimConfig, StepBuffers};

fn measure(num_envs: usize, threads: usize, budget: Duration) -> f64 {
    let mut sim =
        BatchSim::new(num_envs, 0, SimConfig::default()).and_then(|s| s.with_threads(threads)).expect("valid");
    let mut buffers = StepBuffers::new(num_envs, sim.observation_size());
    let mut rng = rand_pcg::Pcg64::seed_from_u64(1);
    let actions: Vec<Vec<f32>> =
        (0..64).map(|_| (0..num_envs * 2).map(|_| rng.random_range(-1.0..=1.0)).collect()).collect();
    // Warm up the pool and caches.
    for a in actions.iter().take(4) {
        sim.step(a, &mut buffers.outputs()).expect("step");
    }
    let start = Instant::now();
    let mut steps = 0usize;
    while start.elapsed() < budget || steps < 8 {
        sim.step(&actions[steps % actions.len()], &mut buffers.outputs()).expect("step");
        steps += 1;
    }
    (steps * num_envs) as f64 / start.elapsed().as_secs_f64()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let flag = |name: &str| args.iter().position(|a| a == name).and_then(|i| args.get(i + 1)).cloned();
    let seconds: f64 = flag("--seconds").and_then(|s| s.parse().ok()).unwrap_or(2.0);
    let budget = Duration::from_secs_f64(seconds);
    let mut rows = Vec::new();
    println!("{:>9} {:>8} {:>15}", "num_envs", "threads", "env_steps_per_s");
    for &num_envs in &[1usize, 64, 256, 1024] {
        for &threads in &[1usize, 2] {
            let rate = measure(num_envs, threads, budget);
            println!("{num_envs:>9} {threads:>8} {rate:>15.0}");
            rows.push(format!("{{\"num_envs\": {num_envs}, \"threads\": {threads}, \"env_steps_per_s\": {rate:.1}}}"));
        }
    }
    if let Some(path) = flag("--json") {
        let tmp = format!("{path}.tmp");
        std::fs::write(&tmp, format!("{{\"sim\": [{}]}}\n", rows.join(", "))).expect("write json");
        std::fs::rename(&tmp, &path).expect("rename json");
    }
}
