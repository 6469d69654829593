//! The load-side estimator.

use super::*;

/// The load-side estimator configured for the testbed's sensors.
///
/// Parameters
/// ----------
/// testbed : Testbed
///     The joint and its sensors (noise levels, accelerometer radius).
///
/// Raises
/// ------
/// HafcError
///     A configuration the core refuses, named by the testbed key.
#[pyclass(module = "hafc._hafc")]
pub(crate) struct LoadEstimator {
    inner: Estimator<f64>,
    state: EstimatorState<f64>,
}

#[pymethods]
impl LoadEstimator {
    #[new]
    fn new(testbed: &Testbed) -> PyResult<Self> {
        let tb = &testbed.inner;
        let joint = setup::joint(tb).try_build().map_err(core_err)?;
        let inner = setup::estimator(tb)
            .try_build(tb.timing.dt, &joint)
            .map_err(core_err)?;
        Ok(LoadEstimator {
            state: inner.state(0.0),
            inner,
        })
    }
    /// One sample; returns a dict of the estimates and their variances.
    /// `gravity`: the accelerometer pair's half-sum `(x, y)` in m/s^2 (the
    /// `gravity` of `Testbed.read`), where the motion plane contains gravity.
    #[pyo3(signature = (theta_m, gyro, angular_acceleration, friction_direction, gravity=None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        theta_m: f64,
        gyro: f64,
        angular_acceleration: f64,
        friction_direction: f64,
        gravity: Option<[f64; 2]>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let o = self.inner.step(
            &mut self.state,
            &EstimatorInput {
                theta_m,
                gyro,
                angular_acceleration,
                friction_direction,
                gravity,
            },
        );
        let d = PyDict::new(py);
        d.set_item("theta_l", o.theta_l)?;
        d.set_item("omega_l", o.omega_l)?;
        d.set_item("gyro_bias", o.gyro_bias)?;
        d.set_item("offset", o.offset)?;
        d.set_item("accel_offset", o.accel_offset)?;
        d.set_item("var_theta_l", o.var_theta_l)?;
        d.set_item("var_omega_l", o.var_omega_l)?;
        d.set_item("var_offset", o.var_offset)?;
        d.set_item("skipped", o.skipped.to_vec())?;
        d.set_item("gated", o.gated.to_vec())?;
        Ok(d)
    }
}
