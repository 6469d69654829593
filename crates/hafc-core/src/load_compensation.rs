//! Load-side friction compensation (28)-(29).
//!
//! ```text
//! fhat_l  = rhat_l Fhat                                      (28)
//! rhat_l' = -gamma_rl Fhat ehat_l,  ehat_l = thhat_l - th_ld   (29)
//! ```
//!
//! The load friction is modelled as a share of the motor-referred friction,
//! `f_l = r_l F` (8); `fhat_l` reaches the load through F1 (10), which smooths
//! it (a critically damped filter, so that `th_md` stays C1; see
//! [`crate::reference`]). `thhat_l` is an *estimated* load position supplied
//! by the caller (a load-side estimator; a load encoder serves only to
//! evaluate).
//!
//! Sign: moving forwards (`Fhat > 0`) the load lags (`ehat_l < 0`), so `rhat_l`
//! grows and F1 advances the motor; backwards both signs flip and the product
//! is the same.
//!
//! # Two forms ([`LoadForm`])
//! - [`LoadForm::Paper`]: (28) with FF-A's `Fhat` of the sample, smoothed by
//!   F1, and (29) on the same unsmoothed `Fhat`. The smoothing delays the
//!   injected offset: at each reversal the load friction flips at once, and
//!   the injected `fhat_l` follows about `1.7/w` later (90 ms at the default
//!   3 Hz), so the load error peaks there; and (29) adapts on a regressor
//!   out of phase with what is injected.
//! - [`LoadForm::Anticipating`] (default): the direction changes of the load
//!   friction are known in advance from the task, so `Fhat` is evaluated
//!   along the desired motion a lead `tau` ahead, `tau` = F1's half delay
//!   plus the sample its input is held ([`crate::reference::Reference::half_delay`]):
//!
//!   ```text
//!   Fhat_a(t) = Khat^T Phihat_d(N th_ld'(t + tau), zhat_a)    (27) along the motion ahead
//!   f_a       = F1's smoothing of Fhat_a,  fhat_l = rhat_l f_a (28)
//!   rhat_l'   = -gamma_rl f_a ehat_l                         (29) on the injected regressor
//!   ```
//!
//!   `zhat_a` is FF-A's nominal internal state (27), run along the rigid
//!   desired motor velocity `N th_ld'` ahead, so the smoothed friction is
//!   half way through its sign change at the reversal itself: the joint is
//!   re-tensioned for the new direction while the load still holds (at a
//!   dwell, in stiction), instead of after it has started to move. `th_md`
//!   stays C1 (the same filter), and (29) is the gradient law of the
//!   injected term `rhat_l f_a`, as (29) is of (28) in the paper's form.
//!   The axis ([`crate::axis`]) supplies `th_ld'(t + tau)` from the task;
//!   without it the lead is zero.
//!
//! # Discretisation and bounds
//! Forward Euler on (29). `rhat_l` is projected onto its physical range
//! `[0, N]` (8): a negative share would mean friction that drives the load,
//! and a share above `N` more load friction than there is in total.

use crate::error::{check, Error};
use crate::Real;

/// Which friction estimate (28) injects; see the [module documentation](self).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "bake", derive(databake::Bake), databake(path = hafc_core::load_compensation))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum LoadForm {
    /// FF-A's `Fhat` of the sample, (29) on it (the paper).
    Paper,
    /// `Fhat` along the desired motion a lead ahead, (29) on its smoothed
    /// value (the default).
    #[default]
    Anticipating,
}

/// Gains of (28)-(29).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "bake", derive(databake::Bake), databake(path = hafc_core::load_compensation))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct LoadCompensationConfig<T> {
    /// Adaptation gain `gamma_rl` of (29), 1/(N m rad s), `>= 0`.
    pub gamma_rl: T,
    /// Initial share `rhat_l(0)`, in `[0, N]`.
    pub r_l_initial: T,
    /// The form of (28)-(29).
    pub form: LoadForm,
}

/// Validated load compensation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadCompensation<T> {
    gamma_dt: T,
    r_max: T,
    r0: T,
    form: LoadForm,
}

/// State of (29), and the anticipating form's internal state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LoadCompensationState<T> {
    /// `rhat_l`.
    pub r_hat: T,
    /// `zhat_a`, FF-A's nominal internal state along the motion ahead, rad
    /// (anticipating form).
    pub z_ahead: T,
    /// The desired load velocity ahead of the last sample, rad/s: its
    /// difference gives the acceleration ahead, from which the load-torque
    /// term (7a) takes the torque ahead ([`crate::compensator`]).
    pub v_ahead: T,
}

