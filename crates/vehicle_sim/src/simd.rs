//! Runtime choice of the vector instruction set, and the lane abstraction vector code
//! is written against: arithmetic only, no physics. [`Lanes`] (`simd/lanes.rs`) is
//! eight f64 lanes; `simd/x86.rs` implements it in two AVX2 registers. The maths on
//! lanes is in [`crate::fastmath`], the tire model on lanes in `tire/lanes.rs`; CPUs
//! without AVX2 (and other architectures) run the scalar reference in [`crate::tire`].
//! Every level gives the same bits: the vector kernels perform, lane by lane, the
//! same IEEE operations in the same order as the scalar code (no fused multiply-add,
//! division stays division, selects only between values both sides compute the same
//! way), so switching levels never changes a result, only the speed.
//!
//! The level is detected once; the environment variable `VEHICLE_SIM_SIMD`
//! (`scalar` or `avx2`; read once, at the first tire evaluation) or, at any time,
//! [`set_simd_level`] can force it lower, which tests and benchmarks use to compare
//! the paths in one process. (Why AVX2 and not AVX-512: see `simd/x86.rs`.)

use std::sync::atomic::{AtomicU8, Ordering};

mod lanes;
#[cfg(target_arch = "x86_64")]
pub(crate) mod x86;

pub(crate) use lanes::Lanes;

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
