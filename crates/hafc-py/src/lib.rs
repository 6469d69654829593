//! Python bindings of hafc (`hafc._hafc`): type conversion only; the logic
//! lives in `hafc-core` and `hafc-sim`.
//!
//! Long calls (`simulate`, `reproduce`) release the GIL. Configuration
//! errors become `hafc.HafcError` (a `ValueError`) naming the field; values
//! of the wrong type become `TypeError`.

use hafc_core::controller::{Controller as CoreController, ControllerConfig, ControllerState};
use hafc_core::estimator::{Estimator, EstimatorInput, EstimatorState};
use hafc_core::feedforward::FeedforwardState;
use hafc_core::lugre::{LuGre as CoreLuGre, LuGreConfig};
use hafc_core::observer::{FeedbackState, Observer, ObserverConfig};
use hafc_core::reference::{LoadReference, Reference, ReferenceConfig, ReferenceState};
use hafc_core::supervisor::{
    Mode, Supervisor as CoreSupervisor, SupervisorConfig, SupervisorState,
};
use hafc_core::trajectory::{Limits, Profile};
use hafc_core::{Compensator as CoreCompensator, CompensatorState, Input, Scheme};
use hafc_sim::experiment::{run_scheme, RunOptions, Sample};
use hafc_sim::plant::{PlantParams, PlantState};
use hafc_sim::reproduce::{reproduce as sim_reproduce, Options};
use hafc_sim::sensors::SensorModel;
use hafc_sim::signals::Signals;
use hafc_sim::sweep::{Row, SweepSpec, NORMS};
use hafc_sim::{SimError, Testbed as SimTestbed};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1};
use pyo3::exceptions::{PyKeyError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::path::PathBuf;

pyo3::create_exception!(
    _hafc,
    HafcError,
    PyValueError,
    "An invalid hafc configuration; the message names the field and the reason."
);

fn sim_err(e: SimError) -> PyErr {
    match &e {
        SimError::Toml { message, .. } if message.contains("invalid type") => {
            PyTypeError::new_err(e.to_string())
        }
        SimError::Io { .. } => pyo3::exceptions::PyOSError::new_err(e.to_string()),
        _ => HafcError::new_err(e.to_string()),
    }
}

fn core_err(e: hafc_core::Error) -> PyErr {
    HafcError::new_err(e.to_string())
}

fn scheme_of(name: &str) -> PyResult<Scheme> {
    hafc_sim::sweep::scheme_named("scheme", name).map_err(sim_err)
}

fn json<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (v.to_string(),))
}

fn to_json(py: Python<'_>, obj: &Bound<'_, PyAny>) -> PyResult<serde_json::Value> {
    let text: String = py
        .import("json")?
        .call_method1("dumps", (obj,))?
        .extract()?;
    serde_json::from_str(&text).map_err(|e| PyTypeError::new_err(e.to_string()))
}

/// The virtual testbed's complete configuration.
#[pyclass(name = "Testbed", module = "hafc._hafc")]
#[derive(Clone)]
struct Testbed {
    inner: SimTestbed,
}

#[pymethods]
impl Testbed {
    /// The default testbed (the paper's setup).
    #[new]
    fn new() -> Self {
        Testbed {
            inner: SimTestbed::default(),
        }
    }

    /// Parses TOML over the default.
    #[staticmethod]
    fn from_toml(text: &str) -> PyResult<Self> {
        SimTestbed::from_toml(text)
            .map(|inner| Testbed { inner })
            .map_err(sim_err)
    }

    /// Reads a TOML file over the default.
    #[staticmethod]
    fn from_file(path: PathBuf) -> PyResult<Self> {
        SimTestbed::from_file(&path)
            .map(|inner| Testbed { inner })
            .map_err(sim_err)
    }

    /// A nested dict (any subset of the sections) over the default.
    #[staticmethod]
    fn from_dict(py: Python<'_>, d: &Bound<'_, PyAny>) -> PyResult<Self> {
        Self::new().updated(py, d)
    }