/// What one sample of (28)-(29) needs.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LoadInput<T> {
    /// FF-A's `Fhat` of this sample, N m (paper form).
    pub f_hat: T,
    /// `Fhat_a`, the friction model along the motion ahead, N m
    /// (anticipating form).
    pub f_ahead: T,
    /// `f_a`, F1's smoothed `Fhat_a` at this sample, N m (anticipating form).
    pub f_smoothed: T,
    /// `thhat_l`, rad, if an estimate is available.
    pub theta_l_hat: Option<T>,
    /// `th_ld`, rad.
    pub theta_ld: T,
    /// Load compensation on (Hybrid in `q1`).
    pub active: bool,
}

/// One step of (28)-(29).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LoadCompensationOutput<T> {
    /// `fhat_l` of (28) as it enters F1's filter (times the gain), N m
    /// (load side); 0 while inactive.
    pub f_hat_l: T,
    /// `ehat_l = thhat_l - th_ld`, rad (0 without an estimate).
    pub e_l_hat: T,
    /// F1's filter input `x` (N m) and gain `r`: F1 injects `r` times the
    /// smoothed `x` ([`crate::reference::Reference::hold_load_friction`]).
    pub filter_input: T,
    /// The gain `r`.
    pub filter_gain: T,
}

impl<T: Real> LoadCompensationConfig<T> {
    /// Validates for sample time `dt` (s) and gear ratio `n`.
    ///
    /// ```
    /// # use hafc_core::{load_compensation::LoadCompensationConfig, Error};
    /// # use hafc_core::load_compensation::LoadForm;
    /// let c = LoadCompensationConfig { gamma_rl: 1e3, r_l_initial: 100.0, form: LoadForm::Paper };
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
            form: self.form,
        })
    }
}

impl<T: Real> LoadCompensation<T> {
    /// The state at start-up, `rhat_l = r_l_initial`, `zhat_a = 0`.
    pub fn state(&self) -> LoadCompensationState<T> {
        LoadCompensationState {
            r_hat: self.r0,
            z_ahead: T::zero(),
            v_ahead: T::zero(),
        }
    }

    /// The form in use.
    pub fn form(&self) -> LoadForm {
        self.form
    }

    /// The same gains with the form `form`.
    pub fn with_form(mut self, form: LoadForm) -> Self {
        self.form = form;
        self
    }

