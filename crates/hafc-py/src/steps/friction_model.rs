//! The compensator's friction model (4)-(7) as a Python class.

use super::*;

/// The modified LuGre model (4)-(7).
///
/// Parameters
/// ----------
/// beta : float
///     Nominal micro-stiffness, N m/rad.
/// fc : float
///     Coulomb level, N m.
/// fs : float
///     Static level, N m (at least ``fc``).
/// vs : float
///     Stribeck velocity, rad/s.
///
/// Raises
/// ------
/// HafcError
///     A parameter out of range, named.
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
