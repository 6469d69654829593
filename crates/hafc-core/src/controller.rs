//! Feedback controller `Cfb` (11): a proportional position loop around a PI
//! velocity loop, with the gain design (21) and torque saturation.
//!
//! ```text
//! u_fb = -( k_v s + k_i integral(s) ),   s = e' + k_p e,   e = th_m - th_md   (11)
//! C_fb(s) = (k_v + k_i/s)(s + k_p)
//! k_p = h k_s / (Jm k_s + h),   k_v = Jm k_s + h                              (21)
//! ```
//!
//! # Discretisation
//! Forward Euler on the integrator, as in the paper: `I(k+1) = I(k) + dt s(k)`,
//! `u_fb(k) = -(k_v s(k) + k_i I(k))`. `e'` is supplied by the caller (the
//! [`crate::compensator`] differences `e` itself, so that the reference and
//! the encoder are compared at the same instant).
//!
//! # Stability check
//! [`ControllerConfig::try_build`] rejects gains whose sampled loop on the
//! motor inertia alone is unstable: the loop `Jm th'' = u` (zero-order hold),
//! with `e'` by backward difference, is a 4-state linear recursion whose
//! spectral radius must be below 1 (by repeated squaring:
//! `spectral_radius_below_one`, accurate at any sample rate, in `f32`
//! too). The motor inertia alone is the conservative case: above the
//! anti-resonance the load decouples, and that is where the sample rate
//! limits the gains.
//!
//! # At the torque limit
//! `u = clamp(u_ff + u_fb, -u_max, u_max)`. While the command is clamped the
//! integrator is held whenever integrating would push the command further
//! into the limit (conditional integration; it still integrates out of the
//! limit), and [`ControllerOutput::saturated`] is set. The
//! [`crate::compensator`] then also freezes the adaptation of `Khat`: the
//! applied torque is not the commanded one, so the error no longer measures
//! the friction-estimation error, and adapting on it would drift `Khat`.

use crate::error::{check, Error};
use crate::Real;
use nalgebra::{Matrix4, SMatrix};

/// Gains of (11) and the torque limit, in SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "bake", derive(databake::Bake), databake(path = hafc_core::controller))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct ControllerConfig<T> {
    /// Position-loop gain `k_p`, 1/s, positive (without it nothing drives `e`
    /// itself to zero).
    pub k_p: T,
    /// Velocity-loop gain `k_v`, N m s/rad, positive.
    pub k_v: T,
    /// Velocity-loop integral gain `k_i`, N m/rad, `>= 0`.
    pub k_i: T,
    /// Motor torque limit `u_max`, N m, positive.
    pub u_max: T,
}

impl<T: Real> ControllerConfig<T> {
    /// Gains from the design (21): `k_p = h k_s / (Jm k_s + h)`,
    /// `k_v = Jm k_s + h`, with `k_i` given (`0` in Theorem 1).
    ///
    /// ```
    /// # use hafc_core::controller::ControllerConfig;
    /// // Jm = 1e-4, k_s = 100, h = 0.01: k_v = 0.01 + 0.01 = 0.02, k_p = 1/0.02 = 50
    /// let c = ControllerConfig::from_h_ks(0.01f64, 100.0, 1e-4, 0.0, 1.0);
    /// assert!((c.k_v - 0.02).abs() < 1e-15 && (c.k_p - 50.0).abs() < 1e-12);
    /// ```
    pub fn from_h_ks(h: T, k_s: T, jm: T, k_i: T, u_max: T) -> Self {
        let k_v = jm * k_s + h;
        ControllerConfig {
            k_p: h * k_s / k_v,
            k_v,
            k_i,
            u_max,
        }
    }

