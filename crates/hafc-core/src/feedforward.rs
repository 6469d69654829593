//! Feedforward friction compensation: the adaptive form FF-A (27), the
//! Coulomb baseline FF-C and the static-map baseline FF-S (31).
//!
//! ```text
//! Phihat_d = [th_md', zhat_d, -|th_md'| zhat_d / g(th_md')]^T
//! zhat_d'  = th_md' - beta |th_md'| / g(th_md') zhat_d               (27)
//! Fhat     = Khat^T Phihat_d,  Khat adapted by (16) with Phihat_d
//!            (+ muhat c(th_md') zhat_d with the load-torque term (7a),
//!            muhat adapted by (16a))
//! FF-C:  Fhat = Fchat sgn(th_md')
//! ```
//!
//! FF-A builds its regressor from the *desired* motor motion: it carries three
//! adaptive variables instead of five, is free of encoder noise, and
//! anticipates direction reversals instead of reacting to them. Its internal
//! state uses the exact held-input step of [`crate::lugre`], so it keeps
//! Property 1 at any speed.

use crate::error::{check, Error};
use crate::lugre::{InternalStep, LuGre};
use crate::observer::{Estimate, Observer};
use crate::Real;
use nalgebra::Vector3;

/// State of FF-A: `Khat` and the nominal internal state `zhat_d`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeedforwardState<T> {
    /// Parameter estimate `Khat`, adapted by (16).
    pub k_hat: Vector3<T>,
    /// Load-torque coefficient `muhat`, adapted by (16a) (`mu(0)`, held,
    /// with the term off).
    pub mu_hat: T,
    /// Nominal internal state `zhat_d` of (27), rad.
    pub z_d: T,
}

impl<T: Real> Observer<T> {
    /// The FF-A state at start-up: `Khat(0)` and `zhat_d = 0`.
    pub fn feedforward_state(&self) -> FeedforwardState<T> {
        FeedforwardState {
            k_hat: self.k_initial(),
            mu_hat: self.mu_initial(),
            z_d: T::zero(),
        }
    }

    /// One FF-A step at desired motor speed `v_d = th_md'` (rad/s),
    /// motor-referred transmitted torque `tau` (N m; the load-torque term's
    /// only, `None` in a build without it) and sliding variable `p`: `Fhat` for this sample, then (16),
    /// (16a) and (27) advance.
    ///
    /// ```
    /// # use hafc_core::{lugre::{LuGreConfig, Sigma}, observer::ObserverConfig};
    /// let m = LuGreConfig { beta: 1e4f64, fc: 0.1, fs: 0.2, vs: 0.5 }.try_build().unwrap();
    /// let obs = ObserverConfig { gamma: [0.0; 3], gamma3: 0.0, gamma4: 0.0, k_s: 50.0,
    ///     initial: Sigma { sigma0: 1e4, sigma1: 0.0, sigma2: 0.0 },
    ///     load_torque: Default::default() }.try_build(m, 1e-3).unwrap();
    /// let mut st = obs.feedforward_state();
    /// obs.step_feedforward(&mut st, -2.0, None, 0.0, true);
    /// // zhat_d jumped to its steady state -g(2)/beta: Fhat = -g(2).
    /// let f = obs.step_feedforward(&mut st, -2.0, None, 0.0, true).f_hat;
    /// assert!((f + m.g(2.0)).abs() < 1e-12);
    /// ```
    #[inline(always)]
    pub fn step_feedforward(
        &self,
        st: &mut FeedforwardState<T>,
        v_d: T,
        tau: Option<T>,
        p: T,
        adapt: bool,
    ) -> Estimate<T> {
        let (phi, step) = self.regressor_d(st.z_d, v_d);
        let mut f_hat = st.k_hat.dot(&phi);
        if adapt {
            self.adapt(&mut st.k_hat, &phi, p);
        }
        if let Some((f, _)) = self.load_term(&step, &mut st.mu_hat, st.z_d, tau, p, adapt) {
            f_hat += f;
        }
        st.z_d = step.apply(st.z_d, T::zero());
        Estimate { f_hat, phi }
    }

    /// `Fhat = Khat^T Phihat_d (+ muhat Phihat_tau,d)` along the desired
    /// speed `v_d` (rad/s) and motor-referred transmitted torque `tau` (N m)
    /// from the nominal state `z` (rad), which then advances by (27); no
    /// adaptation. The anticipating load compensation runs it along the
    /// motion ahead ([`crate::load_compensation`]).
    ///
    /// ```
    /// # use hafc_core::{lugre::{LuGreConfig, Sigma}, observer::ObserverConfig};
    /// let m = LuGreConfig { beta: 1e4f64, fc: 0.1, fs: 0.2, vs: 0.5 }.try_build().unwrap();
    /// let obs = ObserverConfig { gamma: [0.0; 3], gamma3: 0.0, gamma4: 0.0, k_s: 50.0,
    ///     initial: Sigma { sigma0: 1e4, sigma1: 0.0, sigma2: 0.0 },
    ///     load_torque: Default::default() }.try_build(m, 1e-3).unwrap();
    /// let mut z = 0.0;
    /// obs.nominal_friction(&obs.k_initial(), 0.0, &mut z, 2.0, None);
    /// // z jumped to its steady state g(2)/beta: Fhat = g(2), as FF-A would give
    /// let f = obs.nominal_friction(&obs.k_initial(), 0.0, &mut z, 2.0, None);
    /// assert!((f - m.g(2.0)).abs() < 1e-12);
    /// ```
    #[inline(always)]
    pub fn nominal_friction(
        &self,
        k_hat: &Vector3<T>,
        mu_hat: T,
        z: &mut T,
        v_d: T,
        tau: Option<T>,
    ) -> T {
        let (phi, step) = self.regressor_d(*z, v_d);
        let mut f = k_hat.dot(&phi);
        if let Some(l) = self.nominal_load_term(&step, mu_hat, *z, tau) {
            f += l;
        }
        *z = step.apply(*z, T::zero());
        f
    }

