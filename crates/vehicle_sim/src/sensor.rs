//! The surrounding state: drivable distance along a fan of rays from the front-bumper
//! centre (the paper's 90 rays at 1° over ±44.5°), cast with parry2d.

use crate::error::Result;
use crate::world::World;
use serde::{Deserialize, Serialize};

/// Ray fan parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensorParams {
    /// Number of rays; the observation has 8 + this many entries.
    pub num_rays: usize,
    /// Angle between neighbouring rays [rad] (1°); the fan is centred on the heading.
    pub ray_spacing: f64,
    /// Range cap [m].
    pub max_range: f64,
}

impl Default for SensorParams {
    fn default() -> Self {
        Self { num_rays: 90, ray_spacing: 1f64.to_radians(), max_range: 100.0 }
    }
}

impl SensorParams {
    /// Checks that the fan looks forward (prefix `sensor.`; each value's own range is
    /// `crate::ranges`'): it spans at most 180°.
    pub fn validate(&self) -> Result<()> {
        if (self.num_rays as f64 - 1.0) * self.ray_spacing > std::f64::consts::PI {
            return Err(crate::error::invalid("sensor.ray_spacing", "the rays must span at most 180° together"));
        }
        Ok(())
    }

    /// Azimuth of ray `k` from the heading, left positive [rad]:
    /// (k − (n − 1)/2)·spacing, so 90 rays span −44.5° … +44.5°.
    pub fn azimuth(&self, k: usize) -> f64 {
        (k as f64 - 0.5 * (self.num_rays as f64 - 1.0)) * self.ray_spacing
    }
}

/// A ray fan with its directions precomputed in the body frame.
#[derive(Clone, Debug)]
pub struct RaySensor {
    max_range: f64,
    directions: Vec<(f64, f64)>,
}

impl RaySensor {
    /// Precomputes the fan of `params`.
    pub fn new(params: &SensorParams) -> Self {
        let directions = (0..params.num_rays).map(|k| {
            let (s, c) = params.azimuth(k).sin_cos();
            (c, s)
        });
        Self { max_range: params.max_range, directions: directions.collect() }
    }

    /// Writes one distance per ray into `out` for a sensor at `origin` facing `heading`.
    pub fn scan(&self, world: &World, origin: (f64, f64), heading: f64, out: &mut [f32]) {
        let (s, c) = heading.sin_cos();
        for (d, &(dx, dy)) in out.iter_mut().zip(&self.directions) {
            let dir = (c * dx - s * dy, s * dx + c * dy);
            *d = world.ray_distance(origin, dir, self.max_range) as f32;
        }
    }
}
