//! Reference generation: F1, the motor reference from the load reference
//! (10), and F2, the torque feedforward (9).
//!
//! ```text
//! th_md = (N/k_j) (Jl th_ld'' + fhat_l) + N th_ld                         (10)
//! u_ff  = Jm th_md'' + (1/N) Jl th_ld'' + Fhat                            (9)
//! ```
//!
//! (10) inverts the joint's compliance ([`crate::joint`], which holds the
//! drive train's parameters): the motor leads the load by the joint
//! deflection that the load's inertia and friction torque cause. Where the
//! joint torque is known instead (an arm's `tau_Jd` of the method's section
//! 12, `Motion::joint_torque`), it takes the place of `Jl th_ld''` in both:
//! `th_md = (N/k_j) (tau_Jd + fhat_l) + N th_ld`, `u_ff = Jm th_md'' +
//! tau_Jd / N + Fhat` ([`Reference::step_with`] with `Jl = 0`).
//!
//! # Smoothness of `th_md`
//! `th_md'` feeds the feedback loop and `th_md''` feeds (9), so `th_md` must be
//! continuously differentiable with bounded second derivative. The load
//! reference supplies `th_ld` through its fourth derivative (the snap-limited
//! trajectory has them). The load-friction estimate `fhat_l = rhat_l Fhat`
//! does not: `Fhat` changes sign at each reversal and `fhat_l` steps when the
//! load compensation switches on. F1 therefore passes `fhat_l` through a
//! critically damped second-order low-pass of natural frequency `w`
//! ([`crate::filter`]) and uses
//! its output `f` and the filter's own exact derivatives,
//!
//! ```text
//! f'' = w^2 (fhat_l - f) - 2 w f'
//! ```
//!
//! so `f` is C1 with `|f''|` bounded by `w^2` times the input range: `th_md` is
//! C1 with bounded `th_md''` whatever `fhat_l` does, including the instant the
//! hybrid supervisor switches the load compensation on. The filter is
//! discretised exactly (zero-order hold on `fhat_l`); the input takes effect
//! from the next sample (the `fhat_l` of a sample depends, through `Fhat`, on
//! that sample's `th_md'`).
//!
//! The filter may smooth the friction model and apply the share afterwards:
//! [`Reference::hold_load_friction`] takes the filter's input `x` and a gain
//! `r`, and F1 uses `r f`, `r f'`, `r f''` (the anticipating load compensation
//! of [`crate::load_compensation`] filters `Fhat` ahead and applies
//! `rhat_l`; the paper's form filters `rhat_l Fhat` with `r = 1`). Its step
//! response reaches half way after [`Reference::half_delay`].

use crate::error::{check, Error};
use crate::filter::LowPass;
use crate::joint::Joint;
use crate::Real;

/// The desired load motion and its derivatives at one sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LoadReference<T> {
    /// `th_ld`, rad.
    pub theta: T,
    /// `th_ld'`, rad/s.
    pub velocity: T,
    /// `th_ld''`, rad/s^2.
    pub acceleration: T,
    /// `th_ld'''`, rad/s^3.
    pub jerk: T,
    /// `th_ld''''`, rad/s^4.
    pub snap: T,
}

impl<T: Real> LoadReference<T> {
    /// At rest at `theta` (rad).
    pub fn at_rest(theta: T) -> Self {
        LoadReference {
            theta,
            ..Default::default()
        }
    }

    /// `true` if every entry is finite.
    pub fn is_finite(&self) -> bool {
        crate::all_finite([
            self.theta,
            self.velocity,
            self.acceleration,
            self.jerk,
            self.snap,
        ])
    }
}

/// The motor reference F1 produces.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MotorReference<T> {
    /// `th_md`, rad.
    pub theta: T,
    /// `th_md'`, rad/s.
    pub velocity: T,
    /// `th_md''`, rad/s^2.
    pub acceleration: T,
}

/// F1's own parameter (the drive train's are the [`Joint`]'s).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "bake", derive(databake::Bake), databake(path = hafc_core::reference))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct ReferenceConfig<T> {
    /// Natural frequency of the `fhat_l` smoothing filter, Hz, positive and
    /// below a quarter of the sample rate.
    pub filter_hz: T,
}

/// Validated F1/F2 with the precomputed filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference<T> {
    joint: Joint<T>,
    filter: LowPass<T>,
}

/// F1's state: the filtered load friction and its held input.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ReferenceState<T> {
    /// Filter output `f`, N m (load side).
    pub f: T,
    /// Its derivative `f'`, N m/s.
    pub f_dot: T,
    /// Held input `fhat_l`, N m (set by [`Reference::hold_load_friction`]).
    pub input: T,
    /// Gain `r` applied to the filter's output (set with the input).
    pub gain: T,
}