    /// The complete testbed as TOML.
    fn to_toml(&self) -> String {
        self.inner.to_toml()
    }

    /// The complete testbed as a nested dict.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json(
            py,
            &serde_json::to_value(&self.inner).expect("serialisable"),
        )
    }

    /// A copy with the keys of the nested dict `d` replaced, validated.
    fn updated(&self, py: Python<'_>, d: &Bound<'_, PyAny>) -> PyResult<Self> {
        let v = to_json(py, d)?;
        let t: toml::Value =
            toml::Value::try_from(v).map_err(|e| PyTypeError::new_err(e.to_string()))?;
        self.inner
            .overridden(t)
            .map(|inner| Testbed { inner })
            .map_err(sim_err)
    }

    /// The value at a dotted key such as `"drive.k_j"`.
    fn get<'py>(&self, py: Python<'py>, key: &str) -> PyResult<Bound<'py, PyAny>> {
        let mut v = serde_json::to_value(&self.inner).expect("serialisable");
        for part in key.split('.') {
            v = v
                .get(part)
                .cloned()
                .ok_or_else(|| PyKeyError::new_err(format!("unknown key `{key}`")))?;
        }
        json(py, &v)
    }

    /// Sets the value at a dotted key; the testbed is validated and left
    /// unchanged if the value is invalid.
    fn set(&mut self, py: Python<'_>, key: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let d = PyDict::new(py);
        let mut cur = d.clone();
        let parts: Vec<&str> = key.split('.').collect();
        for (i, p) in parts.iter().enumerate() {
            if i + 1 == parts.len() {
                cur.set_item(*p, value)?;
            } else {
                let next = PyDict::new(py);
                cur.set_item(*p, &next)?;
                cur = next;
            }
        }
        *self = self.updated(py, d.as_any())?;
        Ok(())
    }

    /// Anti-resonance and resonance, Hz.
    fn resonances(&self) -> (f64, f64) {
        self.inner.resonances()
    }

    /// The plant's exact lumped static map (the truth an identification is
    /// compared with).
    fn lumped_static_map<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json(
            py,
            &serde_json::to_value(self.inner.lumped_static_map()).expect("serialisable"),
        )
    }

    /// The static map identified on this testbed, which the observers start
    /// from (at half of it); runs the identification once per testbed.
    fn identified<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let tb = &self.inner;
        let m = py
            .detach(|| hafc_sim::identify::identified_map(tb))
            .map_err(sim_err)?;
        json(py, &serde_json::to_value(m).expect("serialisable"))
    }

    fn __eq__(&self, other: &Testbed) -> bool {
        self.inner == other.inner
    }

    fn __repr__(&self) -> String {
        let (fa, fr) = self.inner.resonances();
        format!(
            "Testbed(N={}, anti-resonance {fa:.1} Hz, resonance {fr:.1} Hz)",
            self.inner.drive.n
        )
    }
}

fn testbed_or_default(t: Option<&Testbed>) -> SimTestbed {
    t.map_or_else(SimTestbed::default, |t| t.inner.clone())
}

/// Groups flattened names `a.b[i]` into arrays `a.b` of shape (n, k), from
/// one column per flattened name.
fn signals_dict<'py>(
    py: Python<'py>,
    names: &[String],
    mut columns: Vec<Vec<f64>>,
) -> PyResult<Bound<'py, PyDict>> {
    let m = names.len();
    let d = PyDict::new(py);
    let mut i = 0;
    while i < m {
        let base = names[i].split('[').next().unwrap_or(&names[i]).to_string();
        let mut k = 1;
        while i + k < m && names[i + k].starts_with(&format!("{base}[")) {
            k += 1;
        }
        if names[i].contains('[') {
            let n = columns[i].len();
            let mut inter = Vec::with_capacity(n * k);
            for r in 0..n {
                for c in &columns[i..i + k] {
                    inter.push(c[r]);
                }
            }
            d.set_item(&base, PyArray1::from_vec(py, inter).reshape([n, k])?)?;
        } else {
            d.set_item(
                &base,
                PyArray1::from_vec(py, std::mem::take(&mut columns[i])),
            )?;
        }
        i += k;
    }
    Ok(d)
}

