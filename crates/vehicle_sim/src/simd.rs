//! Runtime choice of the vector instruction set for the tire model, and the lane
//! abstraction the vector kernels are written against.
//!
//! The four tires of a car are evaluated together in eight f64 lanes (see
//! `simd/tire.rs`), held in two AVX2 registers; CPUs without AVX2 (and other
//! architectures) run the scalar reference in [`crate::tire`].
//! Every level gives the same bits: the vector kernels perform, lane by lane, the
//! same IEEE operations in the same order as the scalar code (no fused multiply-add,
//! division stays division, selects only between values both sides compute the same
//! way), so switching levels never changes a result, only the speed.
//!
//! The level is detected once; the environment variable `VEHICLE_SIM_SIMD`
//! (`scalar` or `avx2`; read once, at the first tire evaluation) or, at any time,
//! [`set_simd_level`] can force it lower, which tests and benchmarks use to compare
//! the paths in one process. (Why AVX2 and not AVX-512: see `simd/x86.rs`.)

use std::ops::{Add, Div, Mul, Neg, Sub};
use std::sync::atomic::{AtomicU8, Ordering};

// The lane code is written for any architecture; only x86-64 has a kernel so far.
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
pub(crate) mod tire;
#[cfg(target_arch = "x86_64")]
pub(crate) mod x86;

/// Instruction set level of the tire kernels, from least to most capable.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum SimdLevel {
    /// Plain f64 code, the reference (any CPU).
    Scalar,
    /// Two 256-bit AVX2 registers per eight lanes (x86-64 with AVX2).
    Avx2,
}

impl SimdLevel {
    /// The name `VEHICLE_SIM_SIMD` accepts: `scalar` or `avx2`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Scalar => "scalar",
            Self::Avx2 => "avx2",
        }
    }

    /// The level called `name` (see [`SimdLevel::name`]), if any.
    pub fn from_name(name: &str) -> Option<Self> {
        [Self::Scalar, Self::Avx2].into_iter().find(|l| l.name() == name.trim())
    }

    fn from_code(code: u8) -> Self {
        if code == Self::Avx2 as u8 {
            Self::Avx2
        } else {
            Self::Scalar
        }
    }
}

/// The most capable level this CPU supports.
pub fn detected_simd_level() -> SimdLevel {
    #[cfg(target_arch = "x86_64")]
    if is_x86_feature_detected!("avx2") {
        return SimdLevel::Avx2;
    }
    SimdLevel::Scalar
}

/// Not yet chosen: the first call of [`simd_level`] decides.
const UNSET: u8 = u8::MAX;
static LEVEL: AtomicU8 = AtomicU8::new(UNSET);

/// The level the tire model runs at now: the detected one, or the lower one
/// `VEHICLE_SIM_SIMD` or [`set_simd_level`] asked for.
#[inline]
pub fn simd_level() -> SimdLevel {
    match LEVEL.load(Ordering::Relaxed) {
        UNSET => {
            let requested = std::env::var("VEHICLE_SIM_SIMD").ok().and_then(|v| SimdLevel::from_name(&v));
            set_simd_level(requested.unwrap_or_else(detected_simd_level))
        }
        code => SimdLevel::from_code(code),
    }
}

/// Runs the tire model at `level`, or at the most capable supported level below it;
/// returns the level in effect. Results do not depend on it, so it may change at
/// any time, from any thread.
pub fn set_simd_level(level: SimdLevel) -> SimdLevel {
    let level = level.min(detected_simd_level());
    LEVEL.store(level as u8, Ordering::Relaxed);
    level
}

/// [`crate::fastmath::atan`] of four arguments (the car's slip angles) at
/// [`simd_level`]: the same bits at every level.
#[inline(always)]
pub(crate) fn atan4(x: &[f64; 4]) -> [f64; 4] {
    match simd_level() {
        // SAFETY: `simd_level` is never above the detected level.
        #[cfg(target_arch = "x86_64")]
        SimdLevel::Avx2 => unsafe { x86::atan4_avx2(x) },
        _ => x.map(crate::fastmath::atan),
    }
}

