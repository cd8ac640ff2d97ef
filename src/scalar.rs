//! The scalar type the core computes in: `f32` (what the Cortex-M4F's FPU does) or `f64` (analysis).
//!
//! Every numeric item of the core is generic over [`Real`]. The helpers here never panic, not even on
//! NaN (unlike `f32::clamp`, which panics when its bounds are NaN), so that they are safe on the
//! firmware's hot path.

pub mod lanes;

use lanes::Lanes;
use nalgebra::RealField;

/// A floating-point scalar the core can compute in: implemented for `f32` and `f64`.
pub trait Real: RealField + Copy {
    /// Four of these side by side, one per rotor ([`lanes`]).
    type X4: Lanes<Self>;
    /// Converts a literal constant (written in `f64`) to this type, rounding as `as` does.
    fn lit(x: f64) -> Self;
    /// Converts this value to `f64` exactly (`f32` widens losslessly).
    fn to_f64(self) -> f64;
    /// The correctly rounded square root: the same value as `sqrt`, but where the FPU has a square
    /// root instruction the core's hot path should use, this is that instruction. (`core` has no
    /// `sqrt`, and without `std` nalgebra's calls libm, whose `sqrtf` is a software routine on
    /// ARM: about 20 times slower than the Cortex-M4F's 14-cycle `vsqrt.f32`.)
    #[inline(always)]
    fn sqrt_hw(self) -> Self {
        self.sqrt()
    }
    /// Mantissa bits held by [`Real::octave_key`] (23 for `f32`, 20 for `f64`).
    const OCTAVE_KEY_MANTISSA: u32;
    /// The top 32 bits of the IEEE representation (sign, exponent, leading mantissa bits) as a
    /// signed integer. For non-negative values it grows with the value, and `key >> (m - s)` (m =
    /// [`Real::OCTAVE_KEY_MANTISSA`]) numbers the intervals that split every octave `[2^e, 2^(e+1))`
    /// into `2^s` equal parts: a graded table index computed without a logarithm.
    fn octave_key(self) -> i32;
    /// The value whose top 32 representation bits are `key` and whose other bits are 0: the lower
    /// end of the interval [`Real::octave_key`] numbers.
    fn from_octave_key(key: i32) -> Self;
    /// [`Real::bits32`] is the whole IEEE representation (`f32`).
    const BITS32: bool;
    /// The top 32 bits of the IEEE representation: all of it for `f32` ([`Real::BITS32`]).
    /// Non-negative values order as their representations, so a range test with non-negative ends
    /// can be one unsigned integer comparison ([`crate::rotor::RotorSet::within_limits`]).
    fn bits32(self) -> u32;
}

impl Real for f32 {
    #[cfg(target_arch = "x86_64")]
    type X4 = lanes::F32x4;
    #[cfg(not(target_arch = "x86_64"))]
    type X4 = lanes::Arr4<f32>;
    #[inline(always)]
    fn lit(x: f64) -> Self {
        x as f32
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self as f64
    }
    /// `vsqrt.f32` on hard-float ARM (every `eabihf` target has a VFP with it); elsewhere `sqrt`.
    #[inline(always)]
    fn sqrt_hw(self) -> Self {
        #[cfg(all(target_arch = "arm", target_abi = "eabihf"))]
        {
            // rustc accepts FPU registers as asm operands only with the double-precision `vfp2`
            // feature, which single-precision FPUs (Cortex-M4F) lack; so the value travels in a
            // core register and s0 is saved and restored around the instruction.
            let mut bits = self.to_bits();
            // SAFETY: VFP instructions present on every hard-float ARM target; s0 is restored, the
            // only memory touched is the 4 stack bytes vpush/vpop use.
            unsafe {
                core::arch::asm!(
                    "vpush {{s0}}",
                    "vmov s0, {x}",
                    "vsqrt.f32 s0, s0",
                    "vmov {x}, s0",
                    "vpop {{s0}}",
                    x = inout(reg) bits,
                    options(pure, nomem, preserves_flags),
                )
            };
            f32::from_bits(bits)
        }
        #[cfg(not(all(target_arch = "arm", target_abi = "eabihf")))]
        {
            // std's intrinsic with std, libm without (nalgebra's ComplexField picks).
            <f32 as nalgebra::ComplexField>::sqrt(self)
        }
    }
    const OCTAVE_KEY_MANTISSA: u32 = 23;
    #[inline(always)]
    fn octave_key(self) -> i32 {
        self.to_bits() as i32
    }
    #[inline(always)]
    fn from_octave_key(key: i32) -> Self {
        f32::from_bits(key as u32)
    }
    const BITS32: bool = true;
    #[inline(always)]
    fn bits32(self) -> u32 {
        self.to_bits()
    }
}

