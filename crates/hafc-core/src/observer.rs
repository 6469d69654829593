//! Motor-side adaptive friction observer, feedback form FB-A, (16)-(18).
//!
//! ```text
//! Fhat   = Khat^T Phihat,  Phihat = [v, zhat0, -|v| zhat1 / g(v)]^T
//! Khat'  = -Gamma Phihat p,  Gamma = diag(gamma0, gamma1, gamma2)       (16)
//! zhat0' = v - beta |v| / g(v) zhat0 - gamma3 p                         (17)
//! zhat1' = v - beta |v| / g(v) zhat1 + gamma4 |v| / g(v) p              (18)
//! ```
//!
//! `v = th_m'` is the measured motor velocity and `p = e' + k_s e` the sliding
//! variable of the motor tracking error `e = th_m - th_md`. The two internal
//! states ("dual observer") are what makes the Lyapunov function (24)
//! decrease; see Theorem 1 in the crate documentation.
//!
//! # Discretisation
//! - (17)-(18) use the exact held-input step of [`crate::lugre`]: the
//!   `-gamma3 p` and `gamma4 |v|/g p` corrections are held over the sample
//!   like `v`, so `zhat(k+1) = E zhat + (1-E) z_ss + D w`. For (18),
//!   `D |v|/g = (1 - E)/beta` exactly, so no division by a small speed occurs.
//! - (16) is forward Euler, `Khat(k+1) = Khat(k) - dt Gamma Phihat(k) p(k)`:
//!   `Khat` moves slowly (its rate is set by the designer's `Gamma`), so the
//!   stiffness that forces the exact step on `z` does not arise here.
//!
//! # Projection
//! Every component of the true `K = [sigma1 + sigma2, sigma0, beta sigma1]`
//! is non-negative, so `Khat` is projected onto `K >= 0` after each step of
//! (16) (componentwise clamping, which for a diagonal `Gamma` is the
//! projection in the metric of `Gamma^-1`). The box is convex and contains
//! `K`, so the projection never increases `Kt^T Gamma^-1 Kt` and Theorem 1's
//! `V' <= -h p^2` still holds (tests/theorem1.rs runs with it). Without it an
//! error the friction model cannot explain, such as an unknown payload that
//! leaves F1 and F2 with the wrong inertia, drives `sigma0` negative: the
//! observer then injects friction that pushes the motor
//! (`hafc stress`, case `payload_x2`).
//!
//! # The load-torque term (7a)
//! With [`LoadTorqueConfig`] on, `Fhat` gains `muhat Phihat_tau` and the
//! observer a third internal state, adapted like the elements of `Khat`:
//!
//! ```text
//! Fhat    = Khat^T Phihat + muhat c zhat2,  c = beta |tau| / g(v)
//! muhat'  = -gamma_mu c zhat2 p                                  (16a)
//! zhat2'  = v - beta |v| / g(v) zhat2 - gamma5 c p               (18a)
//! ```
//!
//! with `tau = tau_l / N` the motor-referred transmitted torque (a known
//! signal: the compensator takes the one its reference asks for,
//! [`crate::compensator`]). Theorem 1 carries over: with
//! `zt2 = z - zhat2`, `zt2' = -beta |v|/g zt2 + gamma5 c p`, and adding
//! `1/2 mut^2 / gamma_mu + mu/(2 gamma5) zt2^2` to (24) adds
//! `-mu beta |v| / (gamma5 g) zt2^2` to (26): the `p` terms cancel as those
//! of `zhat0` do (tests/theorem1.rs checks it along a closed loop). `muhat`
//! is projected onto `mu >= 0` with `Khat`: friction does not fall as the
//! load rises. FF-A uses `Phihat_tau,d = c(th_md') zhat_d` with its nominal
//! state ([`crate::feedforward`]). Off (the default, `gamma_mu = 0` and
//! `mu(0) = 0`), nothing of it is computed and the observers are (16)-(18)
//! and (27) to the bit.
//!
//! The adaptation of `Khat` can be frozen per step (`adapt = false`): the
//! hybrid supervisor's state `q1` and torque saturation do so; the internal
//! states keep running so they stay consistent with the motion.

use crate::error::{check, Error};
use crate::lugre::{InternalStep, LuGre, Sigma};
use crate::Real;
use nalgebra::Vector3;

