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
    // out of line: one copy of `ln` for the plan's two powers
    #[inline(never)]
    fn power(self, y: Self) -> Self {
        ComplexField::exp(y * ComplexField::ln(self))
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
    fn finite(self) -> bool {
        self.is_finite()
    }
}

impl Real for f64 {
    #[inline]
    fn power(self, y: Self) -> Self {
        ComplexField::powf(self, y)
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
    use super::all_finite;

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
