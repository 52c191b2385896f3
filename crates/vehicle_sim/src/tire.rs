//! Pacejka Magic Formula tire (MF 5.2 subset: pure and combined slip, no camber,
//! no turn slip), in the form and with the coefficients of the CommonRoad vehicle
//! models (`commonroad-vehicle-models` 3.0.2, `parameters_tire.yaml`, shared by all
//! its vehicles, the BMW 320i included).
//!
//! Conventions (ISO wheel frame: x forward along the wheel heading, y to its left):
//! - longitudinal slip κ = (R·ω − v_x) / |v_x|: positive when driving, −1 when locked;
//! - slip angle α = atan(v_y / |v_x|): positive when the contact patch moves left;
//! - F_x has the sign of κ, F_y the opposite sign of α (`p_ky1` < 0 encodes that, as
//!   in CommonRoad).
//!
//! Road friction enters as MF's λ_μ: it scales the peak D and leaves the slip
//! stiffness K alone, so on a slippery road the peak moves to smaller slip.
//!
//! The combined-slip weights G_xα and G_yκ are clamped to [0, 1]. With the CommonRoad
//! shape factors r_cx1, r_cy1 > 1 the raw cosines turn negative at extreme combined
//! slip (α ≳ 25° with small κ), which would make a sliding tire push with the slip and
//! add energy to the car.

use crate::fastmath::{atan, sin_cos};
use serde::{Deserialize, Serialize};

/// Magic Formula coefficients, all dimensionless unless stated. `Default` is the
/// CommonRoad set with the offset terms (the `h`/`v` shifts and `r_by3`) set to zero;
/// [`TireParams::commonroad`] restores them.
///
/// Why zero the offsets: they are conicity / ply-steer and measurement offsets of one
/// physical tire. They make the tire push sideways at zero slip angle (the car pulls
/// to one side, breaking the benchmark's left/right symmetry) and push forward at zero
/// longitudinal slip (a free-rolling wheel would feed energy to the car).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TireParams {
    /// Shape factor C_x of pure longitudinal force. Raising it sharpens the peak.
    pub p_cx1: f64,
    /// Peak friction μ_x of pure longitudinal force at nominal load (before road
    /// friction scaling). Raising it raises traction and braking grip.
    pub p_dx1: f64,
    /// Camber dependence of μ_x [1/rad²] (unused at zero camber).
    pub p_dx3: f64,
    /// Curvature factor E_x of pure longitudinal force. Raising it (towards 1) makes
    /// the force fall off less after the peak.
    pub p_ex1: f64,
    /// Longitudinal slip stiffness K_x / F_z [1/unit slip]. Raising it stiffens the
    /// tire at small slip.
    pub p_kx1: f64,
    /// Horizontal shift of κ (offset term; 0 by default, 0.0012297 in CommonRoad).
    pub p_hx1: f64,
    /// Vertical shift of F_x / F_z (offset term; 0 by default, −8.8098e-6 in CommonRoad).
    pub p_vx1: f64,
    /// Shape factor C_y of pure lateral force.
    pub p_cy1: f64,
    /// Peak friction μ_y of pure lateral force at nominal load (before road scaling).
    pub p_dy1: f64,
    /// Camber dependence of μ_y [1/rad²] (unused at zero camber).
    pub p_dy3: f64,
    /// Curvature factor E_y of pure lateral force.
    pub p_ey1: f64,
    /// Cornering stiffness K_y / F_z [1/rad]; negative: the force opposes the slip angle.
    pub p_ky1: f64,
    /// Horizontal shift of α [rad] (camber only; unused at zero camber).
    pub p_hy1: f64,
    /// Camber dependence of the α shift (unused at zero camber).
    pub p_hy3: f64,
    /// Vertical shift of F_y / F_z (camber only; unused at zero camber).
    pub p_vy1: f64,
    /// Camber dependence of the F_y shift (unused at zero camber).
    pub p_vy3: f64,
    /// Slope factor of G_xα (how fast slip angle erodes F_x).
    pub r_bx1: f64,
    /// Dependence of G_xα's slope on κ.
    pub r_bx2: f64,
    /// Shape factor of G_xα.
    pub r_cx1: f64,
    /// Curvature factor of G_xα.
    pub r_ex1: f64,
    /// α shift of G_xα [rad] (offset term; 0 by default, 0.0050722 in CommonRoad).
    pub r_hx1: f64,
    /// Slope factor of G_yκ (how fast longitudinal slip erodes F_y).
    pub r_by1: f64,
    /// Dependence of G_yκ's slope on α.
    pub r_by2: f64,
    /// α shift in G_yκ's slope [rad] (offset term; 0 by default, −0.027856 in CommonRoad).
    pub r_by3: f64,
    /// Shape factor of G_yκ.
    pub r_cy1: f64,
    /// Curvature factor of G_yκ.
    pub r_ey1: f64,
    /// κ shift of G_yκ (offset term; 0 by default, 5.7448e-6 in CommonRoad).
    pub r_hy1: f64,
    /// κ-induced side force S_vyκ / (μ_y F_z) (ply-steer; 0 by default, −0.027825 in CommonRoad).
    pub r_vy1: f64,
    /// Camber dependence of S_vyκ (unused at zero camber).
    pub r_vy3: f64,
    /// α dependence of S_vyκ.
    pub r_vy4: f64,
    /// κ dependence of S_vyκ.
    pub r_vy5: f64,
    /// atan(κ) dependence of S_vyκ.
    pub r_vy6: f64,
}

