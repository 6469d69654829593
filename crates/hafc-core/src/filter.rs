//! The critically damped second-order low-pass shared by F1's smoothing of
//! the load friction ([`crate::reference`]) and the disturbance observer's
//! Q-filter ([`crate::dob`]):
//!
//! ```text
//! Q(s) = w^2 / (s + w)^2,   x = [y, y'],   y'' = w^2 (u - y) - 2 w y'
//! ```
//!
//! # Discretisation
//! Exact for an input held over the sample (zero-order hold):
//! `x(k+1) = e^{A dt} x(k) + (I - e^{A dt}) [u; 0]`, with
//! `e^{A dt} = e^{-w dt} [[1 + w dt, dt], [-w^2 dt, 1 - w dt]]`. Stable for any
//! `w dt`; the natural frequency is limited to a quarter of the sample rate
//! so that the sampled filter still resembles the continuous one.

use crate::error::{check, Error};
use crate::Real;

/// A validated critically damped low-pass at one sample time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LowPass<T> {
    w: T,
    a11: T,
    a12: T,
    a21: T,
    a22: T,
    b1: T,
    b2: T,
}

impl<T: Real> LowPass<T> {
    /// Natural frequency `hz` (Hz, positive, at most a quarter of the sample
    /// rate) at sample time `dt` (s); `name` is the configuration field the
    /// errors name, `too_fast` the error above a quarter of the sample rate.
    ///
    /// ```
    /// # use hafc_core::{filter::LowPass, Error};
    /// let fast = "dob.bandwidth_hz: above a quarter of the sample rate";
    /// assert_eq!(LowPass::try_new(300.0f64, 1e-3, "dob.bandwidth_hz", fast),
    ///            Err(Error::OutOfRange(fast)));
    /// assert_eq!(LowPass::try_new(0.0f64, 1e-3, "dob.bandwidth_hz", fast),
    ///            Err(Error::NonPositive("dob.bandwidth_hz")));
    /// ```
    pub fn try_new(
        hz: T,
        dt: T,
        name: &'static str,
        too_fast: &'static str,
    ) -> Result<Self, Error> {
        let dt = check::positive(dt, "dt")?;
        let hz = check::positive(hz, name)?;
        if hz * dt > T::of(0.25) {
            return Err(Error::OutOfRange(too_fast));
        }
        let w = T::two_pi() * hz;
        let wt = w * dt;
        let ex = (-wt).exp_fast();
        Ok(LowPass {
            w,
            a11: ex * (T::one() + wt),
            a12: ex * dt,
            a21: -ex * w * w * dt,
            a22: ex * (T::one() - wt),
            b1: T::one() - ex * (T::one() + wt),
            b2: ex * w * w * dt,
        })
    }

    /// Natural frequency `w`, rad/s.
    pub fn w(&self) -> T {
        self.w
    }

    /// `y''` at state `x = [y, y']` with input `u`.
    #[inline]
    pub fn second_derivative(&self, x: [T; 2], u: T) -> T {
        self.w * self.w * (u - x[0]) - (self.w + self.w) * x[1]
    }

    /// Advances `x = [y, y']` one sample with `u` held.
    ///
    /// ```
    /// # use hafc_core::filter::LowPass;
    /// let q = LowPass::try_new(10.0f64, 1e-3, "hz", "hz: too fast").unwrap();
    /// let mut x = [0.0, 0.0];
    /// for _ in 0..1000 { q.advance(&mut x, 2.0); }
    /// assert!((x[0] - 2.0).abs() < 1e-9 && x[1].abs() < 1e-6); // unit DC gain
    /// ```
    #[inline]
    pub fn advance(&self, x: &mut [T; 2], u: T) {
        let y = self.a11 * x[0] + self.a12 * x[1] + self.b1 * u;
        x[1] = self.a21 * x[0] + self.a22 * x[1] + self.b2 * u;
        x[0] = y;
    }

    /// The discrete matrices `(Phi, Gamma)` of [`Self::advance`], for loop
    /// analysis: `x(k+1) = Phi x(k) + Gamma u(k)`.
    pub(crate) fn matrices(&self) -> ([[T; 2]; 2], [T; 2]) {
        (
            [[self.a11, self.a12], [self.a21, self.a22]],
            [self.b1, self.b2],
        )
    }

    /// The time the step response takes to reach half way, s: `1.678 / w`
    /// (the root of `(1 + w t) e^{-w t} = 1/2`).
    pub fn half_delay(&self) -> T {
        T::of(1.678_346_990_016_661) / self.w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The stepped filter's unit step response crosses one half within the
    /// sample interval that contains `half_delay` (the zero-order-hold
    /// discretisation is exact at the sample instants for a held step), from
    /// a slow filter (its half delay some 500 samples) to the fastest
    /// allowed, in f64 and f32.
    fn crosses_at_the_half_delay<T: Real>() {
        let dt = 1e-3;
        for hz in [0.5, 1.0, 3.0, 5.0, 12.0, 40.0, 100.0, 250.0] {
            let q = LowPass::try_new(T::of(hz), T::of(dt), "hz", "too fast").unwrap();
            let at = q.half_delay().to_f64() / dt;
            let mut x = [T::zero(); 2];
            let mut first_above = None;
            for k in 1..=2000usize {
                q.advance(&mut x, T::one());
                if x[0] >= T::of(0.5) {
                    first_above = Some(k);
                    break;
                }
            }
            let k = first_above.expect("the step response reaches one half");
            assert!(
                (k as f64 - 1.0) < at && at <= k as f64,
                "{hz} Hz: half way at sample {k}, half_delay at {at:.3} samples"
            );
        }
    }

    #[test]
    fn half_delay_is_where_the_stepped_filter_is_half_way() {
        crosses_at_the_half_delay::<f64>();
        crosses_at_the_half_delay::<f32>();
    }
}
