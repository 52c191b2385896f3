//! A batch of envs stepped in parallel with rayon, with same-step autoreset: an env
//! whose episode ended is reset within the same `step` call; its last observation
//! goes to `final_obs`, its outcome to `outcome`.
//!
//! Envs share nothing mutable and each owns its RNG stream, so results are
//! bit-identical for any thread count, and env i behaves the same in any batch size.

use crate::benchmark::Benchmark;
use crate::config::{SimConfig, ACTION_SIZE};
use crate::env::{Env, EnvState};
use crate::error::{invalid, Result, SimError};
use crate::outcome::Outcome;
use crate::reward::NUM_TERMS;
use crate::scenario::ScenarioPin;
use crate::sensor::RaySensor;
use crate::workers::Workers;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Mutable views of the per-step outputs, flat and row-major (env-major).
pub struct StepOutputs<'a> {
    /// Observations after autoreset, N × obs_size.
    pub obs: &'a mut [f32],
    /// R_tot per env.
    pub reward: &'a mut [f32],
    /// The episode ended in success, collision, off-road or spin.
    pub terminated: &'a mut [bool],
    /// The episode hit the time limit.
    pub truncated: &'a mut [bool],
    /// [`Outcome`] code per env.
    pub outcome: &'a mut [i8],
    /// The observation the step reached, before any autoreset (equal to `obs` for
    /// envs still running), N × obs_size: always the s' of the transition.
    pub final_obs: &'a mut [f32],
    /// [safe, prog, aux, term] per env, N × 4.
    pub reward_terms: &'a mut [f32],
}

/// Owned output buffers for Rust callers.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StepBuffers {
    /// See [`StepOutputs::obs`].
    pub obs: Vec<f32>,
    /// See [`StepOutputs::reward`].
    pub reward: Vec<f32>,
    /// See [`StepOutputs::terminated`].
    pub terminated: Vec<bool>,
    /// See [`StepOutputs::truncated`].
    pub truncated: Vec<bool>,
    /// See [`StepOutputs::outcome`].
    pub outcome: Vec<i8>,
    /// See [`StepOutputs::final_obs`].
    pub final_obs: Vec<f32>,
    /// See [`StepOutputs::reward_terms`].
    pub reward_terms: Vec<f32>,
}

impl StepBuffers {
    /// Buffers for `num_envs` envs with observations of `obs_size`.
    pub fn new(num_envs: usize, obs_size: usize) -> Self {
        Self {
            obs: vec![0.0; num_envs * obs_size],
            reward: vec![0.0; num_envs],
            terminated: vec![false; num_envs],
            truncated: vec![false; num_envs],
            outcome: vec![0; num_envs],
            final_obs: vec![0.0; num_envs * obs_size],
            reward_terms: vec![0.0; num_envs * NUM_TERMS],
        }
    }

    /// Views for [`BatchSim::step`].
    pub fn outputs(&mut self) -> StepOutputs<'_> {
        StepOutputs {
            obs: &mut self.obs,
            reward: &mut self.reward,
            terminated: &mut self.terminated,
            truncated: &mut self.truncated,
            outcome: &mut self.outcome,
            final_obs: &mut self.final_obs,
            reward_terms: &mut self.reward_terms,
        }
    }
}

/// An exact copy of a batch's state.
#[derive(Clone, Debug)]
pub struct BatchSnapshot {
    envs: Vec<Env>,
    pins: Vec<Option<ScenarioPin>>,
    ended: Vec<Option<Env>>,
}

/// N envs of one configuration.
#[derive(Debug)]
pub struct BatchSim {
    config: Arc<SimConfig>,
    envs: Vec<Env>,
    pins: Vec<Option<ScenarioPin>>,
    /// Per env, as the last step left it when that step ended its episode (the
    /// autoreset replaced `envs[i]`); `None` for envs that ran on.
    ended: Vec<Option<Env>>,
    workers: Workers,
}

