//! The friction map (31) with its offset (31b), motor side: what an
//! identification produces and what the compensator starts from.

use crate::world::testbed::Testbed;

/// The lumped static friction map referred to the motor side, (31), with
/// its offset (31b): hafc-core's, in `f64`.
pub type FrictionMap = hafc_core::compensator::FrictionMap<f64>;

// The plant's own lumped map is a property of the testbed, computed here
// where the map is declared (the testbed knows nothing of maps).
impl Testbed {
    /// The plant's exact lumped static map referred to the motor side, the
    /// truth an identification is compared with: `Fc` and `Fs` are the sums
    /// of the three frictions' levels (the load's divided by `N`), `sigma2` the
    /// sum of the viscous coefficients (the load's divided by `N^2`), and `vs`
    /// the mean of the motor-referred Stribeck velocities weighted by each
    /// friction's Stribeck drop `Fs - Fc`.
    pub fn lumped_static_map(&self) -> FrictionMap {
        let n = self.drive.n;
        let f = &self.friction;
        let parts = [
            (f.motor, 1.0, 1.0),
            (f.gear, 1.0, 1.0),
            (f.load, 1.0 / n, n),
        ];
        let mut m = FrictionMap {
            fc: 0.0,
            fs: 0.0,
            vs: 0.0,
            sigma2: 0.0,
            offset: f.offset,
        };
        let mut drop = 0.0;
        for (p, scale, vscale) in parts {
            m.fc += p.fc * scale;
            m.fs += p.fs * scale;
            m.sigma2 += p.sigma2 * scale / vscale;
            let d = (p.fs - p.fc) * scale;
            m.vs += d * p.vs * vscale;
            drop += d;
        }
        m.vs = if drop > 0.0 { m.vs / drop } else { 1.0 };
        m
    }
}
