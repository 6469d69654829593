//! `identify_static_map`: the static friction map (31) fitted to measured
//! constant-speed points.

use crate::convert::real_vector;
use crate::errors::sim_err;
use crate::testbed::json;
use pyo3::prelude::*;

/// Fits the static friction map (31) to measured `(velocity, torque)`
/// points (any 1-D array-likes of real numbers, rad/s and N m): a dict with `fc, fs, vs, sigma2`,
/// their `std_err`, `rms`, `r2` and `points`; with `asymmetric`, a dict of
/// `positive` and `negative` fits. Data that cannot identify the model raises
/// `HafcError` naming what is missing.
#[pyfunction]
#[pyo3(signature = (velocity, torque, asymmetric=false))]
pub(crate) fn identify_static_map<'py>(
    py: Python<'py>,
    velocity: &Bound<'py, PyAny>,
    torque: &Bound<'py, PyAny>,
    asymmetric: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let v = real_vector(py, "velocity", velocity)?;
    let u = real_vector(py, "torque", torque)?;
    let (v, u) = (v.as_slice(), u.as_slice());
    let value = if asymmetric {
        let (p, n) = hafc_sim::identify::fit_asymmetric(v, u).map_err(sim_err)?;
        serde_json::json!({"positive": p, "negative": n})
    } else {
        serde_json::to_value(hafc_sim::identify::fit_static_map(v, u).map_err(sim_err)?)
            .expect("serialisable")
    };
    json(py, &value)
}
