//! The paper's reward (section IV-E):
//! R_tot = −λ₁·R_safe + λ₂·R_prog + λ₃·R_aux + R_term, with the bounded shaping
//! r(x; x̄) = 2·0.5^(|x|/x̄) − 1 (1 at x = 0, 0 at the requirement x̄, → −1 beyond).

use serde::{Deserialize, Serialize};

/// How many reward terms a step reports.
pub const NUM_TERMS: usize = 4;
/// The reward terms' names, in the order of every step's `reward_terms`: R_safe, R_prog,
/// R_aux, R_term.
pub const TERM_NAMES: [&str; NUM_TERMS] = ["safe", "prog", "aux", "term"];

/// Reward weights and requirement values (the paper's).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RewardParams {
    /// λ₁, weight of the safe-distance term (subtracted).
    pub safe_weight: f64,
    /// λ₂, weight of the progress term.
    pub progress_weight: f64,
    /// λ₃, weight of the auxiliary term.
    pub aux_weight: f64,
    /// |R_term| on success (+) and failure (−).
    pub terminal_reward: f64,
    /// x̄ of R_safe, on the smallest ray distance [m].
    pub safe_distance: f64,
    /// x̄ on the cross-track error [m] (one lane width).
    pub cross_track: f64,
    /// x̄ on the planar acceleration magnitude [m/s²] (0.3 g).
    pub acceleration: f64,
    /// x̄ on the side slip angle [rad] (20°).
    pub side_slip: f64,
    /// x̄ on the steering-wheel rate [rad/s] (3000°/s).
    pub steer_rate: f64,
}

impl Default for RewardParams {
    fn default() -> Self {
        Self {
            safe_weight: 0.8,
            progress_weight: 0.2,
            aux_weight: 0.2,
            terminal_reward: 50.0,
            safe_distance: 5.0,
            cross_track: 3.5,
            acceleration: 2.943,
            side_slip: 20f64.to_radians(),
            steer_rate: 3000f64.to_radians(),
        }
    }
}

/// r(x; x̄) = 2·0.5^(|x|/x̄) − 1.
pub fn shaped(x: f64, requirement: f64) -> f64 {
    2.0 * 0.5f64.powf(x.abs() / requirement) - 1.0
}

/// What one control step measured, in SI units.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RewardInputs {
    /// Smallest ray distance [m].
    pub min_ray_distance: f64,
    /// Distance travelled along the starting lane this step [m].
    pub progress: f64,
    /// Cross-track error [m].
    pub cross_track: f64,
    /// Planar acceleration magnitude [m/s²].
    pub acceleration: f64,
    /// Side slip angle [rad].
    pub side_slip: f64,
    /// The steering-wheel rate realised over the control step, its mean [rad/s]
    /// (not the commanded rate of `DriverInput::steer_rate`: the actuator bounds that).
    pub mean_steer_rate: f64,
    /// Terminal sign: +1 success, −1 failure, 0 otherwise.
    pub terminal: f64,
}

/// The four reward terms, unweighted: [safe, prog, aux, term].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RewardTerms {
    /// R_safe = r(min ray distance; x̄_safe).
    pub safe: f64,
    /// R_prog = progress along the starting lane [m].
    pub progress: f64,
    /// R_aux = mean of the four shaped auxiliary terms.
    pub aux: f64,
    /// R_term = ±terminal_reward or 0.
    pub terminal: f64,
}

impl RewardTerms {
    /// The terms for one step's measurements.
    pub fn new(p: &RewardParams, m: &RewardInputs) -> Self {
        let aux = 0.25
            * (shaped(m.cross_track, p.cross_track)
                + shaped(m.acceleration, p.acceleration)
                + shaped(m.side_slip, p.side_slip)
                + shaped(m.mean_steer_rate, p.steer_rate));
        Self {
            safe: shaped(m.min_ray_distance, p.safe_distance),
            progress: m.progress,
            aux,
            terminal: m.terminal * p.terminal_reward,
        }
    }

    /// R_tot.
    pub fn total(&self, p: &RewardParams) -> f64 {
        -p.safe_weight * self.safe + p.progress_weight * self.progress + p.aux_weight * self.aux + self.terminal
    }

    /// [safe, prog, aux, term] (the order of [`TERM_NAMES`]).
    pub fn as_array(&self) -> [f64; NUM_TERMS] {
        [self.safe, self.progress, self.aux, self.terminal]
    }
}
