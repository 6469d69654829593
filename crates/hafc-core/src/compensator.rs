//! The whole compensator: F1 (10), F2 (9), `Cfb` (11), a friction
//! compensation scheme and, for the hybrid scheme, the load-side compensation
//! (28)-(29) under the supervisor of section 8. One [`Compensator::step`] per
//! sample and one [`Compensator::end_execution`] at the end of each
//! execution of the repeated task.
//!
//! # One sample
//! 1. F1 turns the load reference into `th_md, th_md', th_md''`.
//! 2. `e = th_m - th_md`; `e'` by differencing `e` itself (encoder and
//!    reference compared at the same instants), or `omega_m - th_md'` when
//!    the caller supplies a velocity measurement. `p = e' + k_s e`.
//! 3. The scheme's friction estimate `Fhat`: none, FF-C, FB-A (16)-(18) on the
//!    measured velocity, or FF-A (27) on `th_md'`.
//! 4. Hybrid in `q1`: `fhat_l` (28), `rhat_l` (29), handed to F1 for the next
//!    sample.
//! 5. `u_ff` by F2 (9), `u = clamp(u_ff + u_fb)` by (11).
//!
//! Adaptation of `Khat` runs in FB-A, FF-A and Hybrid's `q0`; it is undone
//! for a sample whose torque saturated (see [`crate::controller`]).
//!
//! # Non-finite measurements
//! - `theta_m`, the load reference, or a supplied `omega_m` non-finite: the
//!   sample is rejected. The state is left exactly as it was (only a counter
//!   of skipped samples advances, so the next velocity difference spans the
//!   gap), the output is zero torque with every term zero, and
//!   [`Flags::rejected`] is set. What a drive does with repeated rejections
//!   (brake, fault stop) is the firmware's decision.
//! - An optional input (`load_acceleration`, `theta_l_hat`) non-finite: it is
//!   ignored as if absent for that sample (load acceleration falls back to
//!   `th_ld''`; `rhat_l` holds), and [`Flags::ignored_input`] is set.
//! - Should any updated state or the torque be non-finite (e.g. overflow from
//!   absurd but finite inputs), the sample is rejected the same way: a
//!   non-finite value never enters the state.

use crate::controller::{Controller, ControllerConfig, ControllerState};
use crate::error::{check, Error};
use crate::feedforward::{Coulomb, FeedforwardState};
use crate::load_compensation::{LoadCompensation, LoadCompensationConfig, LoadCompensationState};
use crate::lugre::LuGreConfig;
use crate::observer::{FeedbackState, Observer, ObserverConfig};
use crate::reference::{LoadReference, MotorReference, Reference, ReferenceConfig, ReferenceState};
use crate::supervisor::{Mode, Supervisor, SupervisorConfig, SupervisorState, Transition};
use crate::Real;
use nalgebra::Vector3;

/// The five compensation schemes of the paper's comparison.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Scheme {
    /// No friction compensation (F1, F2 without `Fhat`, and `Cfb`).
    NoComp,
    /// Coulomb feedforward `Fchat sgn(th_md')`.
    FfC,
    /// Adaptive observer, feedback form (16)-(18).
    FbA,
    /// Adaptive observer, feedforward form (27).
    FfA,
    /// FF-A plus the supervisor, with load-side compensation in `q1`.
    Hybrid,
}

impl Scheme {
    /// All five, in the paper's order.
    pub const ALL: [Scheme; 5] = [
        Scheme::NoComp,
        Scheme::FfC,
        Scheme::FbA,
        Scheme::FfA,
        Scheme::Hybrid,
    ];

    /// The paper's name: `"No-Comp"`, `"FF-C"`, `"FB-A"`, `"FF-A"`, `"Hybrid"`.
    pub const fn name(self) -> &'static str {
        match self {
            Scheme::NoComp => "No-Comp",
            Scheme::FfC => "FF-C",
            Scheme::FbA => "FB-A",
            Scheme::FfA => "FF-A",
            Scheme::Hybrid => "Hybrid",
        }
    }
}

/// Which load acceleration F2 (9) uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LoadAcceleration {
    /// The desired `th_ld''` (the paper's experiments).
    #[default]
    Desired,
    /// The measured `th_l''` from [`Input::load_acceleration`] (Theorem 1);
    /// falls back to `th_ld''` for a sample without a valid measurement.
    Measured,
}

