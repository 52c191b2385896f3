//! Contract: same-step autoreset. The step that ends an episode reports its outcome,
//! puts the observation it reached in `final_obs` and the new episode's first
//! observation in `obs`; the ended car stays inspectable (`last_step_env`) until the
//! next step; pinned scenarios hold across autoresets.

use vehicle_sim::{BatchSim, Outcome, ScenarioPin, SimConfig, StepBuffers};

#[test]
fn the_ending_step_reports_the_end_and_starts_the_next_episode() {
    let mut sim = BatchSim::new(2, 0, SimConfig::default()).unwrap();
    let k = sim.observation_size();
    let mut obs = vec![0.0; 2 * k];
    let pin = ScenarioPin { kick_impulse: Some(1300.0), obstacles: Some(vec![]), ego_lane: None };
    sim.reset(Some(1), Some(vec![Some(pin.clone()), None]), &mut obs).unwrap();
    let first_obs = obs[..k].to_vec();
    let mut buf = StepBuffers::new(2, k);
    let mut ended_at = None;
    for step in 0..200 {
        sim.step(&[0.0; 4], &mut buf.outputs()).unwrap();
        if buf.outcome[0] != Outcome::Running as i8 {
            ended_at = Some(step);
            break;
        }
        assert_eq!(buf.obs[..k], buf.final_obs[..k], "a running env's final_obs is its obs");
        assert!(sim.last_step_env(0).unwrap().steps() > 0);
    }
    assert!(ended_at.is_some(), "the uncorrected kick never ended the episode");
    assert_eq!(buf.outcome[0], Outcome::Spin as i8);
    assert!(buf.terminated[0] && !buf.truncated[0]);
    // The new episode starts where the pinned one did; the ended one is kept.
    assert_eq!(buf.obs[..k], first_obs[..]);
    assert_ne!(buf.final_obs[..k], buf.obs[..k]);
    let ended = sim.last_step_env(0).unwrap();
    assert_eq!(ended.observation(), &buf.final_obs[..k]);
    assert_eq!(ended.scenario().kick_impulse, 1300.0);
    assert_eq!(sim.envs()[0].steps(), 0);
    // The next step forgets the ended car.
    sim.step(&[0.0; 4], &mut buf.outputs()).unwrap();
    assert_eq!(sim.last_step_env(0).unwrap().steps(), 1);
    assert!(sim.last_step_env(2).is_none());
}

#[test]
fn a_masked_step_leaves_inactive_envs_untouched_and_steps_the_others_as_usual() {
    // Next-step autoreset in one call: env 1 waits (its state is kept bit for bit and it
    // reports its current observation, reward 0 and Running), env 0 and 2 step exactly as
    // an unmasked batch steps them.
    let mut masked = BatchSim::new(3, 4, SimConfig::default()).unwrap();
    let mut plain = BatchSim::new(3, 4, SimConfig::default()).unwrap();
    let k = masked.observation_size();
    let mut obs = vec![0.0; 3 * k];
    masked.reset(Some(4), None, &mut obs).unwrap();
    plain.reset(Some(4), None, &mut obs).unwrap();
    let waiting = format!("{:?}", masked.envs()[1].vehicle());
    let before = masked.envs()[1].observation().to_vec();
    let (mut a, mut b) = (StepBuffers::new(3, k), StepBuffers::new(3, k));
    let actions = [0.3, -0.2, 1.0, 1.0, -0.1, 0.4];
    for _ in 0..5 {
        masked.step_masked(&actions, Some(&[true, false, true]), &mut a.outputs()).unwrap();
        plain.step(&actions, &mut b.outputs()).unwrap();
        for i in [0, 2] {
            assert_eq!(a.obs[i * k..(i + 1) * k], b.obs[i * k..(i + 1) * k]);
            assert_eq!(a.reward[i], b.reward[i]);
        }
        assert_eq!(a.obs[k..2 * k], before[..]);
        assert_eq!(a.final_obs[k..2 * k], before[..]);
        assert_eq!((a.reward[1], a.terminated[1], a.truncated[1]), (0.0, false, false));
        assert_eq!(a.outcome[1], Outcome::Running as i8);
        assert_eq!(a.reward_terms[4..8], [0.0; 4]);
    }
    assert_eq!(format!("{:?}", masked.envs()[1].vehicle()), waiting);
    assert_eq!(masked.envs()[1].steps(), 0);
    // A mask of the wrong length is refused before anything moves.
    assert!(masked.step_masked(&actions, Some(&[true]), &mut a.outputs()).is_err());
}
