//! How an episode ends: collision, off-road, spin, stalled, success, no grip, or the
//! timeout (the paper's section IV-E, with benchmark v2's rules: a success passes every
//! obstacle and holds grip for 100 steps, standing or not; a car that stops before the
//! obstacles has stalled; v3 adds the grip window, `crate::benchmark`; see
//! `docs/benchmark.md`).

use crate::error::Result;
use serde::{Deserialize, Serialize};

/// Episode outcome after a step. The codes are part of the interface.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[repr(i8)]
pub enum Outcome {
    /// Still going.
    #[default]
    Running = 0,
    /// Every obstacle passed and grip regained (a car standing past them included).
    Success = 1,
    /// The footprint intersects an obstacle.
    Collision = 2,
    /// A footprint corner is beyond a road edge.
    Offroad = 3,
    /// |side slip| exceeded the spin threshold.
    Spin = 4,
    /// The time limit ran out (truncation, no terminal reward).
    Timeout = 5,
    /// The car stood (below the stall speed for the stall time) before passing every
    /// obstacle: it blocks the road, a failure like the others.
    Stalled = 6,
    /// Benchmark v3 only: past every obstacle, the grip streak was not complete within
    /// the grip window of passing the last one; a failure.
    NoGrip = 7,
}

impl Outcome {
    /// All outcomes in code order.
    pub const ALL: [Outcome; 8] = [
        Outcome::Running,
        Outcome::Success,
        Outcome::Collision,
        Outcome::Offroad,
        Outcome::Spin,
        Outcome::Timeout,
        Outcome::Stalled,
        Outcome::NoGrip,
    ];

    /// Lower-case name (`"collision"`).
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Running => "running",
            Outcome::Success => "success",
            Outcome::Collision => "collision",
            Outcome::Offroad => "offroad",
            Outcome::Spin => "spin",
            Outcome::Timeout => "timeout",
            Outcome::Stalled => "stalled",
            Outcome::NoGrip => "no_grip",
        }
    }

    /// +1 for success, −1 for a failure, 0 otherwise: the sign of R_term.
    pub fn terminal_sign(self) -> f64 {
        match self {
            Outcome::Success => 1.0,
            Outcome::Collision | Outcome::Offroad | Outcome::Spin | Outcome::Stalled | Outcome::NoGrip => -1.0,
            Outcome::Running | Outcome::Timeout => 0.0,
        }
    }

    /// True for outcomes that end the MDP (not the timeout's truncation).
    pub fn is_terminal(self) -> bool {
        !matches!(self, Outcome::Running | Outcome::Timeout)
    }
}

/// Termination thresholds (the paper's).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TerminationParams {
    /// |β| above this is a spin [rad] (37°, the road wheels' steering limit).
    pub spin_side_slip: f64,
    /// |β| below this counts as grip [rad] (1°).
    pub grip_side_slip: f64,
    /// Consecutive grip steps after the kick needed for success (100 = 5 s).
    pub grip_steps: u32,
    /// Speed below which the car counts as stopping [m/s].
    pub stall_speed: f64,
    /// Time below the stall speed, before every obstacle is passed, that ends the
    /// episode as stalled [s].
    pub stall_time: f64,
    /// Episode length limit [s].
    pub timeout: f64,
}

impl Default for TerminationParams {
    fn default() -> Self {
        Self {
            spin_side_slip: 37f64.to_radians(),
            grip_side_slip: 1f64.to_radians(),
            grip_steps: 100,
            stall_speed: 1.0,
            stall_time: 2.0,
            timeout: 30.0,
        }
    }
}

impl TerminationParams {
    /// Checks that grip is narrower than a spin (prefix `termination.`; each value's own
    /// range is `crate::ranges`').
    pub fn validate(&self) -> Result<()> {
        if self.grip_side_slip >= self.spin_side_slip {
            return Err(crate::error::invalid(
                "termination.grip_side_slip",
                "must be below termination.spin_side_slip",
            ));
        }
        Ok(())
    }
}

/// What the termination rule looks at after a step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EndChecks {
    /// Footprint intersects an obstacle.
    pub collided: bool,
    /// A footprint corner is off the road.
    pub off_road: bool,
    /// |β| [rad] as observed.
    pub side_slip: f64,
    /// Consecutive grip steps since the kick.
    pub grip_steps: u32,
    /// The rear of the car is beyond every obstacle.
    pub passed_obstacles: bool,
    /// Time spent below the stall speed so far, in a row [s]; it matters only before
    /// every obstacle is passed (stalled). Past them a standing car is in grip (β reads
    /// 0 below 1 m/s) and succeeds once the streak is long enough (benchmark v2).
    pub slow_time: f64,
    /// Steps since the step in which the rear first passed every obstacle (0 in that
    /// step), `None` before: the grip window's clock.
    pub steps_since_pass: Option<u32>,
    /// Episode time [s].
    pub time: f64,
}

impl TerminationParams {
    /// The outcome, failures first: collision, off-road, spin, stalled, then success, no
    /// grip (where the rules have a grip window, `Benchmark::grip_window`, and it is over),
    /// timeout.
    pub fn outcome(&self, grip_window: Option<u32>, c: &EndChecks) -> Outcome {
        if c.collided {
            Outcome::Collision
        } else if c.off_road {
            Outcome::Offroad
        } else if c.side_slip.abs() > self.spin_side_slip {
            Outcome::Spin
        } else if !c.passed_obstacles && c.slow_time >= self.stall_time - 1e-9 {
            Outcome::Stalled
        } else if c.grip_steps >= self.grip_steps && c.passed_obstacles {
            Outcome::Success
        } else if grip_window.zip(c.steps_since_pass).is_some_and(|(window, since)| since >= window) {
            Outcome::NoGrip
        } else if c.time >= self.timeout - 1e-9 {
            Outcome::Timeout
        } else {
            Outcome::Running
        }
    }
}