    /// Validates the gains and checks the sampled loop on `jm` (kg m^2) at
    /// sample time `dt` (s) for stability.
    ///
    /// ```
    /// # use hafc_core::{controller::ControllerConfig, Error};
    /// let c = ControllerConfig { k_p: 50.0, k_v: 0.5, k_i: 0.0, u_max: 1.0 };
    /// // k_v dt / Jm = 0.5 * 1e-3 / 1e-4 = 5: far too stiff for 1 kHz.
    /// assert_eq!(c.try_build(1e-3, 1e-4), Err(Error::Unstable("controller: sampled loop on jm")));
    /// assert!(ControllerConfig { k_v: 0.02, ..c }.try_build(1e-3, 1e-4).is_ok());
    /// ```
    pub fn try_build(&self, dt: T, jm: T) -> Result<Controller<T>, Error> {
        let dt = check::positive(dt, "dt")?;
        let jm = check::positive(jm, "jm")?;
        let c = Controller {
            k_p: check::positive(self.k_p, "controller.k_p")?,
            k_v: check::positive(self.k_v, "controller.k_v")?,
            k_i: check::non_negative(self.k_i, "controller.k_i")?,
            u_max: check::positive(self.u_max, "controller.u_max")?,
            dt,
        };
        if !sampled_loop_stable(&c, jm) {
            return Err(Error::Unstable("controller: sampled loop on jm"));
        }
        Ok(c)
    }
}

/// Validated controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Controller<T> {
    k_p: T,
    k_v: T,
    k_i: T,
    u_max: T,
    dt: T,
}

/// Integrator state of (11).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControllerState<T> {
    /// `integral(s)`, rad.
    pub integral: T,
}

/// Each term of one controller step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControllerOutput<T> {
    /// Applied torque `u = clamp(u_ff + u_fb)`, N m.
    pub u: T,
    /// Feedback torque `u_fb` of (11) (before clamping), N m.
    pub u_fb: T,
    /// `s = e' + k_p e`, rad/s.
    pub s: T,
    /// `true` when `|u_ff + u_fb| > u_max` and `u` was clamped.
    pub saturated: bool,
}

impl<T: Real> Controller<T> {
    /// Velocity-loop gain `k_v`, N m s/rad.
    pub fn k_v(&self) -> T {
        self.k_v
    }

    /// Torque limit, N m.
    pub fn u_max(&self) -> T {
        self.u_max
    }

    /// `(k_p, k_v, k_i, dt)`, for loop analyses.
    pub(crate) fn gains(&self) -> (T, T, T, T) {
        (self.k_p, self.k_v, self.k_i, self.dt)
    }

    /// One step of (11) plus the feedforward `u_ff`, with saturation at
    /// `u_limit` (N m: [`Self::u_max`], or less while the drive derates its
    /// torque) and conditional integration.
    ///
    /// ```
    /// # use hafc_core::controller::{ControllerConfig, ControllerState};
    /// let c = ControllerConfig { k_p: 10.0f64, k_v: 0.02, k_i: 1.0, u_max: 1.0 }
    ///     .try_build(1e-3, 1e-4).unwrap();
    /// let mut st = ControllerState::default();
    /// // e = 0.01, e' = 0.1: s = 0.1 + 10*0.01 = 0.2; u_fb = -(0.02*0.2 + 1*0) = -0.004
    /// let out = c.step(&mut st, 0.01, 0.1, 0.5, c.u_max());
    /// assert!((out.u_fb + 0.004).abs() < 1e-15 && (out.u - 0.496).abs() < 1e-15);
    /// assert!((st.integral - 2e-4).abs() < 1e-18); // dt * s
    /// ```
    #[inline]
    pub fn step(
        &self,
        st: &mut ControllerState<T>,
        e: T,
        e_dot: T,
        u_ff: T,
        u_limit: T,
    ) -> ControllerOutput<T> {
        let s = e_dot + self.k_p * e;
        let u_fb = -(self.k_v * s + self.k_i * st.integral);
        let raw = u_ff + u_fb;
        let u = raw.clamp(-u_limit, u_limit);
        let saturated = raw.abs() > u_limit;
        // Integrating adds -k_i dt s to the command: skip it when that pushes
        // further into the active limit.
        if !(saturated && s * raw < T::zero()) {
            st.integral += self.dt * s;
        }
        ControllerOutput {
            u,
            u_fb,
            s,
            saturated,
        }
    }
}

