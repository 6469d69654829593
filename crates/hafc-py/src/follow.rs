//! `hafc.follow`: any motion generator's setpoints (ruckig's, a CAM
//! profile's, a recorded motion's) through the drive's look-ahead buffer
//! and the closed loop on the testbed's plant, one setpoint per sample.

use crate::convert::real_vector;
use crate::errors::{core_err, scheme_of, sim_err, HafcError};
use crate::testbed::{testbed_or_default, Testbed};
use hafc_core::{AnyScheme, Setpoint};
use hafc_sim::world::program::CAPACITY;
use hafc_sim::world::rig::Rig;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Runs the testbed's drive along streamed setpoints.
///
/// Each setpoint enters the drive's look-ahead buffer (``hafc_core::stream``)
/// ``depth`` samples before it is executed, as a motion controller streams
/// them; what a setpoint does not give (velocity, acceleration, jerk, snap)
/// the stream derives. The axis (estimator, compensator) steps the testbed's
/// plant with its sensors each sample.
///
/// Parameters
/// ----------
/// positions : array_like
///     Load-side positions, rad, one per sample (the testbed's ``timing.dt``).
/// testbed : Testbed, optional
///     The joint (default: the default testbed).
/// scheme : {"No-Comp", "FF-C", "FF-S", "DOB", "FB-A", "FF-A", "Hybrid"}
///     The compensation scheme.
/// velocities : array_like, optional
///     Load-side velocities, rad/s, if the generator gives them.
/// torques : array_like, optional
///     Torque feed-forward per sample, N m, motor side (a motion
///     controller's rigid-body torques).
/// tasks : array_like of int, optional
///     The task each setpoint belongs to (0 to 65535; negative: a motion
///     that never repeats). A repeated task is what Hybrid learns.
/// starts : array_like of bool, optional
///     The setpoints that begin an execution (of their task).
/// seed : int
///     The sensor noise's seed.
///
/// Returns
/// -------
/// Result
///     numpy arrays, one value per sample: ``time``, ``reference`` (the
///     executed load reference), ``theta_l`` (the true load angle),
///     ``theta_l_hat``, ``theta_m``, ``u``, ``f_hat`` and ``mode`` (the
///     supervisor's, 0 for q0 and 1 for q1); ``error_rms`` and
///     ``error_max`` (rad) of ``theta_l - reference``; and ``executions``,
///     one value per execution (from each start; the whole motion without
///     ``starts``): ``start`` (its first sample), ``load_2norm``
///     (``sqrt(sum (theta_l - reference)^2)``), ``load_infnorm`` and
///     ``mode`` (the supervisor's at its last sample).
///
/// Raises
/// ------
/// HafcError
///     Arrays of different lengths, a non-finite value, a task out of range,
///     or a configuration the core refuses.
#[pyfunction]
#[pyo3(signature = (positions, *, testbed=None, scheme="Hybrid", velocities=None, torques=None, tasks=None, starts=None, seed=1))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn follow<'py>(
    py: Python<'py>,
    positions: &Bound<'py, PyAny>,
    testbed: Option<&Testbed>,
    scheme: &str,
    velocities: Option<&Bound<'py, PyAny>>,
    torques: Option<&Bound<'py, PyAny>>,
    tasks: Option<&Bound<'py, PyAny>>,
    starts: Option<&Bound<'py, PyAny>>,
    seed: u64,
) -> PyResult<Bound<'py, PyDict>> {
    let sp = Setpoints::read(py, positions, velocities, torques, tasks, starts)?;
    let tbo = testbed_or_default(testbed);
    let tb = tbo.inner.clone();
    let map = crate::testbed::identified(py, &tbo)?;
    let cfg = hafc_sim::control::setup::axis(&tb, scheme_of(scheme)?, &map).map_err(sim_err)?;
    let (axis, stream) = cfg
        .try_build_recommended_stream::<AnyScheme, CAPACITY>()
        .map_err(core_err)?;
    let cols = py
        .detach(|| run(&tb, &axis, &stream, &sp, seed))
        .map_err(core_err)?;
    let e: Vec<f64> = cols[2].iter().zip(&cols[1]).map(|(a, b)| a - b).collect();
    let rms = (e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64).sqrt();
    let max = e.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    let executions = executions(py, &e, &sp.begins, &cols[7])?;
    let d = PyDict::new(py);
    for (name, c) in COLUMNS.into_iter().zip(cols) {
        d.set_item(name, PyArray1::from_vec(py, c))?;
    }
    d.set_item("error_rms", rms)?;
    d.set_item("error_max", max)?;
    d.set_item("executions", executions)?;
    Ok(d)
}

/// What `follow` returns per sample, in the order [`run`] records it.
const COLUMNS: [&str; 8] = [
    "time",
    "reference",
    "theta_l",
    "theta_l_hat",
    "theta_m",
    "u",
    "f_hat",
    "mode",
];

/// The setpoints a motion generator gave, checked.
struct Setpoints {
    x: Vec<f64>,
    v: Option<Vec<f64>>,
    torque: Option<Vec<f64>>,
    tasks: Option<Vec<Option<hafc_core::supervisor::TaskId>>>,
    begins: Vec<bool>,
}

