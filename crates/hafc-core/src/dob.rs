//! DOB: a motor-side disturbance observer, the industrial baseline that
//! estimates friction as whatever torque a nominal rigid model does not
//! explain, and feeds it back.
//!
//! ```text
//! dhat = Q(s) [ u - J_n s w_m ],   Q(s) = w_q^2 / (s + w_q)^2
//! u    = u_ff + u_fb with Fhat = dhat in (9)
//! ```
//!
//! `J_n` is the nominal inertia the drive believes it moves (the testbed uses
//! the rigid-body inertia referred to the motor, `Jm + Jl/N^2`, what a
//! drive's inertia identification measures), `w_m` the motor velocity from
//! the encoder's difference, `u` the torque applied over the sample that
//! velocity spans (the previous command, as limited), and `Q` the
//! critically damped low-pass of [`crate::filter`] at `bandwidth_hz`. `s Q`
//! is proper, so `J_n s Q w_m` is `J_n` times the filter's own derivative
//! state: no numerical differentiation of the encoder beyond the one
//! difference. At frequencies well below `w_q`, `dhat` is the total
//! friction `F` of (3) plus the part of the load's reaction a rigid model
//! misses; above, `Q` rolls it off.
//!
//! # Stability
//! Above the joint's resonance the load decouples and the motor is `Jm`
//! alone, so the DOB's inner loop has the gain `Q (J_n/Jm - 1)`:
//! [`DobConfig::try_build`] rejects a bandwidth whose sampled loop on `Jm`
//! with the controller's gains and the DOB (with its one-sample torque
//! delay) has an eigenvalue on or outside the unit circle. The 9-state
//! loop's slow modes (the integrator's, the Q-filter's) cluster near 1, more
//! so the faster the sampling, where the coefficients of its characteristic
//! polynomial cannot place them (at 10 kHz even `f64` fails): the test is
//! instead on the spectral radius itself, `rho(A) = lim |A^k|^(1/k)`, from
//! `A^(2^20)` by repeated squaring ([`crate::controller`] checks its own
//! loop the same way, and says why it holds in `f32` too).

use crate::controller::{spectral_radius_below_one, Controller};
use crate::error::{check, Error};
use crate::filter::LowPass;
use crate::Real;
use nalgebra::SMatrix;

/// The disturbance observer's configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "bake", derive(databake::Bake), databake(path = hafc_core::dob))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct DobConfig<T> {
    /// Natural frequency of the Q-filter, Hz, positive, at most a quarter of
    /// the sample rate.
    pub bandwidth_hz: T,
    /// Nominal inertia `J_n`, kg m^2 (motor side), positive.
    pub inertia: T,
}

/// Validated disturbance observer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dob<T> {
    q: LowPass<T>,
    inertia: T,
}

/// State: the Q-filtered velocity and torque, and the torque last applied.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DobState<T> {
    /// `[Q w_m, d/dt Q w_m]`.
    pub velocity: [T; 2],
    /// `[Q u, d/dt Q u]`.
    pub torque: [T; 2],
    /// The torque applied over the last sample, N m.
    pub u_last: T,
}

impl<T: Real> DobConfig<T> {
    /// Validates for sample time `dt` and checks the sampled loop on the
    /// motor inertia `jm` with `controller`.
    ///
    /// ```
    /// # use hafc_core::{controller::ControllerConfig, dob::DobConfig, Error};
    /// let c = ControllerConfig { k_p: 40.0, k_v: 0.05, k_i: 1.0, u_max: 2.0 }
    ///     .try_build(1e-3, 1e-4).unwrap();
    /// let ok = DobConfig { bandwidth_hz: 20.0, inertia: 3e-4 };
    /// assert!(ok.try_build(1e-3, 1e-4, &c).is_ok());
    /// assert_eq!(DobConfig { bandwidth_hz: 0.0, ..ok }.try_build(1e-3, 1e-4, &c),
    ///            Err(Error::NonPositive("dob.bandwidth_hz")));
    /// assert_eq!(DobConfig { bandwidth_hz: 240.0, ..ok }.try_build(1e-3, 1e-4, &c),
    ///            Err(Error::Unstable("dob: sampled loop on jm")));
    /// ```
    pub fn try_build(&self, dt: T, jm: T, controller: &Controller<T>) -> Result<Dob<T>, Error> {
        let q = LowPass::try_new(
            self.bandwidth_hz,
            dt,
            "dob.bandwidth_hz",
            "dob.bandwidth_hz: above a quarter of the sample rate",
        )?;
        let dob = Dob {
            q,
            inertia: check::positive(self.inertia, "dob.inertia")?,
        };
        if !loop_stable(
            self.bandwidth_hz,
            self.inertia,
            controller,
            check::positive(jm, "jm")?,
        ) {
            return Err(Error::Unstable("dob: sampled loop on jm"));
        }
        Ok(dob)
    }
}

