//! Helpers shared by the contract tests.
#![allow(dead_code)]

use vehicle_sim::{Env, ObstaclePlacement, Outcome, ScenarioPin, SimConfig, Step};

/// A pin with the given kick and obstacles, ego in the centre lane.
pub fn pin(kick_impulse: f64, obstacles: &[(f64, usize)]) -> ScenarioPin {
    ScenarioPin {
        kick_impulse: Some(kick_impulse),
        obstacles: Some(obstacles.iter().map(|&(distance, lane)| ObstaclePlacement { distance, lane }).collect()),
        ego_lane: None,
    }
}

/// An env of `config` reset to `pin`.
pub fn env_with(config: SimConfig, pin: &ScenarioPin) -> Env {
    let mut env = Env::new(config, 0, 0).expect("valid config");
    env.reset(Some(pin)).expect("valid pin");
    env
}

/// Steps until the episode ends or `max_steps` pass, choosing each action from the
/// observation; returns the last step.
pub fn run(env: &mut Env, max_steps: usize, mut policy: impl FnMut(&Env) -> [f32; 2]) -> Step {
    let mut last = None;
    for _ in 0..max_steps {
        let action = policy(env);
        let step = env.step(action).expect("finite action");
        last = Some(step);
        if step.outcome != Outcome::Running {
            break;
        }
    }
    last.expect("at least one step")
}
