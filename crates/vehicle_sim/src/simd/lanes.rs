//! The lane type vector code is written against: eight f64 lanes with IEEE arithmetic
//! lane by lane and exact bit operations, implemented per instruction set (`x86.rs`).

use std::ops::{Add, Div, Mul, Neg, Sub};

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
