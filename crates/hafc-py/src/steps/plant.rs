//! The testbed's plant and sensors, stepped through the rig.

use super::*;

/// The testbed's two-mass plant with its seeded sensors (the testbed as it
/// stands at the start, its events left out).
///
/// Parameters
/// ----------
/// testbed : Testbed
///     The plant, its friction and its sensors.
/// seed : int
///     The sensor noise's seed.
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
    /// the gyro, the accelerometer pair's raw readings (`accel_plus`,
    /// `accel_minus`, what `Axis.step` takes) and decoded (`angular_acceleration`,
    /// the half-sum `gravity` and its angle `gravity_angle`).
    fn read<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let r = self.rig.read();
        let m = self.pair.decode(r.accel_plus, r.accel_minus);
        let d = PyDict::new(py);
        d.set_item("encoder_m", r.encoder_m)?;
        d.set_item("encoder_l", r.encoder_l)?;
        d.set_item("gyro", r.gyro)?;
        d.set_item("accel_plus", (r.accel_plus[0], r.accel_plus[1]))?;
        d.set_item("accel_minus", (r.accel_minus[0], r.accel_minus[1]))?;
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
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let s = self.rig.state();
        named(
            py,
            "PlantState",
            (s.theta_m, s.omega_m, s.theta_l, s.omega_l),
        )
    }
}