impl Setpoints {
    /// The arrays as `follow` takes them: one value per position each, the
    /// tasks whole numbers up to 65535 (negative: none), the starts
    /// booleans (or 0 and 1).
    fn read<'py>(
        py: Python<'py>,
        positions: &Bound<'py, PyAny>,
        velocities: Option<&Bound<'py, PyAny>>,
        torques: Option<&Bound<'py, PyAny>>,
        tasks: Option<&Bound<'py, PyAny>>,
        starts: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Setpoints> {
        let x = real_vector(py, "positions", positions)?;
        let same = |name: &str, v: Option<&Bound<'py, PyAny>>| -> PyResult<Option<Vec<f64>>> {
            let Some(v) = v else { return Ok(None) };
            let v = real_vector(py, name, v)?;
            if v.len() != x.len() {
                return Err(HafcError::new_err(format!(
                    "{name}: {} values for {} positions",
                    v.len(),
                    x.len()
                )));
            }
            Ok(Some(v))
        };
        let (v, torque) = (same("velocities", velocities)?, same("torques", torques)?);
        let tasks = same("tasks", tasks)?
            .map(|t| {
                t.iter()
                    .enumerate()
                    .map(|(i, &k)| match k {
                        k if k < 0.0 => Ok(None),
                        k if k.fract() == 0.0 && k <= 65535.0 => Ok(Some(k as u16)),
                        k => Err(HafcError::new_err(format!(
                            "tasks: sample {i} is {k}, not a task number (0 to 65535, negative for none)"
                        ))),
                    })
                    .collect::<PyResult<_>>()
            })
            .transpose()?;
        let starts = match starts {
            Some(s) => Some(
                py.import("numpy")?
                    .call_method1("asarray", (s,))?
                    .call_method1("astype", ("float64",))
                    .map_err(|e| HafcError::new_err(format!("starts: expected booleans ({e})")))?,
            ),
            None => None,
        };
        let begins: Vec<bool> = same("starts", starts.as_ref())?
            .map(|s| s.iter().map(|&b| b != 0.0).collect())
            .unwrap_or_default();
        if x.is_empty() {
            return Err(HafcError::new_err("positions: no setpoint"));
        }
        Ok(Setpoints {
            x,
            v,
            torque,
            tasks,
            begins,
        })
    }

    /// Setpoint `i`.
    fn at(&self, i: usize) -> Setpoint<f64> {
        Setpoint {
            velocity: self.v.as_ref().map(|v| v[i]),
            torque: self.torque.as_ref().map_or(0.0, |t| t[i]),
            ..Setpoint::position(self.x[i])
        }
        .of_task(
            self.tasks.as_ref().and_then(|t| t[i]),
            self.begins.get(i).copied().unwrap_or(false),
        )
    }
}

/// The closed loop along the setpoints `sp`, each pushed `depth` samples
/// before it runs: the [`COLUMNS`] per sample.
fn run(
    tb: &hafc_sim::Testbed,
    axis: &hafc_core::Axis<f64, AnyScheme>,
    stream: &hafc_core::Stream<f64, CAPACITY>,
    sp: &Setpoints,
    seed: u64,
) -> Result<[Vec<f64>; 8], hafc_core::Error> {
    let n = sp.x.len();
    let mut rig = Rig::new(tb, seed);
    let mut st = axis.state(rig.state().theta_m);
    let mut sst = Box::new(stream.state(sp.x[0]));
    let depth = stream.depth() as usize;
    for i in 0..depth.min(n) {
        stream.push(&mut sst, &sp.at(i))?;
    }
    let mut cols: [Vec<f64>; 8] = Default::default();
    for i in 0..n {
        // at the motion's end the stream holds its last setpoint
        stream.push(&mut sst, &sp.at((i + depth).min(n - 1)))?;
        let (motion, _) = stream.next(&mut sst);
        let sensors = rig
            .read()
            .sensors(tb.estimator.oracle.then_some(rig.state().theta_l));
        let out = axis.step_motion(&mut st, &sensors, &motion);
        // the joint as it stood when the sample was read (as the
        // experiment's norms take it)
        let s = *rig.state();
        let u = rig.actuate(out.compensator.u);
        rig.advance();
        for (c, y) in cols.iter_mut().zip([
            i as f64 * tb.timing.dt,
            motion.reference.theta,
            s.theta_l,
            out.theta_l_hat,
            s.theta_m,
            u,
            out.compensator.f_hat,
            f64::from(st.compensator.supervisor.mode as u8),
        ]) {
            c.push(y);
        }
    }
    Ok(cols)
}

/// Per execution (from each start; the whole motion without starts) of
/// the load error `e`: its first sample, 2-norm, inf-norm and the
/// supervisor's mode at its last sample (`mode` per sample).
fn executions<'py>(
    py: Python<'py>,
    e: &[f64],
    begins: &[bool],
    mode: &[f64],
) -> PyResult<Bound<'py, PyDict>> {
    let mut first: Vec<usize> = (0..e.len())
        .filter(|&i| begins.get(i) == Some(&true))
        .collect();
    if first.first() != Some(&0) {
        first.insert(0, 0);
    }
    let ends: Vec<usize> = first.iter().skip(1).copied().chain([e.len()]).collect();
    let seg = |f: &dyn Fn(&[f64]) -> f64| -> Vec<f64> {
        first
            .iter()
            .zip(&ends)
            .map(|(&a, &b)| f(&e[a..b]))
            .collect()
    };
    let d = PyDict::new(py);
    d.set_item(
        "start",
        PyArray1::from_vec(py, first.iter().map(|&a| a as i64).collect()),
    )?;
    d.set_item(
        "load_2norm",
        PyArray1::from_vec(py, seg(&|s| s.iter().map(|x| x * x).sum::<f64>().sqrt())),
    )?;
    d.set_item(
        "load_infnorm",
        PyArray1::from_vec(py, seg(&|s| s.iter().fold(0.0_f64, |m, x| m.max(x.abs())))),
    )?;
    d.set_item(
        "mode",
        PyArray1::from_vec(py, ends.iter().map(|&b| mode[b - 1] as i64).collect()),
    )?;
    Ok(d)
}