impl TireParams {
    /// The complete CommonRoad coefficient set, offsets included (not mirror-symmetric).
    pub fn commonroad() -> Self {
        Self {
            p_hx1: 0.0012297,
            p_vx1: -8.8098e-6,
            p_hy1: 0.0026747,
            p_vy1: 0.037318,
            r_hx1: 0.0050722,
            r_by3: -0.027856,
            r_hy1: 5.7448e-6,
            r_vy1: -0.027825,
            ..Self::default()
        }
    }

    /// Peak friction coefficient of this tire on a road of friction factor
    /// `road_friction`: the largest force per unit load that the pure-slip curves reach.
    pub fn peak_friction(&self, road_friction: f64) -> f64 {
        road_friction * self.p_dx1.max(self.p_dy1)
    }
}

impl Default for TireParams {
    fn default() -> Self {
        Self {
            p_cx1: 1.6411,
            p_dx1: 1.1739,
            p_dx3: 0.0,
            p_ex1: 0.46403,
            p_kx1: 22.303,
            p_hx1: 0.0,
            p_vx1: 0.0,
            p_cy1: 1.3507,
            p_dy1: 1.0489,
            p_dy3: -2.8821,
            p_ey1: -0.0074722,
            p_ky1: -21.92,
            p_hy1: 0.0,
            p_hy3: 0.031415,
            p_vy1: 0.0,
            p_vy3: -0.32931,
            r_bx1: 13.276,
            r_bx2: -13.778,
            r_cx1: 1.2568,
            r_ex1: 0.65225,
            r_hx1: 0.0,
            r_by1: 7.1433,
            r_by2: 9.1916,
            r_by3: 0.0,
            r_cy1: 1.0719,
            r_ey1: -0.27572,
            r_hy1: 0.0,
            r_vy1: 0.0,
            r_vy3: -0.27568,
            r_vy4: 12.12,
            r_vy5: 1.9,
            r_vy6: -10.704,
        }
    }
}

/// Forces of one tire in its wheel frame [N], and ∂F_x/∂κ for the implicit wheel update.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TireForce {
    /// Longitudinal force along the wheel heading [N].
    pub fx: f64,
    /// Lateral force, left positive [N].
    pub fy: f64,
    /// Slope ∂F_x/∂κ at this slip [N per unit slip], never negative (see
    /// [`combined_force`]).
    pub dfx_dkappa: f64,
}

/// Magic Formula core y = D·sin(C·atan(B·x − E·(B·x − atan(B·x)))), with dy/dx.
#[inline]
fn magic(b: f64, c: f64, d: f64, e: f64, x: f64) -> (f64, f64) {
    let bx = b * x;
    let inner = bx - e * (bx - atan(bx));
    let (s, co) = sin_cos(c * atan(inner));
    let dinner = b - e * (b - b / (1.0 + bx * bx));
    (d * s, d * co * c * dinner / (1.0 + inner * inner))
}

/// Combined-slip weight cos(C·atan(B·x − E·(B·x − atan(B·x)))) normalised by its value
/// at the shift, clamped to [0, 1].
#[inline]
fn weight(b: f64, c: f64, e: f64, x: f64, shift: f64) -> f64 {
    let g = |x: f64| {
        let bx = b * x;
        sin_cos(c * atan(bx - e * (bx - atan(bx)))).1
    };
    let norm = if shift == 0.0 { 1.0 } else { g(shift) };
    (g(x) / norm).clamp(0.0, 1.0)
}