impl<T: Real> Dob<T> {
    /// `dhat` for this sample (N m, motor side), then the filters advance on
    /// the motor velocity `w_m` (rad/s, the encoder's difference over the
    /// last sample) and the torque applied over that sample.
    ///
    /// ```
    /// # use hafc_core::{controller::ControllerConfig, dob::{DobConfig, DobState}};
    /// let c = ControllerConfig { k_p: 40.0, k_v: 0.05, k_i: 1.0, u_max: 2.0 }
    ///     .try_build(1e-3, 1e-4).unwrap();
    /// let dob = DobConfig { bandwidth_hz: 20.0f64, inertia: 3e-4 }.try_build(1e-3, 1e-4, &c).unwrap();
    /// let mut st = DobState::default();
    /// // a constant torque of 0.1 N m holding a constant speed: all of it is disturbance
    /// let mut d = 0.0;
    /// for _ in 0..2000 { st.u_last = 0.1; d = dob.estimate(&mut st, 5.0); }
    /// assert!((d - 0.1).abs() < 1e-9);
    /// ```
    #[inline]
    pub fn estimate(&self, st: &mut DobState<T>, w_m: T) -> T {
        let d = st.torque[0] - self.inertia * st.velocity[1];
        self.q.advance(&mut st.velocity, w_m);
        self.q.advance(&mut st.torque, st.u_last);
        d
    }
}