    /// `Phihat_d = [v_d, z_d, -|v_d| z_d / g(v_d)]` of (27), with the exact
    /// step that advances `z_d` over the sample.
    #[inline(always)]
    fn regressor_d(&self, z_d: T, v_d: T) -> (Vector3<T>, InternalStep<T>) {
        let step = self.lugre().internal_step(v_d, self.dt());
        let phi = step.regressor(v_d, z_d, z_d);
        (phi, step)
    }
}

/// FF-C: non-adaptive Coulomb feedforward `Fhat = Fchat sgn(th_md')`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coulomb<T> {
    fc_hat: T,
}

impl<T: Real> Coulomb<T> {
    /// From the identified Coulomb level `fc_hat` (N m, `>= 0`).
    pub fn try_new(fc_hat: T) -> Result<Self, Error> {
        Ok(Coulomb {
            fc_hat: check::non_negative(fc_hat, "coulomb_fc")?,
        })
    }

    /// `Fhat = Fchat sgn(v_d)`, with `sgn(0) = 0` (no torque at the dwells).
    ///
    /// ```
    /// # use hafc_core::feedforward::Coulomb;
    /// let c = Coulomb::try_new(0.3).unwrap();
    /// assert_eq!((c.f_hat(-1e-9), c.f_hat(0.0), c.f_hat(5.0)), (-0.3, 0.0, 0.3));
    /// ```
    #[inline]
    pub fn f_hat(&self, v_d: T) -> T {
        self.fc_hat * v_d.sgn()
    }
}

/// FF-S: the identified static map (31) on the desired motor speed, as a
/// drive's friction table does: `Fhat = g(th_md') sgn(th_md') + sigma2 th_md'`
/// with the compensator's `g` (the identified `Fc`, `Fs`, `vs`) and the
/// identified viscous coefficient. Non-adaptive; `Fhat = 0` at rest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaticMap<T> {
    sigma2: T,
}

impl<T: Real> StaticMap<T> {
    /// From the identified viscous coefficient `sigma2` (N m s/rad, `>= 0`).
    pub fn try_new(sigma2: T) -> Result<Self, Error> {
        Ok(StaticMap {
            sigma2: check::non_negative(sigma2, "static_sigma2")?,
        })
    }

    /// `Fhat` at desired motor speed `v_d` (rad/s) with the friction model
    /// `lugre`'s `g`.
    ///
    /// ```
    /// # use hafc_core::{feedforward::StaticMap, lugre::LuGreConfig};
    /// let m = LuGreConfig { beta: 1e4, fc: 0.1, fs: 0.3, vs: 2.0 }.try_build().unwrap();
    /// let ffs = StaticMap::try_new(0.01).unwrap();
    /// assert_eq!(ffs.f_hat(&m, 3.0), m.static_map(3.0, 0.01));
    /// ```
    #[inline]
    pub fn f_hat(&self, lugre: &LuGre<T>, v_d: T) -> T {
        lugre.static_map(v_d, self.sigma2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lugre::{LuGreConfig, Sigma};
    use crate::observer::ObserverConfig;

    fn ff_adapts_toward_sign<T: Real>() {
        // With p > 0 (motor ahead of reference, too much torque) moving
        // forwards, (16) must reduce the estimate: Khat' = -Gamma Phi p and
        // Phi_0 = v > 0 gives k0' < 0.
        let m = LuGreConfig {
            beta: T::of(1e4),
            fc: T::of(0.1),
            fs: T::of(0.2),
            vs: T::of(0.5),
        }
        .try_build()
        .unwrap();
        let o = ObserverConfig {
            gamma: [T::of(1.0), T::of(0.0), T::of(0.0)],
            gamma3: T::zero(),
            gamma4: T::zero(),
            k_s: T::of(10.0),
            initial: Sigma {
                sigma0: T::zero(),
                sigma1: T::zero(),
                sigma2: T::of(0.01),
            },
            load_torque: Default::default(),
        }
        .try_build(m, T::of(1e-3))
        .unwrap();
        let mut st = o.feedforward_state();
        o.step_feedforward(&mut st, T::of(2.0), None, T::of(0.5), true);
        // k0 <- 0.01 - 1e-3 * 1 * 2 * 0.5 = 9e-3
        assert!((st.k_hat[0].to_f64() - 9e-3).abs() < 1e-9);
        // internal state is bounded by Fs/beta whatever the speed
        for v in [1e-6, 1.0, 1e3, -1e5] {
            o.step_feedforward(&mut st, T::of(v), None, T::zero(), false);
            assert!(st.z_d.abs() <= m.z_bound());
        }
    }
    #[test]
    fn ff_f32() {
        ff_adapts_toward_sign::<f32>();
    }
    #[test]
    fn ff_f64() {
        ff_adapts_toward_sign::<f64>();
    }

    #[test]
    fn coulomb_rejects_negative() {
        assert_eq!(
            Coulomb::try_new(-0.1f32),
            Err(Error::Negative("coulomb_fc"))
        );
    }
}
