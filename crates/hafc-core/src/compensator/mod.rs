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
//!    measured velocity, or FF-A (27) on `th_md'`. With the load-torque term
//!    (7a) on, FB-A and FF-A take the transmitted torque the reference asks
//!    for, `tau_l = Jl th_ld'' + fhat_l` (the bracket of (10), with F1's
//!    smoothed `fhat_l`): known to the controller, free of measurement noise,
//!    and known ahead (the anticipating load compensation takes it at the
//!    acceleration ahead, the difference of successive velocities ahead).
//! 4. Hybrid in `q1`: `fhat_l` (28), `rhat_l` (29), handed to F1 for the next
//!    sample (in the anticipating form, along the motion ahead).
//! 5. `u_ff` by F2 (9), `u = clamp(u_ff + u_fb)` by (11).
//! 6. With the payload estimate on ([`crate::payload`]), F1 and F2 take
//!    `Jlhat` for `Jl`, and (9a) adapts it where `Khat` adapts; with the
//!    gravity torque (9b), F1 and F2 add `tau_g`, and (9b) adapts `Ghat`
//!    there too.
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
//!   absurd but finite inputs, or a non-finite
//!   [`Input::torque_feedforward`], which reaches `u_ff`), the sample is
//!   rejected the same way: a non-finite value never enters the state.

use crate::controller::{Controller, ControllerState};
use crate::dob::{Dob, DobState};
use crate::feedforward::{Coulomb, FeedforwardState, StaticMap};
use crate::joint::Joint;
use crate::load_compensation::{LoadCompensation, LoadCompensationState, LoadForm, LoadInput};
use crate::observer::{FeedbackState, Observer};
use crate::offset::Offset;
use crate::payload::{GravityRegressor, Payload};
use crate::reference::{LoadReference, MotorReference, Reference, ReferenceState};
use crate::supervisor::{Mode, Supervisor, SupervisorState, TaskId, TaskTable, Transition};
use crate::Real;
use nalgebra::Vector3;

mod config;
mod snapshot;
mod stages;

pub use config::{
    AnyScheme, CompensatorConfig, FrictionMap, HybridExtended, HybridOnly, LoadAcceleration,
    Scheme, Schemes,
};
pub use snapshot::{SnapshotKey, SNAPSHOT_BYTES, SNAPSHOT_VERSION};
use stages::Inputs;

/// Validated compensator: immutable, `Copy`; one instance can serve many
/// joints with one [`CompensatorState`] each. `S`: the schemes its code
/// contains ([`Schemes`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Compensator<T, S: Schemes = AnyScheme> {
    scheme: Scheme,
    dt: T,
    reference: Reference<T>,
    controller: Controller<T>,
    observer: Observer<T>,
    coulomb: Coulomb<T>,
    static_map: StaticMap<T>,
    dob: Option<Dob<T>>,
    load: LoadCompensation<T>,
    payload: Payload<T>,
    supervisor: Supervisor<T>,
    load_acceleration: LoadAcceleration,
    offset: Offset<T>,
    schemes: core::marker::PhantomData<S>,
}

/// Everything the compensator remembers between samples. (`repr(C)`, the
/// task table last: the fields a sample reads sit within the immediate
/// offsets of the target's floating-point loads.)
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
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
    /// Supervisor of the running task.
    pub supervisor: SupervisorState<T>,
    /// The running task ([`Compensator::begin_task`]); task 0 at start-up.
    pub task: Option<TaskId>,
    /// Disturbance observer (DOB).
    pub dob: DobState<T>,
    /// `e` and `th_m` of the last accepted sample; `None` before the first.
    pub last: Option<(T, T)>,
    /// Samples rejected since the last accepted one.
    pub skipped: u32,
    /// Torque limit in effect, N m: `u_max` unless the drive derates it
    /// ([`Compensator::set_torque_limit`]).
    pub u_limit: T,
    /// Load inertia estimate `Jlhat` of (9a), kg m^2 (the configured `Jl`
    /// with the estimate off).
    pub j_l_hat: T,
    /// The payload's gravity coefficients `Ghat = [G_s, G_c]` of (9b), N m
    /// (load side; the configured ones where they do not adapt).
    pub g_hat: [T; 2],
    /// The supervisor states of the other tasks.
    pub tasks: TaskTable<T>,
}