impl Real for f64 {
    type X4 = lanes::Arr4<f64>;
    #[inline(always)]
    fn lit(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self
    }
    const OCTAVE_KEY_MANTISSA: u32 = 20;
    #[inline(always)]
    fn octave_key(self) -> i32 {
        (self.to_bits() >> 32) as i32
    }
    #[inline(always)]
    fn from_octave_key(key: i32) -> Self {
        f64::from_bits(((key as u32) as u64) << 32)
    }
    const BITS32: bool = false;
    #[inline(always)]
    fn bits32(self) -> u32 {
        (self.to_bits() >> 32) as u32
    }
}

/// `true` when `x` is neither NaN nor ±∞.
#[inline(always)]
#[allow(clippy::eq_op)] // x - x is the NaN/∞ test itself
pub fn finite<T: Real>(x: T) -> bool {
    // `x - x` is 0 for finite x and NaN for NaN and ±∞; comparing with 0 needs no libm.
    (x - x) == T::zero()
}

/// `true` when every element is finite (all tested, no short circuit, so that a short array is
/// one vector compare).
#[inline(always)]
pub fn all_finite<T: Real>(xs: &[T]) -> bool {
    xs.iter().fold(true, |all, &x| all & finite(x))
}

/// The larger of `a` and `b`; `b` when they are unordered (NaN). Never panics.
#[inline(always)]
pub fn max<T: Real>(a: T, b: T) -> T {
    if a > b {
        a
    } else {
        b
    }
}

/// The smaller of `a` and `b`; `b` when they are unordered (NaN). Never panics.
#[inline(always)]
pub fn min<T: Real>(a: T, b: T) -> T {
    if a < b {
        a
    } else {
        b
    }
}

/// `x` limited to `[lo, hi]` (callers guarantee `lo <= hi`). Returns `lo` for a NaN `x`, so a NaN
/// never passes through a clamp. Never panics.
///
/// Written as `min(max(x, lo), hi)`: two selects, which compile to `maxss`/`minss` (`maxps`/`minps`
/// for four rotors side by side) on x86 rather than to branches.
#[inline(always)]
pub fn clamp<T: Real>(x: T, lo: T, hi: T) -> T {
    min(max(x, lo), hi)
}

/// `(x0 + x1) + (x2 + x3)`: the sum of four values as a tree (two dependent additions, not three).
#[inline(always)]
pub fn sum4<T: Real>(x: [T; 4]) -> T {
    (x[0] + x[1]) + (x[2] + x[3])
}

/// Sign of `x` as ±1 (`+1` for `+0`, `-1` for `-0` is not distinguished: returns `+1` for 0).
#[inline(always)]
pub fn sign<T: Real>(x: T) -> T {
    if x < T::zero() {
        -T::one()
    } else {
        T::one()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn helpers_handle_nan_without_panicking() {
        assert!(!finite(f32::NAN));
        assert!(!finite(f64::INFINITY));
        assert!(finite(1.0e30_f32));
        assert_eq!(clamp(f32::NAN, 0.0, 1.0), 0.0);
        assert_eq!(clamp(2.0_f64, 0.0, 1.0), 1.0);
        assert_eq!(clamp(-2.0_f64, 0.0, 1.0), 0.0);
        assert_eq!(clamp(0.5_f64, 0.0, 1.0), 0.5);
        assert_eq!(max(f64::NAN, 1.0), 1.0);
        assert_eq!(min(1.0_f32, 2.0), 1.0);
        assert_eq!(sign(-3.0_f64), -1.0);
        assert_eq!(sign(0.0_f64), 1.0);
    }

    #[test]
    fn octave_keys_number_graded_intervals() {
        // Two parts per octave: [1, 1.5) and [1.5, 2) are neighbours, and so are [0.75, 1) and [1, 1.5).
        let k = |x: f64, sub: u32| {
            (x.octave_key() >> (f64::OCTAVE_KEY_MANTISSA - sub), (x as f32).octave_key() >> (23 - sub))
        };
        for sub in 0..3 {
            let (a, b) = k(1.0, sub);
            assert_eq!(k(1.0 + 0.99 / (1 << sub) as f64, sub), (a, b));
            assert_eq!(k(1.0 + 1.0 / (1 << sub) as f64, sub), (a + 1, b + 1));
            assert_eq!(k(1.0 - 1e-6, sub), (a - 1, b - 1));
        }
        assert_eq!(f64::from_octave_key(1.5_f64.octave_key()), 1.5);
        assert_eq!(f32::from_octave_key(0.75_f32.octave_key()), 0.75);
        assert!((-1.0_f32).octave_key() < 0 && f32::NAN.octave_key() > f32::INFINITY.octave_key());
    }
}
