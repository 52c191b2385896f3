//! The one way long Rust work is called from Python (polars' `enter_polars`): the GIL
//! is released so other Python threads run, a panic is caught instead of unwinding
//! into the interpreter, and a Ctrl-C that arrived meanwhile is raised as soon as the
//! work returns.

use crate::errors::{panicked, value_error};
use pyo3::prelude::*;
use std::panic::{catch_unwind, AssertUnwindSafe};
use vehicle_sim::SimError;

/// How a detached call failed.
pub enum Failure {
    /// Bad input, reported by the simulator.
    Sim(SimError),
    /// A bug: the simulator panicked.
    Panic(PyErr),
    /// A signal handler raised (Ctrl-C: `KeyboardInterrupt`) after the work finished.
    Interrupted(PyErr),
}

impl From<Failure> for PyErr {
    fn from(failure: Failure) -> Self {
        match failure {
            Failure::Sim(e) => value_error(e),
            Failure::Panic(e) | Failure::Interrupted(e) => e,
        }
    }
}

/// Runs `work` without the GIL. Pending signals (Ctrl-C) are checked when it returns,
/// so a `KeyboardInterrupt` surfaces from this call rather than after the next one.
pub fn detached<T, F>(py: Python<'_>, work: F) -> Result<T, Failure>
where
    F: Send + FnOnce() -> Result<T, SimError>,
    T: Send,
{
    let result = py.detach(|| catch_unwind(AssertUnwindSafe(work)));
    let value = match result {
        Ok(Ok(value)) => value,
        Ok(Err(e)) => return Err(Failure::Sim(e)),
        Err(payload) => return Err(Failure::Panic(panicked(payload.as_ref()))),
    };
    py.check_signals().map_err(Failure::Interrupted)?;
    Ok(value)
}