impl BatchSim {
    /// `num_envs` envs seeded from (`seed`, index), each reset with a drawn scenario.
    pub fn new(num_envs: usize, seed: u64, config: SimConfig) -> Result<Self> {
        if num_envs == 0 {
            return Err(invalid("num_envs", "must be at least 1"));
        }
        config.validate()?;
        let config = Arc::new(config);
        let sensor = Arc::new(RaySensor::new(&config.sensor));
        let envs = (0..num_envs).map(|i| Env::with_shared(Arc::clone(&config), Arc::clone(&sensor), seed, i)).collect();
        Ok(Self { config, envs, pins: vec![None; num_envs], ended: vec![None; num_envs], workers: Workers::Global })
    }

    /// Steps on `threads` threads of its own (the caller's and `threads − 1` workers)
    /// instead of rayon's global pool.
    pub fn with_threads(mut self, threads: usize) -> Result<Self> {
        self.workers = Workers::own(threads)?;
        Ok(self)
    }

    /// Number of envs.
    pub fn num_envs(&self) -> usize {
        self.envs.len()
    }

    /// Observation length.
    pub fn observation_size(&self) -> usize {
        self.config.observation_size()
    }

    /// The configuration.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// The envs, for inspection.
    pub fn envs(&self) -> &[Env] {
        &self.envs
    }

    /// Env `i` as the last step left it: the state its episode ended in if that step
    /// ended it (before the autoreset), else its current state.
    pub fn last_step_env(&self, i: usize) -> Option<&Env> {
        self.ended.get(i)?.as_ref().or_else(|| self.envs.get(i))
    }

    /// Resets every env. `seed` restarts each env's stream from (seed, index);
    /// `pins` (one entry per env) fixes scenario elements until the next reset call.
    /// Writes the observations into `obs` (N × obs_size).
    pub fn reset(&mut self, seed: Option<u64>, pins: Option<Vec<Option<ScenarioPin>>>, obs: &mut [f32]) -> Result<()> {
        let n = self.num_envs();
        let k = self.observation_size();
        check_len("obs", obs.len(), n * k)?;
        let pins = pins.unwrap_or_else(|| vec![None; n]);
        check_len("scenarios", pins.len(), n)?;
        for (i, pin) in pins.iter().enumerate() {
            if let Some(pin) = pin {
                pin.validate(&self.config.road, Some(i))?;
            }
        }
        self.pins = pins;
        self.ended.iter_mut().for_each(|e| *e = None);
        let Self { envs, pins, workers, .. } = self;
        let items: Vec<_> = envs.iter_mut().zip(pins.iter()).zip(obs.chunks_mut(k)).collect();
        workers.for_each(items, |((env, pin), o)| {
            if let Some(seed) = seed {
                env.reseed(seed);
            }
            env.reset_validated(pin.as_ref());
            o.copy_from_slice(env.observation());
        });
        Ok(())
    }

    /// Steps every env with its row of `actions` (N × 2) and writes the results.
    /// Every action is checked before any env moves: on error nothing has changed.
    pub fn step(&mut self, actions: &[f32], out: &mut StepOutputs<'_>) -> Result<()> {
        self.step_masked(actions, None, out)
    }

