//! The eight-lane type on x86-64: two AVX2 registers.
//!
//! Every method is an `#[inline(always)]` wrapper of one intrinsic (or a pair). The
//! wrappers carry no target feature themselves; they only ever run inlined into the
//! AVX2 entry points (`tire::lanes::tire_forces_avx2`, `fastmath::atan4_avx2`), which
//! enable AVX2 and which are called only after [`crate::simd::simd_level`] has
//! detected it. That is the safety argument for every `unsafe` block here. Only plain
//! add/sub/mul/div/sqrt intrinsics are used: no `fmadd`, and the kernel enables no
//! FMA, so nothing is fused or reassociated.
//!
//! Why no AVX-512 kernel: one was written (one 512-bit register for the eight lanes)
//! and gave 16% fewer env-steps/s than this one on an AVX-512 Xeon, because the
//! kernel is a single dependency chain per car and 512-bit division and square root
//! have about 1.6 times the latency of 256-bit ones; its intrinsics also need Rust
//! 1.89, above this crate's minimum. Eight lanes of several cars at once would be
//! throughput-bound and could use it.

use super::lanes::Lanes;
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
