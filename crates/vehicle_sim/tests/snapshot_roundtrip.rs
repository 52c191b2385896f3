//! Contract: a snapshot is exact. Restoring it and stepping on with the same actions
//! gives bit-identical results (RNG streams, autoresets and pins included), and a
//! snapshot from another batch shape is refused. The saved text form (for
//! checkpoints) is exact too, even loaded into a fresh batch.

use vehicle_sim::{BatchSim, ScenarioPin, SimConfig, SimError, StepBuffers};

fn steps(sim: &mut BatchSim, n: usize) -> Vec<StepBuffers> {
    let envs = sim.num_envs();
    (0..n)
        .map(|i| {
            let mut buf = StepBuffers::new(envs, sim.observation_size());
            let a = (i as f32 * 0.37).sin();
            let actions: Vec<f32> = (0..envs).flat_map(|e| [a, (e as f32 - 2.0) * 0.3]).collect();
            sim.step(&actions, &mut buf.outputs()).unwrap();
            buf
        })
        .collect()
}

#[test]
fn restore_then_step_repeats_exactly() {
    let mut sim = BatchSim::new(5, 3, SimConfig::default()).unwrap();
    let k = sim.observation_size();
    let mut obs = vec![0.0; 5 * k];
    let pins = vec![None, Some(ScenarioPin { kick_impulse: Some(800.0), ..Default::default() }), None, None, None];
    sim.reset(Some(11), Some(pins), &mut obs).unwrap();
    steps(&mut sim, 30);
    let snap = sim.snapshot();
    // Long enough for episodes to end and autoreset from the RNG streams.
    let first = steps(&mut sim, 300);
    assert!(first.iter().any(|b| b.outcome.iter().any(|&o| o != 0)), "no episode ended");
    sim.restore(&snap).unwrap();
    let second = steps(&mut sim, 300);
    assert_eq!(first, second);
}

#[test]
fn a_snapshot_of_another_shape_is_refused() {
    let a = BatchSim::new(2, 0, SimConfig::default()).unwrap();
    let mut b = BatchSim::new(3, 0, SimConfig::default()).unwrap();
    assert!(matches!(b.restore(&a.snapshot()), Err(SimError::SnapshotMismatch(_))));
    let mut other = SimConfig::default();
    other.road.friction = 0.8;
    let mut c = BatchSim::new(2, 0, other).unwrap();
    assert!(matches!(c.restore(&a.snapshot()), Err(SimError::SnapshotMismatch(_))));
}

#[test]
fn saved_state_loads_exactly_into_a_fresh_batch() {
    let mut sim = BatchSim::new(4, 8, SimConfig::default()).unwrap();
    let k = sim.observation_size();
    let mut obs = vec![0.0; 4 * k];
    let pins = vec![None, None, Some(ScenarioPin { ego_lane: Some(0), ..Default::default() }), None];
    sim.reset(Some(2), Some(pins), &mut obs).unwrap();
    steps(&mut sim, 25);
    let text = sim.save_state();
    let first = steps(&mut sim, 300);
    let mut fresh = BatchSim::new(4, 999, SimConfig::default()).unwrap();
    fresh.load_state(&text).unwrap();
    assert_eq!(first, steps(&mut fresh, 300));
    // Refusals leave the batch as it was.
    let mut other = BatchSim::new(3, 0, SimConfig::default()).unwrap();
    assert!(matches!(other.load_state(&text), Err(SimError::SnapshotMismatch(_))));
    assert!(matches!(other.load_state("{not json"), Err(SimError::SnapshotMismatch(_))));
}
