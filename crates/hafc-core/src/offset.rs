//! A direction offset in the static map (the method's section 13): a torque
//! `b` that is the same in both directions, so that the directions' Coulomb
//! levels are `Fc + b` and `Fc - b` (a torque sensor's bias, cable drag,
//! the residue of a gravity torque).
//!
//! ```text
//! u = b + sgn(v) g(v) + sigma2 v                                      (31b)
//! ```
//!
//! Every scheme that uses the identified map (FF-C, FF-S, FB-A, FF-A,
//! Hybrid) adds `b` to its torque feedforward beside `Fhat`: the offset is
//! fixed from the map (identified where both directions are measured), the
//! element of `K` with the regressor 1 held at its identified value. With
//! the plant's offset `b` known, the closed loop (23) is the one without
//! an offset and Theorem 1 holds as it is (`tests/theorem1.rs` runs it on a
//! plant with an offset). It acts on the motor: it enters the torque
//! command, not the load-side compensation (28)-(29), whose share `r_l` is
//! of the friction `F` itself.
//!
//! Off (the default, `b = 0`) nothing of it is computed. It is one of the
//! extensions: a build without them ([`crate::HybridOnly`], the lean
//! firmware image) contains none of it and refuses a configuration with an
//! offset (`"offset: not in this build"`); a drive with an identified
//! offset builds with [`crate::HybridExtended`]. (Adapting it like `K`,
//! `bhat' = -gamma_b p`, keeps Theorem 1 too, but its state would grow the
//! Hybrid-only image beyond its flash budget.)

use crate::error::{check, Error};
use crate::Real;

/// The offset's configuration: the `offset` of a
/// [`crate::CompensatorConfig`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "bake", derive(databake::Bake), databake(path = hafc_core::offset))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct OffsetConfig<T> {
    /// The identified `b` of (31b), N m (motor side).
    pub b: T,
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
        OffsetConfig { b: T::zero() }
    }

    /// On where it contributes: `b != 0`.
    pub fn is_on(&self) -> bool {
        self.b != T::zero()
    }

    /// Validates the offset for a compensator of `scheme` (used by the
    /// schemes that use the map: FF-C, FF-S, FB-A, FF-A, Hybrid).
    ///
    /// ```
    /// use hafc_core::{offset::OffsetConfig, Error, Scheme};
    /// let c = OffsetConfig { b: f64::NAN };
    /// assert_eq!(c.try_build(Scheme::FfS).err(), Some(Error::NonFinite("offset.b")));
    /// let o = OffsetConfig { b: 0.2f64 }.try_build(Scheme::Dob).unwrap();
    /// assert_eq!(o.torque(), None); // DOB does not use the map
    /// ```
    pub fn try_build(&self, scheme: crate::Scheme) -> Result<Offset<T>, Error> {
        use crate::Scheme::*;
        let b = check::finite(self.b, "offset.b")?;
        Ok(Offset {
            b,
            on: self.is_on() && !matches!(scheme, NoComp | Dob),
        })
    }
}

/// A validated offset.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Offset<T> {
    b: T,
    on: bool,
}

impl<T: Real> Offset<T> {
    /// No offset (what a build without the extensions holds).
    pub fn none() -> Self {
        Offset {
            b: T::zero(),
            on: false,
        }
    }

    /// The torque (31b) adds to the feedforward, N m; `None` where there
    /// is none.
    #[inline]
    pub fn torque(&self) -> Option<T> {
        self.on.then_some(self.b)
    }
}