impl<T: Real> ReferenceConfig<T> {
    /// Validates and precomputes for sample time `dt` (s) on `joint`.
    ///
    /// ```
    /// # use hafc_core::{joint::JointConfig, reference::ReferenceConfig, Error};
    /// let joint = JointConfig { n: 80.0, k_j: 4000.0, d_j: 0.0, j_m: 1e-4, j_l: 0.5 }
    ///     .try_build().unwrap();
    /// let c = ReferenceConfig { filter_hz: 300.0 };
    /// assert_eq!(c.try_build(1e-3, &joint), Err(Error::OutOfRange("reference.filter_hz: above a quarter of the sample rate")));
    /// ```
    pub fn try_build(&self, dt: T, joint: &Joint<T>) -> Result<Reference<T>, Error> {
        let dt = check::positive(dt, "dt")?;
        let filter = LowPass::try_new(
            self.filter_hz,
            dt,
            "reference.filter_hz",
            "reference.filter_hz: above a quarter of the sample rate",
        )?;
        Ok(Reference {
            joint: *joint,
            filter,
        })
    }
}

impl<T: Real> Reference<T> {
    /// The joint F1 and F2 work on.
    pub fn joint(&self) -> &Joint<T> {
        &self.joint
    }

    /// F1 (10) at this sample from the load reference and the filtered load
    /// friction; then the filter advances one sample on its held input.
    ///
    /// ```
    /// # use hafc_core::joint::JointConfig;
    /// # use hafc_core::reference::{LoadReference, ReferenceConfig, ReferenceState};
    /// let joint = JointConfig { n: 80.0f64, k_j: 4000.0, d_j: 0.0, j_m: 1e-4, j_l: 0.5 }
    ///     .try_build().unwrap();
    /// let f1 = ReferenceConfig { filter_hz: 5.0 }.try_build(1e-3, &joint).unwrap();
    /// let mut st = ReferenceState::default();
    /// let r = LoadReference { theta: 0.1, velocity: 0.0, acceleration: 2.0, jerk: 0.0, snap: 0.0 };
    /// // th_md = (80/4000)(0.5*2 + 0) + 80*0.1 = 0.02 + 8
    /// let m = f1.step(&mut st, &r);
    /// assert!((m.theta - 8.02).abs() < 1e-12 && (m.acceleration - 160.0).abs() < 1e-12);
    /// ```
    #[inline]
    pub fn step(&self, st: &mut ReferenceState<T>, r: &LoadReference<T>) -> MotorReference<T> {
        self.advance(st, r, self.joint.j_l(), None)
    }

    /// [`Self::step`] with the load inertia `j_l` (kg m^2) in place of the
    /// joint's (an estimated payload, [`crate::payload`]) and the payload's
    /// gravity torque `tau_g` (N m, load side) with its first two time
    /// derivatives added to the joint torque (9b).
    #[inline]
    pub fn step_with(
        &self,
        st: &mut ReferenceState<T>,
        r: &LoadReference<T>,
        j_l: T,
        tau_g: [T; 3],
    ) -> MotorReference<T> {
        self.advance(st, r, j_l, Some(tau_g))
    }

    /// [`Self::step_with`]; `None`: no gravity torque (none of its
    /// arithmetic either).
    #[inline(always)]
    fn advance(
        &self,
        st: &mut ReferenceState<T>,
        r: &LoadReference<T>,
        j_l: T,
        tau_g: Option<[T; 3]>,
    ) -> MotorReference<T> {
        let mut x = [st.f, st.f_dot];
        let f_ddot = self.filter.second_derivative(x, st.input);
        let g = st.gain;
        let j = &self.joint;
        let plus = |torque: T, i: usize| match tau_g {
            Some(t) => torque + t[i],
            None => torque,
        };
        // the joint torque Jl th_ld'' + r f (+ tau_g) and its derivatives,
        // through (10)
        let m = MotorReference {
            theta: j.motor_angle(r.theta, plus(j_l * r.acceleration + g * st.f, 0)),
            velocity: j.motor_angle(r.velocity, plus(j_l * r.jerk + g * st.f_dot, 1)),
            acceleration: j.motor_angle(r.acceleration, plus(j_l * r.snap + g * f_ddot, 2)),
        };
        self.filter.advance(&mut x, st.input);
        [st.f, st.f_dot] = x;
        m
    }

    /// Sets the filter's input `x` (N m, load side) from the next sample on,
    /// and the gain `r` its output takes in (10): F1 injects
    /// `fhat_l = r f` with `f` the smoothed `x`.
    #[inline]
    pub fn hold_load_friction(&self, st: &mut ReferenceState<T>, x: T, r: T) {
        st.input = x;
        st.gain = r;
    }

    /// The time the filter's step response takes to reach half way, s:
    /// `1.678 / w` (the root of `(1 + w t) e^{-w t} = 1/2`). A step of the
    /// input held one sample later is half way after `half_delay + dt`.
    pub fn half_delay(&self) -> T {
        self.filter.half_delay()
    }