/// Gains of the adaptive observer, shared by FB-A and FF-A.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "bake", derive(databake::Bake), databake(path = hafc_core::observer))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct ObserverConfig<T> {
    /// `Gamma = diag(gamma0, gamma1, gamma2)` of (16), each `>= 0`; the unit of
    /// `gamma_i` is that of `k_i / (Phi_i p s)`. `gamma_i = 0` freezes `k_i`.
    pub gamma: [T; 3],
    /// `gamma3` of (17), rad/(rad/s) per unit `p`, `>= 0`.
    pub gamma3: T,
    /// `gamma4` of (18), `>= 0`.
    pub gamma4: T,
    /// `k_s` of the sliding variable `p = e' + k_s e`, 1/s, positive.
    pub k_s: T,
    /// Initial parameters, as physical `(sigma0, sigma1, sigma2)`; mapped to
    /// `Khat(0)` by (7).
    pub initial: Sigma<T>,
    /// The load-torque term (7a); [`LoadTorqueConfig::off`] for (7).
    pub load_torque: LoadTorqueConfig<T>,
}

/// Gains of the load-torque term (7a), (16a) and (18a).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "bake", derive(databake::Bake), databake(path = hafc_core::observer))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct LoadTorqueConfig<T> {
    /// `gamma_mu` of (16a), `>= 0`, 1/(N m rad/s s) per unit `Phi_tau p`.
    pub gamma: T,
    /// `gamma5` of (18a) (FB-A's `zhat2`), `>= 0`, rad/(rad/s) per unit
    /// `c p`.
    pub gamma5: T,
    /// `mu(0)`, `>= 0`.
    pub initial: T,
}

impl<T: Real> LoadTorqueConfig<T> {
    /// The term off: `Fhat` is (7).
    pub fn off() -> Self {
        LoadTorqueConfig {
            gamma: T::zero(),
            gamma5: T::zero(),
            initial: T::zero(),
        }
    }

    /// On when it can contribute: `mu(0) > 0` or `gamma_mu > 0`.
    pub fn is_on(&self) -> bool {
        self.gamma > T::zero() || self.initial > T::zero()
    }
}

impl<T: Real> Default for LoadTorqueConfig<T> {
    fn default() -> Self {
        Self::off()
    }
}

/// Validated gains of (16a) and (18a), with the sample time.
#[derive(Debug, Clone, Copy, PartialEq)]
struct LoadTorque<T> {
    gamma_dt: T,
    gamma5: T,
    mu0: T,
}

/// Validated observer gains with the sample time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observer<T> {
    lugre: LuGre<T>,
    gamma_dt: Vector3<T>,
    gamma3: T,
    gamma4: T,
    k_s: T,
    dt: T,
    k0: Vector3<T>,
    load_torque: Option<LoadTorque<T>>,
}

impl<T: Real> ObserverConfig<T> {
    /// Validates the gains for the friction model `lugre` and sample time
    /// `dt` (s).
    ///
    /// ```
    /// # use hafc_core::{lugre::{LuGreConfig, Sigma}, observer::ObserverConfig, Error};
    /// let m = LuGreConfig { beta: 1e4, fc: 0.1, fs: 0.2, vs: 0.5 }.try_build().unwrap();
    /// let c = ObserverConfig { gamma: [1.0, -1.0, 0.0], gamma3: 0.0, gamma4: 0.0,
    ///                          k_s: 50.0, initial: Sigma::default(),
    ///                          load_torque: Default::default() };
    /// assert_eq!(c.try_build(m, 1e-3), Err(Error::Negative("observer.gamma[1]")));
    /// ```
    pub fn try_build(&self, lugre: LuGre<T>, dt: T) -> Result<Observer<T>, Error> {
        let dt = check::positive(dt, "dt")?;
        const NAMES: [&str; 3] = [
            "observer.gamma[0]",
            "observer.gamma[1]",
            "observer.gamma[2]",
        ];
        let mut gamma_dt = Vector3::zeros();
        for i in 0..3 {
            gamma_dt[i] = check::non_negative(self.gamma[i], NAMES[i])? * dt;
        }
        // physical parameters: Khat(0) inside the projection's box
        let s = &self.initial;
        check::non_negative(s.sigma0, "observer.initial.sigma0")?;
        check::non_negative(s.sigma1, "observer.initial.sigma1")?;
        check::non_negative(s.sigma2, "observer.initial.sigma2")?;
        let l = &self.load_torque;
        let load = LoadTorque {
            gamma_dt: check::non_negative(l.gamma, "observer.load_torque.gamma")? * dt,
            gamma5: check::non_negative(l.gamma5, "observer.load_torque.gamma5")?,
            mu0: check::non_negative(l.initial, "observer.load_torque.initial")?,
        };
        Ok(Observer {
            lugre,
            gamma_dt,
            gamma3: check::non_negative(self.gamma3, "observer.gamma3")?,
            gamma4: check::non_negative(self.gamma4, "observer.gamma4")?,
            k_s: check::positive(self.k_s, "observer.k_s")?,
            dt,
            k0: s.to_k(lugre.beta()),
            load_torque: l.is_on().then_some(load),
        })
    }
}

