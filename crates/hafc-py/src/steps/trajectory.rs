//! The task's snap-limited trajectory.

use super::*;

/// A snap-limited rest-to-rest move, or the testbed's repeated task.
///
/// Parameters
/// ----------
/// start, target : float
///     The move's ends, rad.
/// velocity, acceleration, jerk, snap : float
///     The limits of the four derivatives (rad/s to rad/s^4).
///
/// Raises
/// ------
/// HafcError
///     A limit that is not positive and finite, named.
#[pyclass(module = "hafc._hafc")]
pub(crate) struct Trajectory {
    task: Option<hafc_core::trajectory::Task<f64>>,
    profile: Option<Profile<f64>>,
}

#[pymethods]
impl Trajectory {
    /// A move from `start` to `target` under the limits.
    #[new]
    #[pyo3(signature = (start, target, *, velocity, acceleration, jerk, snap))]
    fn new(
        start: f64,
        target: f64,
        velocity: f64,
        acceleration: f64,
        jerk: f64,
        snap: f64,
    ) -> PyResult<Self> {
        let lim = Limits {
            velocity,
            acceleration,
            jerk,
            snap,
        };
        let p = Profile::try_new(start, target, &lim).map_err(core_err)?;
        Ok(Trajectory {
            task: None,
            profile: Some(p),
        })
    }
    /// The testbed's repeated task (forward, dwell, back, dwell).
    #[staticmethod]
    fn task(testbed: &Testbed) -> PyResult<Self> {
        Ok(Trajectory {
            task: Some(testbed.inner.task().map_err(sim_err)?),
            profile: None,
        })
    }
    /// Duration of the move, or the task's period, s.
    fn duration(&self) -> f64 {
        match (&self.task, &self.profile) {
            (Some(t), _) => t.period(),
            (_, Some(p)) => p.duration(),
            _ => 0.0,
        }
    }
    /// `(th, th', th'', th''', th'''')` at time `t`.
    fn sample<'py>(&self, py: Python<'py>, t: f64) -> PyResult<Bound<'py, PyAny>> {
        named(py, "Reference", self.at(finite("t", t)?))
    }
    /// The samples at the times `t` (any 1-D array-like of real numbers)
    /// as an array of shape `(len(t), 5)`.
    fn sample_many<'py>(
        &self,
        py: Python<'py>,
        t: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let t = real_vector(py, "t", t)?;
        let mut out = Vec::with_capacity(t.len() * 5);
        for &x in &t {
            let s = self.at(x);
            out.extend_from_slice(&[s.0, s.1, s.2, s.3, s.4]);
        }
        Ok(PyArray1::from_vec(py, out)
            .reshape([t.len(), 5])?
            .into_any())
    }
}

impl Trajectory {
    fn at(&self, t: f64) -> (f64, f64, f64, f64, f64) {
        let r = match (&self.task, &self.profile) {
            (Some(task), _) => task.sample(t),
            (_, Some(p)) => p.sample(t),
            _ => LoadReference::default(),
        };
        (r.theta, r.velocity, r.acceleration, r.jerk, r.snap)
    }
}