/// `signals=`: `"all"`, a list of field paths, or `None`.
#[derive(FromPyObject)]
enum SignalsArg {
    Word(String),
    Paths(Vec<String>),
}

fn signals_of(arg: Option<SignalsArg>, every: u32) -> PyResult<Signals> {
    let s = match arg {
        None => Signals::none().every(every),
        Some(SignalsArg::Word(w)) if w == "all" => Signals::all().every(every),
        Some(SignalsArg::Word(w)) => {
            return Err(HafcError::new_err(format!(
                "signals: expected \"all\", a list of signal names or None, not {w:?}"
            )))
        }
        Some(SignalsArg::Paths(p)) => Signals::select(&p, every),
    };
    s.map_err(sim_err)
}

/// One scheme on a testbed for `executions` executions: the chosen signals
/// as numpy arrays (the MCAP log's names; `signals="all"`, a list of field
/// paths such as `["plant.theta_l", "compensator"]`, or `None` for the
/// metrics alone), every `every`-th sample, plus per-execution metrics and
/// the supervisor states, which are always complete. `events` (a list of
/// dicts, the testbed TOML's `[[events]]`) replaces the testbed's events.
/// Releases the GIL while it runs.
#[pyfunction]
#[pyo3(
    signature = (testbed=None, scheme="Hybrid", executions=10, seed=1, events=None, signals=Some(SignalsArg::Word("all".into())), every=1),
    text_signature = "(testbed=None, scheme='Hybrid', executions=10, seed=1, events=None, signals='all', every=1)"
)]
#[allow(clippy::too_many_arguments)]
fn simulate<'py>(
    py: Python<'py>,
    testbed: Option<&Testbed>,
    scheme: &str,
    executions: u32,
    seed: u64,
    events: Option<&Bound<'py, PyAny>>,
    signals: Option<SignalsArg>,
    every: u32,
) -> PyResult<Bound<'py, PyDict>> {
    let signals = signals_of(signals, every)?;
    let mut tb = testbed_or_default(testbed);
    if let Some(ev) = events {
        let d = PyDict::new(py);
        d.set_item("events", ev)?;
        tb = Testbed { inner: tb }.updated(py, d.as_any())?.inner;
    }
    let scheme = scheme_of(scheme)?;
    if executions == 0 {
        return Err(HafcError::new_err("executions: must be at least 1"));
    }
    let names = signals.names();
    let (columns, run) = py.detach(|| {
        let mut columns: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
        let mut row = Vec::with_capacity(Sample::field_names().len());
        let mut k = 0u64;
        let run = run_scheme(
            &tb,
            scheme,
            RunOptions { executions, seed },
            &mut |s| {
                if signals.keeps(k) {
                    row.clear();
                    s.flatten(&mut row);
                    for (c, v) in columns.iter_mut().zip(signals.pick(&row)) {
                        c.push(v);
                    }
                }
                k += 1;
                Ok(())
            },
            &|| {},
        );
        (columns, run)
    });
    let run = run.map_err(sim_err)?;
    let out = PyDict::new(py);
    out.set_item("scheme", scheme.name())?;
    out.set_item("seed", seed)?;
    out.set_item("signals", signals_dict(py, &names, columns)?)?;
    let ex = PyDict::new(py);
    let col = |f: &dyn Fn(&hafc_sim::experiment::Execution) -> f64| -> Vec<f64> {
        run.executions.iter().map(f).collect()
    };
    ex.set_item(
        "load_2norm",
        PyArray1::from_vec(py, col(&|e| e.norms.load_2norm)),
    )?;
    ex.set_item(
        "load_infnorm",
        PyArray1::from_vec(py, col(&|e| e.norms.load_infnorm)),
    )?;
    ex.set_item(
        "motor_2norm",
        PyArray1::from_vec(py, col(&|e| e.norms.motor_2norm)),
    )?;
    ex.set_item(
        "motor_infnorm",
        PyArray1::from_vec(py, col(&|e| e.norms.motor_infnorm)),
    )?;
    ex.set_item("theta_m", PyArray1::from_vec(py, col(&|e| e.theta_m)))?;
    ex.set_item("r_hat_l", PyArray1::from_vec(py, col(&|e| e.r_hat_l)))?;
    ex.set_item(
        "estimator_rms",
        PyArray1::from_vec(py, col(&|e| e.estimator_rms)),
    )?;
    ex.set_item(
        "rejected",
        PyArray1::from_vec(py, col(&|e| f64::from(e.rejected))),
    )?;
    ex.set_item(
        "saturated",
        PyArray1::from_vec(py, col(&|e| f64::from(e.saturated))),
    )?;
    let k: Vec<f64> = run.executions.iter().flat_map(|e| e.k_hat).collect();
    ex.set_item(
        "k_hat",
        PyArray1::from_vec(py, k).reshape([run.executions.len(), 3])?,
    )?;
    out.set_item("executions", ex)?;
    let states: Vec<&str> = run.executions.iter().map(|e| e.mode).collect();
    out.set_item("supervisor_states", PyList::new(py, states)?)?;
    out.set_item("non_finite_torque", run.non_finite_torque)?;
    out.set_item("torque_limit_violations", run.torque_limit_violations)?;
    Ok(out)
}

