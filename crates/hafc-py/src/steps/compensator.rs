//! The whole compensator, one scheme, stepped a sample at a time.

use super::*;

/// The whole compensator for one scheme, configured from a testbed: the
/// firmware's `Compensator`, one sample per `step`.
///
/// Parameters
/// ----------
/// testbed : Testbed
///     The joint, gains and identified map (the testbed's identification,
///     cached on it).
/// scheme : {"No-Comp", "FF-C", "FF-S", "DOB", "FB-A", "FF-A", "Hybrid"}
///     The compensation scheme.
///
/// Raises
/// ------
/// HafcError
///     A configuration the core refuses, named by the testbed key.
#[pyclass(module = "hafc._hafc")]
pub(crate) struct Compensator {
    pub(super) inner: CoreCompensator<f64>,
    pub(super) state: CompensatorState<f64>,
    pub(super) config: hafc_core::CompensatorConfig<f64>,
}

impl Compensator {
    fn build(py: Python<'_>, testbed: &Testbed, scheme: &str) -> PyResult<Self> {
        let tb = &testbed.inner;
        let map = crate::testbed::identified(py, testbed)?;
        let config = setup::compensator(tb, scheme_of(scheme)?, &map).map_err(sim_err)?;
        let inner = config.try_build().map_err(core_err)?;
        Ok(Compensator {
            state: inner.state(),
            inner,
            config,
        })
    }
}

#[pymethods]
impl Compensator {
    #[new]
    #[pyo3(signature = (testbed, scheme="Hybrid"))]
    fn new(py: Python<'_>, testbed: &Testbed, scheme: &str) -> PyResult<Self> {
        Compensator::build(py, testbed, scheme)
    }
    /// Starts running task `task` (`None`: a motion without one), ending
    /// nothing: call `end_execution` first.
    #[pyo3(signature = (task))]
    fn begin_task(&mut self, task: Option<u16>) {
        self.inner.begin_task(&mut self.state, task);
    }
    /// The running task (`None`: a motion without one).
    #[getter]
    fn task(&self) -> Option<u16> {
        self.state.task
    }
    /// The learned state as the drive's record (bytes), tied to this
    /// configuration and to `identity`.
    #[pyo3(signature = (identity=1))]
    fn snapshot<'py>(&self, py: Python<'py>, identity: u32) -> Bound<'py, pyo3::types::PyBytes> {
        let rec = self
            .inner
            .snapshot(&self.state, &self.config.snapshot_key(identity));
        pyo3::types::PyBytes::new(py, &rec)
    }
    /// Restores a record of `snapshot` (at rest); a record of another
    /// configuration or identity, or a corrupted one, is refused with the
    /// reason and the state is left as it was.
    #[pyo3(signature = (record, identity=1))]
    fn restore(&mut self, record: &[u8], identity: u32) -> PyResult<()> {
        let key = self.config.snapshot_key(identity);
        self.state = self.inner.restore(record, &key).map_err(core_err)?;
        Ok(())
    }
    /// One sample; returns a dict of every term.
    #[pyo3(signature = (theta_m, reference, *, omega_m=None, load_acceleration=None, theta_l_hat=None, load_velocity_ahead=None, torque_feedforward=0.0))]
    #[allow(clippy::too_many_arguments)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        theta_m: f64,
        reference: (f64, f64, f64, f64, f64),
        omega_m: Option<f64>,
        load_acceleration: Option<f64>,
        theta_l_hat: Option<f64>,
        load_velocity_ahead: Option<f64>,
        torque_feedforward: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let o = self.inner.step(
            &mut self.state,
            &Input {
                theta_m,
                omega_m,
                reference: reference_of(reference),
                load_acceleration,
                theta_l_hat,
                load_velocity_ahead,
                torque_feedforward,
                joint_torque: None,
            },
        );
        let d = PyDict::new(py);
        for (k, v) in [
            ("u", o.u),
            ("u_ff", o.u_ff),
            ("u_fb", o.u_fb),
            ("f_hat", o.f_hat),
            ("f_hat_l", o.f_hat_l),
            ("r_hat_l", o.r_hat_l),
            ("mu_hat", o.mu_hat),
            ("j_l_hat", self.state.j_l_hat),
            ("p", o.p),
            ("e", o.e),
            ("e_dot", o.e_dot),
            ("omega_m", o.omega_m),
        ] {
            d.set_item(k, v)?;
        }
        d.set_item("k_hat", (o.k_hat[0], o.k_hat[1], o.k_hat[2]))?;
        d.set_item("g_hat", (self.state.g_hat[0], self.state.g_hat[1]))?;
        d.set_item("z_hat", (o.z_hat[0], o.z_hat[1], o.z_hat[2]))?;
        let m = o.motor_reference;
        d.set_item("th_md", (m.theta, m.velocity, m.acceleration))?;
        d.set_item("mode", o.mode.name())?;
        d.set_item("saturated", o.flags.saturated)?;
        d.set_item("rejected", o.flags.rejected)?;
        Ok(d)
    }
    /// Ends an execution: `(Theta_m, mode_before, mode_after)`.
    fn end_execution<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let t = self.inner.end_execution(&mut self.state);
        named(py, "Transition", (t.theta, t.from.name(), t.to.name()))
    }
}
