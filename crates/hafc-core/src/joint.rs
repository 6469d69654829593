//! The compliant joint as the compensator and the load estimator see it:
//! the nominal two-mass drive train of (1)-(2), held once, so that the
//! reference generator F1 (10), the torque feedforward F2 (9) and the load
//! estimator cannot disagree on it.
//!
//! ```text
//! th_m / N - th_l = tau_j / k_j,   tau_j = Jl th_l'' + f_l        (2), section 7
//! ```
//!
//! The compliance relation is used in both directions: F1 computes the motor
//! angle that puts the load at its reference (`th_md = N th_ld + (N/k_j)
//! tau_j`, [`Joint::motor_angle`]), the estimator the load angle the motor
//! encoder implies (`th_m/N - (Jl/k_j) th_l''`, [`Joint::load_angle`]). The
//! joint damping `d_j` is part of the description (a drive's data sheet
//! gives it), but the method's relations neglect it, as the paper does.

use crate::error::{check, Error};
use crate::Real;

/// The joint's nominal parameters, in SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "bake", derive(databake::Bake), databake(path = hafc_core::joint))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct JointConfig<T> {
    /// Gear ratio `N` (motor turns per load turn), positive.
    pub n: T,
    /// Joint stiffness `k_j`, N m/rad (load side), positive.
    pub k_j: T,
    /// Joint damping `d_j`, N m s/rad (load side), `>= 0`.
    pub d_j: T,
    /// Motor-side inertia `Jm`, kg m^2, positive.
    pub j_m: T,
    /// Load inertia `Jl`, kg m^2, positive.
    pub j_l: T,
}

/// Validated [`JointConfig`] with its ratios precomputed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Joint<T> {
    n: T,
    inv_n: T,
    k_j: T,
    d_j: T,
    j_m: T,
    j_l: T,
    n_over_kj: T,
    jl_over_kj: T,
    j_l_over_n: T,
}

impl<T: Real> JointConfig<T> {
    /// Validates the parameters.
    ///
    /// ```
    /// # use hafc_core::{joint::JointConfig, Error};
    /// let c = JointConfig { n: 80.0, k_j: 0.0, d_j: 0.0, j_m: 1e-4, j_l: 0.5 };
    /// assert_eq!(c.try_build(), Err(Error::NonPositive("joint.k_j")));
    /// ```
    pub fn try_build(&self) -> Result<Joint<T>, Error> {
        let n = check::positive(self.n, "joint.n")?;
        let k_j = check::positive(self.k_j, "joint.k_j")?;
        let d_j = check::non_negative(self.d_j, "joint.d_j")?;
        let j_m = check::positive(self.j_m, "joint.j_m")?;
        let j_l = check::positive(self.j_l, "joint.j_l")?;
        Ok(Joint {
            n,
            inv_n: T::one() / n,
            k_j,
            d_j,
            j_m,
            j_l,
            n_over_kj: n / k_j,
            jl_over_kj: j_l / k_j,
            j_l_over_n: j_l / n,
        })
    }
}

impl<T: Real> Joint<T> {
    /// Gear ratio `N`.
    #[inline]
    pub fn n(&self) -> T {
        self.n
    }

    /// Joint stiffness `k_j`, N m/rad.
    #[inline]
    pub fn k_j(&self) -> T {
        self.k_j
    }

    /// Joint damping `d_j`, N m s/rad.
    #[inline]
    pub fn d_j(&self) -> T {
        self.d_j
    }

    /// Motor-side inertia `Jm`, kg m^2.
    #[inline]
    pub fn j_m(&self) -> T {
        self.j_m
    }

    /// Load inertia `Jl`, kg m^2.
    #[inline]
    pub fn j_l(&self) -> T {
        self.j_l
    }

    /// `Jl / N`, the load inertia referred to the motor torque in (9).
    #[inline]
    pub fn j_l_over_n(&self) -> T {
        self.j_l_over_n
    }

    /// `Jl / k_j`, s^2: how far a load acceleration deflects the joint.
    #[inline]
    pub fn jl_over_kj(&self) -> T {
        self.jl_over_kj
    }

    /// The motor angle that holds the load at `theta_l` (rad) against the
    /// joint torque `tau_j` (N m, load side): `N theta_l + (N/k_j) tau_j`.
    /// Linear, so it maps derivatives to derivatives (F1 applies it to the
    /// angle, the velocity and the acceleration).
    ///
    /// ```
    /// # use hafc_core::joint::JointConfig;
    /// let j = JointConfig { n: 80.0f64, k_j: 4000.0, d_j: 0.0, j_m: 1e-4, j_l: 0.5 }
    ///     .try_build().unwrap();
    /// // 80 * 0.1 + (80/4000) * 1: the load at 0.1 rad, 1 N m through the joint
    /// assert!((j.motor_angle(0.1, 1.0) - 8.02).abs() < 1e-12);
    /// ```
    #[inline]
    pub fn motor_angle(&self, theta_l: T, tau_j: T) -> T {
        self.n_over_kj * tau_j + self.n * theta_l
    }

    /// The load angle the motor angle `theta_m` implies at the load
    /// acceleration `accel` (rad/s^2), friction left out:
    /// `th_m / N - (Jl/k_j) accel` (the estimator's encoder measurement).
    #[inline]
    pub fn load_angle(&self, theta_m: T, accel: T) -> T {
        self.load_angle_with(theta_m, accel, self.jl_over_kj)
    }

    /// [`Self::load_angle`] with `Jl/k_j` given as `jl_over_kj` (s^2; an
    /// estimated payload's, [`crate::payload`]).
    #[inline]
    pub fn load_angle_with(&self, theta_m: T, accel: T, jl_over_kj: T) -> T {
        theta_m * self.inv_n - jl_over_kj * accel
    }

    /// `1/N`.
    #[inline]
    pub fn inv_n(&self) -> T {
        self.inv_n
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn joint() -> Joint<f64> {
        JointConfig {
            n: 80.0,
            k_j: 6000.0,
            d_j: 8.0,
            j_m: 1e-4,
            j_l: 1.2,
        }
        .try_build()
        .unwrap()
    }

    #[test]
    fn the_two_directions_invert_each_other() {
        let j = joint();
        // a load at 0.3 rad accelerating at 5 rad/s^2, no friction: tau_j = Jl a
        let (th_l, a) = (0.3, 5.0);
        let th_m = j.motor_angle(th_l, j.j_l() * a);
        assert!((j.load_angle(th_m, a) - th_l).abs() < 1e-15);
    }

    #[test]
    fn rejects_invalid() {
        let ok = JointConfig {
            n: 80.0,
            k_j: 6000.0,
            d_j: 8.0,
            j_m: 1e-4,
            j_l: 1.2,
        };
        let with = |f: fn(&mut JointConfig<f64>)| {
            let mut c = ok;
            f(&mut c);
            c.try_build()
        };
        assert_eq!(with(|c| c.n = 0.0), Err(Error::NonPositive("joint.n")));
        assert_eq!(
            with(|c| c.k_j = f64::NAN),
            Err(Error::NonFinite("joint.k_j"))
        );
        assert_eq!(with(|c| c.d_j = -1.0), Err(Error::Negative("joint.d_j")));
        assert_eq!(with(|c| c.j_m = 0.0), Err(Error::NonPositive("joint.j_m")));
        assert_eq!(
            with(|c| c.j_l = f64::INFINITY),
            Err(Error::NonFinite("joint.j_l"))
        );
    }
}
