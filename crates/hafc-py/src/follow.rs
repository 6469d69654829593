//! `hafc.follow`: any motion generator's setpoints (ruckig's, a CAM
//! profile's, a recorded motion's) through the drive's look-ahead buffer
//! and the closed loop on the testbed's plant, one setpoint per sample.

use crate::convert::real_vector;
use crate::errors::{core_err, scheme_of, sim_err, HafcError};
use crate::testbed::{testbed_or_default, Testbed};
use hafc_core::{AnyScheme, Sensors, Setpoint};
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
/// seed : int
///     The sensor noise's seed.
///
/// Returns
/// -------
/// Result
///     numpy arrays, one value per sample: ``time``, ``reference`` (the
///     executed load reference), ``theta_l`` (the true load angle),
///     ``theta_l_hat``, ``theta_m``, ``u`` and ``f_hat``; and ``error_rms``
///     and ``error_max`` (rad) of ``theta_l - reference``.
///
/// Raises
/// ------
/// HafcError
///     Arrays of different lengths, a non-finite value, or a configuration
///     the core refuses.
#[pyfunction]
#[pyo3(signature = (positions, *, testbed=None, scheme="Hybrid", velocities=None, torques=None, seed=1))]
pub(crate) fn follow<'py>(
    py: Python<'py>,
    positions: &Bound<'py, PyAny>,
    testbed: Option<&Testbed>,
    scheme: &str,
    velocities: Option<&Bound<'py, PyAny>>,
    torques: Option<&Bound<'py, PyAny>>,
    seed: u64,
) -> PyResult<Bound<'py, PyDict>> {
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
    let (v, tq) = (same("velocities", velocities)?, same("torques", torques)?);
    if x.is_empty() {
        return Err(HafcError::new_err("positions: no setpoint"));
    }
    let tbo = testbed_or_default(testbed);
    let tb = tbo.inner.clone();
    let map = crate::testbed::identified(py, &tbo)?;
    let cfg = hafc_sim::control::setup::axis(&tb, scheme_of(scheme)?, &map).map_err(sim_err)?;
    let (axis, stream) = cfg
        .try_build_recommended_stream::<AnyScheme, CAPACITY>()
        .map_err(core_err)?;
    let sp = |i: usize| Setpoint {
        velocity: v.as_ref().map(|v| v[i]),
        torque: tq.as_ref().map_or(0.0, |t| t[i]),
        ..Setpoint::position(x[i])
    };
    let cols = py.detach(|| -> Result<[Vec<f64>; 7], hafc_core::Error> {
        let mut rig = Rig::new(&tb, seed);
        let mut st = axis.state(rig.state().theta_m);
        let mut sst = Box::new(stream.state(x[0]));
        let depth = stream.depth() as usize;
        for i in 0..depth.min(x.len()) {
            stream.push(&mut sst, &sp(i))?;
        }
        let mut cols: [Vec<f64>; 7] = Default::default();
        for i in 0..x.len() {
            if i + depth < x.len() {
                stream.push(&mut sst, &sp(i + depth))?;
            } else {
                // the motion's end: the stream holds its last setpoint
                stream.push(&mut sst, &sp(x.len() - 1))?;
            }
            let (motion, _) = stream.next(&mut sst);
            let r = rig.read();
            let sensors = Sensors {
                theta_m: r.encoder_m,
                gyro: r.gyro,
                accel_plus: r.accel_plus,
                accel_minus: r.accel_minus,
                theta_l: tb.estimator.oracle.then_some(rig.state().theta_l),
            };
            let out = axis.step_motion(&mut st, &sensors, &motion);
            let u = rig.actuate(out.compensator.u);
            rig.advance();
            let s = rig.state();
            for (c, y) in cols.iter_mut().zip([
                i as f64 * tb.timing.dt,
                motion.reference.theta,
                s.theta_l,
                out.theta_l_hat,
                s.theta_m,
                u,
                out.compensator.f_hat,
            ]) {
                c.push(y);
            }
        }
        Ok(cols)
    });
    let cols = cols.map_err(core_err)?;
    let e: Vec<f64> = cols[2].iter().zip(&cols[1]).map(|(a, b)| a - b).collect();
    let rms = (e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64).sqrt();
    let max = e.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    let d = PyDict::new(py);
    for (name, c) in [
        "time",
        "reference",
        "theta_l",
        "theta_l_hat",
        "theta_m",
        "u",
        "f_hat",
    ]
    .into_iter()
    .zip(cols)
    {
        d.set_item(name, PyArray1::from_vec(py, c))?;
    }
    d.set_item("error_rms", rms)?;
    d.set_item("error_max", max)?;
    Ok(d)
}