    /// [`step`](Self::step) for the envs where `active[i]` (all where None); an inactive
    /// env does not move and reports its current observation (in `obs` and `final_obs`),
    /// reward 0, no reward terms and `Running`: gymnasium's next-step autoreset, where an
    /// env that ended takes its reset step while the others step, is one masked step.
    pub fn step_masked(&mut self, actions: &[f32], active: Option<&[bool]>, out: &mut StepOutputs<'_>) -> Result<()> {
        let n = self.num_envs();
        if let Some(active) = active {
            check_len("active", active.len(), n)?;
        }
        let k = self.observation_size();
        check_len("actions", actions.len(), n * ACTION_SIZE)?;
        check_len("obs", out.obs.len(), n * k)?;
        check_len("reward", out.reward.len(), n)?;
        check_len("terminated", out.terminated.len(), n)?;
        check_len("truncated", out.truncated.len(), n)?;
        check_len("outcome", out.outcome.len(), n)?;
        check_len("final_obs", out.final_obs.len(), n * k)?;
        check_len("reward_terms", out.reward_terms.len(), n * NUM_TERMS)?;
        if let Some(bad) = actions.iter().position(|a| !a.is_finite()) {
            return Err(SimError::NonFiniteAction { env: bad / ACTION_SIZE, component: bad % ACTION_SIZE });
        }
        let Self { envs, pins, workers, ended, .. } = self;
        let StepOutputs { obs, reward, terminated, truncated, outcome, final_obs, reward_terms } = out;
        let rows: Vec<Row<'_>> = envs
            .iter_mut()
            .enumerate()
            .map(|(i, env)| (env, active.map_or(true, |a| a[i])))
            .zip(pins.iter().zip(ended.iter_mut()))
            .zip(actions.chunks(ACTION_SIZE))
            .zip(obs.chunks_mut(k).zip(final_obs.chunks_mut(k)))
            .zip(reward_terms.chunks_mut(NUM_TERMS).zip(reward.iter_mut()))
            .zip(terminated.iter_mut().zip(truncated.iter_mut()).zip(outcome.iter_mut()))
            .map(
                |(
                    (((((env, active), (pin, ended)), action), (obs, final_obs)), (terms, reward)),
                    ((terminated, truncated), outcome),
                )| {
                    Row {
                        env,
                        active,
                        pin,
                        ended,
                        action,
                        obs,
                        final_obs,
                        terms,
                        reward,
                        terminated,
                        truncated,
                        outcome,
                    }
                },
            )
            .collect();
        workers.for_each(rows, Row::step);
        Ok(())
    }

    /// An exact copy of the state (envs, RNG streams, pins).
    pub fn snapshot(&self) -> BatchSnapshot {
        BatchSnapshot { envs: self.envs.clone(), pins: self.pins.clone(), ended: self.ended.clone() }
    }

    /// Returns to a snapshot of this batch; stepping on repeats the same results.
    pub fn restore(&mut self, snapshot: &BatchSnapshot) -> Result<()> {
        if let Some(env) = snapshot.envs.first().filter(|e| e.benchmark() != self.config.benchmark) {
            return Err(SimError::SnapshotMismatch(format!(
                "it was taken under benchmark {}, this batch runs {}",
                env.benchmark().name(),
                self.config.benchmark.name()
            )));
        }
        if snapshot.envs.len() != self.num_envs() {
            return Err(SimError::SnapshotMismatch(format!(
                "it holds {} envs, this batch has {}",
                snapshot.envs.len(),
                self.num_envs()
            )));
        }
        if !snapshot.envs.iter().all(|e| e.shares_config(&self.config)) {
            return Err(SimError::SnapshotMismatch("it was taken from a batch with another configuration".into()));
        }
        self.envs.clone_from(&snapshot.envs);
        self.pins.clone_from(&snapshot.pins);
        self.ended.clone_from(&snapshot.ended);
        Ok(())
    }
}

/// One env's slice of a batch step.
struct Row<'a> {
    env: &'a mut Env,
    active: bool,
    pin: &'a Option<ScenarioPin>,
    ended: &'a mut Option<Env>,
    action: &'a [f32],
    obs: &'a mut [f32],
    final_obs: &'a mut [f32],
    terms: &'a mut [f32],
    reward: &'a mut f32,
    terminated: &'a mut bool,
    truncated: &'a mut bool,
    outcome: &'a mut i8,
}

