//! `identify_static_map` and `points_from_log`: the static friction map (31)
//! fitted to measured constant-speed points, and those points found in a
//! recorded time series.

use crate::convert::real_vector;
use crate::errors::sim_err;
use crate::testbed::json;
use hafc_sim::runs::identify::log::{points_from_arrays, LogSpec};
use hafc_sim::runs::identify::Side;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Fits the static friction map (31) to measured `(velocity, torque)`
/// points (any 1-D array-likes of real numbers, rad/s and N m) within the
/// physical region (`Fc >= 0`, `Fs >= Fc`, `vs > 0`, `sigma2 >= 0`): a dict
/// with `fc, fs, vs, sigma2`, the `model` reported (`"stribeck"` or
/// `"coulomb_viscous"`, with its `reason`), `std_err` and `correlation`
/// (`None` where not determined), `rms`, `r2`, `points`, `active_bounds`,
/// `speed_range`, `aicc`, `stage` and `outliers`. With `asymmetric`, a dict
/// of `positive` and `negative` fits, `None` for a direction that could not
/// be fitted, whose reason is in `errors`. With `load` (the magnitude of
/// the load torque each point's joint transmitted, on the torque's side:
/// `|tau_l| / N` for motor-side points), the load dependence (31a) as well:
/// the dict's `load` gives `mu`, its `std_err`, `correlation`, `fitted`,
/// `reason` (why it was not kept), `levels` and `range`. The direction
/// offset `b` of (31b) is tried on every symmetric fit (`offset`: `b`,
/// `std_err`, `fitted`, `reason` where it was not kept). With `gravity`,
/// the pair `(sin, cos)` of the points' joint-angle regressors
/// (`points_from_log`'s `gravity_sin` and `gravity_cos`), a gravity torque
/// `G_s sin + G_c cos` is fitted with the friction (`gravity`: `g`,
/// `std_err`, `amplitude`, `angle_down`, `span`). With `asymmetric`, also
/// `directions_as_offset`: the directions as one symmetric map with an
/// offset where only their levels differ (else `{"error": reason}`). Data
/// that cannot identify the model, or a map that explains nothing, raise
/// `HafcError` naming what is missing or what the data look like.
#[pyfunction]
#[pyo3(signature = (velocity, torque, asymmetric=false, *, load=None, gravity=None))]
pub(crate) fn identify_static_map<'py>(
    py: Python<'py>,
    velocity: &Bound<'py, PyAny>,
    torque: &Bound<'py, PyAny>,
    asymmetric: bool,
    load: Option<&Bound<'py, PyAny>>,
    gravity: Option<(Bound<'py, PyAny>, Bound<'py, PyAny>)>,
) -> PyResult<Bound<'py, PyAny>> {
    let v = real_vector(py, "velocity", velocity)?;
    let u = real_vector(py, "torque", torque)?;
    let (v, u) = (v.as_slice(), u.as_slice());
    if let Some((sn, cs)) = gravity {
        if asymmetric {
            return Err(crate::errors::HafcError::new_err(
                "gravity: the gravity torque is fitted on both directions together (not with asymmetric)",
            ));
        }
        let (sn, cs) = (
            real_vector(py, "gravity[0]", &sn)?,
            real_vector(py, "gravity[1]", &cs)?,
        );
        if sn.len() != cs.len() {
            return Err(crate::errors::HafcError::new_err(
                "gravity: sin and cos of different lengths",
            ));
        }
        let g: Vec<[f64; 2]> = sn.iter().zip(cs.iter()).map(|(a, b)| [*a, *b]).collect();
        let w = load.map(|l| real_vector(py, "load", l)).transpose()?;
        let f = hafc_sim::runs::identify::fit_points(
            v,
            u,
            w.as_deref(),
            hafc_sim::runs::identify::Gravity::Fit(&g),
            true,
        )
        .map_err(sim_err)?;
        return json(py, &serde_json::to_value(f).expect("serialisable"));
    }
    if let Some(load) = load {
        if asymmetric {
            return Err(crate::errors::HafcError::new_err(
                "load: the load dependence is fitted on both directions together (not with asymmetric)",
            ));
        }
        let w = real_vector(py, "load", load)?;
        let f =
            hafc_sim::runs::identify::fit_load_dependent(v, u, w.as_slice()).map_err(sim_err)?;
        return json(py, &serde_json::to_value(f).expect("serialisable"));
    }
    let value = if asymmetric {
        let a = hafc_sim::runs::identify::fit_asymmetric(v, u).map_err(sim_err)?;
        if let (Err(p), Err(n)) = (&a.positive, &a.negative) {
            return Err(crate::errors::HafcError::new_err(format!(
                "identification data: {p}; {n}"
            )));
        }
        let mut errors = serde_json::Map::new();
        let mut side = |name: &str, r: &Result<_, String>| match r {
            Ok(f) => serde_json::to_value(f).expect("serialisable"),
            Err(e) => {
                errors.insert(name.into(), e.clone().into());
                serde_json::Value::Null
            }
        };
        let (p, n) = (side("positive", &a.positive), side("negative", &a.negative));
        let joined = match hafc_sim::runs::identify::as_offset(&a) {
            Ok(f) => serde_json::to_value(f).expect("serialisable"),
            Err(e) => serde_json::json!({ "error": e }),
        };
        serde_json::json!({"positive": p, "negative": n, "errors": errors, "directions_as_offset": joined})
    } else {
        serde_json::to_value(hafc_sim::runs::identify::fit_static_map(v, u).map_err(sim_err)?)
            .expect("serialisable")
    };
    json(py, &value)
}

