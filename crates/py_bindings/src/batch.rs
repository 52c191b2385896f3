//! `qcsac._sim.BatchSim`: N benchmark envs stepped in parallel (docs/benchmark.md, interfaces).
//!
//! Outputs are NumPy arrays allocated here and written by Rust in place; nothing is
//! done per element in Python. Batch work runs through [`detached`], without the GIL.

use crate::call::{detached, Failure};
use crate::conversions::{self, config_overrides, entropy_seed, scenario_pins, to_py};
use crate::errors::{bad_value, poisoned, value_error};
use crate::fork::PoolOwner;
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::collections::HashMap;
use vehicle_sim::observation::side_slip;
use vehicle_sim::{BatchSim, BatchSnapshot, Benchmark, Env, Outcome, SimConfig, StepOutputs, ACTION_SIZE};

/// A scalar entry of `vehicle_state`: its name and how to read it from an env.
type VehicleField = (&'static str, fn(&Env) -> f64);

/// The scalar entries of `vehicle_state`.
const VEHICLE_FIELDS: [VehicleField; 12] = [
    ("x", |e| e.vehicle().x),
    ("y", |e| e.vehicle().y),
    ("yaw", |e| e.vehicle().yaw),
    ("vx", |e| e.vehicle().body_velocity().0),
    ("vy", |e| e.vehicle().body_velocity().1),
    ("yaw_rate", |e| e.vehicle().yaw_rate),
    ("side_slip", |e| side_slip(e.vehicle())),
    ("steer_wheel_angle", |e| e.vehicle().steer_wheel_angle),
    ("speed", |e| e.vehicle().speed()),
    ("a_long", |e| e.vehicle().a_long),
    ("a_lat", |e| e.vehicle().a_lat),
    ("time", |e| e.time()),
];

/// Reward terms per env in `info["reward_terms"]`: [safe, prog, aux, term].
const REWARD_TERMS: usize = vehicle_sim::reward::NUM_TERMS;

/// N envs of one configuration, stepped in parallel with same-step autoreset.
#[pyclass(name = "BatchSim", module = "qcsac._sim")]
pub struct PyBatchSim {
    sim: BatchSim,
    threads: usize,
    seed: u64,
    owner: PoolOwner,
    poisoned: bool,
}

/// An exact copy of a `BatchSim`'s state, for `BatchSim.restore`.
#[pyclass(name = "BatchSnapshot", module = "qcsac._sim", frozen)]
pub struct PySnapshot {
    inner: BatchSnapshot,
    num_envs: usize,
}

#[pymethods]
impl PySnapshot {
    fn __repr__(&self) -> String {
        format!("BatchSnapshot(num_envs={})", self.num_envs)
    }
}

/// The outcome names in code order: `outcome_names()[code]`.
#[pyfunction]
pub fn outcome_names() -> Vec<&'static str> {
    Outcome::ALL.iter().map(|o| o.name()).collect()
}

/// The names of the outcomes an episode of `benchmark` can have, in code order.
#[pyfunction]
pub fn benchmark_outcomes(benchmark: &str) -> PyResult<Vec<&'static str>> {
    let rules = Benchmark::parse(benchmark).map_err(value_error)?;
    Ok(rules.outcomes().iter().map(|o| o.name()).collect())
}

/// The valid range (lo, hi) of every setting (`"settings"`, by dotted path) and of every
/// pinned scenario value (`"scenario"`): finite and within it, or refused by name.
#[pyfunction]
pub fn value_ranges() -> HashMap<&'static str, HashMap<&'static str, (f64, f64)>> {
    let table = |t: &[vehicle_sim::ranges::Range]| t.iter().map(|r| (r.field, (r.lo, r.hi))).collect();
    HashMap::from([("settings", table(vehicle_sim::ranges::SETTINGS)), ("scenario", table(vehicle_sim::ranges::PINS))])
}

/// The benchmark versions this build runs, oldest first.
#[pyfunction]
pub fn benchmarks() -> Vec<&'static str> {
    Benchmark::ALL.iter().map(|b| b.name()).collect()
}

impl PyBatchSim {
    /// Readies the batch for work in this process; an error once it has panicked.
    fn ready(&mut self) -> PyResult<()> {
        if self.poisoned {
            return Err(poisoned());
        }
        self.owner.adopt(&mut self.sim, self.threads).map_err(value_error)
    }

    /// Marks the batch unusable after a panic, then passes the error on.
    fn fail(&mut self, failure: Failure) -> PyErr {
        self.poisoned |= matches!(failure, Failure::Panic(_));
        failure.into()
    }

    /// `env` if it indexes an env of this batch.
    fn index(&self, env: usize) -> PyResult<usize> {
        let n = self.sim.num_envs();
        if env < n {
            Ok(env)
        } else {
            Err(bad_value("env", &format!("an index in [0, {n})"), env))
        }
    }

    /// Env `i` as the last step left it (`last_step`) or as it stands now.
    fn env(&self, i: usize, last_step: bool) -> &Env {
        if last_step {
            self.sim.last_step_env(i).expect("index checked by the caller")
        } else {
            &self.sim.envs()[i]
        }
    }
}

