//! atan, sin and cos for the tire model, in plain f64 arithmetic (Cephes' rational
//! and polynomial approximations, within a few ulp of the correctly rounded value).
//!
//! Why not libm: the tire model evaluates about a dozen of these per wheel and
//! sub-step, and libm's calls were 60% of the simulator's time. Being plain IEEE
//! arithmetic, these also give the same bits on every platform and libm version,
//! which makes seeded results reproducible across machines.
//!
//! [`atan`] and [`sin_cos`] are the reference. `atan_lanes` and `sin_cos_lanes`
//! evaluate eight arguments at once in vector lanes ([`crate::simd`]) with, lane by
//! lane, the same operations in the same order (less one step that is exact, see
//! `horner_lanes`), so they return the same bits.

use crate::simd::{simd_level, Lanes, SimdLevel};
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};

/// tan(3π/8).
const TAN_3PI_8: f64 = 2.414_213_562_373_095;
/// Low part of π/2 (π/2 = FRAC_PI_2 + PIO2_LO).
const PIO2_LO: f64 = 6.123_233_995_736_766e-17;

const ATAN_P: [f64; 5] = [
    -8.750_608_600_031_904e-1,
    -1.615_753_718_733_365e1,
    -7.500_855_792_314_705e1,
    -1.228_866_684_490_136e2,
    -6.485_021_904_942_025e1,
];
const ATAN_Q: [f64; 5] = [
    2.485_846_490_142_306e1,
    1.650_270_098_316_988_5e2,
    4.328_810_604_912_903e2,
    4.853_903_996_359_137e2,
    1.945_506_571_482_614e2,
];

/// lead·xⁿ + c₀·xⁿ⁻¹ + … + cₙ₋₁ (lead 1 gives Cephes' monic `p1evl`, 0 its `polevl`
/// with the first coefficient in c₀).
#[inline(always)]
fn horner(lead: f64, x: f64, c: &[f64]) -> f64 {
    c.iter().fold(lead, |acc, &k| acc * x + k)
}

/// Arc tangent [rad], odd, in (−π/2, π/2). Branch-free range reduction (one
/// division) so that it pipelines across the four wheels.
#[inline]
pub fn atan(x: f64) -> f64 {
    let a = x.abs();
    let big = a > TAN_3PI_8;
    let mid = a > 0.66;
    // big: atan(a) = π/2 + atan(−1/a); mid: π/4 + atan((a − 1)/(a + 1)).
    let num = if big {
        -1.0
    } else if mid {
        a - 1.0
    } else {
        a
    };
    let den = if big {
        a
    } else if mid {
        a + 1.0
    } else {
        1.0
    };
    let base = if big {
        FRAC_PI_2
    } else if mid {
        FRAC_PI_4
    } else {
        0.0
    };
    let low = if big {
        PIO2_LO
    } else if mid {
        0.5 * PIO2_LO
    } else {
        0.0
    };
    let t = num / den;
    let z = t * t;
    let p = z * horner(0.0, z, &ATAN_P) / horner(1.0, z, &ATAN_Q);
    (base + (t * p + t + low)).copysign(x)
}

/// [`horner`] in lanes, for finite `x`. With lead 0 the first step 0·x + c₀ is c₀
/// exactly (0·x is ±0 for finite x, and c₀ ≠ 0), so it starts from c₀: one multiply
/// and add fewer on the dependency chain, the same bits. Every caller's x is the
/// square of a reduced argument, finite (or NaN, which the result is anyway).
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
#[inline(always)]
fn horner_lanes<V: Lanes>(lead: f64, x: V, c: &[f64]) -> V {
    match c.split_first() {
        Some((&first, rest)) if lead == 0.0 => rest.iter().fold(V::splat(first), |acc, &k| acc * x + V::splat(k)),
        _ => c.iter().fold(V::splat(lead), |acc, &k| acc * x + V::splat(k)),
    }
}

/// [`atan`] of eight arguments: the branches become selects between values each
/// computed as the scalar branch computes it.
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
#[inline(always)]
pub(crate) fn atan_lanes<V: Lanes>(x: V) -> V {
    let a = x.abs();
    let big = a.gt(V::splat(TAN_3PI_8));
    let mid = a.gt(V::splat(0.66));
    let one = V::splat(1.0);
    let pick = |b: V, m: V, small: V| V::select(big, b, V::select(mid, m, small));
    let num = pick(V::splat(-1.0), a - one, a);
    let den = pick(a, a + one, one);
    let base = pick(V::splat(FRAC_PI_2), V::splat(FRAC_PI_4), V::splat(0.0));
    let low = pick(V::splat(PIO2_LO), V::splat(0.5 * PIO2_LO), V::splat(0.0));
    let t = num / den;
    let z = t * t;
    let p = z * horner_lanes(0.0, z, &ATAN_P) / horner_lanes(1.0, z, &ATAN_Q);
    (base + (t * p + t + low)).copysign(x)
}