/// The constant-speed points of a recorded time series (`hafc identify
/// --log`, from arrays: a Parquet or Arrow log read with pandas or pyarrow
/// passes its columns here). `time` s, `position` rad, `torque` N m (a
/// current times its torque constant); gravity `m g l` (N m, at the joint)
/// with `angle_down`, `inertia` on the log's side, `side` and `ratio` as
/// for the command line. Returns a dict of arrays: the windows' `velocity`,
/// `torque`, `torque_std`, `t_start`, `t_end`, `samples`, `load` (the mean
/// magnitude of the gravity and inertia torque removed, the `load` of
/// `identify_static_map`), `gravity_sin` and `gravity_cos` (the means of
/// `sin` and `cos` of the joint angle, referred to the log's side: the
/// gravity regressors of `identify_static_map`; NaN where the joint angle
/// is not known), and per sample the smoothed `sample_velocity`,
/// `sample_acceleration` and `sample_friction`, and the counts `restarts`,
/// `gaps` and `duplicates` (a time that starts again or jumps begins a
/// segment; a repeated time stamp is dropped). `torque_sign = -1` takes the
/// torque with the other sign; `max_angle` (rad) is the longest span of the
/// joint angle one window covers. `fit`: `"windows"` (the constant-speed
/// windows), `"samples"` (the moving samples binned by speed, as `hafc
/// identify --fit samples`: the points then are the bins, and `selection`
/// counts the samples used and left out) or `"auto"` (the samples where the
/// windows are fewer than 8 or in one direction).
#[pyfunction]
#[pyo3(signature = (time, position, torque, *, gravity=0.0, angle_down=0.0, inertia=0.0,
    side=None, ratio=None, window=0.05, min_duration=0.3, tolerance=0.05, torque_sign=1.0,
    max_angle=0.2, fit="windows"))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn points_from_log<'py>(
    py: Python<'py>,
    time: &Bound<'py, PyAny>,
    position: &Bound<'py, PyAny>,
    torque: &Bound<'py, PyAny>,
    gravity: f64,
    angle_down: f64,
    inertia: f64,
    side: Option<&str>,
    ratio: Option<f64>,
    window: f64,
    min_duration: f64,
    tolerance: f64,
    torque_sign: f64,
    max_angle: f64,
    fit: &str,
) -> PyResult<Bound<'py, PyDict>> {
    if !matches!(fit, "windows" | "samples" | "auto") {
        return Err(crate::errors::HafcError::new_err(format!(
            "fit: {fit:?}: one of \"windows\", \"samples\", \"auto\""
        )));
    }
    let t = real_vector(py, "time", time)?;
    let x = real_vector(py, "position", position)?;
    let u = real_vector(py, "torque", torque)?;
    let side = side
        .map(|s| s.parse::<Side>())
        .transpose()
        .map_err(|e| crate::errors::HafcError::new_err(format!("side: {e}")))?;
    let spec = LogSpec {
        gravity,
        angle_down,
        inertia,
        side,
        ratio,
        window,
        min_duration,
        tolerance,
        torque_sign,
        max_angle,
        ..LogSpec::default()
    };
    let (w, m) = py
        .detach(|| points_from_arrays(t.as_slice(), x.as_slice(), u.as_slice(), &spec))
        .map_err(sim_err)?;
    let samples = fit == "samples"
        || (fit == "auto" && !hafc_sim::runs::identify::log::windows_suffice(&w, &m));
    let d = PyDict::new(py);
    let w = if samples {
        let (bins, sel) = hafc_sim::runs::identify::log::sample_points(&m, &spec);
        d.set_item(
            "selection",
            json(py, &serde_json::to_value(sel).expect("serialisable"))?,
        )?;
        bins
    } else {
        w
    };
    let col = |f: fn(&hafc_sim::runs::identify::log::Window) -> f64| {
        w.iter().map(f).collect::<Vec<f64>>()
    };
    d.set_item("velocity", PyArray1::from_vec(py, col(|x| x.velocity)))?;
    d.set_item("torque", PyArray1::from_vec(py, col(|x| x.torque)))?;
    d.set_item("torque_std", PyArray1::from_vec(py, col(|x| x.torque_std)))?;
    d.set_item("load", PyArray1::from_vec(py, col(|x| x.load)))?;
    let g = |k: usize| {
        w.iter()
            .map(|x| x.gravity.map_or(f64::NAN, |g| g[k]))
            .collect::<Vec<f64>>()
    };
    d.set_item("gravity_sin", PyArray1::from_vec(py, g(0)))?;
    d.set_item("gravity_cos", PyArray1::from_vec(py, g(1)))?;
    d.set_item("restarts", m.restarts)?;
    d.set_item("gaps", m.gaps)?;
    d.set_item("duplicates", m.duplicates)?;
    d.set_item("t_start", PyArray1::from_vec(py, col(|x| x.t[0])))?;
    d.set_item("t_end", PyArray1::from_vec(py, col(|x| x.t[1])))?;
    d.set_item(
        "samples",
        PyArray1::from_vec(py, w.iter().map(|x| x.samples as u64).collect()),
    )?;
    d.set_item("sample_velocity", PyArray1::from_vec(py, m.velocity))?;
    d.set_item(
        "sample_acceleration",
        PyArray1::from_vec(py, m.acceleration),
    )?;
    d.set_item("sample_friction", PyArray1::from_vec(py, m.friction))?;
    Ok(d)
}