/// The seven-scheme comparison: `summary.json`'s content plus `table`, a flat
/// dict per scheme (`pandas.DataFrame(result["table"]).T`). With `out`, also
/// writes the logs and figures there. Releases the GIL while it runs.
#[pyfunction]
#[pyo3(signature = (testbed=None, executions=40, seed=1, out=None))]
fn reproduce<'py>(
    py: Python<'py>,
    testbed: Option<&Testbed>,
    executions: u32,
    seed: u64,
    out: Option<PathBuf>,
) -> PyResult<Bound<'py, PyAny>> {
    let tb = testbed_or_default(testbed);
    if executions == 0 {
        return Err(HafcError::new_err("executions: must be at least 1"));
    }
    let opts = Options {
        executions,
        seed,
        out,
        progress: false,
        signals: hafc_sim::signals::Signals::all(),
    };
    let rep = py.detach(|| sim_reproduce(&tb, &opts)).map_err(sim_err)?;
    let mut summary = rep.summary();
    let mut table = serde_json::Map::new();
    for r in &rep.runs {
        let n = r.final_norms();
        let mut row = serde_json::Map::new();
        let vals = [
            ("load_2norm", n.load_2norm),
            ("load_infnorm", n.load_infnorm),
            ("motor_2norm", n.motor_2norm),
            ("motor_infnorm", n.motor_infnorm),
        ];
        let imp = rep.improvement(r.scheme);
        for (i, (k, v)) in vals.iter().enumerate() {
            row.insert((*k).into(), serde_json::json!(v));
            if r.scheme != Scheme::NoComp {
                row.insert(
                    format!("{k}_improvement_percent"),
                    serde_json::json!(imp[i]),
                );
            }
        }
        table.insert(r.scheme.name().into(), serde_json::Value::Object(row));
    }
    summary["table"] = serde_json::Value::Object(table);
    json(py, &summary)
}

/// Fits the static friction map (31) to measured `(velocity, torque)`
/// points (float64 arrays, rad/s and N m): a dict with `fc, fs, vs, sigma2`,
/// their `std_err`, `rms`, `r2` and `points`; with `asymmetric`, a dict of
/// `positive` and `negative` fits. Data that cannot identify the model raises
/// `HafcError` naming what is missing.
#[pyfunction]
#[pyo3(signature = (velocity, torque, asymmetric=false))]
fn identify_static_map<'py>(
    py: Python<'py>,
    velocity: PyReadonlyArray1<'py, f64>,
    torque: PyReadonlyArray1<'py, f64>,
    asymmetric: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let (v, u) = (velocity.as_slice()?, torque.as_slice()?);
    let value = if asymmetric {
        let (p, n) = hafc_sim::identify::fit_asymmetric(v, u).map_err(sim_err)?;
        serde_json::json!({"positive": p, "negative": n})
    } else {
        serde_json::to_value(hafc_sim::identify::fit_static_map(v, u).map_err(sim_err)?)
            .expect("serialisable")
    };
    json(py, &value)
}

