//! Errors as values: every way user input can be wrong, each naming what is wrong.

use std::fmt;

/// An error from building, resetting or stepping the simulator.
#[derive(Clone, Debug, PartialEq)]
pub enum SimError {
    /// A setting has an invalid value; `field` is its dotted path (`road.lanes`).
    InvalidConfig {
        /// Dotted path of the setting.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
    /// An override names a setting that does not exist.
    UnknownSetting {
        /// Dotted path of the unknown key.
        field: String,
    },
    /// A pinned scenario element is invalid.
    InvalidScenario {
        /// Index of the env whose scenario is wrong, where a batch was reset.
        env: Option<usize>,
        /// Which element (`obstacles[1].lane`).
        field: String,
        /// What is wrong with it.
        reason: String,
    },
    /// An action holds NaN or ±inf.
    NonFiniteAction {
        /// Index of the env in the batch.
        env: usize,
        /// 0 = pedal, 1 = steering rate.
        component: usize,
    },
    /// A buffer or list has the wrong length.
    ShapeMismatch {
        /// What was passed.
        what: &'static str,
        /// Length expected.
        expected: usize,
        /// Length given.
        got: usize,
    },
    /// A snapshot taken from a different simulator was restored.
    SnapshotMismatch(String),
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimError::InvalidConfig { field, reason } => write!(f, "invalid setting `{field}`: {reason}"),
            SimError::UnknownSetting { field } => write!(f, "unknown setting `{field}`"),
            SimError::InvalidScenario { env: Some(i), field, reason } => {
                write!(f, "invalid scenario for env {i}: `{field}` {reason}")
            }
            SimError::InvalidScenario { env: None, field, reason } => {
                write!(f, "invalid scenario: `{field}` {reason}")
            }
            SimError::NonFiniteAction { env, component } => {
                let name = if *component == 0 { "pedal" } else { "steering rate" };
                write!(f, "action of env {env} is not finite ({name}, component {component})")
            }
            SimError::ShapeMismatch { what, expected, got } => {
                write!(f, "{what} has length {got}, expected {expected}")
            }
            SimError::SnapshotMismatch(why) => write!(f, "snapshot does not fit this simulator: {why}"),
        }
    }
}

impl std::error::Error for SimError {}

/// Result with a [`SimError`].
pub type Result<T> = std::result::Result<T, SimError>;

pub(crate) fn invalid(field: &str, reason: impl Into<String>) -> SimError {
    SimError::InvalidConfig { field: field.to_string(), reason: reason.into() }
}
