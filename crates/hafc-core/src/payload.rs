//! Online estimate of the load inertia: an unknown payload, an extension of
//! F1 (10) and F2 (9).
//!
//! ```text
//! Jlhat' = -gamma_J (a_l / N) p,   while |a_l| >= a_min                 (9a)
//! Jlhat  in [J_min, J_max]
//! ```
//!
//! F1 and F2 invert the joint with the configured `Jl`: with a payload the
//! configuration does not know, F2's `(Jl/N) a_l` is short of the torque
//! the load's acceleration takes, and F1's deflection `(N/k_j) Jl th_ld''`
//! is short of the joint's. Both then use `Jlhat` instead of `Jl`, and so
//! does the load estimator's encoder measurement `th_m/N - (Jl/k_j) a`
//! ([`crate::estimator`]).
//!
//! (9a) is the gradient law of F2's inertia term, of the form of (16) with
//! the regressor `a_l / N` (`a_l` is the load acceleration F2 uses). Where
//! F2 has too little inertia, the motor lags while the load accelerates
//! (`p a_l < 0`) and `Jlhat` grows. With the measured load acceleration in
//! (9) and `k_i = 0`, the closed loop (23) gains `-(Jt/N) a_l` with
//! `Jt = Jl - Jlhat`, and adding `Jt^2 / (2 gamma_J)` to (24) leaves (26)
//! as it is: the `p` terms cancel as those of (16) do (tests/theorem1.rs
//! checks it along a closed loop).
//!
//! # Guards
//! - **Persistence of excitation.** `Jlhat` moves only while
//!   `|a_l| >= a_min`: at rest and at constant speed the regressor carries no
//!   information on the inertia, only the friction and noise that `p` also
//!   contains.
//! - **Projection** onto the configured bounds `[J_min, J_max]` (componentwise
//!   clamping, which for a scalar is the projection in the metric of
//!   `1/gamma_J`: Theorem 1's `V' <= -h p^2` still holds).
//! - It adapts where `Khat` does (FB-A, FF-A, Hybrid's `q0`) and is undone
//!   on a saturated sample like `Khat` ([`crate::compensator`]). In `q1` it
//!   is frozen: a payload that changes degrades `Theta_m`, the supervisor
//!   returns to `q0`, and both re-adapt, then settle.
//!
//! Off (the default, `gamma_J = 0`), `Jlhat = Jl` for good and nothing of it
//! is computed; a build without the extensions ([`crate::HybridOnly`])
//! contains none of it.

use crate::error::{check, Error};
use crate::Real;

/// Gains and bounds of (9a).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PayloadConfig<T> {
    /// `gamma_J` of (9a), `>= 0`, kg m^2 per unit `(a_l/N) p s`; 0 turns the
    /// estimate off.
    pub gamma: T,
    /// `J_min`, kg m^2, positive, at most the configured `Jl`.
    pub j_min: T,
    /// `J_max`, kg m^2, at least the configured `Jl`.
    pub j_max: T,
    /// `a_min`, rad/s^2, `>= 0`: the load acceleration below which `Jlhat`
    /// holds.
    pub min_acceleration: T,
}

impl<T: Real> Default for PayloadConfig<T> {
    fn default() -> Self {
        Self::off()
    }
}

impl<T: Real> PayloadConfig<T> {
    /// The estimate off (`Jlhat = Jl`; the bounds are not used).
    pub fn off() -> Self {
        PayloadConfig {
            gamma: T::zero(),
            j_min: T::zero(),
            j_max: T::zero(),
            min_acceleration: T::zero(),
        }
    }

    /// On when it can move: `gamma_J > 0`.
    pub fn is_on(&self) -> bool {
        self.gamma > T::zero()
    }

