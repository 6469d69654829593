//! Whole runs: `simulate`, `reproduce`, and the two halves of `hafc.sweep`
//! (`sweep_plan`, `sweep_task`). Each releases the GIL while it runs.

use crate::convert::{json_of, real_vector};
use crate::errors::{scheme_of, sim_err, HafcError};
use crate::testbed::{json, testbed_or_default, Testbed};
use hafc_core::Scheme;
use hafc_sim::record::signals::Signals;
use hafc_sim::runs::experiment::{run_scheme, RunOptions, Sample};
use hafc_sim::runs::reproduce::{reproduce as sim_reproduce, Options};
use hafc_sim::runs::sweep::{Row, SweepSpec, NORMS};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::path::PathBuf;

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
pub(crate) enum SignalsArg {
    Word(String),
    Paths(Vec<String>),
}

/// `tb` with the motion `sp` (a mapping of columns) as its program's one
/// recorded task.
fn with_setpoints(py: Python<'_>, tb: &Testbed, sp: &Bound<'_, PyAny>) -> PyResult<Testbed> {
    use hafc_sim::world::program::{Program, ProgramTask, Recording, Sends, TaskKind};
    let column = |name: &str| -> PyResult<Option<Vec<f64>>> {
        let has: bool = sp
            .call_method1("__contains__", (name,))
            .and_then(|b| b.extract())
            .map_err(|_| {
                HafcError::new_err(
                    "setpoints: expected a dict or a DataFrame of columns (position, velocity, acceleration, torque)",
                )
            })?;
        if !has {
            return Ok(None);
        }
        real_vector(py, &format!("setpoints[{name:?}]"), &sp.get_item(name)?).map(Some)
    };
    let Some(position) = column("position")? else {
        return Err(HafcError::new_err("setpoints: no \"position\" column"));
    };
    let recording = Recording {
        position,
        velocity: column("velocity")?,
        acceleration: column("acceleration")?,
        torque: column("torque")?,
        step: None,
    };
    let task = ProgramTask {
        kind: TaskKind::Recorded,
        recording: Some(recording),
        ..ProgramTask::named("setpoints")
    };
    let mut inner = tb.inner.clone();
    inner.program = Some(Program {
        tasks: vec![task],
        sequence: vec!["setpoints".into()],
        depth: None,
        derivative_step: None,
        sends: Sends::All,
    });
    inner.validate().map_err(|e| {
        HafcError::new_err(
            e.to_string()
                .replace("program.tasks[0].recording.", "setpoints."),
        )
    })?;
    Ok(tb.derived(inner))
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

/// One scheme on a testbed, execution by execution, with its signals.
///
/// Parameters
/// ----------
/// testbed : Testbed, optional
///     The joint (the default testbed where None).
/// scheme : {"No-Comp", "FF-C", "FF-S", "DOB", "FB-A", "FF-A", "Hybrid"}
///     The compensation scheme.
/// executions : int
///     Executions of the task (at least 1).
/// seed : int
///     The sensors' noise seed.
/// events : list of dict, optional
///     Replaces the testbed's events (the TOML's ``[[events]]``).
/// signals : "all", list of str or None
///     The signals kept: every one, those named (field paths such as
///     ``"plant.theta_l"`` or ``"compensator"``), or none (metrics only).
/// every : int
///     Keep every ``every``-th sample of the signals.
/// setpoints : dict or DataFrame, optional
///     Another generator's motion as the task, streamed to the drive: columns
///     ``position`` (rad, load side, one per ``timing.dt``) and optionally
///     ``velocity`` (rad/s), ``acceleration`` (rad/s^2) and ``torque`` (N m,
///     motor side, feed-forward). Each execution plays it from where the joint
///     stands, as the testbed's ``[program]`` task of kind ``recorded`` does
///     (it replaces the testbed's program); the stream derives what it does
///     not give.
///
/// Returns
/// -------
/// dict
///     ``signals`` (numpy arrays by the MCAP log's names), ``executions``
///     (per-execution metrics as arrays: the load and motor 2- and inf-norms,
///     the transitions, the estimates), ``supervisor_states``,
///     ``non_finite_torque`` and ``torque_limit_violations``.
///
/// Raises
/// ------
/// HafcError
///     A testbed, event or signal that is refused, named by its key.
///
/// Notes
/// -----
/// Releases the GIL while it runs: independent runs go in parallel threads.
#[pyfunction]
#[pyo3(
    signature = (testbed=None, scheme="Hybrid", executions=40, seed=1, events=None, signals=Some(SignalsArg::Word("all".into())), every=1, setpoints=None),
    text_signature = "(testbed=None, scheme='Hybrid', executions=40, seed=1, events=None, signals='all', every=1, setpoints=None)"
)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn simulate<'py>(
    py: Python<'py>,
    testbed: Option<&Testbed>,
    scheme: &str,
    executions: u32,
    seed: u64,
    events: Option<&Bound<'py, PyAny>>,
    signals: Option<SignalsArg>,
    every: u32,
    setpoints: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let signals = signals_of(signals, every)?;
    let mut tb = testbed_or_default(testbed);
    if let Some(sp) = setpoints {
        tb = with_setpoints(py, &tb, sp)?;
    }
    if let Some(ev) = events {
        let d = PyDict::new(py);
        d.set_item("events", ev)?;
        tb = tb.updated(d.as_any())?;
    }
    let scheme = scheme_of(scheme)?;
    if executions == 0 {
        return Err(HafcError::new_err("executions: must be at least 1"));
    }
    let names = signals.names();
    let map = crate::testbed::identified(py, &tb)?;
    let tb = tb.inner;
    let (columns, run) = py.detach(|| {
        let mut columns: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
        let mut row = Vec::with_capacity(Sample::field_names().len());
        let mut k = 0u64;
        let run = run_scheme(
            &tb,
            &map,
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
    let col = |f: &dyn Fn(&hafc_sim::runs::experiment::Execution) -> f64| -> Vec<f64> {
        run.executions.iter().map(f).collect()
    };
    for (i, name) in NORMS.iter().enumerate() {
        ex.set_item(*name, PyArray1::from_vec(py, col(&|e| e.norms.values()[i])))?;
    }
    ex.set_item("theta_m", PyArray1::from_vec(py, col(&|e| e.theta_m)))?;
    ex.set_item("r_hat_l", PyArray1::from_vec(py, col(&|e| e.r_hat_l)))?;
    ex.set_item("mu_hat", PyArray1::from_vec(py, col(&|e| e.mu_hat)))?;
    ex.set_item("j_l_hat", PyArray1::from_vec(py, col(&|e| e.j_l_hat)))?;
    let g_hat: Vec<[f64; 2]> = run.executions.iter().map(|e| e.g_hat).collect();
    ex.set_item(
        "g_hat",
        numpy::PyArray2::from_vec2(py, &g_hat.iter().map(|g| g.to_vec()).collect::<Vec<_>>())?,
    )?;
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
    let task: Vec<i64> = run.executions.iter().map(|e| i64::from(e.task)).collect();
    ex.set_item("task", PyArray1::from_vec(py, task))?;
    let changed: Vec<bool> = run.executions.iter().map(|e| e.changed).collect();
    ex.set_item("changed", PyList::new(py, changed)?)?;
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

/// The seven-scheme comparison of the paper's Table 2 on a testbed.
///
/// Parameters
/// ----------
/// testbed : Testbed, optional
///     The joint (the default testbed where None).
/// executions : int
///     Executions of the task per scheme.
/// seed : int
///     The sensors' noise seed.
/// out : str or PathLike, optional
///     Also write the logs and figures there, atomically.
///
/// Returns
/// -------
/// tuple of (dict, str)
///     ``summary.json``'s content with ``table`` (a flat dict per scheme),
///     and the command line's table (``hafc.reproduce`` joins them into a
///     ``SchemeTable``).
///
/// Notes
/// -----
/// Releases the GIL while it runs.
#[pyfunction]
#[pyo3(signature = (testbed=None, executions=40, seed=1, out=None))]
pub(crate) fn reproduce<'py>(
    py: Python<'py>,
    testbed: Option<&Testbed>,
    executions: u32,
    seed: u64,
    out: Option<PathBuf>,
) -> PyResult<(Bound<'py, PyAny>, String)> {
    let tb = testbed_or_default(testbed);
    if executions == 0 {
        return Err(HafcError::new_err("executions: must be at least 1"));
    }
    let opts = Options {
        executions,
        seed,
        out,
        progress: false,
        signals: hafc_sim::record::signals::Signals::all(),
        map: Some(crate::testbed::identified(py, &tb)?),
    };
    let tb = tb.inner;
    let rep = py.detach(|| sim_reproduce(&tb, &opts)).map_err(sim_err)?;
    let mut summary = rep.summary();
    let mut table = serde_json::Map::new();
    for r in &rep.runs {
        let n = r.final_norms();
        let mut row = serde_json::Map::new();
        let imp = rep.improvement(r.scheme);
        for (i, (k, v)) in NORMS.iter().zip(n.values()).enumerate() {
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
    Ok((json(py, &summary)?, rep.table()))
}

/// Every scheme through the built-in plant changes and sensor faults.
///
/// Parameters
/// ----------
/// testbed : Testbed, optional
///     The joint (the default testbed where None).
/// executions : int
///     Executions per scenario.
/// seed : int
///     The sensors' noise seed.
/// out : str or PathLike, optional
///     Also write ``stress.json`` and the figures there.
///
/// Returns
/// -------
/// tuple of (dict, str)
///     ``stress.json``'s content and the command line's table.
///
/// Notes
/// -----
/// Releases the GIL while it runs.
#[pyfunction]
#[pyo3(signature = (testbed=None, executions=40, seed=1, out=None))]
pub(crate) fn stress<'py>(
    py: Python<'py>,
    testbed: Option<&Testbed>,
    executions: u32,
    seed: u64,
    out: Option<PathBuf>,
) -> PyResult<(Bound<'py, PyAny>, String)> {
    let tb = testbed_or_default(testbed).inner;
    let opts = hafc_sim::runs::stress::StressOptions {
        executions,
        seed,
        out,
        progress: false,
    };
    let rep = py
        .detach(|| hafc_sim::runs::stress::stress(&tb, &opts))
        .map_err(sim_err)?;
    Ok((json(py, &rep.json())?, rep.table()))
}

/// `sweep_plan`'s result: spec TOML, keys, plants, tasks.
type SweepPlan<'py> = (String, Vec<String>, Bound<'py, PyAny>, Vec<(usize, u64)>);

/// Expands a sweep spec into its plants and tasks.
///
/// Parameters
/// ----------
/// spec : dict
///     The sweep in the TOML form of ``hafc sweep`` (a testbed, distributions
///     or grids of keys, schemes, seeds).
///
/// Returns
/// -------
/// tuple of (str, list of str, numpy.ndarray, list of (int, int))
///     The self-contained spec TOML every task runs from, the swept keys, the
///     plants (one row per plant, one column per key) and the
///     ``(plant, seed)`` tasks.
///
/// Raises
/// ------
/// HafcError
///     A spec or a plant's testbed that is refused (every plant is validated
///     here, before anything runs).
#[pyfunction]
pub(crate) fn sweep_plan<'py>(
    py: Python<'py>,
    spec: &Bound<'py, PyAny>,
) -> PyResult<SweepPlan<'py>> {
    let v = json_of(spec, "")?;
    let t = toml::Value::try_from(v).map_err(|e| PyTypeError::new_err(e.to_string()))?;
    let spec = SweepSpec::from_toml_value(t, std::path::Path::new(".")).map_err(sim_err)?;
    spec.validate_plants().map_err(sim_err)?;
    let plants = spec.plants();
    let k = spec.vary.len();
    let flat: Vec<f64> = plants.iter().flatten().copied().collect();
    let arr = PyArray1::from_vec(py, flat).reshape([plants.len(), k])?;
    Ok((spec.to_toml(), spec.keys(), arr.into_any(), spec.tasks()))
}

