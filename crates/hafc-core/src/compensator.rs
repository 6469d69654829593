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
//! 3. The scheme's friction estimate `Fhat`: none, FF-C or FF-S (the static
//!    map (31)) on `th_md'`, the disturbance observer's estimate on the
//!    measured velocity and the last torque (DOB), FB-A (16)-(18) on the
//!    measured velocity, or FF-A (27) on `th_md'`.
//! 4. Hybrid in `q1`: `fhat_l` (28), `rhat_l` (29), handed to F1 for the next
//!    sample (in the anticipating form, along the motion ahead).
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
use crate::dob::{Dob, DobConfig, DobState};
use crate::error::{check, Error};
use crate::feedforward::{Coulomb, FeedforwardState, StaticMap};
use crate::joint::{Joint, JointConfig};
use crate::load_compensation::{
    LoadCompensation, LoadCompensationConfig, LoadCompensationState, LoadForm, LoadInput,
};
use crate::lugre::LuGreConfig;
use crate::observer::{FeedbackState, Observer, ObserverConfig};
use crate::reference::{LoadReference, MotorReference, Reference, ReferenceConfig, ReferenceState};
use crate::supervisor::{Mode, Supervisor, SupervisorConfig, SupervisorState, Transition};
use crate::Real;
use nalgebra::Vector3;

/// The compensation schemes: the paper's five and two industrial baselines.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Scheme {
    /// No friction compensation (F1, F2 without `Fhat`, and `Cfb`).
    NoComp,
    /// Coulomb feedforward `Fchat sgn(th_md')`.
    FfC,
    /// The identified static map (31) on `th_md'` as torque feedforward (a
    /// drive's friction table; [`crate::feedforward::StaticMap`]).
    FfS,
    /// A motor-side disturbance observer, its estimate fed back as torque
    /// ([`crate::dob`]).
    Dob,
    /// Adaptive observer, feedback form (16)-(18).
    FbA,
    /// Adaptive observer, feedforward form (27).
    FfA,
    /// FF-A plus the supervisor, with load-side compensation in `q1`.
    Hybrid,
}

impl Scheme {
    /// All seven: the baselines, then the paper's adaptive schemes in its
    /// order.
    pub const ALL: [Scheme; 7] = [
        Scheme::NoComp,
        Scheme::FfC,
        Scheme::FfS,
        Scheme::Dob,
        Scheme::FbA,
        Scheme::FfA,
        Scheme::Hybrid,
    ];