const SIN: [f64; 6] = [
    1.589_623_015_765_465_7e-10,
    -2.505_074_776_285_780_7e-8,
    2.755_731_362_138_572e-6,
    -1.984_126_982_958_954e-4,
    8.333_333_333_322_118e-3,
    -1.666_666_666_666_663e-1,
];
const COS: [f64; 6] = [
    -1.135_853_652_138_768_2e-11,
    2.087_570_084_197_473e-9,
    -2.755_731_417_929_674e-7,
    2.480_158_728_885_170_4e-5,
    -1.388_888_888_887_305_6e-3,
    4.166_666_666_666_659e-2,
];

/// (sin x, cos x) for |x| ≲ 1e6 (the tire only needs |x| ≤ π).
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    // Round to the nearest quadrant by truncating ±0.5 (`f64::round` is a libm call
    // on baseline x86-64).
    let q = x * (1.0 / FRAC_PI_2);
    let j = (q + 0.5f64.copysign(q)) as i64;
    let jf = j as f64;
    let r = (x - jf * FRAC_PI_2) - jf * PIO2_LO;
    let z = r * r;
    let s = r + r * z * horner(0.0, z, &SIN);
    let c = 1.0 - 0.5 * z + z * z * horner(0.0, z, &COS);
    match j.rem_euclid(4) {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// The last [`sin_cos`] argument and its result: a heading or wheel angle that did
/// not change between sub-steps is not evaluated again (the same bits in give the
/// same bits out, so this is exact).
#[derive(Clone, Copy, Debug)]
pub struct SinCosMemo {
    bits: u64,
    value: (f64, f64),
}

impl Default for SinCosMemo {
    fn default() -> Self {
        // A NaN payload no caller passes.
        Self { bits: u64::MAX, value: (f64::NAN, f64::NAN) }
    }
}

impl SinCosMemo {
    /// [`sin_cos`] of `x`.
    #[inline(always)]
    pub fn sin_cos(&mut self, x: f64) -> (f64, f64) {
        if x.to_bits() != self.bits {
            self.bits = x.to_bits();
            self.value = sin_cos(x);
        }
        self.value
    }
}

/// Beyond this |x·2/π| the scalar quadrant index would saturate as an i64.
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
const QUADRANT_LIMIT: f64 = 9.223_372_036_854_776e18;

/// [`sin_cos`] of eight arguments. The quadrant index stays a float: truncating it
/// gives the integer the scalar cast gives (plus zero, so that −0 reads +0 as the
/// integer does), and its remainder by 4 is exact. Lanes out of the i64 range or NaN
/// go through the scalar code.
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
#[inline(always)]
pub(crate) fn sin_cos_lanes<V: Lanes>(x: V) -> (V, V) {
    let q = x * V::splat(1.0 / FRAC_PI_2);
    let rounded = q + V::splat(0.5).copysign(q);
    if !V::all(rounded.abs().lt(V::splat(QUADRANT_LIMIT))) {
        let pairs = x.to_array().map(sin_cos);
        return (V::from_array(&pairs.map(|p| p.0)), V::from_array(&pairs.map(|p| p.1)));
    }
    let jf = rounded.trunc() + V::splat(0.0);
    let r = (x - jf * V::splat(FRAC_PI_2)) - jf * V::splat(PIO2_LO);
    let z = r * r;
    let s = r + r * z * horner_lanes(0.0, z, &SIN);
    let c = V::splat(1.0) - V::splat(0.5) * z + z * z * horner_lanes(0.0, z, &COS);
    let quadrant = jf - V::splat(4.0) * (jf * V::splat(0.25)).floor();
    let is = |k: f64| quadrant.eq(V::splat(k));
    let odd = V::or(is(1.0), is(3.0));
    let (sin, cos) = (V::select(odd, c, s), V::select(odd, s, c));
    // Quadrants 1, 2, 3: (c, −s), (−s, −c), (−c, s).
    let negate = |m, v: V| V::select(m, -v, v);
    (negate(V::or(is(2.0), is(3.0)), sin), negate(V::or(is(1.0), is(2.0)), cos))
}

/// [`atan`] of four arguments (the car's slip angles) at [`simd_level`]: the same bits
/// at every level.
#[inline(always)]
pub(crate) fn atan4(x: &[f64; 4]) -> [f64; 4] {
    match simd_level() {
        // SAFETY: `simd_level` is never above the detected level.
        #[cfg(target_arch = "x86_64")]
        SimdLevel::Avx2 => unsafe { atan4_avx2(x) },
        _ => x.map(atan),
    }
}

/// [`atan`] of four arguments in one AVX2 register: both halves of the eight-lane type
/// hold the same four, so the high half's operations drop out.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn atan4_avx2(x: &[f64; 4]) -> [f64; 4] {
    use crate::simd::x86::Avx2x8;
    atan_lanes(Avx2x8::from_halves(x, x).same_halves()).halves().0
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ulps(a: f64, b: f64) -> f64 {
        ((a - b) / (b.abs().max(1e-300) * f64::EPSILON)).abs()
    }

    #[test]
    fn atan_within_a_few_ulp() {
        let mut worst: f64 = 0.0;
        for i in -200_000..=200_000 {
            let x = (i as f64 * 1e-4).sinh();
            let (a, b) = (atan(x), x.atan());
            if b != 0.0 {
                worst = worst.max(ulps(a, b));
            }
        }
        assert!(worst < 4.0, "atan worst error {worst} ulp");
        assert_eq!(atan(0.0), 0.0);
        assert_eq!(atan(f64::INFINITY), FRAC_PI_2);
    }

    #[test]
    fn sin_cos_within_a_few_ulp_absolute() {
        let mut worst: f64 = 0.0;
        for i in -100_000..=100_000 {
            let x = i as f64 * 4e-5;
            let (s, c) = sin_cos(x);
            worst = worst.max((s - x.sin()).abs()).max((c - x.cos()).abs());
        }
        assert!(worst < 4.0 * f64::EPSILON, "sin/cos worst error {worst}");
    }
}

