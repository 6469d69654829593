//! The step-level classes: one block of the method each (friction model,
//! observers, controller, reference generator, supervisor, trajectory,
//! estimator, whole compensator) and the testbed's plant, advanced one
//! sample at a time.

use crate::convert::real_vector;
use crate::errors::{core_err, finite, positive, scheme_of, sim_err, HafcError};
use crate::testbed::Testbed;
use hafc_core::controller::{Controller as CoreController, ControllerConfig, ControllerState};
use hafc_core::estimator::{Estimator, EstimatorInput, EstimatorState};
use hafc_core::feedforward::FeedforwardState;
use hafc_core::joint::JointConfig;
use hafc_core::lugre::{LuGre as CoreLuGre, LuGreConfig};
use hafc_core::observer::{FeedbackState, Observer, ObserverConfig};
use hafc_core::reference::{LoadReference, Reference, ReferenceConfig, ReferenceState};
use hafc_core::supervisor::{Supervisor as CoreSupervisor, SupervisorConfig, SupervisorState};
use hafc_core::trajectory::{Limits, Profile};
use hafc_core::{Compensator as CoreCompensator, CompensatorState, Input};
use hafc_sim::control::setup;
use hafc_sim::world::rig::Rig;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The load reference `(th, th', th'', th''', th'''')`, each element finite.
fn finite_reference(r: (f64, f64, f64, f64, f64)) -> PyResult<LoadReference<f64>> {
    for (i, x) in [r.0, r.1, r.2, r.3, r.4].into_iter().enumerate() {
        finite(&format!("reference[{i}]"), x)?;
    }
    Ok(reference_of(r))
}

fn reference_of(r: (f64, f64, f64, f64, f64)) -> LoadReference<f64> {
    LoadReference {
        theta: r.0,
        velocity: r.1,
        acceleration: r.2,
        jerk: r.3,
        snap: r.4,
    }
}

/// The modified LuGre model (4)-(7).
#[pyclass(module = "hafc._hafc")]
pub(crate) struct FrictionModel {
    inner: CoreLuGre<f64>,
}

#[pymethods]
impl FrictionModel {
    #[new]
    #[pyo3(signature = (*, beta, fc, fs, vs))]
    fn new(beta: f64, fc: f64, fs: f64, vs: f64) -> PyResult<Self> {
        LuGreConfig { beta, fc, fs, vs }
            .try_build()
            .map(|inner| FrictionModel { inner })
            .map_err(core_err)
    }
    /// `g(v)` of (5).
    fn g(&self, v: f64) -> PyResult<f64> {
        Ok(self.inner.g(finite("v", v)?))
    }
    /// `z'` of (4).
    fn z_dot(&self, v: f64, z: f64) -> PyResult<f64> {
        Ok(self.inner.z_dot(finite("v", v)?, finite("z", z)?))
    }
    /// The regressor `Phi` of (7).
    fn regressor(&self, v: f64, z: f64) -> PyResult<(f64, f64, f64)> {
        let p = self.inner.regressor(finite("v", v)?, finite("z", z)?);
        Ok((p[0], p[1], p[2]))
    }
    /// `z` after `dt` seconds at speed `v` (the exact step).
    fn step_z(&self, z: f64, v: f64, dt: f64) -> PyResult<f64> {
        let (z, v, dt) = (finite("z", z)?, finite("v", v)?, positive("dt", dt)?);
        Ok(self.inner.internal_step(v, dt).apply(z, 0.0))
    }
    /// Property 1's bound `Fs / beta`.
    fn z_bound(&self) -> f64 {
        self.inner.z_bound()
    }
}

/// The adaptive observer, feedback (FB-A, (16)-(18)) or feedforward
/// (FF-A, (27)) form.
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

/// The cascade controller (11) with torque limit.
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
    fn step(&mut self, e: f64, e_dot: f64, u_ff: f64) -> PyResult<(f64, f64, bool)> {
        let (e, e_dot, u_ff) = (
            finite("e", e)?,
            finite("e_dot", e_dot)?,
            finite("u_ff", u_ff)?,
        );
        let o = self
            .inner
            .step(&mut self.state, e, e_dot, u_ff, self.inner.u_max());
        Ok((o.u, o.u_fb, o.saturated))
    }
}

/// Reference generator F1 (10) and torque feedforward F2 (9).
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
    fn step(
        &mut self,
        reference: (f64, f64, f64, f64, f64),
        f_hat_l: f64,
    ) -> PyResult<(f64, f64, f64)> {
        let r = finite_reference(reference)?;
        let f_hat_l = finite("f_hat_l", f_hat_l)?;
        let m = self.inner.step(&mut self.state, &r);
        self.inner.hold_load_friction(&mut self.state, f_hat_l, 1.0);
        Ok((m.theta, m.velocity, m.acceleration))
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

/// The hybrid supervisor (section 8).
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
    fn end_execution(&mut self) -> (f64, &'static str, &'static str) {
        let t = self.inner.end_execution(&mut self.state);
        (t.theta, t.from.name(), t.to.name())
    }
}

