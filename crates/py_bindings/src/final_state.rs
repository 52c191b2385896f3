//! The state each env's last step reached before same-step autoreset replaced it.
//!
//! `BatchSim::step` hands back the final observation of an ended episode but not the
//! car or the scenario it ended in, which the gymnasium info ("vehicle") and the last
//! rendered frame need. So the envs are copied before each step (`Env` is `Clone` and
//! exact) and an ended env's copy is stepped once more with the same action: the same
//! deterministic step, without the reset. This costs a copy per env per step (about 1%
//! of a step) and can go once `vehicle_sim` keeps the ended envs itself.

use vehicle_sim::{Env, Outcome, ACTION_SIZE};

/// Per env: the copy that shows how its last step ended, or `None` while it runs on.
#[derive(Debug, Default)]
pub struct FinalStates {
    ended: Vec<Option<Env>>,
}

impl FinalStates {
    /// No env has ended.
    pub fn clear(&mut self) {
        self.ended.iter_mut().for_each(|e| *e = None);
    }

    /// Records the envs that `outcome` reports ended, from their pre-step copies
    /// `before` and the step's `actions` (validated finite by the step).
    pub fn record(&mut self, before: Vec<Env>, actions: &[f32], outcome: &[i8]) {
        self.ended.resize_with(before.len(), || None);
        for (i, mut env) in before.into_iter().enumerate() {
            self.ended[i] = (outcome[i] != Outcome::Running as i8).then(|| {
                let action = [actions[i * ACTION_SIZE], actions[i * ACTION_SIZE + 1]];
                env.step(action).expect("the batch step validated these actions");
                env
            });
        }
    }

    /// Env `i` as its last step left it: the ended copy, else `current`.
    pub fn get<'a>(&'a self, i: usize, current: &'a Env) -> &'a Env {
        self.ended.get(i).and_then(Option::as_ref).unwrap_or(current)
    }
}
