//! The tire's coefficients and the force it returns: shared by the scalar path
//! (`tire`) and the lane path (`tire::lanes`), which is why they live apart from both.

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
    /// Stiffness for the implicit wheel update [N per unit slip]: the larger of the
    /// slope ∂F_x/∂κ and the secant F_x/κ (see [`super::combined_forces`]).
    pub slip_stiffness: f64,
}
