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
//! The resulting force never exceeds the peak friction times the load (the friction
//! circle), and the combined-slip weights G_xα and G_yκ are clamped to [0, 1]. With the CommonRoad
//! shape factors r_cx1, r_cy1 > 1 the raw cosines turn negative at extreme combined
//! slip (α ≳ 25° with small κ), which would make a sliding tire push with the slip and
//! add energy to the car.

// The lane code is written for any architecture; only x86-64 runs it so far.
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
mod lanes;
mod params;

pub use params::{TireForce, TireParams};

use crate::fastmath::{atan, sin_cos};
use crate::simd::{detected_simd_level, simd_level, SimdLevel};
use std::array::from_fn;

/// Magic Formula core y = D·sin(C·atan(B·x − E·(B·x − atan(B·x)))) and dy/dx, for N
/// tires at once: the stages run lane by lane so the N dependency chains interleave.
#[inline(always)]
fn magic<const N: usize>(b: f64, c: f64, d: &[f64; N], e: f64, x: &[f64; N]) -> ([f64; N], [f64; N]) {
    let bx: [f64; N] = from_fn(|i| b * x[i]);
    let inner: [f64; N] = from_fn(|i| bx[i] - e * (bx[i] - atan(bx[i])));
    let sc: [(f64, f64); N] = from_fn(|i| sin_cos(c * atan(inner[i])));
    let y = from_fn(|i| d[i] * sc[i].0);
    let dy = from_fn(|i| {
        let dinner = b - e * (b - b / (1.0 + bx[i] * bx[i]));
        d[i] * sc[i].1 * c * dinner / (1.0 + inner[i] * inner[i])
    });
    (y, dy)
}

/// Combined-slip weight cos(C·atan(B·x − E·(B·x − atan(B·x)))) normalised by its value
/// at `shift`, clamped to [0, 1], for N tires.
#[inline(always)]
fn weight<const N: usize>(b: &[f64; N], c: f64, e: f64, x: &[f64; N], shift: f64) -> [f64; N] {
    let raw = weight_raw(b, c, e, x);
    let norm = if shift == 0.0 { [1.0; N] } else { weight_raw(b, c, e, &[shift; N]) };
    from_fn(|i| (raw[i] / norm[i]).clamp(0.0, 1.0))
}

#[inline(always)]
fn weight_raw<const N: usize>(b: &[f64; N], c: f64, e: f64, x: &[f64; N]) -> [f64; N] {
    let bx: [f64; N] = from_fn(|i| b[i] * x[i]);
    let inner: [f64; N] = from_fn(|i| bx[i] - e * (bx[i] - atan(bx[i])));
    from_fn(|i| sin_cos(c * atan(inner[i])).1)
}

/// Tire forces at longitudinal slip `kappa`, slip angle `alpha` [rad], vertical load
/// `fz` [N] (≥ 0) and road friction factor `mu_road`.
pub fn combined_force(p: &TireParams, kappa: f64, alpha: f64, fz: f64, mu_road: f64) -> TireForce {
    combined_forces_scalar(p, &[kappa], &[alpha], &[fz], mu_road)[0]
}

/// [`combined_force`] for N tires at once (the car evaluates its four in one call).
///
/// Four tires run in vector lanes at [`simd_level`] (see [`crate::simd`]), which
/// gives the same bits as [`combined_forces_scalar`], the reference, at any level.
#[inline(always)]
pub fn combined_forces<const N: usize>(
    p: &TireParams,
    kappa: &[f64; N],
    alpha: &[f64; N],
    fz: &[f64; N],
    mu_road: f64,
) -> [TireForce; N] {
    if let (Ok(k), Ok(a), Ok(f)) =
        (<&[f64; 4]>::try_from(&kappa[..]), <&[f64; 4]>::try_from(&alpha[..]), <&[f64; 4]>::try_from(&fz[..]))
    {
        let forces = forces_at(simd_level(), p, k, a, f, mu_road);
        return from_fn(|i| forces[i]);
    }
    combined_forces_scalar(p, kappa, alpha, fz, mu_road)
}

/// [`combined_forces`] of four tires at `level`, or at the most capable supported
/// level below it: for comparing the paths (the result is the same at every level).
pub fn combined_forces_at(
    level: SimdLevel,
    p: &TireParams,
    kappa: &[f64; 4],
    alpha: &[f64; 4],
    fz: &[f64; 4],
    mu_road: f64,
) -> [TireForce; 4] {
    forces_at(level.min(detected_simd_level()), p, kappa, alpha, fz, mu_road)
}

/// `level` must be supported by this CPU.
#[inline(always)]
fn forces_at(
    level: SimdLevel,
    p: &TireParams,
    kappa: &[f64; 4],
    alpha: &[f64; 4],
    fz: &[f64; 4],
    mu_road: f64,
) -> [TireForce; 4] {
    match level {
        // SAFETY: the caller checked that the CPU supports `level`.
        #[cfg(target_arch = "x86_64")]
        SimdLevel::Avx2 => unsafe { lanes::tire_forces_avx2(p, kappa, alpha, fz, mu_road) },
        _ => combined_forces_scalar(p, kappa, alpha, fz, mu_road),
    }
}

