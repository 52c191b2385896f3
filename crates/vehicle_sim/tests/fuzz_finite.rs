//! Contract: nothing the driver does breaks the numerics. Random and bang-bang
//! actions for more than 10⁵ steps (5·10⁶ sub-steps) across many episodes keep every
//! observation, reward and state finite, on the default road and on a dry one.

use rand::{Rng, SeedableRng};
use vehicle_sim::{BatchSim, SimConfig, StepBuffers};

fn fuzz(config: SimConfig, seed: u64, steps: usize) -> usize {
    let envs = 32;
    let mut sim = BatchSim::new(envs, seed, config).unwrap();
    let mut buf = StepBuffers::new(envs, sim.observation_size());
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let mut ended = 0;
    for i in 0..steps {
        let bang = (i / 20) % 2 == 0;
        let actions: Vec<f32> = (0..envs * 2)
            .map(|_| if bang { [-1.0, 1.0][rng.random_range(0..2)] } else { rng.random_range(-1.5..1.5) })
            .collect();
        sim.step(&actions, &mut buf.outputs()).unwrap();
        assert!(buf
            .obs
            .iter()
            .chain(&buf.final_obs)
            .chain(&buf.reward)
            .chain(&buf.reward_terms)
            .all(|x| x.is_finite()));
        for e in sim.envs() {
            let s = e.vehicle();
            assert!(s.x.is_finite() && s.yaw.is_finite() && s.wheel_speed.iter().all(|w| w.is_finite()));
            assert!(s.speed() < 45.0, "speed {} out of the validated range", s.speed());
        }
        ended += buf.outcome.iter().filter(|&&o| o != 0).count();
    }
    ended
}

#[test]
fn random_and_bang_bang_actions_stay_finite() {
    let ended = fuzz(SimConfig::default(), 1, 2_500);
    let mut dry = SimConfig::default();
    dry.road.friction = 1.0;
    let ended_dry = fuzz(dry, 2, 1_000);
    // 3,500 batch steps × 32 envs = 112,000 env steps, through many episodes.
    assert!(ended + ended_dry > 500, "only {} episodes ended", ended + ended_dry);
}