// ---------------------------------------------------------------- step level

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
struct FrictionModel {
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
    fn g(&self, v: f64) -> f64 {
        self.inner.g(v)
    }
    /// `z'` of (4).
    fn z_dot(&self, v: f64, z: f64) -> f64 {
        self.inner.z_dot(v, z)
    }
    /// The regressor `Phi` of (7).
    fn regressor(&self, v: f64, z: f64) -> (f64, f64, f64) {
        let p = self.inner.regressor(v, z);
        (p[0], p[1], p[2])
    }
    /// `z` after `dt` seconds at speed `v` (the exact step).
    fn step_z(&self, z: f64, v: f64, dt: f64) -> f64 {
        self.inner.internal_step(v, dt).apply(z, 0.0)
    }
    /// Property 1's bound `Fs / beta`.
    fn z_bound(&self) -> f64 {
        self.inner.z_bound()
    }
}

/// The adaptive observer, feedback (FB-A, (16)-(18)) or feedforward
/// (FF-A, (27)) form.
#[pyclass(module = "hafc._hafc")]
struct AdaptiveObserver {
    inner: Observer<f64>,
    feedback: bool,
    fb: FeedbackState<f64>,
    ff: FeedforwardState<f64>,
}

#[pymethods]
impl AdaptiveObserver {
    #[new]
    #[pyo3(signature = (*, form, beta, fc, fs, vs, gamma, gamma3, gamma4, k_s, sigma0, sigma1, sigma2, dt))]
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
    /// sliding variable `p`: returns `Fhat`.
    #[pyo3(signature = (v, p, adapt=true))]
    fn step(&mut self, v: f64, p: f64, adapt: bool) -> f64 {
        if self.feedback {
            self.inner.step_feedback(&mut self.fb, v, p, adapt).f_hat
        } else {
            self.inner.step_feedforward(&mut self.ff, v, p, adapt).f_hat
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
struct Controller {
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
    fn step(&mut self, e: f64, e_dot: f64, u_ff: f64) -> (f64, f64, bool) {
        let o = self
            .inner
            .step(&mut self.state, e, e_dot, u_ff, self.inner.u_max());
        (o.u, o.u_fb, o.saturated)
    }
}

/// Reference generator F1 (10) and torque feedforward F2 (9).
#[pyclass(module = "hafc._hafc")]
struct ReferenceGenerator {
    inner: Reference<f64>,
    state: ReferenceState<f64>,
}

#[pymethods]
impl ReferenceGenerator {
    #[new]
    #[pyo3(signature = (*, n, k_j, j_m, j_l, filter_hz, dt))]
    fn new(n: f64, k_j: f64, j_m: f64, j_l: f64, filter_hz: f64, dt: f64) -> PyResult<Self> {
        let inner = ReferenceConfig {
            n,
            k_j,
            j_m,
            j_l,
            filter_hz,
        }
        .try_build(dt)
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
    fn step(&mut self, reference: (f64, f64, f64, f64, f64), f_hat_l: f64) -> (f64, f64, f64) {
        let m = self.inner.step(&mut self.state, &reference_of(reference));
        self.inner.hold_load_friction(&mut self.state, f_hat_l, 1.0);
        (m.theta, m.velocity, m.acceleration)
    }
    /// F2 (9).
    fn torque_feedforward(&self, motor_accel: f64, load_accel: f64, f_hat: f64) -> f64 {
        self.inner
            .torque_feedforward(motor_accel, load_accel, f_hat)
    }
}

/// The hybrid supervisor (section 8).
#[pyclass(module = "hafc._hafc")]
struct Supervisor {
    inner: CoreSupervisor<f64>,
    state: SupervisorState<f64>,
}

#[pymethods]
impl Supervisor {
    #[new]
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
    fn accumulate(&mut self, e_m: f64) {
        self.inner.accumulate(&mut self.state, e_m);
    }
    /// Ends an execution: `(Theta_m, mode_before, mode_after)`.
    fn end_execution(&mut self) -> (f64, &'static str, &'static str) {
        let t = self.inner.end_execution(&mut self.state);
        (t.theta, mode_name(t.from), mode_name(t.to))
    }
}

fn mode_name(m: Mode) -> &'static str {
    match m {
        Mode::Q0 => "q0",
        Mode::Q1 => "q1",
    }
}

/// A snap-limited rest-to-rest move, or the testbed's repeated task.
#[pyclass(module = "hafc._hafc")]
struct Trajectory {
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
    fn sample(&self, t: f64) -> (f64, f64, f64, f64, f64) {
        let r = match (&self.task, &self.profile) {
            (Some(task), _) => task.sample(t),
            (_, Some(p)) => p.sample(t),
            _ => LoadReference::default(),
        };
        (r.theta, r.velocity, r.acceleration, r.jerk, r.snap)
    }
    /// The samples at the times `t` (float64 array) as an array of shape
    /// `(len(t), 5)`.
    fn sample_many<'py>(
        &self,
        py: Python<'py>,
        t: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let t = t.as_slice()?;
        let mut out = Vec::with_capacity(t.len() * 5);
        for &x in t {
            let s = self.sample(x);
            out.extend_from_slice(&[s.0, s.1, s.2, s.3, s.4]);
        }
        Ok(PyArray1::from_vec(py, out)
            .reshape([t.len(), 5])?
            .into_any())
    }
}

/// The load-side estimator configured for the testbed's sensors.
#[pyclass(module = "hafc._hafc")]
struct LoadEstimator {
    inner: Estimator<f64>,
    state: EstimatorState<f64>,
}

#[pymethods]
impl LoadEstimator {
    #[new]
    fn new(testbed: &Testbed) -> PyResult<Self> {
        let inner = testbed
            .inner
            .estimator_config()
            .map_err(sim_err)?
            .try_build(testbed.inner.timing.dt)
            .map_err(core_err)?;
        Ok(LoadEstimator {
            state: inner.state(0.0),
            inner,
        })
    }
    /// One sample; returns a dict of the estimates and their variances.
    #[pyo3(signature = (theta_m, gyro, angular_acceleration, friction_direction, gravity_angle=None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        theta_m: f64,
        gyro: f64,
        angular_acceleration: f64,
        friction_direction: f64,
        gravity_angle: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let o = self.inner.step(
            &mut self.state,
            &EstimatorInput {
                theta_m,
                gyro,
                angular_acceleration,
                friction_direction,
                gravity_angle,
            },
        );
        let d = PyDict::new(py);
        d.set_item("theta_l", o.theta_l)?;
        d.set_item("omega_l", o.omega_l)?;
        d.set_item("gyro_bias", o.gyro_bias)?;
        d.set_item("offset", o.offset)?;
        d.set_item("var_theta_l", o.var_theta_l)?;
        d.set_item("var_omega_l", o.var_omega_l)?;
        d.set_item("var_offset", o.var_offset)?;
        d.set_item("skipped", o.skipped.to_vec())?;
        Ok(d)
    }
}

/// The whole compensator for one scheme, configured from a testbed.
#[pyclass(module = "hafc._hafc")]
struct Compensator {
    inner: CoreCompensator<f64>,
    state: CompensatorState<f64>,
}

#[pymethods]
impl Compensator {
    #[new]
    #[pyo3(signature = (testbed, scheme="Hybrid"))]
    fn new(testbed: &Testbed, scheme: &str) -> PyResult<Self> {
        let inner = testbed
            .inner
            .compensator(scheme_of(scheme)?)
            .map_err(sim_err)?
            .try_build()
            .map_err(core_err)?;
        Ok(Compensator {
            state: inner.state(),
            inner,
        })
    }
    /// One sample; returns a dict of every term.
    #[pyo3(signature = (theta_m, reference, *, omega_m=None, load_acceleration=None, theta_l_hat=None, load_velocity_ahead=None))]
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
            ("p", o.p),
            ("e", o.e),
            ("e_dot", o.e_dot),
            ("omega_m", o.omega_m),
        ] {
            d.set_item(k, v)?;
        }
        d.set_item("k_hat", (o.k_hat[0], o.k_hat[1], o.k_hat[2]))?;
        d.set_item("z_hat", (o.z_hat[0], o.z_hat[1], o.z_hat[2]))?;
        let m = o.motor_reference;
        d.set_item("th_md", (m.theta, m.velocity, m.acceleration))?;
        d.set_item("mode", mode_name(o.mode))?;
        d.set_item("saturated", o.flags.saturated)?;
        d.set_item("rejected", o.flags.rejected)?;
        Ok(d)
    }
    /// Ends an execution: `(Theta_m, mode_before, mode_after)`.
    fn end_execution(&mut self) -> (f64, &'static str, &'static str) {
        let t = self.inner.end_execution(&mut self.state);
        (t.theta, mode_name(t.from), mode_name(t.to))
    }
}

