//! The eight-lane type on x86-64, two AVX2 registers, and the tire kernel compiled
//! for it.
//!
//! Every method is an `#[inline(always)]` wrapper of one intrinsic (or a pair). The
//! wrappers carry no target feature themselves; they only ever run inlined into
//! [`tire_forces_avx2`], which enables AVX2 and which [`crate::tire`] calls only
//! after [`crate::simd::simd_level`] has detected it. That is the safety argument for every `unsafe` block here. Only plain
//! add/sub/mul/div/sqrt intrinsics are used: no `fmadd`, and the kernel enables no
//! FMA, so nothing is fused or reassociated.
//!
//! Why no AVX-512 kernel: one was written (one 512-bit register for the eight lanes)
//! and gave 16% fewer env-steps/s than this one on an AVX-512 Xeon, because the
//! kernel is a single dependency chain per car and 512-bit division and square root
//! have about 1.6 times the latency of 256-bit ones; its intrinsics also need Rust
//! 1.89, above this crate's minimum. Eight lanes of several cars at once would be
//! throughput-bound and could use it.

use crate::simd::tire::tire_forces;
use crate::simd::Lanes;
use crate::tire::{TireForce, TireParams};
use std::arch::x86_64::*;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// The sign bit of an f64.
const SIGN: f64 = -0.0;

/// Eight lanes in two AVX2 registers (lanes 0–3, 4–7).
#[derive(Clone, Copy)]
pub(crate) struct Avx2x8(__m256d, __m256d);

/// The arithmetic operators, one intrinsic per register.
macro_rules! binary_ops {
    ($($tr:ident $f:ident $op:ident),*) => {$(
        impl $tr for Avx2x8 {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                unsafe { Self($op(self.0, o.0), $op(self.1, o.1)) }
            }
        }
    )*};
}

binary_ops!(Add add _mm256_add_pd, Sub sub _mm256_sub_pd, Mul mul _mm256_mul_pd, Div div _mm256_div_pd);

impl Neg for Avx2x8 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        unsafe {
            let s = _mm256_set1_pd(SIGN);
            Self(_mm256_xor_pd(self.0, s), _mm256_xor_pd(self.1, s))
        }
    }
}

/// `_mm256_round_pd` modes: towards zero / down, exceptions suppressed.
const TRUNC: i32 = _MM_FROUND_TO_ZERO | _MM_FROUND_NO_EXC;
const FLOOR: i32 = _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC;

/// Applies a one-argument AVX2 intrinsic to both registers.
macro_rules! both {
    ($f:expr, $v:expr) => {{
        let v = $v;
        unsafe { Avx2x8($f(v.0), $f(v.1)) }
    }};
}

/// Applies a two-argument AVX2 intrinsic to both registers of two values.
macro_rules! both2 {
    ($f:expr, $a:expr, $b:expr) => {{
        let (a, b) = ($a, $b);
        unsafe { Avx2x8($f(a.0, b.0), $f(a.1, b.1)) }
    }};
}

impl Lanes for Avx2x8 {
    type Mask = Avx2x8;
    #[inline(always)]
    fn splat(x: f64) -> Self {
        unsafe { Self(_mm256_set1_pd(x), _mm256_set1_pd(x)) }
    }
    #[inline(always)]
    fn from_halves(lo: &[f64; 4], hi: &[f64; 4]) -> Self {
        unsafe { Self(_mm256_loadu_pd(lo.as_ptr()), _mm256_loadu_pd(hi.as_ptr())) }
    }
    #[inline(always)]
    fn halves(self) -> ([f64; 4], [f64; 4]) {
        let (mut lo, mut hi) = ([0.0; 4], [0.0; 4]);
        unsafe {
            _mm256_storeu_pd(lo.as_mut_ptr(), self.0);
            _mm256_storeu_pd(hi.as_mut_ptr(), self.1);
        }
        (lo, hi)
    }
    #[inline(always)]
    fn join(lo: Self, hi: Self) -> Self {
        Self(lo.0, hi.1)
    }
    #[inline(always)]
    fn swap_halves(self) -> Self {
        Self(self.1, self.0)
    }
    #[inline(always)]
    fn same_halves(self) -> Self {
        Self(self.0, self.0)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        both!(_mm256_sqrt_pd, self)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        both2!(_mm256_andnot_pd, Self::splat(SIGN), self)
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        let m = Self::splat(SIGN);
        both2!(_mm256_or_pd, both2!(_mm256_andnot_pd, m, self), both2!(_mm256_and_pd, m, sign))
    }
    #[inline(always)]
    fn trunc(self) -> Self {
        both!(_mm256_round_pd::<TRUNC>, self)
    }
    #[inline(always)]
    fn floor(self) -> Self {
        both!(_mm256_round_pd::<FLOOR>, self)
    }
    #[inline(always)]
    fn gt(self, o: Self) -> Self {
        both2!(_mm256_cmp_pd::<_CMP_GT_OQ>, self, o)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> Self {
        both2!(_mm256_cmp_pd::<_CMP_LT_OQ>, self, o)
    }
    #[inline(always)]
    fn eq(self, o: Self) -> Self {
        both2!(_mm256_cmp_pd::<_CMP_EQ_OQ>, self, o)
    }
    #[inline(always)]
    fn is_nan(self) -> Self {
        both2!(_mm256_cmp_pd::<_CMP_UNORD_Q>, self, self)
    }
    #[inline(always)]
    fn or(a: Self, b: Self) -> Self {
        both2!(_mm256_or_pd, a, b)
    }
    #[inline(always)]
    fn all(mask: Self) -> bool {
        unsafe { _mm256_movemask_pd(mask.0) & _mm256_movemask_pd(mask.1) == 0b1111 }
    }
    #[inline(always)]
    fn select(mask: Self, if_true: Self, if_false: Self) -> Self {
        unsafe {
            Self(_mm256_blendv_pd(if_false.0, if_true.0, mask.0), _mm256_blendv_pd(if_false.1, if_true.1, mask.1))
        }
    }
}

/// The four tires' forces in AVX2 lanes.
///
/// # Safety
/// The CPU must support AVX2.
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn tire_forces_avx2(
    p: &TireParams,
    kappa: &[f64; 4],
    alpha: &[f64; 4],
    fz: &[f64; 4],
    mu_road: f64,
) -> [TireForce; 4] {
    tire_forces::<Avx2x8>(p, kappa, alpha, fz, mu_road)
}

/// [`crate::fastmath::atan`] of four arguments in one AVX2 register: both halves of
/// the eight-lane type hold the same four, so the high half's operations drop out.
///
/// # Safety
/// The CPU must support AVX2.
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn atan4_avx2(x: &[f64; 4]) -> [f64; 4] {
    crate::fastmath::atan_lanes(Avx2x8::from_halves(x, x).same_halves()).halves().0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fastmath::{atan, atan_lanes, sin_cos, sin_cos_lanes};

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