/// Tire forces at longitudinal slip `kappa`, slip angle `alpha` [rad], vertical load
/// `fz` [N] and road friction factor `mu_road`.
///
/// `dfx_dkappa` is the slope of the pure curve scaled by G_xα (the κ dependence of
/// G_xα is left out) and clamped at zero past the peak: it is the Jacobian the
/// linearly implicit wheel update needs, where only a non-negative stiffness keeps
/// the step unconditionally stable.
pub fn combined_force(p: &TireParams, kappa: f64, alpha: f64, fz: f64, mu_road: f64) -> TireForce {
    if fz <= 0.0 {
        return TireForce::default();
    }
    // Pure longitudinal.
    let kappa_x = kappa + p.p_hx1;
    let d_x = mu_road * p.p_dx1 * fz;
    let b_x = p.p_kx1 * fz / (p.p_cx1 * d_x);
    let (fx0, dfx0) = magic(b_x, p.p_cx1, d_x, p.p_ex1, kappa_x);
    let fx0 = fx0 + p.p_vx1 * fz;
    // Pure lateral (zero camber: the camber shifts vanish, sign(0) = 0 in CommonRoad).
    let mu_y = mu_road * p.p_dy1;
    let d_y = mu_y * fz;
    let b_y = p.p_ky1 * fz / (p.p_cy1 * d_y);
    let (fy0, _) = magic(b_y, p.p_cy1, d_y, p.p_ey1, alpha);
    // Combined slip, CommonRoad's sign: its s is −κ (positive under braking).
    let s = -kappa;
    let b_xa = p.r_bx1 / (1.0 + (p.r_bx2 * s).powi(2)).sqrt();
    let g_xa = weight(b_xa, p.r_cx1, p.r_ex1, alpha + p.r_hx1, p.r_hx1);
    let b_yk = p.r_by1 / (1.0 + (p.r_by2 * (alpha - p.r_by3)).powi(2)).sqrt();
    let g_yk = weight(b_yk, p.r_cy1, p.r_ey1, s + p.r_hy1, p.r_hy1);
    let s_vyk = if p.r_vy1 == 0.0 {
        0.0
    } else {
        mu_y * fz * p.r_vy1 / (1.0 + (p.r_vy4 * alpha).powi(2)).sqrt()
            * sin_cos(p.r_vy5 * atan(p.r_vy6 * s)).0
    };
    TireForce {
        fx: g_xa * fx0,
        fy: g_yk * fy0 + s_vyk,
        dfx_dkappa: (g_xa * dfx0).max(0.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pure_slopes_match_stiffness() {
        let p = TireParams::default();
        let fz = 3000.0;
        let f = combined_force(&p, 1e-6, 0.0, fz, 0.5);
        assert!((f.fx / 1e-6 - p.p_kx1 * fz).abs() / (p.p_kx1 * fz) < 1e-3);
        assert!((f.dfx_dkappa - p.p_kx1 * fz).abs() / (p.p_kx1 * fz) < 1e-3);
        let f = combined_force(&p, 0.0, 1e-6, fz, 0.5);
        assert!((f.fy / 1e-6 - p.p_ky1 * fz).abs() / (p.p_ky1 * fz).abs() < 1e-3);
    }

    #[test]
    fn analytic_slope_matches_finite_difference() {
        let p = TireParams::default();
        for &k in &[-0.5, -0.05, 0.01, 0.03, 0.2] {
            let h = 1e-6;
            let fd = (combined_force(&p, k + h, 0.0, 4000.0, 0.5).fx
                - combined_force(&p, k - h, 0.0, 4000.0, 0.5).fx)
                / (2.0 * h);
            let an = combined_force(&p, k, 0.0, 4000.0, 0.5).dfx_dkappa;
            assert!((an - fd.max(0.0)).abs() < 1e-3 * (1.0 + fd.abs()), "{k}: {an} vs {fd}");
        }
    }

    #[test]
    fn weights_never_reverse_force() {
        let p = TireParams::default();
        for i in 0..=80 {
            let alpha = -1.5 + 3.0 * i as f64 / 80.0;
            for j in 0..=40 {
                let kappa = -1.0 + 3.0 * j as f64 / 40.0;
                let f = combined_force(&p, kappa, alpha, 3000.0, 0.5);
                assert!(f.fx * kappa >= 0.0 && f.fy * alpha <= 0.0, "κ {kappa} α {alpha}: {f:?}");
            }
        }
    }
}