/// The plants this process has run sweep tasks on, identified once each (a
/// worker of a distributed sweep runs several seeds of a plant, in the
/// plan's order): the last 64 plants.
static SWEEP_MAPS: hafc_sim::runs::identify::MapCache =
    hafc_sim::runs::identify::MapCache::bounded(64);

/// Runs one task of a sweep: every scheme on one plant and seed.
///
/// Parameters
/// ----------
/// spec : str
///     The spec TOML from ``sweep_plan``.
/// plant : int
///     The plant's row.
/// seed : int
///     The noise seed.
///
/// Returns
/// -------
/// dict of list
///     One row per scheme, the columns of ``hafc.sweep``'s result; a plant
///     that cannot run is recorded in the ``error`` column with NaN metrics.
///
/// Notes
/// -----
/// Releases the GIL while it runs; the worker identifies each plant once
/// (its last 64 plants).
#[pyfunction]
pub(crate) fn sweep_task<'py>(
    py: Python<'py>,
    spec: &str,
    plant: usize,
    seed: u64,
) -> PyResult<Bound<'py, PyDict>> {
    let spec = SweepSpec::from_toml(spec, std::path::Path::new(".")).map_err(sim_err)?;
    let rows: Vec<Row> = py
        .detach(|| spec.run_task_recorded(plant, seed, &SWEEP_MAPS))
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