/// The testbed's two-mass plant with its seeded sensors.
#[pyclass(module = "hafc._hafc")]
struct Plant {
    params: PlantParams,
    state: PlantState,
    sensors: SensorModel,
    pair: hafc_core::estimator::AccelerometerPair<f64>,
    dt: f64,
    integration: hafc_sim::plant::Integration,
    u_applied: f64,
}

#[pymethods]
impl Plant {
    #[new]
    #[pyo3(signature = (testbed, seed=1))]
    fn new(testbed: &Testbed, seed: u64) -> PyResult<Self> {
        let tb = &testbed.inner;
        Ok(Plant {
            params: tb.plant(),
            state: PlantState::default(),
            sensors: SensorModel::new(tb, seed),
            pair: hafc_core::estimator::AccelerometerPair::try_new(tb.sensors.accel_radius)
                .map_err(core_err)?,
            dt: tb.timing.dt,
            integration: tb.timing.integration(),
            u_applied: 0.0,
        })
    }
    /// Reads the sensors at the current state: a dict with the encoders,
    /// the gyro, and the accelerometer pair decoded (`angular_acceleration`,
    /// `gravity_angle`).
    fn read<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let f = self.params.forces(&self.state, self.u_applied);
        let r = self.sensors.read(&self.state, &f);
        let m = self.pair.decode(r.accel_plus, r.accel_minus);
        let d = PyDict::new(py);
        d.set_item("encoder_m", r.theta_m)?;
        d.set_item("encoder_l", r.theta_l)?;
        d.set_item("gyro", r.gyro)?;
        d.set_item("angular_acceleration", m.angular_acceleration)?;
        d.set_item("gravity_angle", m.gravity_angle)?;
        Ok(d)
    }
    /// Advances one control period with torque `u` held.
    fn advance(&mut self, u: f64) {
        self.u_applied = u;
        self.params
            .advance(&mut self.state, u, self.dt, self.integration);
    }
    /// The true state: `(theta_m, omega_m, theta_l, omega_l)`.
    #[getter]
    fn state(&self) -> (f64, f64, f64, f64) {
        let s = &self.state;
        (s.theta_m, s.omega_m, s.theta_l, s.omega_l)
    }
}

