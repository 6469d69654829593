//! Load-side friction compensation (28)-(29).
//!
//! ```text
//! fhat_l  = rhat_l Fhat                                      (28)
//! rhat_l' = -gamma_rl Fhat ehat_l,  ehat_l = thhat_l - th_ld   (29)
//! ```
//!
//! The load friction is modelled as a share of the motor-referred friction,
//! `f_l = r_l F` (8); `fhat_l` reaches the load through F1 (10). `thhat_l` is
//! an *estimated* load position supplied by the caller (a load-side
//! estimator; a load encoder serves only to evaluate).
//!
//! Sign: moving forwards (`Fhat > 0`) the load lags (`ehat_l < 0`), so `rhat_l`
//! grows and F1 advances the motor; backwards both signs flip and the product
//! is the same.
//!
//! # Discretisation and bounds
//! Forward Euler on (29). `rhat_l` is projected onto its physical range
//! `[0, N]` (8): a negative share would mean friction that drives the load,
//! and a share above `N` more load friction than there is in total.

use crate::error::{check, Error};
use crate::Real;

/// Gains of (28)-(29).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadCompensationConfig<T> {
    /// Adaptation gain `gamma_rl` of (29), 1/(N m rad s), `>= 0`.
    pub gamma_rl: T,
    /// Initial share `rhat_l(0)`, in `[0, N]`.
    pub r_l_initial: T,
}

/// Validated load compensation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadCompensation<T> {
    gamma_dt: T,
    r_max: T,
    r0: T,
}

/// State of (29).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LoadCompensationState<T> {
    /// `rhat_l`.
    pub r_hat: T,
}

/// One step of (28)-(29).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LoadCompensationOutput<T> {
    /// `fhat_l` of (28), N m (load side); 0 while inactive.
    pub f_hat_l: T,
    /// `ehat_l = thhat_l - th_ld`, rad (0 without an estimate).
    pub e_l_hat: T,
}

impl<T: Real> LoadCompensationConfig<T> {
    /// Validates for sample time `dt` (s) and gear ratio `n`.
    ///
    /// ```
    /// # use hafc_core::{load_compensation::LoadCompensationConfig, Error};
    /// let c = LoadCompensationConfig { gamma_rl: 1e3, r_l_initial: 100.0 };
    /// assert_eq!(c.try_build(1e-3, 80.0),
    ///            Err(Error::OutOfRange("load.r_l_initial: outside [0, N]")));
    /// ```
    pub fn try_build(&self, dt: T, n: T) -> Result<LoadCompensation<T>, Error> {
        let dt = check::positive(dt, "dt")?;
        let n = check::positive(n, "n")?;
        let g = check::non_negative(self.gamma_rl, "load.gamma_rl")?;
        let r0 = check::finite(self.r_l_initial, "load.r_l_initial")?;
        if r0 < T::zero() || r0 > n {
            return Err(Error::OutOfRange("load.r_l_initial: outside [0, N]"));
        }
        Ok(LoadCompensation {
            gamma_dt: g * dt,
            r_max: n,
            r0,
        })
    }
}

impl<T: Real> LoadCompensation<T> {
    /// The state at start-up, `rhat_l = r_l_initial`.
    pub fn state(&self) -> LoadCompensationState<T> {
        LoadCompensationState { r_hat: self.r0 }
    }

    /// One sample. Inactive: `fhat_l = 0` and `rhat_l` holds. Active: (28),
    /// then (29) if a load estimate `theta_l_hat` is available (else
    /// `rhat_l` holds).
    ///
    /// ```
    /// # use hafc_core::load_compensation::LoadCompensationConfig;
    /// let lc = LoadCompensationConfig { gamma_rl: 1e3f64, r_l_initial: 2.0 }.try_build(1e-3, 80.0).unwrap();
    /// let mut st = lc.state();
    /// // Fhat = 0.5, load lagging by 1e-3 rad: fhat_l = 2*0.5 = 1;
    /// // rhat_l <- 2 - 1e-3*1e3*0.5*(-1e-3) = 2.0005
    /// let out = lc.step(&mut st, 0.5, Some(0.999), 1.0, true);
    /// assert!((out.f_hat_l - 1.0).abs() < 1e-15 && (st.r_hat - 2.0005).abs() < 1e-12);
    /// ```
    #[inline]
    pub fn step(
        &self,
        st: &mut LoadCompensationState<T>,
        f_hat: T,
        theta_l_hat: Option<T>,
        theta_ld: T,
        active: bool,
    ) -> LoadCompensationOutput<T> {
        let e_l_hat = theta_l_hat.map_or(T::zero(), |th| th - theta_ld);
        if !active {
            return LoadCompensationOutput {
                f_hat_l: T::zero(),
                e_l_hat,
            };
        }
        let f_hat_l = st.r_hat * f_hat;
        if theta_l_hat.is_some() {
            st.r_hat = (st.r_hat - self.gamma_dt * f_hat * e_l_hat).clamp(T::zero(), self.r_max);
        }
        LoadCompensationOutput { f_hat_l, e_l_hat }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sign_and_projection<T: Real>() {
        let lc = LoadCompensationConfig {
            gamma_rl: T::of(1e4),
            r_l_initial: T::zero(),
        }
        .try_build(T::of(1e-3), T::of(80.0))
        .unwrap();
        let mut st = lc.state();
        // Backwards (Fhat < 0) the load lags the other way (ehat_l > 0): r grows.
        lc.step(&mut st, T::of(-0.4), Some(T::of(1e-3)), T::zero(), true);
        // r <- 0 - 10 * (-0.4) * 1e-3 = 4e-3
        assert!((st.r_hat.to_f64() - 4e-3).abs() < 1e-9);
        // A load ahead of its reference drives r down, but never below 0.
        for _ in 0..100 {
            lc.step(&mut st, T::of(0.4), Some(T::of(1.0)), T::zero(), true);
        }
        assert_eq!(st.r_hat, T::zero());
        // ... and never above N.
        for _ in 0..100_000 {
            lc.step(&mut st, T::of(1.0), Some(T::of(-1.0)), T::zero(), true);
        }
        assert_eq!(st.r_hat, T::of(80.0));
        // Inactive: no output, no adaptation.
        let out = lc.step(&mut st, T::of(1.0), Some(T::of(-1.0)), T::zero(), false);
        assert_eq!((out.f_hat_l, st.r_hat), (T::zero(), T::of(80.0)));
    }
    #[test]
    fn sign_f32() {
        sign_and_projection::<f32>();
    }
    #[test]
    fn sign_f64() {
        sign_and_projection::<f64>();
    }
}
