//! Python exceptions for what can go wrong at the boundary.
//!
//! Every [`SimError`] is a `ValueError`: the value, shape or setting is wrong and its
//! message names what was expected. A wrong type or dtype is found here, before Rust
//! sees the data, and is a `TypeError`. A Rust panic is a bug, not bad input: it is a
//! `RuntimeError`, and the batch that panicked refuses further use, since a step cut
//! short leaves some envs moved and others not.

use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use vehicle_sim::SimError;

/// A simulator error as a `ValueError`.
pub fn value_error(error: SimError) -> PyErr {
    PyValueError::new_err(error.to_string())
}

/// A `TypeError` saying what `what` must be and what it was.
pub fn type_error(what: &str, expected: &str, got: impl std::fmt::Display) -> PyErr {
    PyTypeError::new_err(format!("{what} must be {expected}, got {got}"))
}

/// A `ValueError` saying what `what` must be and what it was.
pub fn bad_value(what: &str, expected: &str, got: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(format!("{what} must be {expected}, got {got}"))
}

/// The error for a panic caught in Rust, with its message.
pub fn panicked(payload: &(dyn std::any::Any + Send)) -> PyErr {
    let message = payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "no message".into());
    PyRuntimeError::new_err(format!(
        "the simulator panicked (a bug in vehicle_sim, please report it): {message}; \
         this BatchSim is no longer usable, create a new one"
    ))
}

/// The error for any use of a batch after it panicked.
pub fn poisoned() -> PyErr {
    PyRuntimeError::new_err("this BatchSim panicked earlier and its state is undefined; create a new one")
}
