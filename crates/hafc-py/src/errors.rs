//! Errors: `hafc.HafcError` and the conversions of the Rust errors, and
//! the checks of arguments the core takes as already validated.

use hafc_core::Scheme;
use hafc_sim::SimError;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;

pyo3::create_exception!(
    _hafc,
    HafcError,
    PyValueError,
    "An invalid hafc configuration; the message names the field and the reason."
);

pub(crate) fn sim_err(e: SimError) -> PyErr {
    match &e {
        SimError::Toml { message, .. } if message.contains("invalid type") => {
            PyTypeError::new_err(e.to_string())
        }
        SimError::Io { .. } => pyo3::exceptions::PyOSError::new_err(e.to_string()),
        _ => HafcError::new_err(e.to_string()),
    }
}

pub(crate) fn core_err(e: hafc_core::Error) -> PyErr {
    HafcError::new_err(e.to_string())
}

pub(crate) fn scheme_of(name: &str) -> PyResult<Scheme> {
    hafc_sim::runs::sweep::scheme_named("scheme", name).map_err(sim_err)
}

/// `x` if it is finite; otherwise a `HafcError` naming the argument.
pub(crate) fn finite(name: &str, x: f64) -> PyResult<f64> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(HafcError::new_err(format!(
            "{name}: must be finite, got {x}"
        )))
    }
}

/// `x` if it is positive and finite; otherwise a `HafcError` naming the
/// argument.
pub(crate) fn positive(name: &str, x: f64) -> PyResult<f64> {
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(HafcError::new_err(format!(
            "{name}: must be positive and finite, got {x}"
        )))
    }
}
