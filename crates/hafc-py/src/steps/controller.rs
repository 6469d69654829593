//! The feedback controller (11).

use super::*;

/// The cascade controller (11) with torque limit.
///
/// Parameters
/// ----------
/// k_p : float
///     Position gain, 1/s.
/// k_v : float
///     Velocity gain, N m s/rad.
/// k_i : float
///     Integral gain, N m/rad.
/// u_max : float
///     Motor torque limit, N m.
/// dt : float
///     Sample time, s.
/// j_m : float
///     Motor-side inertia, kg m^2.
///
/// Raises
/// ------
/// HafcError
///     A gain or limit out of range, named.
#[pyclass(module = "hafc._hafc")]
pub(crate) struct Controller {
    inner: CoreController<f64>,
    state: ControllerState<f64>,
}

#[pymethods]
impl Controller {
    #[new]
    #[pyo3(signature = (*, k_p, k_v, k_i, u_max, dt, j_m))]
    fn new(k_p: f64, k_v: f64, k_i: f64, u_max: f64, dt: f64, j_m: f64) -> PyResult<Self> {
        let inner = ControllerConfig {
            k_p,
            k_v,
            k_i,
            u_max,
        }
        .try_build(dt, j_m)
        .map_err(core_err)?;
        Ok(Controller {
            inner,
            state: ControllerState::default(),
        })
    }
    /// One sample: returns `(u, u_fb, saturated)`.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        e: f64,
        e_dot: f64,
        u_ff: f64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (e, e_dot, u_ff) = (
            finite("e", e)?,
            finite("e_dot", e_dot)?,
            finite("u_ff", u_ff)?,
        );
        let o = self
            .inner
            .step(&mut self.state, e, e_dot, u_ff, self.inner.u_max());
        named(py, "ControllerOutput", (o.u, o.u_fb, o.saturated))
    }
}