#[pymethods]
impl PyBatchSim {
    #[new]
    #[pyo3(signature = (num_envs, seed=None, config=None, *, threads=None, benchmark=None))]
    fn new(
        py: Python<'_>,
        num_envs: usize,
        seed: Option<&Bound<'_, PyAny>>,
        config: Option<&Bound<'_, PyAny>>,
        threads: Option<usize>,
        benchmark: Option<&str>,
    ) -> PyResult<Self> {
        let rules = benchmark.map_or(Ok(Benchmark::default()), Benchmark::parse).map_err(value_error)?;
        let config = SimConfig::from_overrides(rules, &config_overrides(config)?).map_err(value_error)?;
        let seed = match seed.filter(|s| !s.is_none()) {
            Some(s) => conversions::seed(s)?,
            None => entropy_seed(py)?,
        };
        let cores = std::thread::available_parallelism().map_or(1, usize::from);
        let threads = threads.unwrap_or_else(|| cores.min(num_envs.max(1)));
        if threads == 0 {
            return Err(bad_value("threads", "at least 1", 0));
        }
        let sim =
            detached(py, move || BatchSim::new(num_envs, seed, config)?.with_threads(threads)).map_err(PyErr::from)?;
        Ok(Self { sim, threads, seed, owner: PoolOwner::current(), poisoned: false })
    }

