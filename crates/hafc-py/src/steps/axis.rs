//! The whole controller of one joint, as the firmware runs it.

use super::*;
use hafc_core::{AnyScheme, AxisState, Setpoint, Stream, StreamState};
use hafc_sim::world::program::CAPACITY;

/// The whole controller of one joint, the firmware's ``Axis``: the load
/// estimator, the compensator, and either the testbed's repeated task or
/// setpoints streamed through the drive's look-ahead buffer, one ``step``
/// per sample on the raw sensor readings.
///
/// Parameters
/// ----------
/// testbed : Testbed
///     The joint, its sensors, gains, task and identified map.
/// scheme : {"No-Comp", "FF-C", "FF-S", "DOB", "FB-A", "FF-A", "Hybrid"}
///     The compensation scheme.
/// streamed : bool
///     Take the motion from ``push``-ed setpoints (else the testbed's task).
/// theta_m : float
///     The motor encoder's angle at start-up, rad.
/// position : float
///     Streamed: the load position the stream starts at, rad.
///
/// Raises
/// ------
/// HafcError
///     A configuration the core refuses, named by the testbed key.
#[pyclass(module = "hafc._hafc")]
pub(crate) struct Axis {
    axis: hafc_core::Axis<f64, AnyScheme>,
    st: Box<AxisState<f64>>,
    stream: Stream<f64, CAPACITY>,
    sst: Box<StreamState<f64, CAPACITY>>,
    streamed: bool,
}

#[pymethods]
impl Axis {
    #[new]
    #[pyo3(signature = (testbed, scheme="Hybrid", *, streamed=false, theta_m=0.0, position=0.0))]
    fn new(
        py: Python<'_>,
        testbed: &Testbed,
        scheme: &str,
        streamed: bool,
        theta_m: f64,
        position: f64,
    ) -> PyResult<Self> {
        let tb = &testbed.inner;
        let map = crate::testbed::identified(py, testbed)?;
        let cfg = setup::axis(tb, scheme_of(scheme)?, &map).map_err(sim_err)?;
        let (axis, stream) = cfg
            .try_build_recommended_stream::<AnyScheme, CAPACITY>()
            .map_err(core_err)?;
        let (theta_m, position) = (finite("theta_m", theta_m)?, finite("position", position)?);
        Ok(Axis {
            st: Box::new(axis.state(theta_m)),
            sst: Box::new(stream.state(position)),
            axis,
            stream,
            streamed,
        })
    }

    /// Samples between a setpoint's arrival and its execution.
    #[getter]
    fn depth(&self) -> u32 {
        self.stream.depth()
    }

    /// Takes one setpoint (load side; streamed axes).
    ///
    /// Parameters
    /// ----------
    /// position : float
    ///     rad.
    /// velocity : float, optional
    ///     rad/s (else derived).
    /// torque : float
    ///     Torque feed-forward, N m, motor side.
    ///
    /// Raises
    /// ------
    /// HafcError
    ///     A non-finite value, named.
    #[pyo3(signature = (position, *, velocity=None, torque=0.0))]
    fn push(&mut self, position: f64, velocity: Option<f64>, torque: f64) -> PyResult<()> {
        let sp = Setpoint {
            velocity,
            torque,
            ..Setpoint::position(position)
        };
        self.stream.push(&mut self.sst, &sp).map_err(core_err)
    }

    /// A cycle without a setpoint (a lost frame).
    fn missed(&mut self) {
        self.stream.missed(&mut self.sst);
    }

    /// One sample on the raw readings.
    ///
    /// Parameters
    /// ----------
    /// theta_m : float
    ///     Motor encoder, rad.
    /// gyro : float
    ///     Gyro rate, rad/s.
    /// accel_plus, accel_minus : tuple of 2 floats
    ///     The accelerometers at `+r` and `-r`, m/s^2 (``Plant.read``'s).
    ///
    /// Returns
    /// -------
    /// dict
    ///     ``u`` (the torque command, N m), ``theta_l_hat``, ``f_hat``,
    ///     ``reference`` (the load reference's angle), ``rejected``,
    ///     ``saturated`` and ``end`` (the supervisor's transition at the end
    ///     of an execution, or None).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        theta_m: f64,
        gyro: f64,
        accel_plus: (f64, f64),
        accel_minus: (f64, f64),
    ) -> PyResult<Bound<'py, PyDict>> {
        let sensors = hafc_core::Sensors {
            theta_m,
            gyro,
            accel_plus: [accel_plus.0, accel_plus.1],
            accel_minus: [accel_minus.0, accel_minus.1],
            theta_l: None,
        };
        let out = if self.streamed {
            let (motion, _) = self.stream.next(&mut self.sst);
            self.axis.step_motion(&mut self.st, &sensors, &motion)
        } else {
            self.axis.step(&mut self.st, &sensors)
        };
        let c = &out.compensator;
        let d = PyDict::new(py);
        d.set_item("u", c.u)?;
        d.set_item("theta_l_hat", out.theta_l_hat)?;
        d.set_item("f_hat", c.f_hat)?;
        d.set_item("reference", out.reference.theta)?;
        d.set_item("rejected", c.flags.rejected)?;
        d.set_item("saturated", c.flags.saturated)?;
        match out.end {
            Some(t) => d.set_item(
                "end",
                named(py, "Transition", (t.theta, t.from.name(), t.to.name()))?,
            )?,
            None => d.set_item("end", py.None())?,
        }
        Ok(d)
    }
}
