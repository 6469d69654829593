//! A direction offset in the static map (the method's section 13): a torque
//! `b` that is the same in both directions, so that the directions' Coulomb
//! levels are `Fc + b` and `Fc - b` (a torque sensor's bias, cable drag,
//! the residue of a gravity torque).
//!
//! ```text
//! u = b + sgn(v) g(v) + sigma2 v                                      (31b)
//! bhat' = -gamma_b p,   |bhat| <= b_max                               (16b)
//! ```
//!
//! FF-C and FF-S add the identified `b` to their feedforward. FB-A and
//! FF-A (and Hybrid) carry it as one more element of `K` with the regressor
//! 1 (section 11): `Fhat = Khat^T Phihat + bhat`, adapted by (16b), the form
//! of (16) with `Phi = 1`, started at the identified `b`. With `bt = b -
//! bhat`, the closed loop (23) gains `-bt`, and adding `bt^2 / (2 gamma_b)`
//! to (24) leaves (26) as it is: the `p` terms cancel as those of (16) do
//! (`tests/theorem1.rs` checks it along a closed loop, and that the flipped
//! sign makes V grow). The projection onto `|bhat| <= b_max`, a disk
//! containing the true `b`, keeps `V' <= -h p^2`.
//!
//! The offset acts on the motor: it enters the torque command beside
//! `Fhat`, not the load-side compensation (28)-(29), whose share `r_l` is
//! of the friction `F` itself. It adapts where `Khat` does (FB-A, FF-A,
//! Hybrid's `q0`), is undone on a saturated sample and is frozen in `q1`.
//! Off (the default, `b = 0`, `gamma_b = 0`) nothing of it is computed.

use crate::error::{check, Error};
use crate::Real;

/// The offset's configuration: the `offset` of a
/// [`crate::CompensatorConfig`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OffsetConfig<T> {
    /// The identified `b` of (31b), N m (motor side): FF-C's and FF-S's,
    /// and the observers' initial `bhat`.
    pub b: T,
    /// `gamma_b` of (16b), `>= 0`, N m per unit `p` and second (0: `bhat`
    /// stays at `b`).
    pub gamma: T,
    /// `b_max`, N m: the projection's bound, at least `|b|` (0 with the
    /// offset off).
    pub max: T,
}

impl<T: Real> Default for OffsetConfig<T> {
    /// [`OffsetConfig::off`].
    fn default() -> Self {
        Self::off()
    }
}

impl<T: Real> OffsetConfig<T> {
    /// No offset: nothing of it is computed.
    pub fn off() -> Self {
        OffsetConfig {
            b: T::zero(),
            gamma: T::zero(),
            max: T::zero(),
        }
    }

    /// On where it can contribute: `b != 0` or `gamma_b > 0`.
    pub fn is_on(&self) -> bool {
        self.b != T::zero() || self.gamma > T::zero()
    }

    /// Validates the offset at the sample time `dt`.
    ///
    /// ```
    /// use hafc_core::{offset::OffsetConfig, Error};
    /// let c = OffsetConfig { b: 0.3f64, gamma: 1.0, max: 0.2 };
    /// assert_eq!(c.try_build(1e-3).err(), Some(Error::OutOfRange("offset.max: below |offset.b|")));
    /// let c = OffsetConfig { b: 0.1f64, gamma: -1.0, max: 0.2 };
    /// assert_eq!(c.try_build(1e-3).err(), Some(Error::Negative("offset.gamma")));
    /// ```
    pub fn try_build(&self, dt: T) -> Result<Offset<T>, Error> {
        let b = check::finite(self.b, "offset.b")?;
        let gamma = check::non_negative(self.gamma, "offset.gamma")?;
        let max = check::non_negative(self.max, "offset.max")?;
        if max < b.abs() {
            return Err(Error::OutOfRange("offset.max: below |offset.b|"));
        }
        Ok(Offset {
            b,
            gamma_dt: gamma * dt,
            max,
            on: self.is_on(),
        })
    }
}

/// A validated offset.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Offset<T> {
    b: T,
    gamma_dt: T,
    max: T,
    on: bool,
}

impl<T: Real> Offset<T> {
    /// `true` where the offset contributes ([`OffsetConfig::is_on`]).
    #[inline]
    pub fn is_on(&self) -> bool {
        self.on
    }

    /// The identified `b`, N m.
    #[inline]
    pub fn b(&self) -> T {
        self.b
    }

    /// `b_max`, N m.
    #[inline]
    pub fn max(&self) -> T {
        self.max
    }

    /// One sample of (16b) with its projection: `bhat - gamma_b dt p`,
    /// within `[-b_max, b_max]`.
    ///
    /// ```
    /// use hafc_core::offset::OffsetConfig;
    /// let o = OffsetConfig { b: 0.0f64, gamma: 10.0, max: 0.5 }.try_build(1e-3).unwrap();
    /// let mut b = 0.0;
    /// o.adapt(&mut b, -2.0); // the motor lags: more offset
    /// assert!((b - 0.02).abs() < 1e-15);
    /// for _ in 0..100 { o.adapt(&mut b, -2.0); }
    /// assert_eq!(b, 0.5); // projected onto the bound
    /// ```
    #[inline]
    pub fn adapt(&self, b_hat: &mut T, p: T) {
        *b_hat = (*b_hat - self.gamma_dt * p).within(-self.max, self.max);
    }
}
