//! The benchmark's versions: a version is a rule set, not a setting. Results of two
//! versions are never comparable, so every digest of a simulator carries its version and
//! a batch's version is chosen when it is made, never through the settings' overrides
//! (`docs/benchmark.md`, history).
//!
//! - **v2**, the paper's rule and the benchmark of Table I and Fig. 7: a success passes
//!   every obstacle and holds grip for `termination.grip_steps` steps after the kick,
//!   standing or not.
//! - **v3** = v2 + the *grip window*: a car past every obstacle whose grip streak has not
//!   reached `termination.grip_steps` within [`GRIP_WINDOW`] steps of passing the last
//!   one has failed to regain grip (`no_grip`, R_term −50). It closes v2's one audited
//!   hole, a centre-lane weave that out-earns success by breaking the streak until the
//!   timeout.

use crate::error::{invalid, Result};
use crate::outcome::Outcome;
use serde::{Deserialize, Serialize};

/// Steps after the step in which the rear passes the last obstacle by which a v3 car must
/// have succeeded (150 = 7.5 s at 20 Hz): room for a full 100-step streak begun at the
/// pass, too short for the post-pass reward (about +0.6 a step at most) to outweigh the −50.
pub const GRIP_WINDOW: u32 = 150;

/// A version of the benchmark's rules.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Benchmark {
    /// The paper's rules (Table I, Fig. 7).
    V2,
    /// v2 with the grip window: the default for new work.
    V3,
}

impl Default for Benchmark {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl Benchmark {
    /// Every version this build runs, oldest first.
    pub const ALL: [Benchmark; 2] = [Benchmark::V2, Benchmark::V3];
    /// The version a simulator runs when none is named: the one for new work.
    pub const DEFAULT: Benchmark = Benchmark::V3;

    /// Its name (`"v3"`).
    pub const fn name(self) -> &'static str {
        match self {
            Benchmark::V2 => "v2",
            Benchmark::V3 => "v3",
        }
    }

    /// The version called `name`; the error lists the versions there are.
    pub fn parse(name: &str) -> Result<Self> {
        Self::ALL.into_iter().find(|b| b.name() == name).ok_or_else(|| {
            let names: Vec<&str> = Self::ALL.iter().map(|b| b.name()).collect();
            invalid("benchmark", format!("is {name:?}, not one of {}", names.join(", ")))
        })
    }

    /// Steps after passing the last obstacle within which the grip streak must complete,
    /// if this version has the rule.
    pub fn grip_window(self) -> Option<u32> {
        match self {
            Benchmark::V2 => None,
            Benchmark::V3 => Some(GRIP_WINDOW),
        }
    }

    /// The outcomes an episode of this version can have, in code order (`running` first).
    pub fn outcomes(self) -> Vec<Outcome> {
        Outcome::ALL.into_iter().filter(|&o| o != Outcome::NoGrip || self.grip_window().is_some()).collect()
    }
}
