//! The road: straight along x, lanes of equal width, one friction factor everywhere.
//!
//! Lanes are numbered from the right (lane 0 has the most negative y); the road's
//! centre line is y = 0, so with 3 lanes of 3.5 m the edges are at ±5.25 m and the
//! centre lane (1) is centred on y = 0.

use serde::{Deserialize, Serialize};

/// Road parameters (the paper's: 3 lanes, friction "reduced by 50%").
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RoadParams {
    /// Number of lanes (≥ 2).
    pub lanes: usize,
    /// Lane width [m].
    pub lane_width: f64,
    /// Friction factor scaling the tires' peak grip (1 = the dry road the tire data
    /// was measured on). Lowering it makes the kick harder to recover from.
    pub friction: f64,
}

impl Default for RoadParams {
    fn default() -> Self {
        Self { lanes: 3, lane_width: 3.5, friction: 0.5 }
    }
}

impl RoadParams {
    /// Distance from the road's centre line to either edge [m].
    pub fn half_width(&self) -> f64 {
        0.5 * self.lanes as f64 * self.lane_width
    }

    /// y of a lane's centre line [m].
    pub fn lane_centre(&self, lane: usize) -> f64 {
        (lane as f64 + 0.5) * self.lane_width - self.half_width()
    }

    /// The lane the ego starts in unless told otherwise: the middle one (the left of
    /// the two middle ones for an even count).
    pub fn centre_lane(&self) -> usize {
        self.lanes / 2
    }
}