    /// F2 (9): `u_ff = Jm th_md'' + (1/N) Jl a_l + Fhat`, where `a_l` is
    /// `th_ld''` or, with a load acceleration sensor, the measured `th_l''`.
    ///
    /// ```
    /// # use hafc_core::{joint::JointConfig, reference::ReferenceConfig};
    /// let joint = JointConfig { n: 80.0f64, k_j: 4000.0, d_j: 0.0, j_m: 1e-4, j_l: 0.8 }
    ///     .try_build().unwrap();
    /// let f = ReferenceConfig { filter_hz: 5.0 }.try_build(1e-3, &joint).unwrap();
    /// // 1e-4 * 100 + 0.8/80 * 2 + 0.3 = 0.01 + 0.02 + 0.3
    /// assert!((f.torque_feedforward(100.0, 2.0, 0.3) - 0.33).abs() < 1e-15);
    /// ```
    #[inline]
    pub fn torque_feedforward(&self, motor_accel: T, load_accel: T, f_hat: T) -> T {
        self.torque_feedforward_with(motor_accel, load_accel, f_hat, self.joint.j_l_over_n())
    }

    /// [`Self::torque_feedforward`] with `Jl/N` given as `j_l_over_n`
    /// (kg m^2, an estimated payload's, [`crate::payload`]).
    #[inline]
    pub fn torque_feedforward_with(
        &self,
        motor_accel: T,
        load_accel: T,
        f_hat: T,
        j_l_over_n: T,
    ) -> T {
        self.joint.j_m() * motor_accel + j_l_over_n * load_accel + f_hat
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn f1<T: Real>() -> Reference<T> {
        let joint = crate::joint::JointConfig {
            n: T::of(80.0),
            k_j: T::of(4000.0),
            d_j: T::zero(),
            j_m: T::of(1e-4),
            j_l: T::of(0.5),
        }
        .try_build()
        .unwrap();
        ReferenceConfig {
            filter_hz: T::of(5.0),
        }
        .try_build(T::of(1e-3), &joint)
        .unwrap()
    }

    /// A step in fhat_l gives a motor reference whose derivative is
    /// continuous (C1) and whose second derivative stays within
    /// (N/k_j) w^2 |step| (the filter's bound).
    fn smooth_at_switch_on<T: Real>(tol: f64) {
        let f = f1::<T>();
        let mut st = ReferenceState::default();
        let r = LoadReference::at_rest(T::zero());
        let step = 0.2; // N m
        let w = 2.0 * core::f64::consts::PI * 5.0;
        let bound = 80.0 / 4000.0 * w * w * step;
        let dt = 1e-3;
        let mut prev = f.step(&mut st, &r);
        f.hold_load_friction(&mut st, T::of(step), T::one());
        let mut max_dv = 0.0f64;
        for _ in 0..2000 {
            let m = f.step(&mut st, &r);
            assert!(m.acceleration.to_f64().abs() <= bound * (1.0 + tol));
            // velocity increments are O(dt): no jump
            max_dv = max_dv.max((m.velocity - prev.velocity).to_f64().abs());
            // derivative consistency: (theta(k) - theta(k-1))/dt ~ mean velocity
            let fd = (m.theta - prev.theta).to_f64() / dt;
            let mean = 0.5 * (m.velocity + prev.velocity).to_f64();
            assert!(
                (fd - mean).abs() <= 1e-3 * bound * dt + 1e-4,
                "{fd} vs {mean}"
            );
            prev = m;
        }
        assert!(max_dv <= bound * dt * 1.01, "velocity jumped by {max_dv}");
        // settles on the static offset N/k_j * step
        assert!((prev.theta.to_f64() - 80.0 / 4000.0 * step).abs() < 1e-6);
        // a gain scales the injected friction: 0.5 * step
        f.hold_load_friction(&mut st, T::of(step), T::of(0.5));
        let m = f.step(&mut st, &r);
        assert!((m.theta.to_f64() - 80.0 / 4000.0 * 0.5 * step).abs() < 1e-6);
    }

    /// The step response is half way after half_delay: (1 + w t) e^{-w t} = 1/2.
    #[test]
    fn half_delay_is_the_step_response_midpoint() {
        let f = f1::<f64>();
        let t = f.half_delay();
        let wt = 2.0 * core::f64::consts::PI * 5.0 * t;
        assert!(((1.0 + wt) * (-wt).exp() - 0.5).abs() < 1e-12, "{t}");
    }
    #[test]
    fn smooth_f32() {
        smooth_at_switch_on::<f32>(1e-4);
    }
    #[test]
    fn smooth_f64() {
        smooth_at_switch_on::<f64>(1e-9);
    }

    #[test]
    fn rejects_bad() {
        let joint = f1::<f64>().joint;
        assert!(ReferenceConfig { filter_hz: 5.0 }
            .try_build(1e-3, &joint)
            .is_ok());
        assert_eq!(
            ReferenceConfig { filter_hz: 0.0 }.try_build(1e-3, &joint),
            Err(Error::NonPositive("reference.filter_hz"))
        );
        assert_eq!(
            ReferenceConfig { filter_hz: 5.0 }.try_build(-1e-3, &joint),
            Err(Error::NonPositive("dt"))
        );
    }
}