    /// The benchmark's full default settings, read from Rust.
    #[staticmethod]
    fn default_config(py: Python<'_>) -> PyResult<Bound<'_, PyAny>> {
        to_py(py, &SimConfig::default().to_json())
    }

    /// This batch's full settings (the defaults with its overrides merged in).
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.sim.config().to_json())
    }

    /// The benchmark version whose rules this batch plays by (`"v3"`).
    #[getter]
    fn benchmark(&self) -> &'static str {
        self.sim.config().benchmark.name()
    }

    /// Number of envs.
    #[getter]
    fn num_envs(&self) -> usize {
        self.sim.num_envs()
    }

    /// Length of one observation (98 with the default 90 rays).
    #[getter]
    fn observation_size(&self) -> usize {
        self.sim.observation_size()
    }

    /// Length of one action: pedal, steering-wheel rate.
    #[getter]
    fn action_size(&self) -> usize {
        ACTION_SIZE
    }

    /// Threads stepping this batch: the caller's and `threads − 1` workers of its own.
    #[getter]
    fn threads(&self) -> usize {
        self.threads
    }

    /// The seed the envs' streams were last started from (drawn when none was given).
    #[getter]
    fn seed(&self) -> u64 {
        self.seed
    }

    /// Resets every env; returns the observations (N, obs_size) float32.
    #[pyo3(signature = (seed=None, scenarios=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<&Bound<'py, PyAny>>,
        scenarios: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let n = self.sim.num_envs();
        let new_seed = seed.filter(|s| !s.is_none()).map(conversions::seed).transpose()?;
        let pins = scenario_pins(scenarios, n)?;
        let obs = PyArray2::<f32>::zeros(py, [n, self.sim.observation_size()], false);
        // SAFETY: `obs` was just created here and no other reference to it exists.
        let out = unsafe { obs.as_slice_mut() }.expect("a new array is contiguous");
        self.ready()?;
        // All state changes happen inside the call, so a Ctrl-C raised as it returns
        // leaves the batch consistent.
        let Self { sim, seed, .. } = &mut *self;
        let result = detached(py, move || {
            sim.reset(new_seed, pins, out)?;
            *seed = new_seed.unwrap_or(*seed);
            Ok(())
        });
        result.map_err(|f| self.fail(f))?;
        Ok(obs)
    }

    /// Steps every env with its row of `actions` (N, 2) float32; with `active` (N,) bool,
    /// only those envs (the others hold still and report their current observation).
    /// Returns obs, reward, terminated, truncated, info (see the stub for the layout).
    #[pyo3(signature = (actions, *, active=None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
        active: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, pyo3::types::PyTuple>> {
        let n = self.sim.num_envs();
        let k = self.sim.observation_size();
        let actions = conversions::actions(actions, n)?;
        let active = active.map(|a| conversions::mask(a, n)).transpose()?;
        let obs = PyArray2::<f32>::zeros(py, [n, k], false);
        let reward = PyArray1::<f32>::zeros(py, n, false);
        let terminated = PyArray1::<bool>::zeros(py, n, false);
        let truncated = PyArray1::<bool>::zeros(py, n, false);
        let outcome = PyArray1::<i8>::zeros(py, n, false);
        let final_obs = PyArray2::<f32>::zeros(py, [n, k], false);
        let reward_terms = PyArray2::<f32>::zeros(py, [n, REWARD_TERMS], false);
        // SAFETY: the arrays were just created here and no other reference to them exists.
        let mut out = unsafe {
            StepOutputs {
                obs: obs.as_slice_mut().expect("contiguous"),
                reward: reward.as_slice_mut().expect("contiguous"),
                terminated: terminated.as_slice_mut().expect("contiguous"),
                truncated: truncated.as_slice_mut().expect("contiguous"),
                outcome: outcome.as_slice_mut().expect("contiguous"),
                final_obs: final_obs.as_slice_mut().expect("contiguous"),
                reward_terms: reward_terms.as_slice_mut().expect("contiguous"),
            }
        };
        self.ready()?;
        let sim = &mut self.sim;
        let result = detached(py, move || {
            sim.step_masked(&actions, active.as_deref(), &mut out)?;
            Ok(())
        });
        result.map_err(|f| self.fail(f))?;
        let info = PyDict::new(py);
        info.set_item("outcome", outcome)?;
        info.set_item("final_obs", final_obs)?;
        info.set_item("reward_terms", reward_terms)?;
        (obs, reward, terminated, truncated, info).into_pyobject(py)
    }

    /// Per-env car state as (N,) float64 arrays (wheel_speed (N, 4)); `vx`, `vy` are
    /// body-frame velocities (v_long, v_lat). With `last_step`, an env that just ended
    /// reports the state it ended in rather than the one autoreset started.
    #[pyo3(signature = (last_step=false))]
    fn vehicle_state<'py>(&self, py: Python<'py>, last_step: bool) -> PyResult<Bound<'py, PyDict>> {
        let n = self.sim.num_envs();
        let envs: Vec<&Env> = (0..n).map(|i| self.env(i, last_step)).collect();
        let dict = PyDict::new(py);
        for (name, field) in VEHICLE_FIELDS {
            dict.set_item(name, PyArray1::from_iter(py, envs.iter().map(|e| field(e))))?;
        }
        let wheels: Vec<f64> = envs.iter().flat_map(|e| e.vehicle().wheel_speed).collect();
        dict.set_item("wheel_speed", PyArray1::from_vec(py, wheels).reshape([n, 4])?)?;
        Ok(dict)
    }

    /// One env's car state as floats (wheel_speed a (4,) array): `vehicle_state` for
    /// a single env without building N-sized arrays.
    #[pyo3(signature = (env, last_step=false))]
    fn vehicle<'py>(&self, py: Python<'py>, env: usize, last_step: bool) -> PyResult<Bound<'py, PyDict>> {
        let e = self.env(self.index(env)?, last_step);
        let dict = PyDict::new(py);
        for (name, field) in VEHICLE_FIELDS {
            dict.set_item(name, field(e))?;
        }
        dict.set_item("wheel_speed", PyArray1::from_slice(py, &e.vehicle().wheel_speed))?;
        Ok(dict)
    }

    /// The current episodes' scenarios, one dict per env in the form `reset` pins:
    /// {"kick_impulse": N·s, "obstacles": [{"distance": m, "lane": int}], "ego_lane": int}.
    #[pyo3(signature = (last_step=false))]
    fn scenarios<'py>(&self, py: Python<'py>, last_step: bool) -> PyResult<Bound<'py, PyList>> {
        let items = (0..self.sim.num_envs())
            .map(|i| serde_json::to_value(self.env(i, last_step).scenario()).expect("plain data serialises"))
            .map(|v| to_py(py, &v))
            .collect::<PyResult<Vec<_>>>()?;
        PyList::new(py, items)
    }

    /// Drawing geometry of env `env` in road coordinates [m] (see the stub).
    #[pyo3(signature = (env, last_step=false))]
    fn scene<'py>(&self, py: Python<'py>, env: usize, last_step: bool) -> PyResult<Bound<'py, PyDict>> {
        crate::scene::scene(py, self.env(self.index(env)?, last_step))
    }

    /// An exact copy of the state: restoring it and stepping on repeats the results.
    fn snapshot(&self) -> PyResult<PySnapshot> {
        if self.poisoned {
            return Err(poisoned());
        }
        Ok(PySnapshot { inner: self.sim.snapshot(), num_envs: self.sim.num_envs() })
    }

    /// Returns to `snapshot`, taken from a batch of the same size, settings and benchmark version.
    fn restore(&mut self, snapshot: &Bound<'_, PySnapshot>) -> PyResult<()> {
        self.ready()?;
        self.sim.restore(&snapshot.get().inner).map_err(value_error)?;
        Ok(())
    }

    /// The whole dynamic state as JSON text, for checkpoints that must resume exactly.
    fn save_state(&self) -> PyResult<String> {
        if self.poisoned {
            return Err(poisoned());
        }
        Ok(self.sim.save_state())
    }

    /// Loads a `save_state` text from a batch of the same size, settings and benchmark version.
    fn load_state(&mut self, text: &str) -> PyResult<()> {
        self.ready()?;
        self.sim.load_state(text).map_err(value_error)?;
        Ok(())
    }

    fn __repr__(&self) -> String {
        format!(
            "BatchSim(num_envs={}, seed={}, threads={}, observation_size={}, benchmark={:?})",
            self.sim.num_envs(),
            self.seed,
            self.threads,
            self.sim.observation_size(),
            self.sim.config().benchmark.name()
        )
    }
}
