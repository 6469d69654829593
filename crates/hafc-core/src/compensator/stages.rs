//! The stages of one sample of [`Compensator::step`], each inlined into it
//! (and through it into the axis step): the inputs checked, the load's
//! terms, the motor reference and the tracking error, the friction
//! estimate, the load-side compensation, the torque feed-forward and the
//! payload's adaptation. The step itself (`mod.rs`) runs them in order and
//! commits their states only if everything they computed is finite.

use super::*;
use crate::load_compensation::LoadCompensationOutput;

/// A sample's inputs, each optional one `None` where it is not finite (and
/// flagged as ignored).
pub(super) struct Inputs<T> {
    pub(super) omega_m: Option<T>,
    pub(super) load_accel: Option<T>,
    pub(super) theta_l_hat: Option<T>,
    pub(super) v_ahead: Option<T>,
    pub(super) joint_torque: Option<[T; 3]>,
}

impl<T: Real> Inputs<T> {
    /// The inputs of `input`; `None` where an essential one (the motor
    /// angle, the reference, a measured speed given) is not finite.
    #[inline(always)]
    pub(super) fn of(input: &Input<T>, flags: &mut Flags) -> Option<Self> {
        let omega_m = valid(input.omega_m, &mut flags.ignored_input);
        let r = &input.reference;
        let essential = crate::all_finite([
            input.theta_m,
            r.theta,
            r.velocity,
            r.acceleration,
            r.jerk,
            r.snap,
        ]);
        if input.omega_m.is_some() && omega_m.is_none() || !essential {
            return None;
        }
        Some(Inputs {
            omega_m,
            load_accel: valid(input.load_acceleration, &mut flags.ignored_input),
            theta_l_hat: valid(input.theta_l_hat, &mut flags.ignored_input),
            v_ahead: valid(input.load_velocity_ahead, &mut flags.ignored_input),
            joint_torque: match input.joint_torque {
                Some(t) if !crate::all_finite(t) => {
                    flags.ignored_input = true;
                    None
                }
                t => t,
            },
        })
    }
}

/// Which extensions run this sample, and the load's terms along the
/// reference: its inertia, the payload's gravity torque (9b) and the
/// transmitted torque of the load-torque term (7a).
pub(super) struct LoadTerms<T> {
    /// `None` unless the build and the configuration have the term: a build
    /// without it compiles none of it.
    pub(super) tau: Option<T>,
    pub(super) payload: bool,
    pub(super) gravity: bool,
    pub(super) j_l: T,
    pub(super) j_l_n: T,
    pub(super) phi: Option<GravityRegressor<T>>,
    pub(super) tau_g: [T; 3],
    /// The motion's joint torque replaces the joint's load model: F1 and F2
    /// take `tau_g` with `Jl = 0`.
    pub(super) known: bool,
}

/// The motor reference of the sample and the tracking error.
pub(super) struct Tracking<T> {
    /// The reference generator's state, advanced (committed with the rest).
    pub(super) reference: ReferenceState<T>,
    pub(super) m: MotorReference<T>,
    pub(super) e: T,
    pub(super) e_dot: T,
    /// The motor speed: measured, else the difference of the angle.
    pub(super) v: T,
    /// The time since the last accepted sample.
    pub(super) span: T,
}

impl<T: Real, S: Schemes> Compensator<T, S> {
    /// The load's terms of the sample ([`LoadTerms`]); `known`, the
    /// motion's joint torque (`Input::joint_torque`), replaces the joint's
    /// load model where the build has the extensions.
    #[inline(always)]
    pub(super) fn load_terms(
        &self,
        st: &CompensatorState<T>,
        r: &LoadReference<T>,
        known: Option<[T; 3]>,
    ) -> LoadTerms<T> {
        let load_torque = S::EXTENSIONS && self.observer.has_load_torque();
        if let (true, Some(tau_g)) = (S::EXTENSIONS, known) {
            let tau = load_torque.then(|| {
                self.transmitted_torque(r.acceleration, &st.reference, T::zero(), tau_g[0])
            });
            return LoadTerms {
                tau,
                payload: false,
                gravity: false,
                j_l: T::zero(),
                j_l_n: T::zero(),
                phi: None,
                tau_g,
                known: true,
            };
        }
        let payload = S::EXTENSIONS && self.payload.is_on();
        let gravity = S::EXTENSIONS && self.payload.gravity().is_on();
        let (j_l, j_l_n) = self.load_inertia(st);
        // the payload's gravity torque (9b) along the reference
        let phi = gravity.then(|| GravityRegressor::at(r.theta));
        let tau_g = match &phi {
            Some(phi) => self
                .payload
                .gravity()
                .torque(st.g_hat, phi, r.velocity, r.acceleration),
            None => [T::zero(); 3],
        };
        let tau = load_torque
            .then(|| self.transmitted_torque(r.acceleration, &st.reference, j_l_n, tau_g[0]));
        LoadTerms {
            tau,
            payload,
            gravity,
            j_l,
            j_l_n,
            phi,
            tau_g,
            known: false,
        }
    }