/// Complete configuration, in SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompensatorConfig<T> {
    /// Sample time, s.
    pub dt: T,
    /// Compensation scheme.
    pub scheme: Scheme,
    /// Drive-train nominal values for F1/F2.
    pub reference: ReferenceConfig<T>,
    /// Gains of (11) and the torque limit.
    pub controller: ControllerConfig<T>,
    /// The modified LuGre model (4)-(5).
    pub lugre: LuGreConfig<T>,
    /// Observer gains and initial parameters (FB-A, FF-A, Hybrid).
    pub observer: ObserverConfig<T>,
    /// FF-C's Coulomb level `Fchat`, N m.
    pub coulomb_fc: T,
    /// Load-side compensation (Hybrid).
    pub load: LoadCompensationConfig<T>,
    /// Supervisor threshold (Hybrid).
    pub supervisor: SupervisorConfig<T>,
    /// Acceleration used in (9).
    pub load_acceleration: LoadAcceleration,
}

impl<T: Real> CompensatorConfig<T> {
    /// The Theorem 1 setting: gains from `(h, k_s)` by (21) with the
    /// observer's `k_s`, `k_i = 0`, and the measured load acceleration in (9).
    pub fn theorem1(mut self, h: T) -> Self {
        self.controller = ControllerConfig::from_h_ks(
            h,
            self.observer.k_s,
            self.reference.j_m,
            T::zero(),
            self.controller.u_max,
        );
        self.load_acceleration = LoadAcceleration::Measured;
        self
    }

    /// Validates every block and precomputes the discrete coefficients.
    pub fn try_build(&self) -> Result<Compensator<T>, Error> {
        let dt = check::positive(self.dt, "dt")?;
        let lugre = self.lugre.try_build()?;
        let reference = self.reference.try_build(dt)?;
        Ok(Compensator {
            scheme: self.scheme,
            dt,
            reference,
            controller: self.controller.try_build(dt, self.reference.j_m)?,
            observer: self.observer.try_build(lugre, dt)?,
            coulomb: Coulomb::try_new(self.coulomb_fc)?,
            load: self.load.try_build(dt, self.reference.n)?,
            supervisor: self.supervisor.try_build()?,
            load_acceleration: self.load_acceleration,
        })
    }
}

/// Validated compensator: immutable, `Copy`; one instance can serve many
/// joints with one [`CompensatorState`] each.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Compensator<T> {
    scheme: Scheme,
    dt: T,
    reference: Reference<T>,
    controller: Controller<T>,
    observer: Observer<T>,
    coulomb: Coulomb<T>,
    load: LoadCompensation<T>,
    supervisor: Supervisor<T>,
    load_acceleration: LoadAcceleration,
}

/// Everything the compensator remembers between samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompensatorState<T> {
    /// F1's load-friction filter.
    pub reference: ReferenceState<T>,
    /// Integrator of (11).
    pub controller: ControllerState<T>,
    /// FB-A observer.
    pub feedback: FeedbackState<T>,
    /// FF-A observer (also Hybrid).
    pub feedforward: FeedforwardState<T>,
    /// Load-side compensation.
    pub load: LoadCompensationState<T>,
    /// Supervisor.
    pub supervisor: SupervisorState<T>,
    /// `e` and `th_m` of the last accepted sample; `None` before the first.
    pub last: Option<(T, T)>,
    /// Samples rejected since the last accepted one.
    pub skipped: u32,
}

/// Measurements and reference for one sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Input<T> {
    /// Motor encoder angle `th_m`, rad (motor side).
    pub theta_m: T,
    /// Measured motor velocity, rad/s, if the drive has one; else `e'` and
    /// `th_m'` come from differencing.
    pub omega_m: Option<T>,
    /// Desired load motion at this sample.
    pub reference: LoadReference<T>,
    /// Measured load acceleration `th_l''`, rad/s^2, for
    /// [`LoadAcceleration::Measured`].
    pub load_acceleration: Option<T>,
    /// Estimated load angle `thhat_l`, rad, for (29).
    pub theta_l_hat: Option<T>,
}

/// Conditions of one sample; see the [module documentation](self).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Flags {
    /// The torque was clamped at `u_max`; adaptation was undone for the sample.
    pub saturated: bool,
    /// The sample was rejected (non-finite essential input or result); `u = 0`.
    pub rejected: bool,
    /// A non-finite optional input was ignored.
    pub ignored_input: bool,
}