impl Row<'_> {
    fn step(self) {
        if !self.active {
            self.obs.copy_from_slice(self.env.observation());
            self.final_obs.copy_from_slice(self.env.observation());
            self.terms.iter_mut().for_each(|t| *t = 0.0);
            *self.reward = 0.0;
            (*self.terminated, *self.truncated, *self.outcome) = (false, false, Outcome::Running as i8);
            *self.ended = None;
            return;
        }
        let step = self.env.step_finite([self.action[0], self.action[1]]);
        self.final_obs.copy_from_slice(self.env.observation());
        for (t, v) in self.terms.iter_mut().zip(step.terms.as_array()) {
            *t = v as f32;
        }
        *self.reward = step.reward as f32;
        *self.terminated = step.outcome.is_terminal();
        *self.truncated = step.outcome == Outcome::Timeout;
        *self.outcome = step.outcome as i8;
        if step.outcome == Outcome::Running {
            *self.ended = None;
        } else {
            match self.ended {
                Some(kept) => kept.clone_from(self.env),
                None => *self.ended = Some(self.env.clone()),
            }
            self.env.reset_validated(self.pin.as_ref());
        }
        self.obs.copy_from_slice(self.env.observation());
    }
}

/// The saved form of a batch (see [`BatchSim::save_state`]).
#[derive(Serialize, Deserialize)]
struct SavedBatch {
    format: u32,
    /// Absent from states saved before v3, all of them v2's.
    #[serde(default = "saved_before_v3")]
    benchmark: Benchmark,
    config: serde_json::Value,
    envs: Vec<EnvState>,
    pins: Vec<Option<ScenarioPin>>,
}

fn saved_before_v3() -> Benchmark {
    Benchmark::V2
}

/// Version of the saved-state format.
const SAVED_FORMAT: u32 = 3;
/// The format before the version was saved (all of its states are v2's); still read.
const SAVED_FORMAT_BEFORE_V3: u32 = 2;

impl BatchSim {
    /// The whole dynamic state (every env's car, scenario, episode counters and RNG
    /// stream, and the pins) as JSON text, for checkpoints that must resume exactly.
    /// Floats are written in shortest round-trip form, so loading is bit-exact.
    pub fn save_state(&self) -> String {
        let saved = SavedBatch {
            format: SAVED_FORMAT,
            benchmark: self.config.benchmark,
            config: self.config.to_json(),
            envs: self.envs.iter().map(Env::saved_state).collect(),
            pins: self.pins.clone(),
        };
        serde_json::to_string(&saved).expect("plain data serialises")
    }

    /// Loads a state written by [`BatchSim::save_state`] from a batch of the same size
    /// and configuration; on error nothing has changed.
    pub fn load_state(&mut self, text: &str) -> Result<()> {
        let saved: SavedBatch = serde_json::from_str(text)
            .map_err(|e| SimError::SnapshotMismatch(format!("not a saved batch state: {e}")))?;
        if saved.format != SAVED_FORMAT && saved.format != SAVED_FORMAT_BEFORE_V3 {
            return Err(SimError::SnapshotMismatch(format!(
                "format {} (this build reads {SAVED_FORMAT})",
                saved.format
            )));
        }
        if saved.benchmark != self.config.benchmark {
            return Err(SimError::SnapshotMismatch(format!(
                "it was saved under benchmark {}, this batch runs {}",
                saved.benchmark.name(),
                self.config.benchmark.name()
            )));
        }
        if saved.config != self.config.to_json() {
            return Err(SimError::SnapshotMismatch("it was saved with another configuration".into()));
        }
        if saved.envs.len() != self.num_envs() || saved.pins.len() != self.num_envs() {
            return Err(SimError::SnapshotMismatch(format!(
                "it holds {} envs, this batch has {}",
                saved.envs.len(),
                self.num_envs()
            )));
        }
        let mut envs = self.envs.clone();
        for (env, state) in envs.iter_mut().zip(saved.envs) {
            env.load_state(state)?;
        }
        self.envs = envs;
        self.pins = saved.pins;
        self.ended.iter_mut().for_each(|e| *e = None);
        Ok(())
    }
}

fn check_len(what: &'static str, got: usize, expected: usize) -> Result<()> {
    if got == expected {
        Ok(())
    } else {
        Err(SimError::ShapeMismatch { what, expected, got })
    }
}
