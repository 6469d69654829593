//! The float type hafc is generic over.
//!
//! Every block is written once for `T: Real` and instantiated as `f32` on the
//! target and `f64` on the host. Transcendental functions come from
//! nalgebra's `RealField`, which `no_std` builds route through `libm`.

use nalgebra::{ComplexField, RealField};

/// A real scalar: `f32` or `f64`.
///
/// `RealField` supplies arithmetic and `libm`-backed functions
/// (`exp`, `sqrt`, `abs`, ...); this trait adds lossless-enough conversion
/// of the literal constants used by the algorithms.
pub trait Real: RealField + Copy + core::fmt::Debug + Default + 'static {
    /// Converts an `f64` constant to `Self` (rounding for `f32`).
    fn of(x: f64) -> Self;
    /// Converts `self` to `f64` (exact for both implementations).
    fn to_f64(self) -> f64;
    /// Converts `self` to `f32` (rounding for `f64`; what a stored record
    /// holds, [`crate::compensator::SNAPSHOT_BYTES`]).
    fn to_f32(self) -> f32;
    /// Converts an `f32` to `Self` (exact).
    fn of_f32(x: f32) -> Self;
    /// Converts a small integer (a count or a sign) to `Self`: a single
    /// conversion instruction on an FPU, where going through `f64` would call
    /// the soft-float library. Exact for `|n| <= 2^24` in `f32`.
    fn of_i32(n: i32) -> Self;
    /// Converts a count to `Self` (rounding above `2^24` in `f32`).
    fn of_u32(n: u32) -> Self;
    /// `true` if the value is neither infinite nor NaN.
    #[inline]
    fn finite(self) -> bool {
        self.to_f64().is_finite()
    }
    /// `self^y` for `self > 0`: `libm`'s `pow` in `f64`; `exp(y ln self)`
    /// in `f32` (within a few ulp of `powf`), because single-precision
    /// `powf` takes 1.5 KB of a firmware image's flash and the one power hafc
    /// takes is at start-up (the trajectory plan), where `exp` and `ln` are
    /// linked anyway.
    fn power(self, y: Self) -> Self;
    /// Natural logarithm, out of line in `f32`: hafc takes logarithms only
    /// at start-up (the trajectory plan's powers, the controller's
    /// stability test), and one copy of `logf` serves them all.
    fn log_e(self) -> Self;
    /// The value as a count: `None` if negative, non-finite or above
    /// `u32::MAX` (the fraction is dropped). One conversion instruction in
    /// `f32`, where going through `f64` would link the soft-float library.
    fn count(self) -> Option<u32>;
    /// `max(self, lo)` by one comparison: on this FPU `RealField::max`
    /// is a call to `fmaxf`. A NaN `self` stays NaN (the blocks' finiteness
    /// checks catch it; `fmax` would hide it).
    #[inline]
    fn at_least(self, lo: Self) -> Self {
        if self < lo {
            lo
        } else {
            self
        }
    }
    /// `min(self, hi)` by one comparison; a NaN `self` stays NaN.
    #[inline]
    fn at_most(self, hi: Self) -> Self {
        if self > hi {
            hi
        } else {
            self
        }
    }
    /// `self` clamped to `[lo, hi]` (`lo <= hi`) by two comparisons; a NaN
    /// `self` stays NaN.
    #[inline]
    fn within(self, lo: Self, hi: Self) -> Self {
        self.at_least(lo).at_most(hi)
    }
    /// The `x` above which `exp(-x) < ulp(1) / 8`: there `-expm1(-x)`
    /// rounds to exactly 1 in this type for any faithful `expm1` (`libm`
    /// itself returns `-1` from this point on: `27 ln 2` in `f32`, `56 ln 2`
    /// in `f64`), so that the call can be skipped without changing a bit.
    const EXPM1_SATURATED: Self;
    /// Sign with `sgn(0) = 0` (the convention of (4) and FF-C).
    #[inline]
    fn sgn(self) -> Self {
        if self > Self::zero() {
            Self::one()
        } else if self < Self::zero() {
            -Self::one()
        } else {
            Self::zero()
        }
    }
}

