//! The Hybrid supervisor (section 8).

use super::*;

/// The hybrid supervisor (section 8).
///
/// Parameters
/// ----------
/// rule : {"settling", "literal"}
///     The switching rule.
/// enter : float
///     Settling rule: the relative change of `Theta_m` that counts as
///     converged.
/// leave : float
///     Settling rule: the relative rise above the level of `q1` that counts
///     as a degradation.
/// delta : float
///     Literal rule: the threshold, rad.
///
/// Raises
/// ------
/// HafcError
///     A threshold out of range, named.
#[pyclass(module = "hafc._hafc")]
pub(crate) struct Supervisor {
    inner: CoreSupervisor<f64>,
    state: SupervisorState<f64>,
}

#[pymethods]
impl Supervisor {
    #[new]
    // the core's DEFAULT_ENTER, DEFAULT_LEAVE, DEFAULT_DELTA, as literals so
    // that Python shows them: the stub is checked against the core's
    // constants (hafc-sim's tests) and the runtime against the stub
    // (stubtest)
    #[pyo3(signature = (*, rule="settling", enter=0.05, leave=0.25, delta=0.03))]
    fn new(rule: &str, enter: f64, leave: f64, delta: f64) -> PyResult<Self> {
        let config = match rule {
            "settling" => SupervisorConfig::Settling { enter, leave },
            "literal" => SupervisorConfig::Literal { delta },
            other => {
                return Err(HafcError::new_err(format!(
                    "rule: expected \"settling\" or \"literal\", got {other:?}"
                )))
            }
        };
        let inner = config.try_build().map_err(core_err)?;
        Ok(Supervisor {
            inner,
            state: SupervisorState::default(),
        })
    }
    /// Adds one motor-error sample to (30).
    fn accumulate(&mut self, e_m: f64) -> PyResult<()> {
        self.inner.accumulate(&mut self.state, finite("e_m", e_m)?);
        Ok(())
    }
    /// Ends an execution: `(Theta_m, mode_before, mode_after)`.
    fn end_execution<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let t = self.inner.end_execution(&mut self.state);
        named(py, "Transition", (t.theta, t.from.name(), t.to.name()))
    }
}
