//! Configuration errors.
//!
//! Every configuration is validated once, when its `try_build` turns physical
//! parameters into the precomputed coefficients a step uses. The error names
//! the offending field and the reason, so a drive's commissioning tool can
//! show it verbatim.

use core::fmt;

/// Why a configuration was rejected. The `&'static str` is the field name as
/// written in the configuration struct (e.g. `"observer.gamma3"`), or for
/// [`Error::OutOfRange`] a short statement of the violated relation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Error {
    /// The field is NaN or infinite.
    NonFinite(&'static str),
    /// The field must be strictly positive.
    NonPositive(&'static str),
    /// The field must be zero or positive.
    Negative(&'static str),
    /// A relation between fields does not hold (e.g. `"fs < fc"`).
    OutOfRange(&'static str),
    /// The gains give an unstable sampled loop; the string says which loop.
    Unstable(&'static str),
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::NonFinite(n) => write!(f, "{n}: must be finite"),
            Error::NonPositive(n) => write!(f, "{n}: must be positive"),
            Error::Negative(n) => write!(f, "{n}: must not be negative"),
            Error::OutOfRange(n) => write!(f, "out of range: {n}"),
            Error::Unstable(n) => write!(f, "unstable: {n}"),
        }
    }
}

impl core::error::Error for Error {}

impl Error {
    /// The configuration field the error is about (`"supervisor.enter"`;
    /// for a relation between fields, the section, `"lugre"`).
    pub fn field(&self) -> &'static str {
        match self {
            Error::NonFinite(n) | Error::NonPositive(n) | Error::Negative(n) => n,
            Error::OutOfRange(n) | Error::Unstable(n) => match n.split_once(": ") {
                Some((field, _)) => field,
                None => n,
            },
        }
    }

    /// Why the value is refused, without the field's name or the kind of
    /// the error (`"must be positive"`; `"outside (0, 1)"` for an
    /// [`Error::OutOfRange`], `"sampled loop on jm"` for an
    /// [`Error::Unstable`]).
    pub fn reason(&self) -> &'static str {
        match self {
            Error::NonFinite(_) => "must be finite",
            Error::NonPositive(_) => "must be positive",
            Error::Negative(_) => "must not be negative",
            Error::OutOfRange(n) => match n.split_once(": ") {
                Some((_, r)) => r,
                None => "out of range",
            },
            Error::Unstable(n) => match n.split_once(": ") {
                Some((_, r)) => r,
                None => "unstable",
            },
        }
    }
}

/// Validation helpers shared by every `try_build`.
pub(crate) mod check {
    use super::Error;
    use crate::Real;

    /// `x` finite.
    pub fn finite<T: Real>(x: T, name: &'static str) -> Result<T, Error> {
        if x.finite() {
            Ok(x)
        } else {
            Err(Error::NonFinite(name))
        }
    }

    /// `x` finite and `> 0`.
    pub fn positive<T: Real>(x: T, name: &'static str) -> Result<T, Error> {
        if finite(x, name)? > T::zero() {
            Ok(x)
        } else {
            Err(Error::NonPositive(name))
        }
    }

    /// `x` finite and `>= 0`.
    pub fn non_negative<T: Real>(x: T, name: &'static str) -> Result<T, Error> {
        if finite(x, name)? >= T::zero() {
            Ok(x)
        } else {
            Err(Error::Negative(name))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn display_names_field_and_reason() {
        extern crate std;
        use std::string::ToString;
        assert_eq!(
            Error::NonPositive("lugre.beta").to_string(),
            "lugre.beta: must be positive"
        );
        assert_eq!(
            Error::OutOfRange("fs < fc").to_string(),
            "out of range: fs < fc"
        );
    }

    #[test]
    fn field_and_reason_split_the_message() {
        let e = Error::OutOfRange("supervisor.enter: outside (0, 1)");
        assert_eq!(
            (e.field(), e.reason()),
            ("supervisor.enter", "outside (0, 1)")
        );
        let e = Error::Unstable("controller: sampled loop on jm");
        assert_eq!(
            (e.field(), e.reason()),
            ("controller", "sampled loop on jm")
        );
        let e = Error::NonPositive("lugre.beta");
        assert_eq!((e.field(), e.reason()), ("lugre.beta", "must be positive"));
        let e = Error::OutOfRange("fs < fc");
        assert_eq!((e.field(), e.reason()), ("fs < fc", "out of range"));
    }

    #[test]
    fn checks_reject_bad_values() {
        assert_eq!(check::positive(0.0f64, "x"), Err(Error::NonPositive("x")));
        assert_eq!(check::positive(f32::NAN, "x"), Err(Error::NonFinite("x")));
        assert_eq!(
            check::non_negative(-1e-9f64, "x"),
            Err(Error::Negative("x"))
        );
        assert_eq!(check::non_negative(0.0f32, "x"), Ok(0.0));
    }
}
