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

/// Fits the static friction map (31) to constant-speed points.
///
/// The fit stays in the physical region (``Fc >= 0``, ``Fs >= Fc``,
/// ``vs > 0``, ``sigma2 >= 0``), falls back to Coulomb + viscous where the
/// points do not determine the Stribeck drop (and says why), and tries the
/// direction offset ``b`` of (31b) on every symmetric fit.
///
/// Parameters
/// ----------
/// velocity, torque : array_like
///     The points, rad/s and N m (any 1-D array-likes of real numbers).
/// asymmetric : bool
///     Fit each direction on its own instead.
/// load : array_like, optional
///     The magnitude of the load torque each point's joint transmitted, on the
///     torque's side: the load dependence (31a) is fitted as well.
/// gravity : tuple of array_like, optional
///     The points' joint-angle regressors ``(sin, cos)`` (``points_from_log``'s
///     ``gravity_sin`` and ``gravity_cos``): a gravity torque
///     ``G_s sin + G_c cos`` is fitted with the friction.
///
/// Returns
/// -------
/// dict
///     ``fc, fs, vs, sigma2``, the ``model`` (``"stribeck"`` or
///     ``"coulomb_viscous"`` with its ``reason``), ``std_err`` and
///     ``correlation`` (None where not determined), ``rms``, ``r2``,
///     ``points``, ``active_bounds``, ``speed_range``, ``aicc``, ``stage``,
///     ``outliers``, and where fitted ``load``, ``offset`` and ``gravity``.
///     With ``asymmetric``: ``positive`` and ``negative`` fits (None where a
///     direction could not be fitted, its reason in ``errors``) and
///     ``directions_as_offset``.
///
/// Raises
/// ------
/// HafcError
///     Data that cannot identify the model, or a map that explains nothing,
///     naming what is missing or what the data look like.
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

/// The points of a recorded time series (``hafc identify --log``, from arrays).
///
/// Parameters
/// ----------
/// time, position, torque : array_like
///     s, rad and N m (a current times its torque constant); a Parquet or
///     Arrow log read with pandas or pyarrow passes its columns here.
/// gravity, angle_down : float
///     A known gravity torque ``m g l`` (N m, at the joint) and the angle at
///     which the load hangs down.
/// inertia : float
///     The inertia on the log's side, whose torque ``J a`` is removed.
/// side : {"motor", "joint"}, optional
///     The side of the reducer the log was recorded on.
/// ratio : float, optional
///     The gear ratio (needed for gravity on a motor-side log).
/// window, min_duration, tolerance : float
///     The differentiation window (s), the shortest constant-speed window (s)
///     and the largest relative speed deviation within one.
/// torque_sign : {1.0, -1.0}
///     ``-1`` takes the torque with the other sign convention.
/// max_angle : float
///     The longest span of the joint angle one window covers, rad.
/// fit : {"windows", "samples", "auto"}
///     The constant-speed windows, the moving samples binned by speed, or the
///     samples where the windows are fewer than 8, in one direction, or slower
///     than the log.
///
/// Returns
/// -------
/// dict
///     The points' ``velocity``, ``torque``, ``torque_std``, ``t_start``,
///     ``t_end``, ``samples``, ``load``, ``gravity_sin`` and ``gravity_cos``
///     (NaN where the joint angle is not known); per sample the smoothed
///     ``sample_velocity``, ``sample_acceleration`` and ``sample_friction``;
///     the counts ``restarts``, ``gaps`` and ``duplicates``; with the samples,
///     ``selection`` (the samples used and left out).
///
/// Raises
/// ------
/// HafcError
///     A log that cannot be read, named by the argument and the sample.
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

/// The observers FF-A, FB-A and FF-S replayed offline on a recorded log.
///
/// Parameters
/// ----------
/// time, position, torque : array_like
///     s, rad and N m.
/// side : {"motor", "joint"}
///     The side of the reducer the log was recorded on.
/// testbed : Testbed, optional
///     The joint: its gear ratio, inertias and the observers' gains.
/// friction_map : dict, optional
///     The map the observers start from (``fc, fs, vs, sigma2``, motor side);
///     None fits the log's own windows (or its moving samples).
/// inertia : float, optional
///     The inertia on the log's side (default: the testbed's rigid-body one).
/// gravity, angle_down, ratio, window, min_duration, tolerance
///     As for ``points_from_log``.
/// compare : dict of array_like, optional
///     Other models' friction predictions at the same samples (N m, the
///     log's side), scored beside the observers.
/// dynamic : bool
///     Fit the LuGre model by output error along the log as well; the
///     observers start from it, and it is scored as ``LuGre``.
///
/// Returns
/// -------
/// dict
///     ``summary`` (``replay.json``'s content: RMS errors over the log, its
///     second half and per speed band, ``Khat``; motor side, ``to_log_side``
///     the factor to the log's; ``compared``; ``dynamic``), and arrays
///     ``time``, ``friction`` (motor side), ``f_hat`` and ``k_hat`` (dicts
///     by observer).
///
/// Raises
/// ------
/// HafcError
///     A log, a map or a comparison column that is refused, or a dynamic fit
///     the log does not determine, with the reason.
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
