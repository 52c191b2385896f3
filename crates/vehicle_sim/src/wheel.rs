//! Wheel spin dynamics, I_w·ω̇ = T_drive − T_resist·sgn(ω) − R·F_x, integrated on
//! purpose for the stiff tire mode.
//!
//! The tire force couples back into the spin with stiffness ∂(R·F_x)/∂ω = R²·K_x/v,
//! an eigenvalue of −R²·K_x/(I_w·v): thousands per second at walking pace, far beyond
//! what a 1 ms explicit step survives. The update is linearly implicit in that force
//! (unconditionally stable for any non-negative stiffness) and treats the brake and
//! rolling resistance as Coulomb friction: they can stop the wheel and hold it, never
//! drive it backwards, so there is no chatter around ω = 0.

use serde::{Deserialize, Serialize};

/// Wheel parameters. `Default` is CommonRoad's BMW 320i (`R_w`, `I_y_w`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WheelParams {
    /// Effective rolling radius R [m].
    pub radius: f64,
    /// Spin inertia of one wheel about its axle [kg·m²]. Raising it slows wheel
    /// spin-up under throttle and lock-up under braking.
    pub spin_inertia: f64,
}

impl Default for WheelParams {
    fn default() -> Self {
        Self { radius: 0.344, spin_inertia: 1.7 }
    }
}

/// Torques acting on one wheel during a sub-step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WheelTorques {
    /// Drive torque, forward positive [N·m].
    pub drive: f64,
    /// Magnitude of the torque resisting rotation in either direction (brake plus
    /// rolling resistance) [N·m], ≥ 0.
    pub resist: f64,
}

/// Advances the spin rate `omega` [rad/s] by `dt` [s] given the torques, the current
/// tire force `fx` [N] and its stiffness `dfx_domega` [N·s/rad] (≥ 0).
pub fn advance_spin(p: &WheelParams, omega: f64, torques: WheelTorques, fx: f64, dfx_domega: f64, dt: f64) -> f64 {
    let step = dt / (p.spin_inertia + dt * p.radius * dfx_domega);
    let free = omega + step * (torques.drive - p.radius * fx);
    let stop = step * torques.resist;
    if free.abs() <= stop {
        0.0
    } else {
        free - stop.copysign(free)
    }
}
