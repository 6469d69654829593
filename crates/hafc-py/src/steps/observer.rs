//! The adaptive friction observers FB-A (16)-(18) and FF-A (27).

use super::*;

/// The adaptive observer, feedback (FB-A, (16)-(18)) or feedforward
/// (FF-A, (27)) form.
///
/// Parameters
/// ----------
/// form : {"feedback", "feedforward"}
///     FB-A or FF-A.
/// beta, fc, fs, vs : float
///     The friction model's `g(v)` (as for ``FrictionModel``).
/// gamma : tuple of 3 floats
///     The adaptation gains `Gamma = diag(gamma0, gamma1, gamma2)` of (16).
/// gamma3, gamma4 : float
///     The gains of (17) and (18).
/// k_s : float
///     The sliding variable's `k_s`, 1/s.
/// sigma0, sigma1, sigma2 : float
///     The initial physical parameters, mapped to `Khat(0)` by (7).
/// dt : float
///     Sample time, s.
/// load_torque : tuple of 3 floats
///     ``(gamma_mu, gamma5, mu0)`` of the load-torque term (7a); zeros: off.
///
/// Raises
/// ------
/// HafcError
///     A parameter out of range, named.
#[pyclass(module = "hafc._hafc")]
pub(crate) struct AdaptiveObserver {
    inner: Observer<f64>,
    feedback: bool,
    fb: FeedbackState<f64>,
    ff: FeedforwardState<f64>,
}

#[pymethods]
impl AdaptiveObserver {
    #[new]
    #[pyo3(signature = (*, form, beta, fc, fs, vs, gamma, gamma3, gamma4, k_s, sigma0, sigma1, sigma2, dt, load_torque=(0.0, 0.0, 0.0)))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        form: &str,
        beta: f64,
        fc: f64,
        fs: f64,
        vs: f64,
        gamma: (f64, f64, f64),
        gamma3: f64,
        gamma4: f64,
        k_s: f64,
        sigma0: f64,
        sigma1: f64,
        sigma2: f64,
        dt: f64,
        load_torque: (f64, f64, f64),
    ) -> PyResult<Self> {
        let feedback = match form {
            "feedback" => true,
            "feedforward" => false,
            _ => {
                return Err(HafcError::new_err(
                    "form: must be \"feedback\" or \"feedforward\"",
                ))
            }
        };
        let lugre = LuGreConfig { beta, fc, fs, vs }
            .try_build()
            .map_err(core_err)?;
        let inner = ObserverConfig {
            gamma: [gamma.0, gamma.1, gamma.2],
            gamma3,
            gamma4,
            k_s,
            initial: hafc_core::lugre::Sigma {
                sigma0,
                sigma1,
                sigma2,
            },
            load_torque: hafc_core::observer::LoadTorqueConfig {
                gamma: load_torque.0,
                gamma5: load_torque.1,
                initial: load_torque.2,
            },
        }
        .try_build(lugre, dt)
        .map_err(core_err)?;
        Ok(AdaptiveObserver {
            fb: inner.feedback_state(),
            ff: inner.feedforward_state(),
            inner,
            feedback,
        })
    }
    /// One sample at speed `v` (measured for FB-A, desired for FF-A) and
    /// sliding variable `p`: returns `Fhat`. `tau` is the motor-referred
    /// transmitted torque of the load-torque term (7a) (`load_torque =
    /// (gamma_mu, gamma5, mu0)` at construction; off by default).
    #[pyo3(signature = (v, p, adapt=true, tau=0.0))]
    fn step(&mut self, v: f64, p: f64, adapt: bool, tau: f64) -> PyResult<f64> {
        let (v, p, tau) = (finite("v", v)?, finite("p", p)?, finite("tau", tau)?);
        Ok(if self.feedback {
            self.inner
                .step_feedback(&mut self.fb, v, Some(tau), p, adapt)
                .f_hat
        } else {
            self.inner
                .step_feedforward(&mut self.ff, v, Some(tau), p, adapt)
                .f_hat
        })
    }
    /// `muhat` of the load-torque term (7a).
    #[getter]
    fn mu_hat(&self) -> f64 {
        if self.feedback {
            self.fb.mu_hat
        } else {
            self.ff.mu_hat
        }
    }
    /// `Khat`.
    #[getter]
    fn k_hat(&self) -> (f64, f64, f64) {
        let k = if self.feedback {
            self.fb.k_hat
        } else {
            self.ff.k_hat
        };
        (k[0], k[1], k[2])
    }
}