/// What a drive has learned ([`Compensator::learned`]): the estimates a
/// learned-state record carries, for display and logging.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Learned<T> {
    /// `Khat = [sigma1 + sigma2, sigma0, beta sigma1]` of (7).
    pub k_hat: [T; 3],
    /// `muhat` of the load-torque term (7a) (0 without it).
    pub mu_hat: T,
    /// `rhat_l` of the load-side compensation (28).
    pub r_hat_l: T,
    /// The supervisor's mode for the running task (`q0` for a scheme other
    /// than Hybrid).
    pub mode: Mode,
    /// `Jlhat` of (9a), kg m^2 (the configured `Jl` with the estimate off).
    pub j_l_hat: T,
    /// `Ghat = [G_s, G_c]` of (9b), N m.
    pub g_hat: [T; 2],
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
    /// A torque the motion controller adds (gravity, a process force; the
    /// torque offset of a fieldbus drive profile), N m, motor side: added to
    /// `u_ff` of (9). Zero when none.
    pub torque_feedforward: T,
    /// The joint torque the motion needs, `tau_Jd` and its first two time
    /// derivatives, N m (load side): a motion controller's rigid-body
    /// torque, the method's section 12. Where the build has the extensions,
    /// F1 (10) deflects the motor by it and F2 (9) feeds `tau_Jd / N`
    /// forward, in place of the joint's own load model (`Jl th_ld''`, the
    /// payload estimate (9a) and its gravity torque (9b)); `None`: the
    /// joint's own model. A build without the extensions ignores it.
    pub joint_torque: Option<[T; 3]>,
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
    /// `muhat` of the load-torque term (7a) after the sample (as `k_hat`; 0
    /// with the term off).
    pub mu_hat: T,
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
    fn rejected(st: &CompensatorState<T>, (k_hat, mu_hat): (Vector3<T>, T), flags: Flags) -> Self {
        Output {
            u: T::zero(),
            u_ff: T::zero(),
            u_fb: T::zero(),
            f_hat: T::zero(),
            f_hat_l: T::zero(),
            r_hat_l: st.load.r_hat,
            e_l_hat: T::zero(),
            k_hat,
            mu_hat,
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
            self.feedback.mu_hat,
            self.feedforward.mu_hat,
            self.feedback.z0,
            self.feedback.z1,
            self.feedback.z2,
            self.feedforward.z_d,
            self.controller.integral,
            self.reference.f,
            self.reference.f_dot,
            self.reference.input,
            self.reference.gain,
            self.load.r_hat,
            self.load.z_ahead,
            self.load.v_ahead,
            self.dob.velocity[0],
            self.dob.velocity[1],
            self.dob.torque[0],
            self.dob.torque[1],
            self.dob.u_last,
            self.supervisor.sum_sq,
            self.j_l_hat,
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
    /// A saturated sample: the adaptation of `Khat` (and, where the build
    /// has the load-torque term, of `muhat`) is undone.
    fn keep_k_hat(&mut self, st: &CompensatorState<T>, load_torque: bool) {
        match self {
            Advanced::Feedback(s) => {
                s.k_hat = st.feedback.k_hat;
                if load_torque {
                    s.mu_hat = st.feedback.mu_hat;
                }
            }
            Advanced::Feedforward(s) => {
                s.k_hat = st.feedforward.k_hat;
                if load_torque {
                    s.mu_hat = st.feedforward.mu_hat;
                }
            }
            Advanced::Nothing | Advanced::Dob(_) => {}
        }
    }

    /// Every value the sample changed is finite (`muhat`, `zhat2` only
    /// change in a build with the load-torque term).
    fn is_finite(&self, load_torque: bool) -> bool {
        match self {
            Advanced::Nothing => true,
            Advanced::Feedback(s) => {
                crate::all_finite([s.k_hat[0], s.k_hat[1], s.k_hat[2], s.z0, s.z1])
                    && (!load_torque || crate::all_finite([s.mu_hat, s.z2]))
            }
            Advanced::Feedforward(s) => {
                crate::all_finite([s.k_hat[0], s.k_hat[1], s.k_hat[2], s.z_d])
                    && (!load_torque || s.mu_hat.finite())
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

impl<T: Real, S: Schemes> Compensator<T, S> {
    /// The configured scheme (a constant where `S` contains one only).
    #[inline]
    pub fn scheme(&self) -> Scheme {
        match S::ONLY {
            Some(s) => s,
            None => self.scheme,
        }
    }

    /// The build contains `scheme`'s code ([`Schemes::ONLY`]).
    #[inline]
    fn contains(scheme: Scheme) -> bool {
        S::ONLY.is_none_or(|s| s == scheme)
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

    /// The anticipating form's friction ahead: the nominal friction (7)
    /// (with (7a), `mu_hat` and the motor-referred transmitted torque
    /// `tau_ahead`) with `k_hat` along the desired motor motion at the load
    /// velocity `v_ahead` a lead ahead ([`Self::lead_time`]), or at the
    /// sample's desired load velocity `velocity` where none is given;
    /// advances its bristle state `z_ahead`.
    #[inline]
    pub fn friction_ahead(
        &self,
        (k_hat, mu_hat): (&Vector3<T>, T),
        z_ahead: &mut T,
        v_ahead: Option<T>,
        velocity: T,
        tau_ahead: Option<T>,
    ) -> T {
        let v = self.reference.joint().n() * v_ahead.unwrap_or(velocity);
        self.observer
            .nominal_friction(k_hat, mu_hat, z_ahead, v, tau_ahead)
    }

    /// The motor-referred transmitted torque the reference asks for,
    /// `(Jl a_l + fhat_l + tau_g) / N` N m, at load acceleration `a_l`
    /// (rad/s^2) with F1's smoothed load friction in `rs`, `Jl/N` =
    /// `j_l_over_n` (the joint's, or the payload estimate's) and the
    /// payload's gravity torque `tau_g` (N m, load side; 0 without (9b)): the
    /// load-torque term's signal (see the [module documentation](self)).
    #[inline]
    pub fn transmitted_torque(&self, a_l: T, rs: &ReferenceState<T>, j_l_over_n: T, tau_g: T) -> T {
        j_l_over_n * a_l + (rs.gain * rs.f + tau_g) * self.joint().inv_n()
    }

    /// The payload's gravity torque (9b) at the load angle `theta` (rad)
    /// with the state's `Ghat`, N m (load side): 0 where the build or the
    /// configuration has none. The load estimator's encoder measurement
    /// subtracts its deflection ([`crate::axis`]).
    #[inline]
    pub fn gravity_torque(&self, st: &CompensatorState<T>, theta: T) -> T {
        let g = self.payload.gravity();
        if S::EXTENSIONS && g.is_on() {
            let phi = GravityRegressor::at(theta);
            g.torque(st.g_hat, &phi, T::zero(), T::zero())[0]
        } else {
            T::zero()
        }
    }

    /// The payload estimate (9a) in use.
    pub fn payload(&self) -> &Payload<T> {
        &self.payload
    }

    /// `(Jl, Jl/N)` for F1, F2 and the load-torque term: `Jlhat`'s where the
    /// build and the configuration estimate the payload, the joint's
    /// otherwise.
    #[inline]
    pub fn load_inertia(&self, st: &CompensatorState<T>) -> (T, T) {
        let j = self.reference.joint();
        if S::EXTENSIONS && self.payload.is_on() {
            (st.j_l_hat, st.j_l_hat / j.n())
        } else {
            (j.j_l(), j.j_l_over_n())
        }
    }

    /// Hybrid with the anticipating load compensation.
    fn anticipates(&self) -> bool {
        self.scheme() == Scheme::Hybrid && self.load.form() == LoadForm::Anticipating
    }

    /// The lead `tau` in samples at which [`Input::load_velocity_ahead`] is
    /// wanted: F1's half delay plus one sample, rounded to whole samples
    /// (the setpoint a stream holds that far ahead, [`crate::stream`]), for
    /// the anticipating load compensation ([`crate::load_compensation`]); 0
    /// otherwise.
    pub fn lead_samples(&self) -> u32 {
        if self.anticipates() {
            let lead = (self.reference.half_delay() + self.dt) / self.dt;
            lead.round().count().unwrap_or(u32::MAX)
        } else {
            0
        }
    }

    /// The lead `tau` = [`Self::lead_samples`] `dt`, s.
    pub fn lead_time(&self) -> T {
        T::of_u32(self.lead_samples()) * self.dt
    }

    /// The same compensator with the load compensation's form `form` (a
    /// streamed axis without enough look-ahead falls back to the paper's,
    /// [`crate::stream`]).
    pub fn with_load_form(mut self, form: LoadForm) -> Self {
        self.load = self.load.with_form(form);
        self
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
            task: Some(0),
            tasks: TaskTable::default(),
            dob: DobState::default(),
            last: None,
            skipped: 0,
            u_limit: self.controller.u_max(),
            j_l_hat: self.joint().j_l(),
            g_hat: self.payload.gravity().initial(),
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
            st.u_limit = limit.within(T::zero(), self.controller.u_max());
        }
        st.u_limit
    }

    /// What the drive has learned, read from its state: the running
    /// scheme's parameter estimate `Khat` (the initial one for a scheme
    /// that does not adapt) and `muhat` of (7a), the load-side estimate
    /// `rhat_l` of (28), the supervisor's mode for the running task, and
    /// the payload's `Jlhat` (9a) and `Ghat` (9b).
    pub fn learned(&self, st: &CompensatorState<T>) -> Learned<T> {
        let (k_hat, mu_hat) = self.k_hat(st);
        Learned {
            k_hat: [k_hat[0], k_hat[1], k_hat[2]],
            mu_hat,
            r_hat_l: st.load.r_hat,
            mode: match self.scheme() {
                Scheme::Hybrid => st.supervisor.mode,
                _ => Mode::Q0,
            },
            j_l_hat: st.j_l_hat,
            g_hat: st.g_hat,
        }
    }

    fn k_hat(&self, st: &CompensatorState<T>) -> (Vector3<T>, T) {
        let (k, mu) = match self.scheme() {
            Scheme::FbA => (st.feedback.k_hat, st.feedback.mu_hat),
            Scheme::FfA | Scheme::Hybrid => (st.feedforward.k_hat, st.feedforward.mu_hat),
            Scheme::NoComp | Scheme::FfC | Scheme::FfS | Scheme::Dob => {
                (self.observer.k_initial(), self.observer.mu_initial())
            }
        };
        // a build without the term: `muhat` is `mu(0) = 0` for good
        (k, if S::EXTENSIONS { mu } else { T::zero() })
    }

    /// One sample: the torque command and every term behind it.
    pub fn step(&self, st: &mut CompensatorState<T>, input: &Input<T>) -> Output<T> {
        self.step_inline(st, input)
    }

    /// [`Self::step`], inlined into its caller: the axis step
    /// ([`crate::axis`]), where the outputs nobody reads (a drive's interrupt
    /// reads the torque) are then not computed.
    #[inline(always)]
    pub(crate) fn step_inline(&self, st: &mut CompensatorState<T>, input: &Input<T>) -> Output<T> {
        let mut flags = Flags::default();
        let Some(ins) = Inputs::of(input, &mut flags) else {
            flags.ignored_input = false;
            st.skipped = st.skipped.saturating_add(1);
            return Output::rejected(st, self.k_hat(st), flags);
        };
        let r = &input.reference;

        // The sample advances copies of the states it changes, checks the
        // values it computed, and commits them only if all are finite: a
        // rejected sample leaves `st` as it was without copying the whole
        // state twice or scanning what it did not touch.
        let lt = self.load_terms(st, r, ins.joint_torque);
        let mut tr = self.track(st, input, ins.omega_m, &lt);
        let p = self.observer.sliding(tr.e, tr.e_dot);
        let mode = match self.scheme() {
            Scheme::Hybrid => st.supervisor.mode,
            _ => Mode::Q0,
        };
        let adapt = mode == Mode::Q0;
        let (f_hat, mut advanced) = self.friction(st, tr.m.velocity, tr.v, lt.tau, p, adapt);
        let (load, lc) = self.load_stage(
            st,
            r,
            &lt,
            &mut tr,
            ins.v_ahead,
            f_hat,
            ins.theta_l_hat,
            mode,
        );
        let a_l = match self.load_acceleration {
            LoadAcceleration::Desired => r.acceleration,
            LoadAcceleration::Measured => ins.load_accel.unwrap_or(r.acceleration),
        };
        let u_ff = self.feedforward(tr.m.acceleration, a_l, f_hat, &lt, input.torque_feedforward);
        let mut controller = st.controller;
        let c = self
            .controller
            .step(&mut controller, tr.e, tr.e_dot, u_ff, st.u_limit);
        if c.saturated {
            advanced.keep_k_hat(st, S::EXTENSIONS);
        }
        let adaptive = matches!(self.scheme(), Scheme::FbA | Scheme::FfA | Scheme::Hybrid);
        let learns = adaptive && adapt && !c.saturated;
        let (j_l_hat, g_hat) = self.adapt_payload(st, r, &lt, a_l, p, c.u_fb, learns);
        let mut supervisor = st.supervisor;
        self.supervisor.trace(&mut supervisor, r.theta);
        self.supervisor.accumulate(&mut supervisor, tr.e);
        flags.saturated = c.saturated;

        let reference = &tr.reference;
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
        let loaded =
            !S::EXTENSIONS || crate::all_finite([load.v_ahead, j_l_hat, g_hat[0], g_hat[1]]);
        if !(computed && loaded && advanced.is_finite(S::EXTENSIONS)) {
            st.skipped = st.skipped.saturating_add(1);
            return Output::rejected(st, self.k_hat(st), flags);
        }
        st.reference = tr.reference;
        st.controller = controller;
        st.load = load;
        st.supervisor = supervisor;
        if lt.payload {
            st.j_l_hat = j_l_hat;
        }
        if lt.gravity {
            st.g_hat = g_hat;
        }
        advanced.commit(st);
        if Self::contains(Scheme::Dob) {
            st.dob.u_last = c.u;
        }
        st.last = Some((tr.e, input.theta_m));
        st.skipped = 0;
        let (k_hat, mu_hat) = self.k_hat(st);
        Output {
            u: c.u,
            u_ff,
            u_fb: c.u_fb,
            f_hat,
            f_hat_l: lc.f_hat_l,
            r_hat_l: st.load.r_hat,
            e_l_hat: lc.e_l_hat,
            k_hat,
            mu_hat,
            z_hat: if Self::contains(Scheme::FbA) {
                [st.feedback.z0, st.feedback.z1, st.feedforward.z_d]
            } else {
                // FB-A's states stay at rest in a build without it
                [T::zero(), T::zero(), st.feedforward.z_d]
            },
            p,
            e: tr.e,
            e_dot: tr.e_dot,
            omega_m: tr.v,
            motor_reference: tr.m,
            mode,
            flags,
        }
    }

    /// Starts running `task` (its supervisor state from the table; `None`:
    /// a motion without a task, which runs in the mode the last task left
    /// and decides nothing). See [`crate::supervisor`]'s many tasks. The
    /// running task's execution should have ended first
    /// ([`Self::end_execution`]); what it accumulated is discarded.
    pub fn begin_task(&self, st: &mut CompensatorState<T>, task: Option<TaskId>) {
        st.tasks.switch(&mut st.supervisor, &mut st.task, task);
    }

    /// Ends an execution of the running task: `Theta_m,k` (30) and the
    /// supervisor's decision. Only the Hybrid scheme acts on the mode; the
    /// others report `Theta_m,k` and stay in `q0`. A motion without a task
    /// reports `Theta_m,k` and decides nothing.
    pub fn end_execution(&self, st: &mut CompensatorState<T>) -> Transition<T> {
        if st.task.is_none() {
            return self.supervisor.end_untracked(&mut st.supervisor);
        }
        let mut t = self.supervisor.end_execution(&mut st.supervisor);
        if self.scheme() != Scheme::Hybrid {
            st.supervisor.mode = Mode::Q0;
            t.to = Mode::Q0;
        }
        t
    }
}

#[cfg(test)]
pub(crate) mod tests;
