//! `qcsac._sim`: the `vehicle_sim` benchmark as a Python extension module.
//!
//! Thin on purpose: every number and rule lives in `vehicle_sim`; this crate only moves
//! NumPy arrays and dicts across the boundary, releases the GIL while Rust works, and
//! turns Rust errors into Python exceptions. One file per Python concern: the batch
//! class ([`batch`]), value conversions ([`conversions`]), exceptions ([`errors`]),
//! the GIL-free call helper ([`call`]), fork recovery ([`fork`]) and drawing geometry
//! ([`scene`]).

mod batch;
mod call;
mod conversions;
mod errors;
mod fork;
mod scene;

/// The Rust core of the oversteer benchmark: `BatchSim` steps N envs in parallel.
#[pyo3::pymodule]
mod _sim {
    #[pymodule_export]
    use super::batch::{benchmark_outcomes, benchmarks, outcome_names, value_ranges, PyBatchSim, PySnapshot};

    #[pymodule_export]
    const ACTION_SIZE: usize = vehicle_sim::ACTION_SIZE;

    /// The version a simulator runs when none is named: the one for new work.
    #[pymodule_export]
    const DEFAULT_BENCHMARK: &str = vehicle_sim::Benchmark::DEFAULT.name();

    /// The vehicle-state entries of the observation, by index; the rays follow them.
    #[pymodule_export]
    const OBSERVATION_FIELDS: [&str; vehicle_sim::observation::index::RAYS] = vehicle_sim::observation::index::NAMES;

    /// Benchmark v3's grip window: steps after passing the last obstacle within which the
    /// grip streak must be complete (`no_grip` otherwise).
    #[pymodule_export]
    const GRIP_WINDOW: u32 = vehicle_sim::benchmark::GRIP_WINDOW;

    /// The reward terms of `info["reward_terms"]`, by column.
    #[pymodule_export]
    const REWARD_TERMS: [&str; vehicle_sim::reward::NUM_TERMS] = vehicle_sim::reward::TERM_NAMES;
}