/// `sweep_plan`'s result: spec TOML, keys, plants, tasks.
type SweepPlan<'py> = (String, Vec<String>, Bound<'py, PyAny>, Vec<(usize, u64)>);

/// Expands a sweep spec (a dict in the TOML form of `hafc_sim::sweep`):
/// `(spec, keys, plants, tasks)`, with `spec` the self-contained TOML every
/// task runs from, `plants` a float64 array (one row per plant, one column
/// per key) and `tasks` the `(plant, seed)` pairs. Every plant's testbed is
/// validated here, before anything runs.
#[pyfunction]
fn sweep_plan<'py>(py: Python<'py>, spec: &Bound<'py, PyAny>) -> PyResult<SweepPlan<'py>> {
    let v = to_json(py, spec)?;
    let t = toml::Value::try_from(v).map_err(|e| PyTypeError::new_err(e.to_string()))?;
    let spec = SweepSpec::from_toml_value(t, std::path::Path::new(".")).map_err(sim_err)?;
    spec.validate_plants().map_err(sim_err)?;
    let plants = spec.plants();
    let k = spec.vary.len();
    let flat: Vec<f64> = plants.iter().flatten().copied().collect();
    let arr = PyArray1::from_vec(py, flat).reshape([plants.len(), k])?;
    Ok((spec.to_toml(), spec.keys(), arr.into_any(), spec.tasks()))
}

