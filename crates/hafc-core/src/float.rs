//! The float type hafc is generic over.
//!
//! Every block is written once for `T: Real` and instantiated as `f32` on the
//! target and `f64` on the host. Transcendental functions come from
//! nalgebra's `RealField`, which `no_std` builds route through `libm`, except
//! those a firmware takes every sample or every execution: `exp`, `expm1`,
//! `atan2` and `sqrt` ([`Real::exp_fast`] and its kin) are `libm`'s (and
//! `std`'s) in `f64`, the host's results, and hafc's own in `f32`
//! ([`exp_f32`], [`exp_m1_f32`], [`atan2_f32`], [`sqrt_f32`]): within an ulp
//! or two, and without the calls and register spills of `libm`'s on a
//! Cortex-M4F.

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
    /// `e^self` on a sample's path (the Stribeck curve (5)): `libm`'s in
    /// `f64`; in `f32` [`exp_f32`], inline and within 1 ulp, where `libm`'s
    /// `expf` is a call of some 66 instructions and the register spills
    /// around it.
    fn exp_fast(self) -> Self;
    /// `e^self - 1`, accurate near 0 (the exact step of (4)): `libm`'s in
    /// `f64`; in `f32` [`exp_m1_f32`], within 2 ulp.
    fn exp_m1_fast(self) -> Self;
    /// `atan2(self, x)`, rad, in `(-pi, pi]` (the accelerometer pair's
    /// gravity angle): `libm`'s in `f64`; in `f32` [`atan2_f32`], within
    /// 3e-7 rad (about one ulp of pi), where `libm`'s `atan2f` and `atanf` take some 90
    /// instructions a sample.
    fn atan2_fast(self, x: Self) -> Self;
    /// `sqrt(self)`: `std`'s (correctly rounded) in `f64`; in `f32`
    /// [`sqrt_f32`], within 1 ulp, where `libm`'s `sqrtf` computes the root
    /// bit by bit in integer arithmetic (this FPU's `VSQRT` is not reachable
    /// from `no_std` Rust without `unsafe`).
    fn sqrt_fast(self) -> Self;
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
        exp_f32(y * self.log_e())
    }
    #[inline]
    fn exp_fast(self) -> Self {
        exp_f32(self)
    }
    #[inline]
    fn exp_m1_fast(self) -> Self {
        exp_m1_f32(self)
    }
    #[inline]
    fn atan2_fast(self, x: Self) -> Self {
        atan2_f32(self, x)
    }
    #[inline]
    fn sqrt_fast(self) -> Self {
        sqrt_f32(self)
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
    fn exp_fast(self) -> Self {
        ComplexField::exp(self)
    }
    #[inline]
    fn exp_m1_fast(self) -> Self {
        ComplexField::exp_m1(self)
    }
    #[inline]
    fn atan2_fast(self, x: Self) -> Self {
        RealField::atan2(self, x)
    }
    #[inline]
    fn sqrt_fast(self) -> Self {
        ComplexField::sqrt(self)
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

/// `x = k ln 2 + r` with `|r| <= ln 2 / 2` (plus rounding), and `e^r - 1`:
/// Cephes' single-precision reduction (`ln 2` in two parts, the first exact
/// in products with `k`) and its minimax polynomial (`expf.c`), written so
/// that `e^r - 1 = r + r^2 P(r)` keeps its relative accuracy near 0. `k` is
/// rounded by the `1.5 * 2^23` shift (exact for `|k| < 2^22`; the callers
/// clamp `x` first). A NaN `x` gives `k = 0` and a NaN `e^r - 1`.
#[inline]
fn exp_reduced(x: f32) -> (i32, f32) {
    const SHIFT: f32 = 12_582_912.0;
    let kf = (x * core::f32::consts::LOG2_E + SHIFT) - SHIFT;
    let r = (x - kf * 0.693_359_4) - kf * -2.121_944_4e-4;
    let p = ((((1.987_569_1e-4 * r + 1.398_199_9e-3) * r + 8.333_452e-3) * r + 4.166_579_6e-2) * r
        + 1.666_666_5e-1)
        * r
        + 0.5;
    // (`as` saturates; NaN gives 0)
    (kf as i32, r + r * r * p)
}

/// `m 2^k` for `k` in `[-150, 128]` and `m` in `[0.5, 2]`: `m` times two
/// normal powers of two in turn, so that the first product is exact, a
/// subnormal result rounds once, and `m 2^128` is finite below
/// `f32::MAX` (the last half ulp of `ln f32::MAX`'s neighbourhood).
#[inline]
fn scaled(m: f32, k: i32) -> f32 {
    let half = k >> 1;
    let f = |n: i32| f32::from_bits(((n + 127) as u32) << 23);
    (m * f(half)) * f(k - half)
}

/// The argument range where `e^x` is neither 0 nor inf in `f32`, widened a
/// little: clamped into it, the reduction's `k` stays in [`scaled`]'s range
/// and the results underflow to 0 and overflow to inf by themselves.
#[inline]
fn exp_argument(x: f32) -> f32 {
    x.within(-104.0, 89.0)
}

/// `e^x` in `f32` within 1 ulp: the reduction `x = k ln 2 + r` (Cephes'
/// polynomial for `e^r - 1`) and a scaling by `2^k` in two exact steps,
/// without a call and with no branch but the clamp. NaN stays NaN.
///
/// ```
/// use hafc_core::float::exp_f32;
/// assert_eq!(exp_f32(0.0), 1.0);
/// assert!((exp_f32(1.0) - core::f32::consts::E).abs() <= f32::EPSILON * 3.0);
/// assert_eq!(exp_f32(-200.0), 0.0);
/// assert_eq!(exp_f32(100.0), f32::INFINITY);
/// assert!(exp_f32(f32::NAN).is_nan());
/// ```
#[inline]
pub fn exp_f32(x: f32) -> f32 {
    let (k, em) = exp_reduced(exp_argument(x));
    scaled(1.0 + em, k)
}

/// `e^x - 1` in `f32` within 2 ulp (1 ulp for `x <= 0`, where hafc takes
/// it): `2^k (e^r - 1) + (2^k - 1)` from the reduction of [`exp_f32`], which is `e^r - 1`
/// itself for `|x| < ln 2 / 2`. It rounds to exactly `-1` from
/// [`Real::EXPM1_SATURATED`] down, as a faithful `expm1f` does.
///
/// ```
/// use hafc_core::float::exp_m1_f32;
/// assert_eq!(exp_m1_f32(0.0), 0.0);
/// assert!((exp_m1_f32(1e-6) - 1e-6).abs() < 1e-12);
/// assert_eq!(exp_m1_f32(-30.0), -1.0);
/// assert!(exp_m1_f32(f32::NAN).is_nan());
/// ```
#[inline]
pub fn exp_m1_f32(x: f32) -> f32 {
    let (k, em) = exp_reduced(exp_argument(x));
    if k > 64 {
        // `2^k` itself may overflow, and the 1 is below the rounding
        return scaled(1.0 + em, k) - 1.0;
    }
    let s = scaled(1.0, k);
    s * em + (s - 1.0)
}

/// `atan2(y, x)` in `f32`, rad, within 3e-7 (about one ulp of pi): the ratio of the smaller
/// to the larger magnitude, in `[0, 1]`, reduced by `atan t = pi/4 +
/// atan((t - 1)/(t + 1))` above `tan(pi/8)`, Cephes' single-precision
/// minimax polynomial (`atanf.c`), and the octant restored. `atan2(0, 0)`
/// is 0, as `libm`'s (with its signs); NaN in either gives NaN.
///
/// ```
/// use hafc_core::float::atan2_f32;
/// for (y, x) in [(0.3f32, 0.9f32), (-2.0, 0.5), (1.0, -1.0), (-0.1, -3.0)] {
///     assert!((atan2_f32(y, x) - y.atan2(x)).abs() < 3e-7);
/// }
/// assert_eq!(atan2_f32(0.0, 0.0), 0.0);
/// assert!(atan2_f32(f32::NAN, 1.0).is_nan());
/// ```
#[inline]
pub fn atan2_f32(y: f32, x: f32) -> f32 {
    use core::f32::consts::{FRAC_PI_2, FRAC_PI_4, PI};
    let (ax, ay) = (x.abs(), y.abs());
    let steep = ay > ax;
    let (num, den) = if steep { (ax, ay) } else { (ay, ax) };
    // (where `den` is 0, `num` is 0 or NaN)
    let t = if den == 0.0 { num } else { num / den };
    let reduced = t > 0.414_213_57;
    let (t, base) = if reduced {
        ((t - 1.0) / (t + 1.0), FRAC_PI_4)
    } else {
        (t, 0.0)
    };
    let z = t * t;
    let a = base
        + (((8.053_744_5e-2 * z - 1.387_768_6e-1) * z + 1.997_771_1e-1) * z - 3.333_295e-1) * z * t
        + t;
    let a = if steep { FRAC_PI_2 - a } else { a };
    let a = if x.is_sign_negative() { PI - a } else { a };
    if y.is_sign_negative() {
        -a
    } else {
        a
    }
}

/// `sqrt(x)` in `f32` within 1 ulp: Heron's iteration `s <- (s + x/s) / 2`
/// three times from the halved exponent (`bits / 2 + 0x1fbd1df5`, within 4 %
/// of the root; the three steps take that to the rounding), subnormal `x`
/// scaled by `2^24` first. As the IEEE root: `sqrt(+-0) = +-0`,
/// `sqrt(inf) = inf`, NaN below 0 and for NaN.
///
/// ```
/// use hafc_core::float::sqrt_f32;
/// assert_eq!(sqrt_f32(4.0), 2.0);
/// assert_eq!(sqrt_f32(0.0), 0.0);
/// assert_eq!(sqrt_f32(f32::INFINITY), f32::INFINITY);
/// assert!(sqrt_f32(-1.0).is_nan() && sqrt_f32(f32::NAN).is_nan());
/// ```
///
/// Inline, for the supervisor's two roots at the end of each execution (the
/// step's worst case); code run once takes the out-of-line `sqrt_once`.
#[inline]
pub fn sqrt_f32(x: f32) -> f32 {
    let (x, scale) = if x < f32::MIN_POSITIVE {
        (x * 16_777_216.0, 1.0 / 4096.0)
    } else {
        (x, 1.0)
    };
    if !(x > 0.0 && x < f32::INFINITY) {
        return if x == 0.0 || x == f32::INFINITY {
            x
        } else {
            f32::NAN
        };
    }
    let mut s = f32::from_bits((x.to_bits() >> 1) + 0x1fbd_1df5);
    for _ in 0..3 {
        s = 0.5 * (s + x / s);
    }
    s * scale
}

/// [`Real::sqrt_fast`] out of line, for code run once (start-up, a restored
/// record): one copy of the root serves it all.
#[inline(never)]
pub(crate) fn sqrt_once<T: Real>(x: T) -> T {
    x.sqrt_fast()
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
    use super::{all_finite, atan2_f32, exp_f32, exp_m1_f32, sqrt_f32, Real};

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

    /// Distance in units in the last place of `want` (rounded to `f32`).
    fn ulps(got: f32, want: f64) -> f64 {
        let w = want as f32;
        if got == w {
            return 0.0;
        }
        let ulp = f64::from(f32::from_bits(w.abs().to_bits() + 1) - w.abs());
        (f64::from(got) - want).abs() / ulp
    }

    #[test]
    fn the_exponentials_are_within_their_ulps() {
        let (mut exp, mut m1_neg, mut m1) = (0.0f64, 0.0f64, 0.0f64);
        // up to ln(f32::MAX) = 88.7228, where the results stay finite
        for i in 0..=400_000 {
            let x = -87.0 + 175.72 * f64::from(i) / 400_000.0;
            let x32 = x as f32;
            let xd = f64::from(x32);
            if xd.exp() < f64::from(f32::MAX) {
                exp = exp.max(ulps(exp_f32(x32), xd.exp()));
                assert!(
                    exp_f32(x32).is_finite() && exp_m1_f32(x32).is_finite(),
                    "{x32}"
                );
            }
            let u = ulps(exp_m1_f32(x32), xd.exp_m1());
            if xd <= 0.0 {
                m1_neg = m1_neg.max(u);
            }
            if xd.exp() < f64::from(f32::MAX) {
                m1 = m1.max(u);
            }
        }
        // subnormal results: within half of the smallest subnormal, and
        // monotone
        let mut last = 0.0f32;
        for i in 0..=20_000 {
            let x = -104.0 + 17.0 * f64::from(i) / 20_000.0;
            let (x32, want) = (x as f32, (x as f32 as f64).exp());
            let got = exp_f32(x32);
            assert!(
                (f64::from(got) - want).abs() <= 0.5001 * 2f64.powi(-149) + 1e-7 * want,
                "{x32}"
            );
            assert!(got >= last, "{x32}");
            last = got;
        }
        // near 0, where the relative accuracy of `e^x - 1` matters
        for i in 1..=100_000 {
            for x in [1e-9 * f64::from(i), -1e-6 * f64::from(i)] {
                let x32 = x as f32;
                let u = ulps(exp_m1_f32(x32), f64::from(x32).exp_m1());
                m1 = m1.max(u);
                if x < 0.0 {
                    m1_neg = m1_neg.max(u);
                }
            }
        }
        std::println!("exp {exp:.2} ulp, expm1 {m1:.2} ulp ({m1_neg:.2} for x <= 0)");
        assert!(
            exp <= 1.0 && m1_neg <= 1.0 && m1 <= 2.0,
            "{exp} {m1_neg} {m1}"
        );
        assert_eq!(exp_f32(-104.0), 0.0);
        assert_eq!(exp_f32(88.8), f32::INFINITY);
        assert_eq!(exp_m1_f32(88.8), f32::INFINITY);
        assert_eq!(exp_m1_f32(-104.0), -1.0);
        assert!(exp_f32(f32::NAN).is_nan() && exp_m1_f32(f32::NAN).is_nan());
        assert_eq!(exp_f32(-1e30), 0.0);
        assert_eq!(exp_m1_f32(f32::INFINITY), f32::INFINITY);
    }

    #[test]
    fn atan2_is_within_its_bound_in_every_octant() {
        let mut worst = 0.0f64;
        for i in 0..200_000 {
            // every angle of (-pi, pi), just inside its ends
            let a = core::f64::consts::PI * (2.0 * f64::from(i) / 200_000.0 - 1.0) * 0.999_999;
            for r in [1e-3, 0.7, 9.81, 300.0] {
                let (y, x) = ((r * a.sin()) as f32, (r * a.cos()) as f32);
                let want = f64::from(y).atan2(f64::from(x));
                worst = worst.max((f64::from(atan2_f32(y, x)) - want).abs());
            }
        }
        std::println!("atan2: {worst:.3e} rad");
        assert!(worst <= 3e-7, "{worst}");
        for (y, x) in [
            (0.0f32, 0.0f32),
            (0.0, -0.0),
            (-0.0, 0.0),
            (-0.0, -0.0),
            (0.0, 5.0),
        ] {
            assert_eq!(
                atan2_f32(y, x).to_bits(),
                y.atan2(x).to_bits(),
                "({y}, {x})"
            );
        }
        assert!(atan2_f32(1.0, f32::NAN).is_nan() && atan2_f32(f32::NAN, 0.0).is_nan());
        assert_eq!(atan2_f32(f32::INFINITY, 1.0), core::f32::consts::FRAC_PI_2);
    }

    #[test]
    fn sqrt_is_within_an_ulp() {
        let mut worst = 0.0f64;
        // every exponent, 2^12 mantissas each, subnormals included
        for e in 0u32..255 {
            for m in 0u32..4096 {
                let x = f32::from_bits((e << 23) | (m << 11) | (m & 0x7ff));
                if x > 0.0 {
                    worst = worst.max(ulps(sqrt_f32(x), f64::from(x).sqrt()));
                }
            }
        }
        std::println!("sqrt: {worst:.2} ulp");
        assert!(worst <= 1.0, "{worst}");
        assert_eq!(sqrt_f32(-0.0).to_bits(), (-0.0f32).to_bits());
        assert!(ulps(sqrt_f32(f32::MAX), f64::from(f32::MAX).sqrt()) <= 1.0);
        assert!(sqrt_f32(-f32::MIN_POSITIVE).is_nan());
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