/// State of the FB-A observer: `Khat`, `zhat0`, `zhat1` (and `muhat`,
/// `zhat2` of the load-torque term).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeedbackState<T> {
    /// Parameter estimate `Khat` of (16).
    pub k_hat: Vector3<T>,
    /// Load-torque coefficient `muhat` of (16a) (`mu(0)`, held, with the
    /// term off).
    pub mu_hat: T,
    /// Internal-state estimate `zhat0` of (17), rad.
    pub z0: T,
    /// Internal-state estimate `zhat1` of (18), rad.
    pub z1: T,
    /// Internal-state estimate `zhat2` of (18a), rad (0 with the term off).
    pub z2: T,
}

/// What one observer step estimated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate<T> {
    /// Friction estimate `Fhat = Khat^T Phihat`, N m, from the state before the step.
    pub f_hat: T,
    /// The regressor used, `Phihat` of (16) or `Phihat_d` of (27).
    pub phi: Vector3<T>,
}

impl<T: Real> Observer<T> {
    /// The friction model the observer runs.
    pub fn lugre(&self) -> &LuGre<T> {
        &self.lugre
    }

    /// `k_s` of `p = e' + k_s e`, 1/s.
    pub fn k_s(&self) -> T {
        self.k_s
    }

    /// Sample time, s.
    pub fn dt(&self) -> T {
        self.dt
    }

    /// `Khat(0)` from the configured initial sigmas.
    pub fn k_initial(&self) -> Vector3<T> {
        self.k0
    }

    /// `mu(0)` of the load-torque term (0 with it off).
    pub fn mu_initial(&self) -> T {
        self.load_torque.map_or(T::zero(), |l| l.mu0)
    }

    /// The load-torque term (7a) is on.
    pub fn has_load_torque(&self) -> bool {
        self.load_torque.is_some()
    }

    /// The FB-A state at start-up: `Khat(0)`, `mu(0)` and the internal
    /// states at rest.
    pub fn feedback_state(&self) -> FeedbackState<T> {
        FeedbackState {
            k_hat: self.k0,
            mu_hat: self.mu_initial(),
            z0: T::zero(),
            z1: T::zero(),
            z2: T::zero(),
        }
    }

    /// The sliding variable `p = e' + k_s e` (rad/s).
    #[inline]
    pub fn sliding(&self, e: T, e_dot: T) -> T {
        e_dot + self.k_s * e
    }

    /// The adaptation law (16), one forward-Euler sample projected onto
    /// `K >= 0`: `Khat <- max(0, Khat - dt Gamma phi p)`. Also used by FF-A
    /// with `Phihat_d`.
    ///
    /// ```
    /// # use hafc_core::{lugre::{LuGreConfig, Sigma}, observer::ObserverConfig, nalgebra::Vector3};
    /// let m = LuGreConfig { beta: 1e3f64, fc: 0.1, fs: 0.2, vs: 0.5 }.try_build().unwrap();
    /// let obs = ObserverConfig { gamma: [1.0, 1e6, 0.0], gamma3: 0.0, gamma4: 0.0, k_s: 50.0,
    ///     initial: Sigma { sigma0: 10.0, sigma1: 0.0, sigma2: 0.0 },
    ///     load_torque: Default::default() }.try_build(m, 1e-3).unwrap();
    /// let mut k = obs.k_initial(); // [0, 10, 0]
    /// // k1 <- 10 - 1e-3 * 1e6 * 1e-4 * 50 = 5; k0 would go to -1e-3 * 2 * 50 = -0.1: held at 0
    /// obs.adapt(&mut k, &Vector3::new(2.0, 1e-4, 0.0), 50.0);
    /// assert_eq!(k, Vector3::new(0.0, 5.0, 0.0));
    /// ```
    #[inline]
    pub fn adapt(&self, k_hat: &mut Vector3<T>, phi: &Vector3<T>, p: T) {
        *k_hat -= self.gamma_dt.component_mul(phi) * p;
        // (a NaN stays NaN, for the compensator's finiteness check to see)
        for k in k_hat.iter_mut() {
            if *k < T::zero() {
                *k = T::zero();
            }
        }
    }

