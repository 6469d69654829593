//! The link-mounted accelerometer pair: its geometry and what a reading
//! of it gives the estimator (the module documentation, "Sensors and
//! geometry").

use super::*;

/// Decodes a pair of two-axis accelerometers at `+r` and `-r` on the payload
/// (geometry in the [module documentation](super)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AccelerometerPair<T> {
    inv_2r: T,
}

/// What the accelerometer pair measures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairReading<T> {
    /// Load angular acceleration `th_l''`, rad/s^2.
    pub angular_acceleration: T,
    /// `th_l'^2` from the radial difference, rad^2/s^2.
    pub rate_squared: T,
    /// The half-sum `[x, y]`, m/s^2: gravity in the payload frame when the
    /// motion plane contains it.
    pub gravity: [T; 2],
}

impl<T: Real> PairReading<T> {
    /// Angle of the gravity vector in the payload frame, `atan2(sx, sy)`,
    /// rad: the absolute load angle when the motion plane contains gravity
    /// (the estimator computes it from [`Self::gravity`] itself).
    pub fn gravity_angle(&self) -> T {
        let [sx, sy] = self.gravity;
        sx.atan2_fast(sy)
    }

    /// Magnitude of the half-sum, m/s^2 (`g` when the plane contains
    /// gravity); a square root, computed only when asked for.
    pub fn gravity_magnitude(&self) -> T {
        let [sx, sy] = self.gravity;
        crate::float::sqrt_once(sx * sx + sy * sy)
    }
}

impl<T: Real> AccelerometerPair<T> {
    /// Accelerometers at distance `radius` (m, positive) from the axis.
    pub fn try_new(radius: T) -> Result<Self, Error> {
        let r = check::positive(radius, "accelerometers.radius")?;
        Ok(AccelerometerPair {
            inv_2r: T::one() / (r + r),
        })
    }

    /// From the specific forces `[x, y]` (m/s^2) of the accelerometers at
    /// `+r` and `-r`.
    ///
    /// ```
    /// # use hafc_core::estimator::AccelerometerPair;
    /// let pair = AccelerometerPair::try_new(0.2f64).unwrap();
    /// // th = 0.3 rad, th' = 2 rad/s, th'' = 5 rad/s^2, g = 9.81
    /// let (g, th, w, a, r) = (9.81, 0.3f64, 2.0, 5.0, 0.2);
    /// let f = |ri: f64| [-ri * w * w + g * th.sin(), ri * a + g * th.cos()];
    /// let m = pair.decode(f(r), f(-r));
    /// assert!((m.angular_acceleration - 5.0).abs() < 1e-12);
    /// assert!((m.gravity_angle() - 0.3).abs() < 1e-12 && (m.rate_squared - 4.0).abs() < 1e-12);
    /// assert!((m.gravity_magnitude() - 9.81).abs() < 1e-12);
    /// ```
    pub fn decode(&self, plus: [T; 2], minus: [T; 2]) -> PairReading<T> {
        let half = T::of(0.5);
        let sx = (plus[0] + minus[0]) * half;
        let sy = (plus[1] + minus[1]) * half;
        PairReading {
            angular_acceleration: (plus[1] - minus[1]) * self.inv_2r,
            rate_squared: -(plus[0] - minus[0]) * self.inv_2r,
            gravity: [sx, sy],
        }
    }
}