/// A snap-limited rest-to-rest move, or the testbed's repeated task.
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
    fn sample(&self, t: f64) -> PyResult<(f64, f64, f64, f64, f64)> {
        Ok(self.at(finite("t", t)?))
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

/// The load-side estimator configured for the testbed's sensors.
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

/// The whole compensator for one scheme, configured from a testbed.
#[pyclass(module = "hafc._hafc")]
pub(crate) struct Compensator {
    inner: CoreCompensator<f64>,
    state: CompensatorState<f64>,
    config: hafc_core::CompensatorConfig<f64>,
}

impl Compensator {
    fn build(py: Python<'_>, testbed: &Testbed, scheme: &str) -> PyResult<Self> {
        let tb = &testbed.inner;
        let map = crate::testbed::identified(py, tb)?;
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
    fn end_execution(&mut self) -> (f64, &'static str, &'static str) {
        let t = self.inner.end_execution(&mut self.state);
        (t.theta, t.from.name(), t.to.name())
    }
}

/// Setpoints streamed through the drive's look-ahead buffer
/// (`hafc_core::stream`), for a testbed's compensator.
#[pyclass(module = "hafc._hafc")]
pub(crate) struct SetpointStream {
    stream: hafc_core::Stream<f64, { hafc_sim::world::program::CAPACITY }>,
    state: Box<hafc_core::StreamState<f64, { hafc_sim::world::program::CAPACITY }>>,
    compensator: CoreCompensator<f64>,
    config: hafc_core::CompensatorConfig<f64>,
}

#[pymethods]
impl SetpointStream {
    #[new]
    #[pyo3(signature = (testbed, scheme="Hybrid", *, depth=None, derivative_step=None, position=0.0))]
    fn new(
        py: Python<'_>,
        testbed: &Testbed,
        scheme: &str,
        depth: Option<u32>,
        derivative_step: Option<u32>,
        position: f64,
    ) -> PyResult<Self> {
        let tb = &testbed.inner;
        let map = crate::testbed::identified(py, tb)?;
        let axis = setup::axis(tb, scheme_of(scheme)?, &map).map_err(sim_err)?;
        let own = axis.try_build().map_err(core_err)?;
        let rec =
            hafc_core::StreamConfig::recommended(own.compensator().lead_samples(), tb.timing.dt);
        let sc = hafc_core::StreamConfig {
            depth: depth.unwrap_or(rec.depth),
            derivative_step: derivative_step.unwrap_or(rec.derivative_step),
        };
        let (built, stream) = axis
            .try_build_streamed::<hafc_core::AnyScheme, { hafc_sim::world::program::CAPACITY }>(&sc)
            .map_err(core_err)?;
        let position = finite("position", position)?;
        Ok(SetpointStream {
            state: Box::new(stream.state(position)),
            stream,
            compensator: *built.compensator(),
            config: axis.compensator,
        })
    }
    /// Cycles between a setpoint's arrival and its execution.
    #[getter]
    fn depth(&self) -> u32 {
        self.stream.depth()
    }
    /// The preview the compensator gets, samples (0: the paper's form).
    #[getter]
    fn lead(&self) -> u32 {
        self.stream.lead()
    }
    /// Setpoints waiting.
    #[getter]
    fn waiting(&self) -> u32 {
        self.stream.waiting(&self.state)
    }
    /// A compensator that matches the stream (the paper's form of the load
    /// compensation without enough look-ahead).
    fn compensator(&self) -> Compensator {
        Compensator {
            state: self.compensator.state(),
            inner: self.compensator,
            config: self.config,
        }
    }
    /// Takes one setpoint (load side); what is not given is derived. A
    /// non-finite value is refused naming the field (and replaced by an
    /// extrapolation, as the drive does).
    #[pyo3(signature = (position, *, velocity=None, acceleration=None, jerk=None, snap=None, torque=0.0, task=None, starts=false))]
    #[allow(clippy::too_many_arguments)]
    fn push(
        &mut self,
        position: f64,
        velocity: Option<f64>,
        acceleration: Option<f64>,
        jerk: Option<f64>,
        snap: Option<f64>,
        torque: f64,
        task: Option<u16>,
        starts: bool,
    ) -> PyResult<()> {
        let sp = hafc_core::Setpoint {
            position,
            velocity,
            acceleration,
            jerk,
            snap,
            torque,
            task,
            starts,
        };
        self.stream.push(&mut self.state, &sp).map_err(core_err)
    }
    /// A cycle without a setpoint (a lost frame).
    fn missed(&mut self) {
        self.stream.missed(&mut self.state);
    }
    /// The motion of this cycle: a dict with `reference`
    /// `(th, th', th'', th''', th'''')`, `velocity_ahead`,
    /// `torque_feedforward`, `task`, `starts`, `ends`, and the flags
    /// `paper_form`, `short`, `holding`.
    fn next<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let (m, f) = self.stream.next(&mut self.state);
        let r = m.reference;
        let d = PyDict::new(py);
        d.set_item(
            "reference",
            (r.theta, r.velocity, r.acceleration, r.jerk, r.snap),
        )?;
        d.set_item("velocity_ahead", m.velocity_ahead)?;
        d.set_item("torque_feedforward", m.torque_feedforward)?;
        d.set_item("task", m.task)?;
        d.set_item("starts", m.starts)?;
        d.set_item("ends", m.ends)?;
        d.set_item("paper_form", f.paper_form)?;
        d.set_item("short", f.short)?;
        d.set_item("holding", f.holding)?;
        Ok(d)
    }
    /// Streams recorded setpoints (positions, optionally velocities, one per
    /// sample) through the emptied buffer, `depth` of them before the first
    /// cycle, and returns the
    /// executed motion aligned with them: numpy arrays `theta`, `velocity`,
    /// `acceleration`, `jerk`, `snap`, `velocity_ahead` (NaN without a
    /// preview), and the count `short` of samples with a shorter preview.
    #[pyo3(signature = (positions, velocities=None))]
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        positions: &Bound<'py, PyAny>,
        velocities: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let x = real_vector(py, "positions", positions)?;
        let v = velocities
            .map(|v| real_vector(py, "velocities", v))
            .transpose()?;
        if let Some(v) = &v {
            if v.len() != x.len() {
                return Err(HafcError::new_err(format!(
                    "velocities: {} values for {} positions",
                    v.len(),
                    x.len()
                )));
            }
        }
        let sp = |i: usize| hafc_core::Setpoint {
            velocity: v.as_ref().map(|v| v[i]),
            ..hafc_core::Setpoint::position(x[i])
        };
        let s = &self.stream;
        let st = &mut *self.state;
        *st = s.state(x.first().copied().unwrap_or(0.0));
        let mut cols: [Vec<f64>; 6] = Default::default();
        let mut short = 0u32;
        let depth = s.depth() as usize;
        for i in 0..depth.min(x.len()) {
            s.push(st, &sp(i)).map_err(core_err)?;
        }
        for i in 0..x.len() {
            if i + depth < x.len() {
                s.push(st, &sp(i + depth)).map_err(core_err)?;
            }
            let (m, f) = s.next(st);
            let r = m.reference;
            for (c, y) in cols.iter_mut().zip([
                r.theta,
                r.velocity,
                r.acceleration,
                r.jerk,
                r.snap,
                m.velocity_ahead.unwrap_or(f64::NAN),
            ]) {
                c.push(y);
            }
            short += u32::from(f.short);
        }
        let d = PyDict::new(py);
        let names = [
            "theta",
            "velocity",
            "acceleration",
            "jerk",
            "snap",
            "velocity_ahead",
        ];
        for (name, c) in names.iter().zip(cols) {
            d.set_item(*name, PyArray1::from_vec(py, c))?;
        }
        d.set_item("short", short)?;
        Ok(d)
    }
}