    /// Validates the gains for sample time `dt` (s) and the configured load
    /// inertia `j_l` (kg m^2), which the bounds must contain (where the
    /// estimate is on).
    ///
    /// ```
    /// # use hafc_core::{payload::PayloadConfig, Error};
    /// let c = PayloadConfig { gamma: 2.0, j_min: 0.5, j_max: 4.0, min_acceleration: 1.0 };
    /// assert!(c.try_build(1e-3, 1.27).is_ok());
    /// assert_eq!(c.try_build(1e-3, 5.0), Err(Error::OutOfRange("payload: j_max below joint.j_l")));
    /// ```
    pub fn try_build(&self, dt: T, j_l: T) -> Result<Payload<T>, Error> {
        let dt = check::positive(dt, "dt")?;
        let gamma = check::non_negative(self.gamma, "payload.gamma")?;
        if gamma == T::zero() {
            return Ok(Payload {
                gamma_dt: T::zero(),
                j_min: j_l,
                j_max: j_l,
                a_min: T::zero(),
                on: false,
            });
        }
        let j_min = check::positive(self.j_min, "payload.j_min")?;
        let j_max = check::positive(self.j_max, "payload.j_max")?;
        if j_min > j_l {
            return Err(Error::OutOfRange("payload: j_min above joint.j_l"));
        }
        if j_max < j_l {
            return Err(Error::OutOfRange("payload: j_max below joint.j_l"));
        }
        Ok(Payload {
            gamma_dt: gamma * dt,
            j_min,
            j_max,
            a_min: check::non_negative(self.min_acceleration, "payload.min_acceleration")?,
            on: true,
        })
    }
}

/// Validated (9a).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Payload<T> {
    gamma_dt: T,
    j_min: T,
    j_max: T,
    a_min: T,
    on: bool,
}

impl<T: Real> Payload<T> {
    /// The estimate moves (`gamma_J > 0`).
    #[inline]
    pub fn is_on(&self) -> bool {
        self.on
    }

    /// One forward-Euler sample of (9a) on `j_l_hat` at F2's load
    /// acceleration `a_l` (rad/s^2), `1/N` and sliding variable `p`, under
    /// its guards.
    ///
    /// ```
    /// # use hafc_core::payload::PayloadConfig;
    /// let c = PayloadConfig { gamma: 10.0, j_min: 0.5, j_max: 4.0, min_acceleration: 1.0 };
    /// let law = c.try_build(1e-3, 1.0f64).unwrap();
    /// let mut j = 1.0;
    /// // the motor lags (p < 0) while the load accelerates: more inertia
    /// law.adapt(&mut j, 8.0, 1.0 / 80.0, -2.0);
    /// assert!((j - (1.0 + 1e-3 * 10.0 * 0.1 * 2.0)).abs() < 1e-15);
    /// // below a_min it holds
    /// law.adapt(&mut j, 0.5, 1.0 / 80.0, -2.0);
    /// assert!((j - 1.002).abs() < 1e-15);
    /// ```
    #[inline]
    pub fn adapt(&self, j_l_hat: &mut T, a_l: T, inv_n: T, p: T) {
        if a_l.abs() >= self.a_min {
            *j_l_hat = (*j_l_hat - self.gamma_dt * a_l * inv_n * p).within(self.j_min, self.j_max);
        }
    }

    /// `[J_min, J_max]`, kg m^2.
    pub fn bounds(&self) -> (T, T) {
        (self.j_min, self.j_max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn projection_and_guard() {
        let c = PayloadConfig {
            gamma: 1e3f32,
            j_min: 0.5,
            j_max: 2.0,
            min_acceleration: 1.0,
        };
        let law = c.try_build(1e-3, 1.0).unwrap();
        let mut j = 1.0;
        for _ in 0..10_000 {
            law.adapt(&mut j, 8.0, 1.0 / 80.0, -5.0);
        }
        assert_eq!(j, 2.0, "held at j_max");
        for _ in 0..10_000 {
            law.adapt(&mut j, -8.0, 1.0 / 80.0, -5.0);
        }
        assert_eq!(j, 0.5, "held at j_min");
        // a NaN stays visible (the compensator rejects the sample)
        law.adapt(&mut j, 8.0, 1.0 / 80.0, f32::NAN);
        assert!(j.is_nan());
    }

    #[test]
    fn rejects_bounds_that_miss_the_configuration() {
        let ok = PayloadConfig {
            gamma: 1.0,
            j_min: 0.5,
            j_max: 2.0,
            min_acceleration: 1.0,
        };
        assert_eq!(
            PayloadConfig { j_min: 1.5, ..ok }.try_build(1e-3, 1.0),
            Err(Error::OutOfRange("payload: j_min above joint.j_l"))
        );
        assert_eq!(
            PayloadConfig { gamma: -1.0, ..ok }.try_build(1e-3, 1.0),
            Err(Error::Negative("payload.gamma"))
        );
        assert_eq!(
            PayloadConfig { j_min: 0.0, ..ok }.try_build(1e-3, 1.0),
            Err(Error::NonPositive("payload.j_min"))
        );
        assert!(PayloadConfig::<f64>::off().try_build(1e-3, 1.0).is_ok());
    }
}
