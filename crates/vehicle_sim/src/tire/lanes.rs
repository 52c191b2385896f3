//! The combined-slip tire model of [`crate::tire`] for the car's four tires in eight
//! vector lanes, written once for any [`Lanes`] type.
//!
//! The Magic Formula evaluations come in pairs of the same shape: the pure
//! longitudinal and lateral curves, and the two combined-slip weights G_xα and G_yκ
//! (and their normalisations). Each pair fills one eight-lane value, the longitudinal
//! quantity in lanes 0–3 (one per wheel) and the lateral in lanes 4–7, with the
//! coefficients splatted per half. So one atan evaluation serves eight tire curves.
//!
//! Each expression repeats the scalar reference's operations in its order (see the
//! scalar line it mirrors in [`crate::tire::combined_forces`]); where the reference
//! branches, both sides are computed and selected, which is exact because each side
//! is computed as the reference computes it. `tests/simd_bit_identity.rs` holds the
//! two to the same bits.

use super::params::{TireForce, TireParams};
use crate::fastmath::{atan_lanes, sin_cos_lanes};
use crate::simd::Lanes;

/// The four tires' forces in AVX2 lanes.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn tire_forces_avx2(
    p: &TireParams,
    kappa: &[f64; 4],
    alpha: &[f64; 4],
    fz: &[f64; 4],
    mu_road: f64,
) -> [TireForce; 4] {
    tire_forces::<crate::simd::x86::Avx2x8>(p, kappa, alpha, fz, mu_road)
}

/// Magic Formula core (y, dy/dx) per lane, as the reference's `magic`.
#[inline(always)]
fn magic<V: Lanes>(b: V, c: V, d: V, e: V, x: V) -> (V, V) {
    let one = V::splat(1.0);
    let bx = b * x;
    let inner = bx - e * (bx - atan_lanes(bx));
    let (sin, cos) = sin_cos_lanes(c * atan_lanes(inner));
    let dinner = b - e * (b - b / (one + bx * bx));
    (d * sin, d * cos * c * dinner / (one + inner * inner))
}

/// Un-normalised combined-slip weight, as the reference's `weight_raw`.
#[inline(always)]
fn weight_raw<V: Lanes>(b: V, c: V, e: V, x: V) -> V {
    let bx = b * x;
    let inner = bx - e * (bx - atan_lanes(bx));
    sin_cos_lanes(c * atan_lanes(inner)).1
}

/// [`crate::tire::combined_forces`] for four tires, lane by lane the same operations.
#[inline(always)]
pub(crate) fn tire_forces<V: Lanes>(
    p: &TireParams,
    kappa: &[f64; 4],
    alpha: &[f64; 4],
    fz: &[f64; 4],
    mu_road: f64,
) -> [TireForce; 4] {
    let (zero, one) = (V::splat(0.0), V::splat(1.0));
    let fz = V::from_halves(fz, fz).max_zero();
    let kappa = V::from_halves(kappa, kappa);
    let alpha = V::from_halves(alpha, alpha);
    let peak = p.peak_friction(mu_road);
    // Pure slip: lanes 0–3 longitudinal (x = κ + p_hx1), 4–7 lateral (x = α).
    let b_x = p.p_kx1 / (p.p_cx1 * mu_road * p.p_dx1);
    let mu_y = mu_road * p.p_dy1;
    let b_y = p.p_ky1 / (p.p_cy1 * mu_y);
    let x = V::join(kappa + V::splat(p.p_hx1), alpha);
    let d = V::pair(mu_road * p.p_dx1, mu_y) * fz;
    let (y0, dy0) = magic(V::pair(b_x, b_y), V::pair(p.p_cx1, p.p_cy1), d, V::pair(p.p_ex1, p.p_ey1), x);
    // Combined-slip weights: lanes 0–3 G_xα, 4–7 G_yκ, with s = −κ.
    let s = -kappa;
    let w = V::pair(p.r_bx2, p.r_by2) * V::join(s, alpha - V::splat(p.r_by3));
    let b = V::pair(p.r_bx1, p.r_by1) / (one + w * w).sqrt();
    let (c, e) = (V::pair(p.r_cx1, p.r_cy1), V::pair(p.r_ex1, p.r_ey1));
    let raw = weight_raw(b, c, e, V::join(alpha + V::splat(p.r_hx1), s + V::splat(p.r_hy1)));
    let norm = if p.r_hx1 == 0.0 && p.r_hy1 == 0.0 {
        one
    } else {
        let shift = V::pair(p.r_hx1, p.r_hy1);
        V::select(shift.eq(zero), one, weight_raw(b, c, e, shift))
    };
    let g = (raw / norm).clamp01();
    // κ-induced side force, in lanes 4–7.
    let s_vyk = if p.r_vy1 == 0.0 {
        zero
    } else {
        let w = V::splat(p.r_vy4) * alpha;
        V::splat(mu_y) * fz * V::splat(p.r_vy1) / (one + w * w).sqrt()
            * sin_cos_lanes(V::splat(p.r_vy5) * atan_lanes(V::splat(p.r_vy6) * s)).0
    };
    // Lanes 0–3 F_x = G_xα (F_x0 + p_vx1 F_z), 4–7 F_y = G_yκ F_y0 + S_vyκ.
    let weighted = g * V::join(y0 + V::splat(p.p_vx1) * fz, y0);
    let f = V::join(weighted, weighted + s_vyk);
    // Friction circle: the swapped square puts F_y² beside F_x² in every lane (the
    // sum is the reference's F_x² + F_y² in lanes 0–3; addition commutes exactly).
    let sq = f * f;
    let total = (sq + sq.swap_halves()).sqrt();
    let limit = V::splat(peak) * fz;
    // Both halves hold the same total, limit and so scale.
    let scale = V::select(total.gt(limit), limit / total, one).same_halves();
    let forces = scale * f;
    let secant = V::select(kappa.abs().gt(V::splat(1e-9)), f / kappa, zero);
    let slope = g * dy0;
    let stiffness = scale * slope.max_num(secant).max_zero();
    let ((fx, fy), (k, _)) = (forces.halves(), stiffness.halves());
    std::array::from_fn(|i| TireForce { fx: fx[i], fy: fy[i], slip_stiffness: k[i] })
}