/// Every term of one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Output<T> {
    /// Torque command `u`, N m.
    pub u: T,
    /// Feedforward `u_ff` of (9), N m.
    pub u_ff: T,
    /// Feedback `u_fb` of (11) (before clamping), N m.
    pub u_fb: T,
    /// Friction estimate `Fhat`, N m (motor side).
    pub f_hat: T,
    /// Load friction estimate `fhat_l` of (28), N m (load side).
    pub f_hat_l: T,
    /// `rhat_l` after the sample.
    pub r_hat_l: T,
    /// `ehat_l = thhat_l - th_ld`, rad.
    pub e_l_hat: T,
    /// `Khat` after the sample (of the scheme's observer; initial value for
    /// the non-adaptive schemes).
    pub k_hat: Vector3<T>,
    /// Internal-state estimates after the sample: `[zhat0, zhat1, zhat_d]`, rad.
    pub z_hat: [T; 3],
    /// Sliding variable `p = e' + k_s e`, rad/s.
    pub p: T,
    /// Motor error `e = th_m - th_md`, rad.
    pub e: T,
    /// `e'`, rad/s.
    pub e_dot: T,
    /// Motor velocity used, rad/s.
    pub omega_m: T,
    /// The motor reference of F1.
    pub motor_reference: MotorReference<T>,
    /// Supervisor state during the sample.
    pub mode: Mode,
    /// Conditions of the sample.
    pub flags: Flags,
}

impl<T: Real> Output<T> {
    fn rejected(st: &CompensatorState<T>, k_hat: Vector3<T>, flags: Flags) -> Self {
        Output {
            u: T::zero(),
            u_ff: T::zero(),
            u_fb: T::zero(),
            f_hat: T::zero(),
            f_hat_l: T::zero(),
            r_hat_l: st.load.r_hat,
            e_l_hat: T::zero(),
            k_hat,
            z_hat: [st.feedback.z0, st.feedback.z1, st.feedforward.z_d],
            p: T::zero(),
            e: T::zero(),
            e_dot: T::zero(),
            omega_m: T::zero(),
            motor_reference: MotorReference::default(),
            mode: st.supervisor.mode,
            flags: Flags {
                rejected: true,
                ..flags
            },
        }
    }
}

fn valid<T: Real>(x: Option<T>, ignored: &mut bool) -> Option<T> {
    match x {
        Some(v) if v.finite() => Some(v),
        Some(_) => {
            *ignored = true;
            None
        }
        None => None,
    }
}

impl<T: Real> CompensatorState<T> {
    fn is_finite(&self) -> bool {
        let v3 = |k: &Vector3<T>| k.iter().all(|x| x.finite());
        v3(&self.feedback.k_hat)
            && v3(&self.feedforward.k_hat)
            && self.feedback.z0.finite()
            && self.feedback.z1.finite()
            && self.feedforward.z_d.finite()
            && self.controller.integral.finite()
            && self.reference.f.finite()
            && self.reference.f_dot.finite()
            && self.reference.input.finite()
            && self.load.r_hat.finite()
            && self.supervisor.sum_sq.finite()
    }
}

impl<T: Real> Compensator<T> {
    /// The configured scheme.
    pub fn scheme(&self) -> Scheme {
        self.scheme
    }

    /// Sample time, s.
    pub fn dt(&self) -> T {
        self.dt
    }

    /// The observer (gains, friction model) in use.
    pub fn observer(&self) -> &Observer<T> {
        &self.observer
    }

    /// F1/F2 in use.
    pub fn reference(&self) -> &Reference<T> {
        &self.reference
    }

    /// The state at start-up: at rest, `Khat(0)` from the configuration,
    /// supervisor in `q0`.
    pub fn state(&self) -> CompensatorState<T> {
        CompensatorState {
            reference: ReferenceState::default(),
            controller: ControllerState::default(),
            feedback: self.observer.feedback_state(),
            feedforward: self.observer.feedforward_state(),
            load: self.load.state(),
            supervisor: SupervisorState::default(),
            last: None,
            skipped: 0,
        }
    }

    fn k_hat(&self, st: &CompensatorState<T>) -> Vector3<T> {
        match self.scheme {
            Scheme::FbA => st.feedback.k_hat,
            Scheme::FfA | Scheme::Hybrid => st.feedforward.k_hat,
            Scheme::NoComp | Scheme::FfC => self.observer.k_initial(),
        }
    }