/// The observers FF-A, FB-A and FF-S replayed offline on a recorded log
/// (`hafc replay`, from arrays): `time` s, `position` rad, `torque` N m,
/// on the `side` given (`"motor"` or `"joint"`, required); the joint's gains
/// and gear ratio from `testbed`; the map they start from, `friction_map`, as
/// a dict of `fc, fs, vs, sigma2` (motor side), or `None` to fit the log's own
/// constant-speed windows; `inertia` on the log's side (default: the
/// testbed's rigid-body inertia). `compare`: a dict of other models'
/// friction predictions at the same samples (arrays, N m on the log's side),
/// scored beside the observers (`summary["compared"]`). `dynamic`: fit the
/// LuGre model by output error along the log as well (`hafc replay
/// --dynamic`: `summary["dynamic"]`, and the fitted model scored as
/// `LuGre`). Returns a dict: `summary` (what `replay.json` holds: RMS
/// errors, per speed band, `Khat`; motor side, `to_log_side` the factor to
/// the log's), and arrays `time`, `friction` (the log's friction torque,
/// motor side), `f_hat` and `k_hat` (dicts by observer).
#[pyfunction]
#[pyo3(signature = (time, position, torque, *, side, testbed=None, friction_map=None, inertia=None,
    gravity=0.0, angle_down=0.0, ratio=None, window=0.05, min_duration=0.3, tolerance=0.05,
    compare=None, dynamic=false))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn replay_log<'py>(
    py: Python<'py>,
    time: &Bound<'py, PyAny>,
    position: &Bound<'py, PyAny>,
    torque: &Bound<'py, PyAny>,
    side: &str,
    testbed: Option<&crate::testbed::Testbed>,
    friction_map: Option<&Bound<'py, PyAny>>,
    inertia: Option<f64>,
    gravity: f64,
    angle_down: f64,
    ratio: Option<f64>,
    window: f64,
    min_duration: f64,
    tolerance: f64,
    compare: Option<&Bound<'py, PyDict>>,
    dynamic: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let mut columns = Vec::new();
    if let Some(c) = compare {
        for (k, v) in c.iter() {
            let name: String = k.extract().map_err(|_| {
                crate::errors::HafcError::new_err("compare: the keys must be column names (str)")
            })?;
            let x = real_vector(py, &format!("compare[{name:?}]"), &v)?;
            columns.push((name, x));
        }
    }
    let log = hafc_sim::runs::identify::log::Log {
        time: real_vector(py, "time", time)?,
        position: real_vector(py, "position", position)?,
        torque: real_vector(py, "torque", torque)?,
        side: None,
        compare: columns,
    };
    let side = side
        .parse::<Side>()
        .map_err(|e| crate::errors::HafcError::new_err(format!("side: {e}")))?;
    let map = match friction_map {
        None => None,
        Some(m) => Some(
            serde_json::from_value::<hafc_sim::control::map::FrictionMap>(crate::convert::json_of(
                m,
                "friction_map",
            )?)
            .map_err(|e| crate::errors::HafcError::new_err(format!("friction_map: {e}")))?,
        ),
    };
    let tb = crate::testbed::testbed_or_default(testbed).inner;
    let spec = LogSpec {
        gravity,
        angle_down,
        side: Some(side),
        ratio,
        window,
        min_duration,
        tolerance,
        ..LogSpec::default()
    };
    let r = py
        .detach(|| hafc_sim::runs::replay::replay_log(&tb, log, spec, inertia, map, dynamic))
        .map_err(sim_err)?;
    let d = PyDict::new(py);
    d.set_item(
        "summary",
        json(py, &serde_json::to_value(&r.replay).expect("serialisable"))?,
    )?;
    d.set_item("time", PyArray1::from_vec(py, r.motion.time.clone()))?;
    d.set_item(
        "friction",
        PyArray1::from_vec(py, r.motion.friction.clone()),
    )?;
    let (f_hat, k_hat) = (PyDict::new(py), PyDict::new(py));
    for o in &r.replay.observers {
        f_hat.set_item(&o.scheme, PyArray1::from_vec(py, o.f_hat.clone()))?;
        if !o.k_hat.is_empty() {
            let flat: Vec<f64> = o.k_hat.iter().flatten().copied().collect();
            k_hat.set_item(
                &o.scheme,
                PyArray1::from_vec(py, flat).reshape([o.k_hat.len(), 3])?,
            )?;
        }
    }
    d.set_item("f_hat", f_hat)?;
    d.set_item("k_hat", k_hat)?;
    Ok(d)
}