/// Runs one task of a sweep (`spec` from `sweep_plan`): one row per scheme,
/// as a dict of lists (the columns of `hafc.sweep`'s result). A plant that
/// cannot run is recorded in the `error` column with NaN metrics. Releases
/// the GIL while it runs.
#[pyfunction]
fn sweep_task<'py>(
    py: Python<'py>,
    spec: &str,
    plant: usize,
    seed: u64,
) -> PyResult<Bound<'py, PyDict>> {
    let spec = SweepSpec::from_toml(spec, std::path::Path::new(".")).map_err(sim_err)?;
    let rows: Vec<Row> = py
        .detach(|| spec.run_task_recorded(plant, seed))
        .map_err(sim_err)?;
    let d = PyDict::new(py);
    let col = |f: &dyn Fn(&Row) -> f64| -> Vec<f64> { rows.iter().map(f).collect() };
    d.set_item("plant", rows.iter().map(|r| r.plant).collect::<Vec<_>>())?;
    for (i, key) in spec.keys().iter().enumerate() {
        d.set_item(key, col(&|r| r.values[i]))?;
    }
    d.set_item(
        "scheme",
        rows.iter().map(|r| r.scheme.clone()).collect::<Vec<_>>(),
    )?;
    d.set_item("seed", rows.iter().map(|r| r.seed).collect::<Vec<_>>())?;
    for (i, n) in NORMS.iter().enumerate() {
        d.set_item(*n, col(&|r| r.norms[i]))?;
    }
    for (i, n) in NORMS.iter().enumerate() {
        d.set_item(
            format!("{n}_improvement_percent"),
            col(&|r| r.improvement[i]),
        )?;
    }
    // the supervisor summary and the safety counts, in sweep.csv's order
    let int = |f: fn(&Row) -> i64| rows.iter().map(f).collect::<Vec<_>>();
    d.set_item("q1_executions", int(|r| i64::from(r.q1_executions)))?;
    d.set_item("first_q1", int(|r| r.first_q1))?;
    d.set_item("transitions", int(|r| i64::from(r.transitions)))?;
    let states: Vec<&str> = rows.iter().map(|r| r.final_state.as_str()).collect();
    d.set_item("final_state", states)?;
    d.set_item("rejected", int(|r| r.rejected as i64))?;
    d.set_item("saturated", int(|r| r.saturated as i64))?;
    d.set_item("non_finite_torque", int(|r| r.non_finite_torque as i64))?;
    d.set_item(
        "torque_limit_violations",
        int(|r| r.torque_limit_violations as i64),
    )?;
    d.set_item(
        "error",
        rows.iter().map(|r| r.error.clone()).collect::<Vec<_>>(),
    )?;
    Ok(d)
}

/// The compiled module.
#[pymodule]
fn _hafc(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("HafcError", m.py().get_type::<HafcError>())?;
    m.add_class::<Testbed>()?;
    m.add_class::<FrictionModel>()?;
    m.add_class::<AdaptiveObserver>()?;
    m.add_class::<Controller>()?;
    m.add_class::<ReferenceGenerator>()?;
    m.add_class::<Supervisor>()?;
    m.add_class::<Trajectory>()?;
    m.add_class::<LoadEstimator>()?;
    m.add_class::<Compensator>()?;
    m.add_class::<Plant>()?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(reproduce, m)?)?;
    m.add_function(wrap_pyfunction!(identify_static_map, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_plan, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_task, m)?)?;
    Ok(())
}
