//! The reference generator F1 (10) with its filter.

use super::*;

/// Reference generator F1 (10) and torque feedforward F2 (9).
///
/// Parameters
/// ----------
/// n : float
///     Gear ratio.
/// k_j : float
///     Joint stiffness, N m/rad.
/// j_m, j_l : float
///     Motor and load inertia, kg m^2.
/// filter_hz : float
///     The smoothing filter of the load friction estimate in F1, Hz.
/// dt : float
///     Sample time, s.
/// d_j : float
///     Joint damping, N m s/rad.
///
/// Raises
/// ------
/// HafcError
///     A parameter out of range, named.
#[pyclass(module = "hafc._hafc")]
pub(crate) struct ReferenceGenerator {
    inner: Reference<f64>,
    state: ReferenceState<f64>,
}

#[pymethods]
impl ReferenceGenerator {
    #[new]
    #[pyo3(signature = (*, n, k_j, j_m, j_l, filter_hz, dt, d_j=0.0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        n: f64,
        k_j: f64,
        j_m: f64,
        j_l: f64,
        filter_hz: f64,
        dt: f64,
        d_j: f64,
    ) -> PyResult<Self> {
        let joint = JointConfig {
            n,
            k_j,
            d_j,
            j_m,
            j_l,
        }
        .try_build()
        .map_err(core_err)?;
        let inner = ReferenceConfig { filter_hz }
            .try_build(dt, &joint)
            .map_err(core_err)?;
        Ok(ReferenceGenerator {
            inner,
            state: ReferenceState::default(),
        })
    }
    /// `(th_md, th_md', th_md'')` from the load reference
    /// `(th_ld, th_ld', th_ld'', th_ld''', th_ld'''')`; `f_hat_l` takes
    /// effect from the next sample.
    #[pyo3(signature = (reference, f_hat_l=0.0))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        reference: (f64, f64, f64, f64, f64),
        f_hat_l: f64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let r = finite_reference(reference)?;
        let f_hat_l = finite("f_hat_l", f_hat_l)?;
        let m = self.inner.step(&mut self.state, &r);
        self.inner.hold_load_friction(&mut self.state, f_hat_l, 1.0);
        named(py, "MotorReference", (m.theta, m.velocity, m.acceleration))
    }
    /// F2 (9).
    fn torque_feedforward(&self, motor_accel: f64, load_accel: f64, f_hat: f64) -> PyResult<f64> {
        Ok(self.inner.torque_feedforward(
            finite("motor_accel", motor_accel)?,
            finite("load_accel", load_accel)?,
            finite("f_hat", f_hat)?,
        ))
    }
}