impl Real for f32 {
    const EXPM1_SATURATED: f32 = 27.0 * core::f32::consts::LN_2;
    // out of line: one copy of `ln` for the plan's two powers and the
    // controller's test
    #[inline(never)]
    fn power(self, y: Self) -> Self {
        ComplexField::exp(y * self.log_e())
    }
    #[inline(never)]
    fn log_e(self) -> Self {
        ComplexField::ln(self)
    }
    #[inline]
    fn count(self) -> Option<u32> {
        // 2^32 is exact in f32; `as` truncates toward zero
        (0.0..4_294_967_296.0)
            .contains(&self)
            .then_some(self as u32)
    }
    #[inline]
    fn of_i32(n: i32) -> Self {
        n as f32
    }
    #[inline]
    fn of_u32(n: u32) -> Self {
        n as f32
    }
    #[inline]
    fn of(x: f64) -> Self {
        x as f32
    }
    #[inline]
    fn to_f64(self) -> f64 {
        f64::from(self)
    }

    #[inline]
    fn to_f32(self) -> f32 {
        self
    }

    #[inline]
    fn of_f32(x: f32) -> Self {
        x
    }

    #[inline]
    fn finite(self) -> bool {
        self.is_finite()
    }
}

impl Real for f64 {
    const EXPM1_SATURATED: f64 = 56.0 * core::f64::consts::LN_2;
    #[inline]
    fn power(self, y: Self) -> Self {
        ComplexField::powf(self, y)
    }
    #[inline]
    fn log_e(self) -> Self {
        ComplexField::ln(self)
    }
    #[inline]
    fn count(self) -> Option<u32> {
        (0.0..4_294_967_296.0)
            .contains(&self)
            .then_some(self as u32)
    }
    #[inline]
    fn of_i32(n: i32) -> Self {
        n as f64
    }
    #[inline]
    fn of_u32(n: u32) -> Self {
        n as f64
    }
    #[inline]
    fn of(x: f64) -> Self {
        x
    }
    #[inline]
    fn to_f64(self) -> f64 {
        self
    }
    #[inline]
    fn to_f32(self) -> f32 {
        self as f32
    }
    #[inline]
    fn of_f32(x: f32) -> Self {
        f64::from(x)
    }
    #[inline]
    fn finite(self) -> bool {
        self.is_finite()
    }
}

/// `true` if every value is finite, with one comparison: `x * 0` is `0`
/// for a finite `x` and NaN otherwise, and a NaN survives the sum. Exact (no
/// overflow for large finite values) and branch-free, where one test per
/// value would cost a compare and a branch each on a small core.
#[inline]
pub(crate) fn all_finite<T: Real>(xs: impl IntoIterator<Item = T>) -> bool {
    let zero = T::zero();
    xs.into_iter().fold(zero, |acc, x| acc + x * zero) == zero
}

#[cfg(test)]
mod tests {
    use super::{all_finite, Real};

    #[test]
    fn comparisons_bound_and_keep_nan() {
        assert_eq!(2.0f32.within(0.0, 1.0), 1.0);
        assert_eq!((-2.0f64).within(0.0, 1.0), 0.0);
        assert_eq!(0.5f32.at_least(0.0).at_most(1.0), 0.5);
        assert!(f32::NAN.within(0.0, 1.0).is_nan());
        assert!(f64::NAN.at_least(0.0).is_nan());
    }

    #[test]
    fn counts_refuse_what_no_u32_holds() {
        assert_eq!(3.7f32.count(), Some(3));
        assert_eq!(4_294_967_295.0f64.count(), Some(u32::MAX));
        for bad in [-1.0, 4_294_967_296.0, f64::NAN, f64::INFINITY] {
            assert_eq!(bad.count(), None);
            assert_eq!((bad as f32).count(), None);
        }
    }

    #[test]
    fn all_finite_finds_any_nan_or_infinity() {
        assert!(all_finite([0.0f32, -1.0, f32::MAX, f32::MIN_POSITIVE]));
        assert!(all_finite([f64::MAX, f64::MAX]));
        assert!(all_finite::<f64>([]));
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            assert!(!all_finite([1.0, bad, 2.0]));
        }
        assert!(!all_finite([f64::INFINITY, f64::NEG_INFINITY]));
    }
}