/// Schur-Cohn-Jury test of the sampled loop on a rigid inertia `jm`:
/// state `[x(k), w(k), x(k-1), I(k)]` with zero-order-hold torque.
fn sampled_loop_stable<T: Real>(c: &Controller<T>, jm: T) -> bool {
    let (dt, k_p, k_v, k_i) = (c.dt, c.k_p, c.k_v, c.k_i);
    let (one, zero) = (T::one(), T::zero());
    let b = dt / jm;
    let cc = dt * dt / (jm + jm);
    // u = -gx x(k) + gp x(k-1) - k_i I(k)
    let gx = k_v * (one / dt + k_p);
    let gp = k_v / dt;
    let a = Matrix4::new(
        one - cc * gx,
        dt,
        cc * gp,
        -cc * k_i,
        -b * gx,
        one,
        b * gp,
        -b * k_i,
        one,
        zero,
        zero,
        zero,
        one + dt * k_p,
        zero,
        -one,
        // Without integral action I(k) does not feed back: its mode z = 1
        // is not part of the loop, so it is left out.
        if k_i == zero { zero } else { one },
    );
    spectral_radius_below_one(a)
}

/// `rho(A) < 1` for a loop matrix `A`, from `log |A^(2^m)| / 2^m` with
/// `m = 20`: each squaring is renormalised (Frobenius norm) and its
/// logarithm accumulated. With `k = 2^20` a mode `1e-4` inside the unit
/// circle still reads as inside for any transient amplification below
/// `e^100`; a mode on the circle (a free integrator, a Jordan block), or
/// within `1e-7` of it, reads as outside. Unlike the roots of the characteristic polynomial, which a fast
/// sample rate clusters near 1 beyond what even `f64` coefficients can
/// place, this stays accurate at any rate: squaring perturbs `A` by the
/// rounding of its entries, which moves a cluster of slow modes by about the
/// square root of it (3e-4 in `f32`), within the margin of the slow modes at
/// 10 kHz (2e-3 for the default gains; tested in `f32` and `f64`).
pub(crate) fn spectral_radius_below_one<T: Real, const N: usize>(mut a: SMatrix<T, N, N>) -> bool {
    let mut log_norm = T::zero();
    for _ in 0..20 {
        let n = crate::float::sqrt_once(a.norm_squared());
        if !(n > T::zero() && n.finite()) {
            // nilpotent: stable; non-finite: not
            return n == T::zero();
        }
        a /= n;
        log_norm = (log_norm + n.log_e()) * T::of(2.0);
        a = a * a;
    }
    let n = crate::float::sqrt_once(a.norm_squared());
    if n == T::zero() {
        return true;
    }
    let log_rho = (log_norm + n.log_e()) / T::of_u32(1 << 20);
    // rounding leaves a mode on the circle within 1e-12 (f64) or 1e-8 (f32)
    // of it either way
    log_rho.finite() && log_rho < T::of(-1e-7)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spectral_radius_of_known_matrices() {
        use nalgebra::Matrix2;
        // rotation by 1 rad scaled by 0.999: stable; by 1.001: not
        let rot = |r: f64| {
            Matrix2::new(
                r * 1f64.cos(),
                -r * 1f64.sin(),
                r * 1f64.sin(),
                r * 1f64.cos(),
            )
        };
        assert!(spectral_radius_below_one(rot(0.999)));
        assert!(!spectral_radius_below_one(rot(1.001)));
        // a Jordan block at 0.9999 with a huge coupling: transient growth
        // of 1e6, still stable
        assert!(spectral_radius_below_one(Matrix2::new(
            0.9999, 1e6, 0.0, 0.9999
        )));
        // on the circle (a free integrator): not strictly stable
        assert!(!spectral_radius_below_one(Matrix2::new(1.0, 0.0, 0.0, 0.5)));
        // nilpotent, zero, non-finite
        assert!(spectral_radius_below_one(Matrix2::new(0.0, 1.0, 0.0, 0.0)));
        assert!(spectral_radius_below_one(Matrix2::<f64>::zeros()));
        assert!(!spectral_radius_below_one(Matrix2::new(
            f64::NAN,
            0.0,
            0.0,
            0.5
        )));
    }

    /// The check holds at 10 kHz too, in f32 and f64: the same gains as at
    /// 1 kHz are stable, and a k_v far above the sampled limit is not.
    fn fast_sampling<T: Real>() {
        let mk = |kv: f64| ControllerConfig {
            k_p: T::of(40.0),
            k_v: T::of(kv),
            k_i: T::of(1.0),
            u_max: T::one(),
        };
        assert!(mk(0.05).try_build(T::of(1e-4), T::of(1e-4)).is_ok());
        assert!(mk(2.0).try_build(T::of(1e-4), T::of(1e-4)).is_err());
    }
    #[test]
    fn fast_sampling_f32() {
        fast_sampling::<f32>();
    }
    #[test]
    fn fast_sampling_f64() {
        fast_sampling::<f64>();
    }

    fn saturation_and_antiwindup<T: Real>() {
        let c = ControllerConfig {
            k_p: T::of(10.0),
            k_v: T::of(0.02),
            k_i: T::of(1.0),
            u_max: T::of(0.1),
        }
        .try_build(T::of(1e-3), T::of(1e-4))
        .unwrap();
        let mut st = ControllerState::default();
        // Large negative error: s < 0, u_fb > 0, command far above +u_max.
        for _ in 0..100 {
            let out = c.step(&mut st, T::of(-1.0), T::zero(), T::zero(), c.u_max());
            assert!(out.saturated);
            assert_eq!(out.u, T::of(0.1));
        }
        assert_eq!(st.integral, T::zero(), "integrator held at the limit");
        // A large reversed error saturates the other way: integrating would
        // push into that limit too, so the integrator still holds.
        let out = c.step(&mut st, T::of(1.0), T::zero(), T::zero(), c.u_max());
        assert!(out.saturated && out.u == T::of(-0.1));
        assert_eq!(st.integral, T::zero());
        // Within the limit (s = 0.05, u_fb = -0.001) it integrates: dt s = 5e-5.
        let out = c.step(&mut st, T::of(0.005), T::zero(), T::zero(), c.u_max());
        assert!(!out.saturated);
        assert!((st.integral.to_f64() - 5e-5).abs() < 1e-9);
        // A derated limit clamps there: u_fb = -(0.02 * 0.05 + 5e-5) = -1.05e-3.
        let out = c.step(&mut st, T::of(0.005), T::zero(), T::zero(), T::of(1e-3));
        assert!(out.saturated && out.u == T::of(-1e-3));
    }
    #[test]
    fn antiwindup_f32() {
        saturation_and_antiwindup::<f32>();
    }
    #[test]
    fn antiwindup_f64() {
        saturation_and_antiwindup::<f64>();
    }

    fn stability_boundary<T: Real>() {
        // k_p = 10 on J = 1e-4 at dt = 1e-3. Spectral radius of the loop
        // matrix (numerically, with and without k_i = 1): 0.990 at
        // k_v = 0.14 (k_v dt/J = 1.4) and 1.005 at k_v = 0.2 (2.0).
        for k_i in [0.0, 1.0] {
            let mk = |kv: f64| ControllerConfig {
                k_p: T::of(10.0),
                k_v: T::of(kv),
                k_i: T::of(k_i),
                u_max: T::one(),
            };
            assert!(mk(0.14).try_build(T::of(1e-3), T::of(1e-4)).is_ok());
            assert!(mk(0.2).try_build(T::of(1e-3), T::of(1e-4)).is_err());
        }
    }
    #[test]
    fn stability_f32() {
        stability_boundary::<f32>();
    }
    #[test]
    fn stability_f64() {
        stability_boundary::<f64>();
    }

    #[test]
    fn rejects_bad() {
        let ok = ControllerConfig {
            k_p: 1.0,
            k_v: 0.01,
            k_i: 0.0,
            u_max: 1.0,
        };
        assert_eq!(
            ControllerConfig { k_v: 0.0, ..ok }.try_build(1e-3, 1e-4),
            Err(Error::NonPositive("controller.k_v"))
        );
        assert_eq!(
            ControllerConfig { k_p: 0.0, ..ok }.try_build(1e-3, 1e-4),
            Err(Error::NonPositive("controller.k_p"))
        );
        assert_eq!(
            ControllerConfig { k_i: -1.0, ..ok }.try_build(1e-3, 1e-4),
            Err(Error::Negative("controller.k_i"))
        );
        assert_eq!(
            ControllerConfig {
                u_max: f64::INFINITY,
                ..ok
            }
            .try_build(1e-3, 1e-4),
            Err(Error::NonFinite("controller.u_max"))
        );
    }
}