    /// One sample: the torque command and every term behind it.
    pub fn step(&self, st: &mut CompensatorState<T>, input: &Input<T>) -> Output<T> {
        let mut flags = Flags::default();
        let omega_m = valid(input.omega_m, &mut flags.ignored_input);
        if input.omega_m.is_some() && omega_m.is_none()
            || !input.theta_m.finite()
            || !input.reference.is_finite()
        {
            flags.ignored_input = false;
            st.skipped = st.skipped.saturating_add(1);
            return Output::rejected(st, self.k_hat(st), flags);
        }
        let load_accel = valid(input.load_acceleration, &mut flags.ignored_input);
        let theta_l_hat = valid(input.theta_l_hat, &mut flags.ignored_input);

        let mut next = *st;
        let r = &input.reference;
        let m = self.reference.step(&mut next.reference, r);
        let e = input.theta_m - m.theta;
        let span = self.dt * T::of(f64::from(st.skipped) + 1.0);
        let (e_dot, v) = match (omega_m, st.last) {
            (Some(w), _) => (w - m.velocity, w),
            (None, Some((e0, th0))) => ((e - e0) / span, (input.theta_m - th0) / span),
            (None, None) => (T::zero(), T::zero()),
        };
        let p = self.observer.sliding(e, e_dot);
        let mode = match self.scheme {
            Scheme::Hybrid => st.supervisor.mode,
            _ => Mode::Q0,
        };
        let adapt = mode == Mode::Q0;
        let f_hat = match self.scheme {
            Scheme::NoComp => T::zero(),
            Scheme::FfC => self.coulomb.f_hat(m.velocity),
            Scheme::FbA => {
                self.observer
                    .step_feedback(&mut next.feedback, v, p, adapt)
                    .f_hat
            }
            Scheme::FfA | Scheme::Hybrid => {
                self.observer
                    .step_feedforward(&mut next.feedforward, m.velocity, p, adapt)
                    .f_hat
            }
        };
        let lc = self.load.step(
            &mut next.load,
            f_hat,
            theta_l_hat,
            r.theta,
            self.scheme == Scheme::Hybrid && mode == Mode::Q1,
        );
        self.reference
            .hold_load_friction(&mut next.reference, lc.f_hat_l);
        let a_l = match self.load_acceleration {
            LoadAcceleration::Desired => r.acceleration,
            LoadAcceleration::Measured => load_accel.unwrap_or(r.acceleration),
        };
        let u_ff = self
            .reference
            .torque_feedforward(m.acceleration, a_l, f_hat);
        let c = self.controller.step(&mut next.controller, e, e_dot, u_ff);
        if c.saturated {
            next.feedback.k_hat = st.feedback.k_hat;
            next.feedforward.k_hat = st.feedforward.k_hat;
        }
        self.supervisor.accumulate(&mut next.supervisor, e);
        next.last = Some((e, input.theta_m));
        next.skipped = 0;
        flags.saturated = c.saturated;

        if !(next.is_finite() && c.u.finite() && u_ff.finite() && p.finite()) {
            st.skipped = st.skipped.saturating_add(1);
            return Output::rejected(st, self.k_hat(st), flags);
        }
        *st = next;
        Output {
            u: c.u,
            u_ff,
            u_fb: c.u_fb,
            f_hat,
            f_hat_l: lc.f_hat_l,
            r_hat_l: st.load.r_hat,
            e_l_hat: lc.e_l_hat,
            k_hat: self.k_hat(st),
            z_hat: [st.feedback.z0, st.feedback.z1, st.feedforward.z_d],
            p,
            e,
            e_dot,
            omega_m: v,
            motor_reference: m,
            mode,
            flags,
        }
    }

    /// Ends an execution of the repeated task: `Theta_m,k` (30) and the
    /// supervisor's decision. Only the Hybrid scheme acts on the mode; the
    /// others report `Theta_m,k` and stay in `q0`.
    pub fn end_execution(&self, st: &mut CompensatorState<T>) -> Transition<T> {
        let mut t = self.supervisor.end_execution(&mut st.supervisor);
        if self.scheme != Scheme::Hybrid {
            st.supervisor.mode = Mode::Q0;
            t.to = Mode::Q0;
        }
        t
    }
}