/// The sampled loop on a rigid `jm` (zero-order hold, reference zero) with
/// the controller (11), `e'` and `w_m` by the encoder's difference, and the
/// DOB on the previous torque. State
/// `[th(k), w(k), th(k-1), I(k), Qw, (Qw)', Qu, (Qu)', u(k-1)]`.
fn loop_stable<T: Real>(hz: T, inertia: T, c: &Controller<T>, jm: T) -> bool {
    let (k_p, k_v, k_i, dt) = c.gains();
    let Ok(q) = LowPass::try_new(hz, dt, "dob.bandwidth_hz", "dob.bandwidth_hz") else {
        return false;
    };
    let (phi, gamma) = q.matrices();
    let z = T::zero();
    let inv_dt = T::one() / dt;
    // u = -(k_v s + k_i I) + Qu - J_n (Qw)',  s = (th - th_prev)/dt + k_p th
    let u = [
        -k_v * (inv_dt + k_p),
        z,
        k_v * inv_dt,
        -k_i,
        z,
        -inertia,
        T::one(),
        z,
        z,
    ];
    let w_hat = [inv_dt, z, -inv_dt, z, z, z, z, z, z];
    let mut a = SMatrix::<T, 9, 9>::zeros();
    for j in 0..9 {
        a[(0, j)] = dt * dt / (jm + jm) * u[j];
        a[(1, j)] = dt / jm * u[j];
        a[(3, j)] = dt * (w_hat[j] + if j == 0 { k_p } else { z });
        a[(4, j)] = gamma[0] * w_hat[j];
        a[(5, j)] = gamma[1] * w_hat[j];
        a[(8, j)] = u[j];
    }
    a[(0, 0)] += T::one();
    a[(0, 1)] += dt;
    a[(1, 1)] += T::one();
    a[(2, 0)] = T::one();
    a[(3, 3)] += T::one();
    for (r, c2) in [(4usize, 4usize), (6, 6)] {
        a[(r, c2)] += phi[0][0];
        a[(r, c2 + 1)] += phi[0][1];
        a[(r + 1, c2)] += phi[1][0];
        a[(r + 1, c2 + 1)] += phi[1][1];
    }
    a[(6, 8)] += gamma[0];
    a[(7, 8)] += gamma[1];
    if k_i == T::zero() {
        // I(k) does not feed back: its mode z = 1 is not part of the loop
        a[(3, 3)] = T::zero();
    }
    spectral_radius_below_one(a)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::ControllerConfig;

    fn controller<T: Real>() -> Controller<T> {
        ControllerConfig {
            k_p: T::of(40.0),
            k_v: T::of(0.05),
            k_i: T::of(1.0),
            u_max: T::of(2.0),
        }
        .try_build(T::of(1e-3), T::of(1e-4))
        .unwrap()
    }

    /// The loop check against a simulation of the same sampled loop: where
    /// the check says stable, an initial error decays; where it says
    /// unstable, it grows.
    fn check_agrees_with_simulation<T: Real>() {
        for (dt, rates) in [
            (1e-3, [5.0, 20.0, 60.0, 120.0, 180.0, 240.0]),
            (1e-4, [1.0, 12.0, 100.0, 600.0, 1500.0, 2400.0]),
        ] {
            agrees_at::<T>(dt, &rates);
        }
    }

    fn agrees_at<T: Real>(dt: f64, rates: &[f64]) {
        let c = ControllerConfig {
            k_p: T::of(40.0),
            k_v: T::of(0.05),
            k_i: T::of(1.0),
            u_max: T::of(2.0),
        }
        .try_build(T::of(dt), T::of(1e-4))
        .unwrap();
        let jm = 1e-4;
        let mut seen = [false; 2];
        for &hz in rates {
            let cfg = DobConfig {
                bandwidth_hz: T::of(hz),
                inertia: T::of(3e-4),
            };
            let built = cfg.try_build(T::of(dt), T::of(jm), &c);
            // simulate the rigid loop from an initial error, in f64
            let (k_p, k_v, k_i) = (40.0, 0.05, 1.0);
            let q = LowPass::try_new(hz, dt, "hz", "hz: too fast").unwrap();
            let (mut th, mut w, mut th_prev, mut i_s) = (1e-3, 0.0, 1e-3, 0.0);
            let mut st = DobState::<f64>::default();
            let mut peak_late = 0.0f64;
            let steps = (20.0 / dt) as usize;
            for k in 0..steps {
                let s = (th - th_prev) / dt + k_p * th;
                let w_hat = (th - th_prev) / dt;
                let d = st.torque[0] - 3e-4 * st.velocity[1];
                q.advance(&mut st.velocity, w_hat);
                q.advance(&mut st.torque, st.u_last);
                let u = -(k_v * s + k_i * i_s) + d;
                i_s += dt * s;
                th_prev = th;
                th += dt * w + dt * dt / (2.0 * jm) * u;
                w += dt / jm * u;
                st.u_last = u;
                if k > steps * 3 / 4 {
                    peak_late = peak_late.max(th.abs());
                }
                if !th.is_finite() || th.abs() > 1e6 {
                    peak_late = f64::INFINITY;
                    break;
                }
            }
            let decays = peak_late < 1e-6;
            assert_eq!(
                built.is_ok(),
                decays,
                "{hz} Hz: check {built:?}, late peak {peak_late}"
            );
            seen[usize::from(decays)] = true;
        }
        assert_eq!(seen, [true, true], "both verdicts occur");
    }
    #[test]
    fn check_agrees_f32() {
        check_agrees_with_simulation::<f32>();
    }
    #[test]
    fn check_agrees_f64() {
        check_agrees_with_simulation::<f64>();
    }

    #[test]
    fn rejects_bad() {
        let c = controller::<f64>();
        let ok = DobConfig {
            bandwidth_hz: 20.0,
            inertia: 3e-4,
        };
        assert_eq!(
            DobConfig {
                inertia: -1.0,
                ..ok
            }
            .try_build(1e-3, 1e-4, &c),
            Err(Error::NonPositive("dob.inertia"))
        );
        assert_eq!(
            DobConfig {
                bandwidth_hz: 300.0,
                ..ok
            }
            .try_build(1e-3, 1e-4, &c),
            Err(Error::OutOfRange(
                "dob.bandwidth_hz: above a quarter of the sample rate"
            ))
        );
        assert_eq!(
            DobConfig {
                bandwidth_hz: f64::NAN,
                ..ok
            }
            .try_build(1e-3, 1e-4, &c),
            Err(Error::NonFinite("dob.bandwidth_hz"))
        );
    }
}