/// The scalar reference of [`combined_forces`], for N tires in lock-step arrays.
///
/// `slip_stiffness` is what the linearly implicit wheel update needs: the slope of
/// the pure curve scaled by G_xα (its κ dependence left out), but never less than the
/// secant F_x/κ. The secant is what keeps the update honest past the peak, where the
/// slope falls to zero while the force stays large: with it the tire alone can only
/// drive the slip towards zero within a step, never across it (near standstill one
/// saturated step would otherwise flip the wheel and feed energy into the car).
#[inline(always)]
pub fn combined_forces_scalar<const N: usize>(
    p: &TireParams,
    kappa: &[f64; N],
    alpha: &[f64; N],
    fz: &[f64; N],
    mu_road: f64,
) -> [TireForce; N] {
    let fz: [f64; N] = from_fn(|i| fz[i].max(0.0));
    let peak = p.peak_friction(mu_road);
    // Pure longitudinal. B = K/(C·D) with K and D both ∝ F_z: the load cancels.
    let kappa_x: [f64; N] = from_fn(|i| kappa[i] + p.p_hx1);
    let d_x: [f64; N] = from_fn(|i| mu_road * p.p_dx1 * fz[i]);
    let b_x = p.p_kx1 / (p.p_cx1 * mu_road * p.p_dx1);
    let (fx0, dfx0) = magic(b_x, p.p_cx1, &d_x, p.p_ex1, &kappa_x);
    // Pure lateral (zero camber: the camber shifts vanish, sign(0) = 0 in CommonRoad).
    let mu_y = mu_road * p.p_dy1;
    let d_y: [f64; N] = from_fn(|i| mu_y * fz[i]);
    let b_y = p.p_ky1 / (p.p_cy1 * mu_y);
    let (fy0, _) = magic(b_y, p.p_cy1, &d_y, p.p_ey1, alpha);
    // Combined slip, CommonRoad's sign: its s is −κ (positive under braking).
    let s: [f64; N] = from_fn(|i| -kappa[i]);
    let b_xa: [f64; N] = from_fn(|i| p.r_bx1 / (1.0 + (p.r_bx2 * s[i]).powi(2)).sqrt());
    let alpha_s: [f64; N] = from_fn(|i| alpha[i] + p.r_hx1);
    let g_xa = weight(&b_xa, p.r_cx1, p.r_ex1, &alpha_s, p.r_hx1);
    let b_yk: [f64; N] = from_fn(|i| p.r_by1 / (1.0 + (p.r_by2 * (alpha[i] - p.r_by3)).powi(2)).sqrt());
    let kappa_s: [f64; N] = from_fn(|i| s[i] + p.r_hy1);
    let g_yk = weight(&b_yk, p.r_cy1, p.r_ey1, &kappa_s, p.r_hy1);
    from_fn(|i| {
        let s_vyk = if p.r_vy1 == 0.0 {
            0.0
        } else {
            mu_y * fz[i] * p.r_vy1 / (1.0 + (p.r_vy4 * alpha[i]).powi(2)).sqrt()
                * sin_cos(p.r_vy5 * atan(p.r_vy6 * s[i])).0
        };
        let fx = g_xa[i] * (fx0[i] + p.p_vx1 * fz[i]);
        let fy = g_yk[i] * fy0[i] + s_vyk;
        // The weights are fitted per axis; where their vector sum passes the peak
        // friction (by ~0.1% with these coefficients) it is scaled back onto it.
        let limit = peak * fz[i];
        let total = (fx * fx + fy * fy).sqrt();
        let scale = if total > limit { limit / total } else { 1.0 };
        let secant = if kappa[i].abs() > 1e-9 { fx / kappa[i] } else { 0.0 };
        let slope = g_xa[i] * dfx0[i];
        TireForce { fx: scale * fx, fy: scale * fy, slip_stiffness: scale * slope.max(secant).max(0.0) }
    })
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
        assert!((f.slip_stiffness - p.p_kx1 * fz).abs() / (p.p_kx1 * fz) < 1e-3);
        let f = combined_force(&p, 0.0, 1e-6, fz, 0.5);
        assert!((f.fy / 1e-6 - p.p_ky1 * fz).abs() / (p.p_ky1 * fz).abs() < 1e-3);
    }

    #[test]
    fn analytic_slope_matches_finite_difference() {
        let p = TireParams::default();
        for &k in &[-0.5, -0.05, 0.01, 0.03, 0.2] {
            let h = 1e-6;
            let fd = (combined_force(&p, k + h, 0.0, 4000.0, 0.5).fx - combined_force(&p, k - h, 0.0, 4000.0, 0.5).fx)
                / (2.0 * h);
            let f = combined_force(&p, k, 0.0, 4000.0, 0.5);
            let expected = fd.max(f.fx / k);
            assert!(
                (f.slip_stiffness - expected).abs() < 1e-3 * (1.0 + expected),
                "{k}: {} vs {expected}",
                f.slip_stiffness
            );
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
