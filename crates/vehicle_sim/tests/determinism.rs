//! Contract: results are bit-identical for any rayon thread count and any batch size:
//! env i of a batch seeded with s depends only on (s, i) and its actions.

use rand::{Rng, SeedableRng};
use vehicle_sim::{BatchSim, SimConfig, StepBuffers};

/// Runs `steps` random-action steps and returns every output, concatenated as bits.
fn run(num_envs: usize, threads: usize, steps: usize, keep: usize) -> Vec<u32> {
    let mut sim = BatchSim::new(num_envs, 42, SimConfig::default()).unwrap().with_threads(threads).unwrap();
    let mut buf = StepBuffers::new(num_envs, sim.observation_size());
    let mut rng = rand_pcg::Pcg64::seed_from_u64(9);
    let mut trace = Vec::new();
    for _ in 0..steps {
        // The same per-env actions whatever the batch size: draw for the largest batch.
        let actions: Vec<f32> = (0..64 * 2).map(|_| rng.random_range(-1.0..=1.0)).collect();
        sim.step(&actions[..num_envs * 2], &mut buf.outputs()).unwrap();
        let k = sim.observation_size();
        trace.extend(buf.obs[..keep * k].iter().map(|x| x.to_bits()));
        trace.extend(buf.final_obs[..keep * k].iter().map(|x| x.to_bits()));
        trace.extend(buf.reward[..keep].iter().map(|x| x.to_bits()));
        trace.extend(buf.reward_terms[..keep * 4].iter().map(|x| x.to_bits()));
        trace.extend(buf.outcome[..keep].iter().map(|&o| o as u32));
    }
    trace
}

#[test]
fn bit_identical_across_thread_counts() {
    let one = run(16, 1, 150, 16);
    assert_eq!(one, run(16, 2, 150, 16));
    assert_eq!(one, run(16, 3, 150, 16));
}

#[test]
fn env_i_is_the_same_in_any_batch_size() {
    let small = run(3, 1, 150, 3);
    assert_eq!(small, run(16, 2, 150, 3));
    assert_eq!(small, run(64, 2, 150, 3));
}

#[test]
fn reset_with_a_seed_restarts_the_streams() {
    let mut sim = BatchSim::new(4, 1, SimConfig::default()).unwrap();
    let k = sim.observation_size();
    let mut a = vec![0.0; 4 * k];
    let mut b = vec![0.0; 4 * k];
    sim.reset(Some(5), None, &mut a).unwrap();
    let first: Vec<_> = sim.envs().iter().map(|e| e.scenario().clone()).collect();
    sim.reset(None, None, &mut b).unwrap();
    let second: Vec<_> = sim.envs().iter().map(|e| e.scenario().clone()).collect();
    assert_ne!(first, second, "an unseeded reset draws new scenarios");
    sim.reset(Some(5), None, &mut b).unwrap();
    let again: Vec<_> = sim.envs().iter().map(|e| e.scenario().clone()).collect();
    assert_eq!(first, again);
    assert_eq!(a, b);
}