    /// The load-torque term of one sample, `(muhat Phi_tau, gamma5 c)` (the
    /// term, and the gain of (18a)'s correction) for the internal state `z`
    /// at the step's speed and the motor-referred transmitted torque `tau`,
    /// and (16a) applied to `mu_hat` when `adapt`; `None` with the term off.
    #[inline]
    pub(crate) fn load_term(
        &self,
        step: &InternalStep<T>,
        mu_hat: &mut T,
        z: T,
        tau: Option<T>,
        p: T,
        adapt: bool,
    ) -> Option<(T, T)> {
        let (l, tau) = (self.load_torque?, tau?);
        let c = step.load_weight(self.lugre.beta(), tau);
        let phi = c * z;
        let f = *mu_hat * phi;
        if adapt {
            *mu_hat -= l.gamma_dt * phi * p;
            if *mu_hat < T::zero() {
                *mu_hat = T::zero();
            }
        }
        Some((f, l.gamma5 * c))
    }

    /// `muhat Phi_tau` along the desired motion from the nominal state `z`
    /// without adaptation (`None` with the term off): the anticipating load
    /// compensation's share of (7a).
    #[inline]
    pub(crate) fn nominal_load_term(
        &self,
        step: &InternalStep<T>,
        mu_hat: T,
        z: T,
        tau: Option<T>,
    ) -> Option<T> {
        let mut mu = mu_hat;
        self.load_term(step, &mut mu, z, tau, T::zero(), false)
            .map(|t| t.0)
    }