/// Eight f64 lanes. The operators are the IEEE operations lane by lane; everything
/// else is exact (bit manipulation, rounding to an integer, comparisons, selects).
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
pub(crate) trait Lanes:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self> + Neg<Output = Self>
{
    /// Result of a lane-wise comparison.
    type Mask: Copy;
    /// Every lane `x`.
    fn splat(x: f64) -> Self;
    /// Lanes 0–3 from `lo`, 4–7 from `hi`.
    fn from_halves(lo: &[f64; 4], hi: &[f64; 4]) -> Self;
    /// Lanes 0–3 and 4–7.
    fn halves(self) -> ([f64; 4], [f64; 4]);
    /// Lanes 0–3 of `lo`, 4–7 of `hi`.
    fn join(lo: Self, hi: Self) -> Self;
    /// Lanes 4–7 then 0–3.
    fn swap_halves(self) -> Self;
    /// A value whose two halves are equal, as it is: a two-register type may return
    /// its low half twice, so that the high half's operations drop out.
    fn same_halves(self) -> Self;
    /// Correctly rounded square root.
    fn sqrt(self) -> Self;
    /// |x| (clears the sign bit).
    fn abs(self) -> Self;
    /// |x| with the sign bit of `sign`.
    fn copysign(self, sign: Self) -> Self;
    /// Rounded towards zero to an integer.
    fn trunc(self) -> Self;
    /// Rounded down to an integer.
    fn floor(self) -> Self;
    /// self > other (false where either is NaN).
    fn gt(self, other: Self) -> Self::Mask;
    /// self < other (false where either is NaN).
    fn lt(self, other: Self) -> Self::Mask;
    /// self == other (false where either is NaN).
    fn eq(self, other: Self) -> Self::Mask;
    /// Lanes that are NaN.
    fn is_nan(self) -> Self::Mask;
    /// Lanes where `a` or `b` holds.
    fn or(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// True when `mask` holds in every lane.
    fn all(mask: Self::Mask) -> bool;
    /// `if_true` where `mask` holds, else `if_false`.
    fn select(mask: Self::Mask, if_true: Self, if_false: Self) -> Self;

    /// `f64::max` of two values that may be NaN, as compiled for x86-64: the other
    /// operand where `self` is NaN, else `other` if it is larger, else `self` (so
    /// max(−0, +0) is −0). The bit-identity test pins this at signed zeros.
    #[inline(always)]
    fn max_num(self, other: Self) -> Self {
        Self::select(self.is_nan(), other, Self::select(other.gt(self), other, self))
    }

    /// `f64::max(self, 0.0)` as compiled for x86-64, where the constant is known not
    /// to be NaN: `self` if it is larger than zero, else +0 (NaN and −0 give +0).
    #[inline(always)]
    fn max_zero(self) -> Self {
        let zero = Self::splat(0.0);
        Self::select(self.gt(zero), self, zero)
    }

    /// `f64::clamp(self, 0.0, 1.0)`: NaN and −0 pass through.
    #[inline(always)]
    fn clamp01(self) -> Self {
        let (zero, one) = (Self::splat(0.0), Self::splat(1.0));
        let low = Self::select(self.lt(zero), zero, self);
        Self::select(low.gt(one), one, low)
    }

    /// Lanes 0–3 `lo`, lanes 4–7 `hi`.
    #[inline(always)]
    fn pair(lo: f64, hi: f64) -> Self {
        Self::from_halves(&[lo; 4], &[hi; 4])
    }

    /// The eight lanes, for the scalar fallback of out-of-range arguments.
    #[inline(always)]
    fn to_array(self) -> [f64; 8] {
        let (lo, hi) = self.halves();
        std::array::from_fn(|i| if i < 4 { lo[i] } else { hi[i - 4] })
    }

    /// Lanes from an array (inverse of [`Lanes::to_array`]).
    #[inline(always)]
    fn from_array(a: &[f64; 8]) -> Self {
        Self::from_halves(&[a[0], a[1], a[2], a[3]], &[a[4], a[5], a[6], a[7]])
    }
}