    /// One sample. Inactive: `fhat_l = 0` (F1's filter decays to zero) and
    /// `rhat_l` holds. Active: (28), then (29) if a load estimate is
    /// available (else `rhat_l` holds). `zhat_a` is advanced by the caller
    /// ([`crate::observer::Observer::nominal_friction`]).
    ///
    /// ```
    /// # use hafc_core::load_compensation::{LoadCompensationConfig, LoadForm, LoadInput};
    /// let lc = LoadCompensationConfig { gamma_rl: 1e3f64, r_l_initial: 2.0, form: LoadForm::Paper }
    ///     .try_build(1e-3, 80.0).unwrap();
    /// let mut st = lc.state();
    /// // Fhat = 0.5, load lagging by 1e-3 rad: fhat_l = 2*0.5 = 1;
    /// // rhat_l <- 2 - 1e-3*1e3*0.5*(-1e-3) = 2.0005
    /// let input = LoadInput { f_hat: 0.5, theta_l_hat: Some(0.999), theta_ld: 1.0, active: true,
    ///                         ..Default::default() };
    /// let out = lc.step(&mut st, &input);
    /// assert!((out.f_hat_l - 1.0).abs() < 1e-15 && (st.r_hat - 2.0005).abs() < 1e-12);
    /// // The anticipating form hands F1 the friction ahead (0.3) with the gain
    /// // rhat_l = 2, and adapts on F1's smoothed value of it (0.5):
    /// let lc = LoadCompensationConfig { gamma_rl: 1e3f64, r_l_initial: 2.0,
    ///     form: LoadForm::Anticipating }.try_build(1e-3, 80.0).unwrap();
    /// let mut st = lc.state();
    /// let input = LoadInput { f_ahead: 0.3, f_smoothed: 0.5, ..input };
    /// let out = lc.step(&mut st, &input);
    /// assert_eq!((out.filter_input, out.filter_gain), (0.3, 2.0));
    /// assert!((out.f_hat_l - 0.6).abs() < 1e-15 && (st.r_hat - 2.0005).abs() < 1e-12);
    /// ```
    #[inline]
    pub fn step(
        &self,
        st: &mut LoadCompensationState<T>,
        input: &LoadInput<T>,
    ) -> LoadCompensationOutput<T> {
        let e_l_hat = input
            .theta_l_hat
            .map_or(T::zero(), |th| th - input.theta_ld);
        let (x, r, regressor) = match self.form {
            LoadForm::Paper => (st.r_hat * input.f_hat, T::one(), input.f_hat),
            LoadForm::Anticipating => (input.f_ahead, st.r_hat, input.f_smoothed),
        };
        if !input.active {
            return LoadCompensationOutput {
                f_hat_l: T::zero(),
                e_l_hat,
                filter_input: T::zero(),
                filter_gain: r,
            };
        }
        if input.theta_l_hat.is_some() {
            st.r_hat =
                (st.r_hat - self.gamma_dt * regressor * e_l_hat).within(T::zero(), self.r_max);
        }
        LoadCompensationOutput {
            f_hat_l: r * x,
            e_l_hat,
            filter_input: x,
            filter_gain: r,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper<T: Real>(
        lc: &LoadCompensation<T>,
        st: &mut LoadCompensationState<T>,
        f_hat: f64,
        theta_l_hat: f64,
        active: bool,
    ) -> LoadCompensationOutput<T> {
        let input = LoadInput {
            f_hat: T::of(f_hat),
            theta_l_hat: Some(T::of(theta_l_hat)),
            active,
            ..Default::default()
        };
        lc.step(st, &input)
    }

    fn sign_and_projection<T: Real>() {
        let lc = LoadCompensationConfig {
            gamma_rl: T::of(1e4),
            r_l_initial: T::zero(),
            form: LoadForm::Paper,
        }
        .try_build(T::of(1e-3), T::of(80.0))
        .unwrap();
        let mut st = lc.state();
        // Backwards (Fhat < 0) the load lags the other way (ehat_l > 0): r grows.
        paper(&lc, &mut st, -0.4, 1e-3, true);
        // r <- 0 - 10 * (-0.4) * 1e-3 = 4e-3
        assert!((st.r_hat.to_f64() - 4e-3).abs() < 1e-9);
        // A load ahead of its reference drives r down, but never below 0.
        for _ in 0..100 {
            paper(&lc, &mut st, 0.4, 1.0, true);
        }
        assert_eq!(st.r_hat, T::zero());
        // ... and never above N.
        for _ in 0..100_000 {
            paper(&lc, &mut st, 1.0, -1.0, true);
        }
        assert_eq!(st.r_hat, T::of(80.0));
        // Inactive: no output, no adaptation.
        let out = paper(&lc, &mut st, 1.0, -1.0, false);
        assert_eq!((out.f_hat_l, st.r_hat), (T::zero(), T::of(80.0)));
        assert_eq!(out.filter_input, T::zero());
    }
    #[test]
    fn sign_f32() {
        sign_and_projection::<f32>();
    }
    #[test]
    fn sign_f64() {
        sign_and_projection::<f64>();
    }

    /// The anticipating form adapts on the smoothed regressor, not on the
    /// friction ahead: with the two of opposite sign, r moves as the
    /// smoothed one says.
    fn anticipating_adapts_on_what_is_injected<T: Real>() {
        let lc = LoadCompensationConfig {
            gamma_rl: T::of(1e4),
            r_l_initial: T::of(1.0),
            form: LoadForm::Anticipating,
        }
        .try_build(T::of(1e-3), T::of(80.0))
        .unwrap();
        let mut st = lc.state();
        let input = LoadInput {
            f_hat: T::of(-9.0),
            f_ahead: T::of(-0.4),
            f_smoothed: T::of(0.4),
            theta_l_hat: Some(T::of(-1e-3)),
            theta_ld: T::zero(),
            active: true,
        };
        let out = lc.step(&mut st, &input);
        // r <- 1 - 10 * 0.4 * (-1e-3) = 1.004 (FF-A's Fhat plays no part)
        assert!((st.r_hat.to_f64() - 1.004).abs() < 1e-6);
        assert_eq!((out.filter_input, out.filter_gain), (T::of(-0.4), T::one()));
        // inactive: the filter decays to zero under the same gain
        let out = lc.step(
            &mut st,
            &LoadInput {
                active: false,
                ..input
            },
        );
        assert_eq!(out.filter_input, T::zero());
        assert_eq!(out.filter_gain, st.r_hat);
    }
    #[test]
    fn anticipating_f32() {
        anticipating_adapts_on_what_is_injected::<f32>();
    }
    #[test]
    fn anticipating_f64() {
        anticipating_adapts_on_what_is_injected::<f64>();
    }
}