#[cfg(all(test, target_arch = "x86_64"))]
mod avx2_tests {
    use super::*;
    use crate::simd::x86::Avx2x8;

    #[target_feature(enable = "avx2")]
    unsafe fn atan8(x: &[f64; 8]) -> [f64; 8] {
        atan_lanes(Avx2x8::from_array(x)).to_array()
    }

    #[target_feature(enable = "avx2")]
    unsafe fn sin_cos8(x: &[f64; 8]) -> ([f64; 8], [f64; 8]) {
        let (s, c) = sin_cos_lanes(Avx2x8::from_array(x));
        (s.to_array(), c.to_array())
    }

    fn same(a: f64, b: f64) -> bool {
        a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
    }

    /// Every magnitude, the branch points, the quadrant boundaries, the range where
    /// the quadrant index leaves i64 (the scalar fallback), infinities and NaN.
    #[test]
    fn lanes_match_the_scalar_functions_bit_for_bit() {
        if !is_x86_feature_detected!("avx2") {
            return;
        }
        let special = [
            0.0,
            -0.0,
            5e-324,
            0.66,
            2.414_213_562_373_095,
            std::f64::consts::FRAC_PI_4,
            std::f64::consts::FRAC_PI_2,
            9.3e18,
            -2e19,
            1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            f64::MAX,
        ];
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for round in 0..200_000 {
            let x: [f64; 8] = std::array::from_fn(|_| {
                let r = next();
                match r % 4 {
                    0 => special[(r >> 8) as usize % special.len()] * if r & 128 == 0 { 1.0 } else { -1.0 },
                    1 => f64::from_bits(r >> 2) * if r & 2 == 0 { 1.0 } else { -1.0 },
                    _ => ((r >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2f64.powi((r % 40) as i32 - 20),
                }
            });
            // Every eighth round keeps all lanes in range, so the vector path runs.
            let x = if round % 8 == 0 { x.map(|v| if v.is_finite() { v % 1e6 } else { 0.5 }) } else { x };
            // SAFETY: AVX2 was detected above.
            let (a, (s, c)) = unsafe { (atan8(&x), sin_cos8(&x)) };
            let a4 = unsafe { atan4_avx2(&[x[0], x[1], x[2], x[3]]) };
            for i in 0..4 {
                assert!(same(a4[i], atan(x[i])), "atan4({:e}): {:e} vs {:e}", x[i], a4[i], atan(x[i]));
            }
            for i in 0..8 {
                let (rs, rc) = sin_cos(x[i]);
                assert!(same(a[i], atan(x[i])), "atan({:e}): {:e} vs {:e}", x[i], a[i], atan(x[i]));
                assert!(same(s[i], rs) && same(c[i], rc), "sin_cos({:e}): {:?} vs {:?}", x[i], (s[i], c[i]), (rs, rc));
            }
        }
    }
}