/// The testbed's two-mass plant with its seeded sensors (the testbed as it
/// stands at the start, its events left out).
#[pyclass(module = "hafc._hafc")]
pub(crate) struct Plant {
    rig: Rig,
    pair: hafc_core::estimator::AccelerometerPair<f64>,
}

#[pymethods]
impl Plant {
    #[new]
    #[pyo3(signature = (testbed, seed=1))]
    fn new(testbed: &Testbed, seed: u64) -> PyResult<Self> {
        let tb = &testbed.inner;
        Ok(Plant {
            rig: Rig::new(tb, seed),
            pair: hafc_core::estimator::AccelerometerPair::try_new(tb.sensors.accel_radius)
                .map_err(core_err)?,
        })
    }
    /// Reads the sensors at the current state: a dict with the encoders,
    /// the gyro, and the accelerometer pair decoded (`angular_acceleration`,
    /// the half-sum `gravity` and its angle `gravity_angle`).
    fn read<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let r = self.rig.read();
        let m = self.pair.decode(r.accel_plus, r.accel_minus);
        let d = PyDict::new(py);
        d.set_item("encoder_m", r.encoder_m)?;
        d.set_item("encoder_l", r.encoder_l)?;
        d.set_item("gyro", r.gyro)?;
        d.set_item("angular_acceleration", m.angular_acceleration)?;
        d.set_item("gravity", m.gravity)?;
        d.set_item("gravity_angle", m.gravity_angle())?;
        Ok(d)
    }
    /// Advances one control period with torque `u` commanded (applied at
    /// once, or one period later with `drive.delay`).
    fn advance(&mut self, u: f64) -> PyResult<()> {
        let u = finite("u", u)?;
        self.rig.actuate(u);
        self.rig.advance();
        Ok(())
    }
    /// The true state: `(theta_m, omega_m, theta_l, omega_l)`.
    #[getter]
    fn state(&self) -> (f64, f64, f64, f64) {
        let s = self.rig.state();
        (s.theta_m, s.omega_m, s.theta_l, s.omega_l)
    }
}
