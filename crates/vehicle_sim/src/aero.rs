//! Aerodynamic drag, F = ½·ρ·C_d·A·|v|·v, acting at the centre of gravity against
//! the velocity (no lift, no side force).

use serde::{Deserialize, Serialize};

/// Drag parameters of a 3-series saloon (C_d ≈ 0.30, frontal area ≈ 2.1 m²).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AeroParams {
    /// Air density ρ [kg/m³].
    pub air_density: f64,
    /// Drag coefficient times frontal area C_d·A [m²]. Raising it slows a coasting car.
    pub drag_area: f64,
}

impl Default for AeroParams {
    fn default() -> Self {
        Self { air_density: 1.225, drag_area: 0.63 }
    }
}

impl AeroParams {
    /// Drag force (x, y) [N] for a velocity (x, y) [m/s] in any frame.
    pub fn drag(&self, vx: f64, vy: f64) -> (f64, f64) {
        let k = 0.5 * self.air_density * self.drag_area * vx.hypot(vy);
        (-k * vx, -k * vy)
    }
}