    /// F1 (10) on a copy of the reference state, and the tracking error
    /// against the motor angle.
    #[inline(always)]
    pub(super) fn track(
        &self,
        st: &CompensatorState<T>,
        input: &Input<T>,
        omega_m: Option<T>,
        lt: &LoadTerms<T>,
    ) -> Tracking<T> {
        let r = &input.reference;
        let mut reference = st.reference;
        // (the build without the extensions runs the configured joint's)
        let m = if lt.payload || lt.gravity || lt.known {
            self.reference
                .step_with(&mut reference, r, lt.j_l, lt.tau_g)
        } else {
            self.reference.step(&mut reference, r)
        };
        let e = input.theta_m - m.theta;
        let span = self.dt * T::of_u32(st.skipped.saturating_add(1));
        let (e_dot, v) = match (omega_m, st.last) {
            (Some(w), _) => (w - m.velocity, w),
            (None, Some((e0, th0))) => ((e - e0) / span, (input.theta_m - th0) / span),
            (None, None) => (T::zero(), T::zero()),
        };
        Tracking {
            reference,
            m,
            e,
            e_dot,
            v,
            span,
        }
    }

    /// The scheme's friction estimate `Fhat`, with its advanced state.
    #[inline(always)]
    pub(super) fn friction(
        &self,
        st: &CompensatorState<T>,
        v_desired: T,
        v: T,
        tau: Option<T>,
        p: T,
        adapt: bool,
    ) -> (T, Advanced<T>) {
        match self.scheme() {
            Scheme::NoComp => (T::zero(), Advanced::Nothing),
            Scheme::FfC => (self.coulomb.f_hat(v_desired), Advanced::Nothing),
            Scheme::FfS => (
                self.static_map.f_hat(self.observer.lugre(), v_desired),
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
                let f = self.observer.step_feedback(&mut s, v, tau, p, adapt).f_hat;
                (f, Advanced::Feedback(s))
            }
            Scheme::FfA | Scheme::Hybrid => {
                let mut s = st.feedforward;
                let f = self
                    .observer
                    .step_feedforward(&mut s, v_desired, tau, p, adapt)
                    .f_hat;
                (f, Advanced::Feedforward(s))
            }
        }
    }

    /// The load-side compensation (section 7) on a copy of its state, with
    /// the friction ahead where the load's speed is previewed; holds the
    /// load friction F1 filters in `tr.reference`.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(super) fn load_stage(
        &self,
        st: &CompensatorState<T>,
        r: &LoadReference<T>,
        lt: &LoadTerms<T>,
        tr: &mut Tracking<T>,
        v_ahead: Option<T>,
        f_hat: T,
        theta_l_hat: Option<T>,
        mode: Mode,
    ) -> (LoadCompensationState<T>, LoadCompensationOutput<T>) {
        let mut load = st.load;
        let f_ahead = if self.anticipates() {
            let tau_ahead = match (lt.tau, v_ahead, st.last) {
                (None, _, _) => None,
                (Some(_), Some(w), Some(_)) => {
                    let a = (w - load.v_ahead) / tr.span;
                    load.v_ahead = w;
                    Some(self.transmitted_torque(a, &st.reference, lt.j_l_n, lt.tau_g[0]))
                }
                (Some(t), w, _) => {
                    load.v_ahead = w.unwrap_or(r.velocity);
                    Some(t)
                }
            };
            self.friction_ahead(
                (&st.feedforward.k_hat, st.feedforward.mu_hat),
                &mut load.z_ahead,
                v_ahead,
                r.velocity,
                tau_ahead,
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
                active: self.scheme() == Scheme::Hybrid && mode == Mode::Q1,
            },
        );
        self.reference
            .hold_load_friction(&mut tr.reference, lc.filter_input, lc.filter_gain);
        (load, lc)
    }

    /// F2, the torque feed-forward (9), with the payload's gravity torque
    /// and the map's offset (31b) where the build and the configuration
    /// have them, and the setpoint's own torque.
    #[inline(always)]
    pub(super) fn feedforward(
        &self,
        motor_acceleration: T,
        a_l: T,
        f_hat: T,
        lt: &LoadTerms<T>,
        torque_feedforward: T,
    ) -> T {
        let u_ff = if lt.payload || lt.gravity || lt.known {
            self.reference
                .torque_feedforward_with(motor_acceleration, a_l, f_hat, lt.j_l_n)
                + lt.tau_g[0] * self.joint().inv_n()
        } else {
            self.reference
                .torque_feedforward(motor_acceleration, a_l, f_hat)
        } + torque_feedforward;
        // (31b): the map's offset beside Fhat, on the motor only
        match self.offset.torque() {
            Some(b) if S::EXTENSIONS => u_ff + b,
            _ => u_ff,
        }
    }

    /// The payload's inertia (9a) and gravity (9b) estimates, adapted on
    /// copies where the sample `learns` (an adaptive scheme in `q0`, the
    /// command not saturated), (9b) under its own guards on the feedback
    /// torque `u_fb`.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(super) fn adapt_payload(
        &self,
        st: &CompensatorState<T>,
        r: &LoadReference<T>,
        lt: &LoadTerms<T>,
        a_l: T,
        p: T,
        u_fb: T,
        learns: bool,
    ) -> (T, [T; 2]) {
        let mut j_l_hat = st.j_l_hat;
        let mut g_hat = st.g_hat;
        if lt.payload && learns {
            self.payload
                .adapt(&mut j_l_hat, a_l, self.joint().inv_n(), p);
        }
        let g = self.payload.gravity();
        if let Some(phi) = &lt.phi {
            if g.adapts() && g.learns_at(r.velocity, r.acceleration) && learns {
                let eps = -u_fb / self.controller.k_v();
                g.adapt(&mut g_hat, phi, self.joint().inv_n(), eps);
            }
        }
        (j_l_hat, g_hat)
    }
}