    /// The name: `"No-Comp"`, `"FF-C"`, `"FF-S"`, `"DOB"`, `"FB-A"`, `"FF-A"`,
    /// `"Hybrid"`.
    pub const fn name(self) -> &'static str {
        match self {
            Scheme::NoComp => "No-Comp",
            Scheme::FfC => "FF-C",
            Scheme::FfS => "FF-S",
            Scheme::Dob => "DOB",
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
    /// The joint's nominal parameters (F1/F2, the controller's and DOB's
    /// motor inertia, and, in an [`crate::AxisConfig`], the load estimator).
    pub joint: JointConfig<T>,
    /// F1's load-friction filter.
    pub reference: ReferenceConfig<T>,
    /// Gains of (11) and the torque limit.
    pub controller: ControllerConfig<T>,
    /// The modified LuGre model (4)-(5).
    pub lugre: LuGreConfig<T>,
    /// Observer gains and initial parameters (FB-A, FF-A, Hybrid).
    pub observer: ObserverConfig<T>,
    /// FF-C's Coulomb level `Fchat`, N m.
    pub coulomb_fc: T,
    /// FF-S's viscous coefficient `sigma2` of (31), N m s/rad (its `Fc`,
    /// `Fs`, `vs` are the friction model's).
    pub static_sigma2: T,
    /// The disturbance observer (DOB; validated only for that scheme).
    pub dob: DobConfig<T>,
    /// Load-side compensation (Hybrid).
    pub load: LoadCompensationConfig<T>,
    /// Supervisor rule (Hybrid).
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
            self.joint.j_m,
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
        let joint = self.joint.try_build()?;
        let reference = self.reference.try_build(dt, &joint)?;
        let controller = self.controller.try_build(dt, joint.j_m())?;
        let dob = match self.scheme {
            Scheme::Dob => Some(self.dob.try_build(dt, joint.j_m(), &controller)?),
            _ => None,
        };
        Ok(Compensator {
            scheme: self.scheme,
            dt,
            reference,
            controller,
            observer: self.observer.try_build(lugre, dt)?,
            coulomb: Coulomb::try_new(self.coulomb_fc)?,
            static_map: StaticMap::try_new(self.static_sigma2)?,
            dob,
            load: self.load.try_build(dt, joint.n())?,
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
    static_map: StaticMap<T>,
    dob: Option<Dob<T>>,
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
    /// Disturbance observer (DOB).
    pub dob: DobState<T>,
    /// `e` and `th_m` of the last accepted sample; `None` before the first.
    pub last: Option<(T, T)>,
    /// Samples rejected since the last accepted one.
    pub skipped: u32,
    /// Torque limit in effect, N m: `u_max` unless the drive derates it
    /// ([`Compensator::set_torque_limit`]).
    pub u_limit: T,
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
    /// The desired load velocity a lead ahead, `th_ld'(t + tau)` with
    /// `tau` = [`Compensator::lead_time`], rad/s: the anticipating load
    /// compensation's preview (without it, the lead is zero).
    pub load_velocity_ahead: Option<T>,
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

#[cfg(test)]
impl<T: Real> CompensatorState<T> {
    /// Every value of the state finite (what the tests check after a step).
    fn is_finite(&self) -> bool {
        let (b, f) = (&self.feedback.k_hat, &self.feedforward.k_hat);
        crate::all_finite([
            b[0],
            b[1],
            b[2],
            f[0],
            f[1],
            f[2],
            self.feedback.z0,
            self.feedback.z1,
            self.feedforward.z_d,
            self.controller.integral,
            self.reference.f,
            self.reference.f_dot,
            self.reference.input,
            self.reference.gain,
            self.load.r_hat,
            self.load.z_ahead,
            self.dob.velocity[0],
            self.dob.velocity[1],
            self.dob.torque[0],
            self.dob.torque[1],
            self.dob.u_last,
            self.supervisor.sum_sq,
        ])
    }
}

/// The scheme's own state as one sample advanced it, not yet committed.
enum Advanced<T> {
    /// The scheme keeps no state of its own (No-Comp, FF-C, FF-S).
    Nothing,
    /// FB-A's observer.
    Feedback(FeedbackState<T>),
    /// FF-A's observer (also Hybrid's).
    Feedforward(FeedforwardState<T>),
    /// The disturbance observer.
    Dob(DobState<T>),
}

impl<T: Real> Advanced<T> {
    /// A saturated sample: the adaptation of `Khat` is undone.
    fn keep_k_hat(&mut self, st: &CompensatorState<T>) {
        match self {
            Advanced::Feedback(s) => s.k_hat = st.feedback.k_hat,
            Advanced::Feedforward(s) => s.k_hat = st.feedforward.k_hat,
            Advanced::Nothing | Advanced::Dob(_) => {}
        }
    }

    fn is_finite(&self) -> bool {
        match self {
            Advanced::Nothing => true,
            Advanced::Feedback(s) => {
                crate::all_finite([s.k_hat[0], s.k_hat[1], s.k_hat[2], s.z0, s.z1])
            }
            Advanced::Feedforward(s) => {
                crate::all_finite([s.k_hat[0], s.k_hat[1], s.k_hat[2], s.z_d])
            }
            Advanced::Dob(s) => {
                crate::all_finite([s.velocity[0], s.velocity[1], s.torque[0], s.torque[1]])
            }
        }
    }

    fn commit(self, st: &mut CompensatorState<T>) {
        match self {
            Advanced::Nothing => {}
            Advanced::Feedback(s) => st.feedback = s,
            Advanced::Feedforward(s) => st.feedforward = s,
            Advanced::Dob(s) => st.dob = s,
        }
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

    /// The joint F1/F2 use, which an axis's load estimator shares.
    pub fn joint(&self) -> &Joint<T> {
        self.reference.joint()
    }

    /// The feedback law (11) in use.
    pub fn controller(&self) -> &Controller<T> {
        &self.controller
    }

    /// The load-side compensation (28)-(29) in use.
    pub fn load_compensation(&self) -> &LoadCompensation<T> {
        &self.load
    }

    /// The supervisor in use.
    pub fn supervisor(&self) -> &Supervisor<T> {
        &self.supervisor
    }

    /// The anticipating form's friction ahead: the nominal friction (7) with
    /// `k_hat` along the desired motor motion at the load velocity `v_ahead`
    /// a lead ahead ([`Self::lead_time`]), or at the sample's desired load
    /// velocity `velocity` where none is given; advances its bristle state
    /// `z_ahead`.
    #[inline]
    pub fn friction_ahead(
        &self,
        k_hat: &Vector3<T>,
        z_ahead: &mut T,
        v_ahead: Option<T>,
        velocity: T,
    ) -> T {
        let v = self.reference.joint().n() * v_ahead.unwrap_or(velocity);
        self.observer.nominal_friction(k_hat, z_ahead, v)
    }

    /// Hybrid with the anticipating load compensation.
    fn anticipates(&self) -> bool {
        self.scheme == Scheme::Hybrid && self.load.form() == LoadForm::Anticipating
    }

    /// The lead `tau` (s) at which [`Input::load_velocity_ahead`] is wanted:
    /// F1's half delay plus one sample for the anticipating load
    /// compensation ([`crate::load_compensation`]), 0 otherwise.
    pub fn lead_time(&self) -> T {
        if self.anticipates() {
            self.reference.half_delay() + self.dt
        } else {
            T::zero()
        }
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
            dob: DobState::default(),
            last: None,
            skipped: 0,
            u_limit: self.controller.u_max(),
        }
    }

    /// Sets the torque limit in effect from the next sample on, N m: a drive
    /// derating its current (temperature, supply voltage, a fault) tells the
    /// compensator, so that the command stays within what the amplifier
    /// delivers and adaptation pauses on the samples that reach it (see
    /// [`crate::controller`]). The limit is clamped to `[0, u_max]`; a
    /// non-finite value is ignored. Returns the limit in effect.
    ///
    /// ```
    /// # fn demo(c: &hafc_core::Compensator<f64>) {
    /// let mut st = c.state();
    /// let u_max = c.controller().u_max();
    /// assert_eq!(c.set_torque_limit(&mut st, 0.6 * u_max), 0.6 * u_max);
    /// assert_eq!(c.set_torque_limit(&mut st, f64::NAN), 0.6 * u_max);
    /// assert_eq!(c.set_torque_limit(&mut st, 10.0 * u_max), u_max);
    /// # }
    /// ```
    pub fn set_torque_limit(&self, st: &mut CompensatorState<T>, limit: T) -> T {
        if limit.finite() {
            st.u_limit = limit.clamp(T::zero(), self.controller.u_max());
        }
        st.u_limit
    }

    fn k_hat(&self, st: &CompensatorState<T>) -> Vector3<T> {
        match self.scheme {
            Scheme::FbA => st.feedback.k_hat,
            Scheme::FfA | Scheme::Hybrid => st.feedforward.k_hat,
            Scheme::NoComp | Scheme::FfC | Scheme::FfS | Scheme::Dob => self.observer.k_initial(),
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
        let v_ahead = valid(input.load_velocity_ahead, &mut flags.ignored_input);

        // The sample advances copies of the states it changes, checks the
        // values it computed, and commits them only if all are finite: a
        // rejected sample leaves `st` as it was without copying the whole
        // state twice or scanning what it did not touch.
        let r = &input.reference;
        let mut reference = st.reference;
        let m = self.reference.step(&mut reference, r);
        let e = input.theta_m - m.theta;
        let span = self.dt * T::of_u32(st.skipped.saturating_add(1));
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
        let (f_hat, mut advanced) = match self.scheme {
            Scheme::NoComp => (T::zero(), Advanced::Nothing),
            Scheme::FfC => (self.coulomb.f_hat(m.velocity), Advanced::Nothing),
            Scheme::FfS => (
                self.static_map.f_hat(self.observer.lugre(), m.velocity),
                Advanced::Nothing,
            ),
            Scheme::Dob => match &self.dob {
                Some(d) => {
                    let mut s = st.dob;
                    (d.estimate(&mut s, v), Advanced::Dob(s))
                }
                None => (T::zero(), Advanced::Nothing),
            },
            Scheme::FbA => {
                let mut s = st.feedback;
                let f = self.observer.step_feedback(&mut s, v, p, adapt).f_hat;
                (f, Advanced::Feedback(s))
            }
            Scheme::FfA | Scheme::Hybrid => {
                let mut s = st.feedforward;
                let f = self
                    .observer
                    .step_feedforward(&mut s, m.velocity, p, adapt)
                    .f_hat;
                (f, Advanced::Feedforward(s))
            }
        };
        let mut load = st.load;
        let f_ahead = if self.anticipates() {
            self.friction_ahead(
                &st.feedforward.k_hat,
                &mut load.z_ahead,
                v_ahead,
                r.velocity,
            )
        } else {
            T::zero()
        };
        let lc = self.load.step(
            &mut load,
            &LoadInput {
                f_hat,
                f_ahead,
                f_smoothed: st.reference.f,
                theta_l_hat,
                theta_ld: r.theta,
                active: self.scheme == Scheme::Hybrid && mode == Mode::Q1,
            },
        );
        self.reference
            .hold_load_friction(&mut reference, lc.filter_input, lc.filter_gain);
        let a_l = match self.load_acceleration {
            LoadAcceleration::Desired => r.acceleration,
            LoadAcceleration::Measured => load_accel.unwrap_or(r.acceleration),
        };
        let u_ff = self
            .reference
            .torque_feedforward(m.acceleration, a_l, f_hat);
        let mut controller = st.controller;
        let c = self
            .controller
            .step(&mut controller, e, e_dot, u_ff, st.u_limit);
        if c.saturated {
            advanced.keep_k_hat(st);
        }
        let mut supervisor = st.supervisor;
        self.supervisor.accumulate(&mut supervisor, e);
        flags.saturated = c.saturated;

        let computed = crate::all_finite([
            reference.f,
            reference.f_dot,
            reference.input,
            reference.gain,
            controller.integral,
            load.r_hat,
            load.z_ahead,
            supervisor.sum_sq,
            c.u,
            u_ff,
            p,
        ]);
        if !(computed && advanced.is_finite()) {
            st.skipped = st.skipped.saturating_add(1);
            return Output::rejected(st, self.k_hat(st), flags);
        }
        st.reference = reference;
        st.controller = controller;
        st.load = load;
        st.supervisor = supervisor;
        advanced.commit(st);
        st.dob.u_last = c.u;
        st.last = Some((e, input.theta_m));
        st.skipped = 0;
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

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::lugre::Sigma;
    use proptest::prelude::*;

    /// A paper-like configuration for the unit tests.
    pub(crate) fn config<T: Real>(scheme: Scheme) -> CompensatorConfig<T> {
        CompensatorConfig {
            dt: T::of(1e-3),
            scheme,
            joint: JointConfig {
                n: T::of(80.0),
                k_j: T::of(6000.0),
                d_j: T::of(8.0),
                j_m: T::of(1e-4),
                j_l: T::of(1.27),
            },
            reference: ReferenceConfig {
                filter_hz: T::of(5.0),
            },
            controller: ControllerConfig {
                k_p: T::of(40.0),
                k_v: T::of(0.03),
                k_i: T::of(0.3),
                u_max: T::of(2.5),
            },
            lugre: LuGreConfig {
                beta: T::of(1e3),
                fc: T::of(0.08),
                fs: T::of(0.12),
                vs: T::of(5.0),
            },
            observer: ObserverConfig {
                gamma: [T::of(1e-2), T::of(1e5), T::of(1.0)],
                gamma3: T::of(0.01),
                gamma4: T::of(0.01),
                k_s: T::of(40.0),
                initial: Sigma {
                    sigma0: T::of(500.0),
                    sigma1: T::of(0.005),
                    sigma2: T::of(1e-4),
                },
            },
            coulomb_fc: T::of(0.04),
            static_sigma2: T::of(2e-4),
            dob: DobConfig {
                bandwidth_hz: T::of(20.0),
                inertia: T::of(3e-4),
            },
            load: LoadCompensationConfig {
                gamma_rl: T::of(1e4),
                r_l_initial: T::of(1.0),
                form: LoadForm::Paper,
            },
            supervisor: SupervisorConfig::recommended(),
            load_acceleration: LoadAcceleration::Desired,
        }
    }

    fn moving(t: f64) -> LoadReference<f64> {
        LoadReference {
            theta: 0.1 * t,
            velocity: 0.1,
            ..Default::default()
        }
    }

    fn input<T: Real>(theta_m: f64, t: f64) -> Input<T> {
        let r = moving(t);
        Input {
            theta_m: T::of(theta_m),
            reference: LoadReference {
                theta: T::of(r.theta),
                velocity: T::of(r.velocity),
                ..Default::default()
            },
            theta_l_hat: Some(T::of(r.theta - 1e-4)),
            ..Default::default()
        }
    }

    fn nonfinite_policy<T: Real>() {
        for scheme in Scheme::ALL {
            let c = config::<T>(scheme).try_build().unwrap();
            let mut st = c.state();
            for k in 0..10 {
                c.step(
                    &mut st,
                    &input(80.0 * 0.1 * k as f64 * 1e-3, k as f64 * 1e-3),
                );
            }
            let before = st;
            for bad in [
                T::of(f64::NAN),
                T::of(f64::INFINITY),
                T::of(f64::NEG_INFINITY),
            ] {
                let mut i = input::<T>(0.0, 0.01);
                i.theta_m = bad;
                let o = c.step(&mut st, &i);
                assert!(o.flags.rejected && o.u == T::zero(), "{}", scheme.name());
                let mut i = input::<T>(0.0, 0.01);
                i.reference.jerk = bad;
                assert!(c.step(&mut st, &i).flags.rejected);
                let mut i = input::<T>(0.0, 0.01);
                i.omega_m = Some(bad);
                assert!(c.step(&mut st, &i).flags.rejected);
            }
            // nothing but the skip counter moved
            assert_eq!(st.skipped, 9);
            st.skipped = 0;
            assert_eq!(st, before, "{}", scheme.name());
            // optional inputs: ignored, flagged, state stays finite
            let mut i = input::<T>(80.0 * 0.1 * 0.011, 0.011);
            i.theta_l_hat = Some(T::of(f64::NAN));
            i.load_acceleration = Some(T::of(f64::INFINITY));
            let o = c.step(&mut st, &i);
            assert!(o.flags.ignored_input && !o.flags.rejected && o.u.finite());
            // the velocity difference spans the rejected samples: after nine
            // skipped samples it divides by 10 dt
            let mut st2 = before;
            st2.skipped = 9;
            let o = c.step(&mut st2, &input(80.0 * 0.1 * 0.019, 0.019));
            let want = (80.0 * 0.1 * 0.019 - 80.0 * 0.1 * 0.009) / 0.01;
            assert!(
                (o.omega_m.to_f64() - want).abs() < 1e-3 * want,
                "{:?}",
                o.omega_m
            );
        }
    }
    #[test]
    fn nonfinite_f32() {
        nonfinite_policy::<f32>();
    }
    #[test]
    fn nonfinite_f64() {
        nonfinite_policy::<f64>();
    }

    fn theorem1_setting<T: Real>(tol: f64) {
        let c = config::<T>(Scheme::FbA).theorem1(T::of(0.02));
        // (21): k_v = 1e-4 * 40 + 0.02 = 0.024, k_p = 0.02 * 40 / 0.024
        assert!((c.controller.k_v.to_f64() - 0.024).abs() < tol);
        assert!((c.controller.k_p.to_f64() - 0.8 / 0.024).abs() < tol * 1e3);
        assert_eq!(c.controller.k_i, T::zero());
        assert_eq!(c.load_acceleration, LoadAcceleration::Measured);
        // the measured acceleration is used in (9): u_ff differs by Jl/N (a - a_d)
        let comp = c.try_build().unwrap();
        let mut st = comp.state();
        let mut i = input::<T>(0.0, 0.0);
        let mut copy = st;
        let a = comp.step(&mut copy, &i).u_ff;
        i.load_acceleration = Some(T::of(2.0));
        let b = comp.step(&mut st, &i).u_ff;
        assert!(((b - a).to_f64() - 1.27 / 80.0 * 2.0).abs() < tol);
    }
    #[test]
    fn theorem1_setting_f32() {
        theorem1_setting::<f32>(1e-6);
    }
    #[test]
    fn theorem1_setting_f64() {
        theorem1_setting::<f64>(1e-12);
    }

    fn hybrid_switches_load_compensation<T: Real>() {
        let c = config::<T>(Scheme::Hybrid).try_build().unwrap();
        let mut st = c.state();
        let o = c.step(&mut st, &input(0.0, 0.0));
        assert_eq!((o.mode, o.f_hat_l), (Mode::Q0, T::zero()));
        st.supervisor.mode = Mode::Q1;
        let k_before = st.feedforward.k_hat;
        let o = c.step(&mut st, &input(0.0, 1e-3));
        // q1: Khat frozen; fhat_l = rhat_l Fhat with rhat_l(0) = 1
        assert_eq!(st.feedforward.k_hat, k_before);
        assert!(o.f_hat_l == o.f_hat && o.f_hat != T::zero());
        // and F1 will smooth it in from the next sample
        assert_eq!(st.reference.input, o.f_hat_l);
        // other schemes ignore the supervisor
        let c = config::<T>(Scheme::FfA).try_build().unwrap();
        let mut st = c.state();
        st.supervisor.mode = Mode::Q1;
        let o = c.step(&mut st, &input(0.0, 0.0));
        assert_eq!((o.mode, o.f_hat_l), (Mode::Q0, T::zero()));
        assert_eq!(c.end_execution(&mut st).to, Mode::Q0);
    }
    #[test]
    fn hybrid_switches_f32() {
        hybrid_switches_load_compensation::<f32>();
    }
    #[test]
    fn hybrid_switches_f64() {
        hybrid_switches_load_compensation::<f64>();
    }

    #[test]
    fn rejects_invalid_config() {
        let ok = config::<f64>(Scheme::Hybrid);
        assert!(ok.try_build().is_ok());
        let mut c = ok;
        c.dt = 0.0;
        assert_eq!(c.try_build().err(), Some(Error::NonPositive("dt")));
        let mut c = ok;
        c.lugre.fs = 0.01;
        assert_eq!(
            c.try_build().err(),
            Some(Error::OutOfRange("lugre: fs < fc"))
        );
        let mut c = ok;
        c.controller.k_v = 1.0;
        assert_eq!(
            c.try_build().err(),
            Some(Error::Unstable("controller: sampled loop on jm"))
        );
        let mut c = ok;
        c.coulomb_fc = f64::NAN;
        assert_eq!(c.try_build().err(), Some(Error::NonFinite("coulomb_fc")));
    }

    proptest! {
        /// Any finite input gives a finite output, for every scheme, in f32
        /// and f64: either a finite torque or a rejection with u = 0.
        #[test]
        fn finite_in_finite_out(
            samples in proptest::collection::vec(
                (-1e6f64..1e6, -1e3f64..1e3, -1e4f64..1e4, -1e6f64..1e6, proptest::option::of(-1e3f64..1e3)),
                1..40),
            scheme in 0usize..Scheme::ALL.len(),
        ) {
            let scheme = Scheme::ALL[scheme];
            let c64 = config::<f64>(scheme).try_build().unwrap();
            let c32 = config::<f32>(scheme).try_build().unwrap();
            let (mut s64, mut s32) = (c64.state(), c32.state());
            for (th, v, a, j, thl) in samples {
                let i = Input {
                    theta_m: th,
                    omega_m: None,
                    reference: LoadReference { theta: th / 80.0, velocity: v, acceleration: a, jerk: j, snap: -j },
                    load_acceleration: Some(a),
                    theta_l_hat: thl,
                    load_velocity_ahead: None,
                };
                let o = c64.step(&mut s64, &i);
                prop_assert!(o.u.is_finite() && o.u.abs() <= 2.5);
                prop_assert!(s64.is_finite());
                let i32 = Input {
                    theta_m: th as f32,
                    omega_m: None,
                    reference: LoadReference { theta: (th / 80.0) as f32, velocity: v as f32,
                        acceleration: a as f32, jerk: j as f32, snap: -j as f32 },
                    load_acceleration: Some(a as f32),
                    theta_l_hat: thl.map(|x| x as f32),
                    load_velocity_ahead: None,
                };
                let o = c32.step(&mut s32, &i32);
                prop_assert!(o.u.is_finite() && o.u.abs() <= 2.5);
                prop_assert!(s32.is_finite());
            }
        }

        /// Invalid configurations are always rejected.
        #[test]
        fn invalid_always_rejected(field in 0usize..8, bad in prop_oneof![
            Just(f64::NAN), Just(f64::INFINITY), Just(0.0), -1e6f64..-1e-12]) {
            let mut c = config::<f64>(Scheme::Hybrid);
            match field {
                0 => c.dt = bad,
                1 => c.joint.n = bad,
                2 => c.joint.k_j = bad,
                3 => c.lugre.beta = bad,
                4 => c.lugre.vs = bad,
                5 => c.observer.k_s = bad,
                6 => c.controller.u_max = bad,
                _ => c.supervisor = SupervisorConfig::Settling { enter: bad, leave: 0.25 },
            }
            prop_assert!(c.try_build().is_err());
        }
    }
}