    /// One FB-A step at measured speed `v` (rad/s), motor-referred
    /// transmitted torque `tau` (N m; the load-torque term's, which a build
    /// without it passes as `None` so that none of it is compiled) and
    /// sliding variable `p`: returns `Fhat` for this sample, then advances
    /// (16)-(18) (and (16a), (18a)) to the next.
    ///
    /// ```
    /// # use hafc_core::{lugre::{LuGreConfig, Sigma}, observer::ObserverConfig};
    /// let m = LuGreConfig { beta: 1e4f64, fc: 0.1, fs: 0.2, vs: 0.5 }.try_build().unwrap();
    /// let init = Sigma { sigma0: 1e4, sigma1: 0.0, sigma2: 0.01 };
    /// let obs = ObserverConfig { gamma: [1.0, 1e6, 0.0], gamma3: 0.0, gamma4: 0.0,
    ///                            k_s: 50.0, initial: init, load_torque: Default::default() }.try_build(m, 1e-3).unwrap();
    /// let mut st = obs.feedback_state();
    /// // Steady sliding at 1 rad/s: zhat0 settles on g(1)/beta, so
    /// // Fhat -> sigma0 g(1)/beta + sigma2 = g(1) + 0.01 with p = 0.
    /// for _ in 0..10 { obs.step_feedback(&mut st, 1.0, None, 0.0, true); }
    /// let f = obs.step_feedback(&mut st, 1.0, None, 0.0, true).f_hat;
    /// assert!((f - (m.g(1.0) + 0.01)).abs() < 1e-12);
    /// ```
    #[inline]
    pub fn step_feedback(
        &self,
        st: &mut FeedbackState<T>,
        v: T,
        tau: Option<T>,
        p: T,
        adapt: bool,
    ) -> Estimate<T> {
        let step = self.lugre.internal_step(v, self.dt);
        let phi = step.regressor(v, st.z0, st.z1);
        let mut f_hat = st.k_hat.dot(&phi);
        if adapt {
            self.adapt(&mut st.k_hat, &phi, p);
        }
        if let Some((f, gain)) = self.load_term(&step, &mut st.mu_hat, st.z2, tau, p, adapt) {
            f_hat += f;
            // (18a): held forcing -gamma5 c p
            st.z2 = step.apply(st.z2, -gain * p);
        }
        // (17): held forcing -gamma3 p; (18): D * gamma4 |v|/g p = gamma4 p (1-E)/beta.
        st.z0 = step.apply(st.z0, -self.gamma3 * p);
        st.z1 = step.apply(st.z1, T::zero()) + self.gamma4 * p * step.gain / self.lugre.beta();
        Estimate { f_hat, phi }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lugre::LuGreConfig;

    fn obs<T: Real>(g3: f64, g4: f64) -> Observer<T> {
        let m = LuGreConfig {
            beta: T::of(1e3),
            fc: T::of(0.1),
            fs: T::of(0.2),
            vs: T::of(0.5),
        }
        .try_build()
        .unwrap();
        ObserverConfig {
            gamma: [T::of(2.0), T::of(3.0), T::of(4.0)],
            gamma3: T::of(g3),
            gamma4: T::of(g4),
            k_s: T::of(10.0),
            initial: Sigma {
                sigma0: T::of(100.0),
                sigma1: T::of(0.5),
                sigma2: T::of(0.01),
            },
            load_torque: Default::default(),
        }
        .try_build(m, T::of(1e-3))
        .unwrap()
    }

    fn hand_step<T: Real>(tol: f64) {
        // v = 0: E = 1, D = dt. Phi = [0, z0, 0].
        // Start z0 = 1e-4, z1 = 0, Khat = [0.51, 100, 500], p = 0.2.
        let o = obs::<T>(0.5, 0.7);
        let mut st = o.feedback_state();
        st.z0 = T::of(1e-4);
        let est = o.step_feedback(&mut st, T::zero(), None, T::of(0.2), true);
        // Fhat = 100 * 1e-4 = 0.01
        assert!((est.f_hat.to_f64() - 0.01).abs() < tol);
        // Khat1 <- 100 - dt*3*1e-4*0.2 = 100 - 6e-8
        assert!((st.k_hat[1].to_f64() - (100.0 - 6e-8)).abs() < tol * 100.0);
        // zhat0 <- 1e-4 - dt*0.5*0.2 = 1e-4 - 1e-4 = 0
        assert!(st.z0.to_f64().abs() < tol);
        // zhat1: (1-E) = 0 at rest, so no correction.
        assert_eq!(st.z1, T::zero());
        // Moving: v = 0.5, g = 0.1 + 0.1/e = 0.136788, a = 1e3*0.5/0.136788 = 3655.3,
        // a dt = 3.6553, 1-E = 0.974153; z1 <- 0.974153*z_ss + 0.7*0.2*0.974153/1e3
        let mut st = o.feedback_state();
        o.step_feedback(&mut st, T::of(0.5), None, T::of(0.2), false);
        let zss = 0.136_787_944 / 1e3;
        let want = 0.974_153 * zss + 0.7 * 0.2 * 0.974_153 / 1e3;
        assert!(
            (st.z1.to_f64() - want).abs() < 1e-5 * want.abs(),
            "{:?}",
            st.z1
        );
        assert_eq!(st.k_hat, o.k_initial(), "adapt = false freezes Khat");
    }
    #[test]
    fn hand_step_f32() {
        hand_step::<f32>(1e-6);
    }
    #[test]
    fn hand_step_f64() {
        hand_step::<f64>(1e-12);
    }

    #[test]
    fn rejects_bad_gains() {
        let m = LuGreConfig {
            beta: 1e3,
            fc: 0.1,
            fs: 0.2,
            vs: 0.5,
        }
        .try_build()
        .unwrap();
        let ok = ObserverConfig {
            gamma: [1.0, 1.0, 0.0],
            gamma3: 0.0,
            gamma4: 0.0,
            k_s: 1.0,
            initial: Sigma::default(),
            load_torque: Default::default(),
        };
        assert!(ok.try_build(m, 1e-3).is_ok());
        assert_eq!(
            ObserverConfig { k_s: 0.0, ..ok }.try_build(m, 1e-3),
            Err(Error::NonPositive("observer.k_s"))
        );
        assert_eq!(
            ObserverConfig {
                gamma3: f64::NAN,
                ..ok
            }
            .try_build(m, 1e-3),
            Err(Error::NonFinite("observer.gamma3"))
        );
        assert_eq!(ok.try_build(m, -1.0), Err(Error::NonPositive("dt")));
    }
}
