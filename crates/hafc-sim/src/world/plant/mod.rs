//! The two-mass plant (1)-(2) with three dynamic frictions.
//!
//! ```text
//! Jm th_m'' + f_m + f_h = u - (1/N + e'(th_m)) tau_j                 (1)
//! Jl th_l''  + f_l + tau_e + m g l cos(th_l + alpha) = tau_j         (2)
//! tau_j = k_j (th_m/N + e(th_m) - th_l) + d_j (th_m'/N + e'(th_m) th_m' - th_l')
//! ```
//!
//! `e(th_m)` is the harmonic drive's transmission error, a small kinematic
//! error periodic in the motor angle (`A sin(h th_m + phi)`, mainly at
//! `h = 2`, twice the wave-generator frequency); `1/N + e'` is the
//! transmission's virtual-work ratio, so the joint conserves energy.
//! `tau_e` is a torque the load's surroundings demand of the joint (a load
//! motor in torque control or a brake on an identification rig, a weight on
//! a drum): 0 on the testbed except in the identification's loaded sweeps.
//! `m g l cos(th_l + alpha)` is the payload's gravity torque on a joint
//! whose plane of motion contains gravity (`drive.gravity_torque`, 0 by
//! default: a balanced load; `th_l = 0` where the payload's `x` axis is
//! horizontal, `alpha` the centre of mass's angle from it).
//! `f_m` (motor bearing) and `f_h` (gear meshing) act on the motor side at
//! `th_m'`, `f_l` (load bearing) on the load side at `th_l'`. Each is a
//! standard LuGre friction with its own parameters:
//!
//! ```text
//! z' = v - sigma0 |v| / g(v) z,   g(v) = Fc + (Fs - Fc) exp(-(v/vs)^2)
//! f  = sigma0 z + sigma1 z' + sigma2 v
//! ```
//!
//! with optionally different levels `Fc, Fs` for negative velocities
//! (`Fc = Fs = 0` makes an element purely viscous).
//!
//! # Friction that changes with the state
//! A strain-wave gear's friction is not constant; each element optionally
//! has levels that depend on the torque it carries, the motor angle and the
//! drive's temperature:
//!
//! ```text
//! g(v) = k_th k_pos (g0(v) + mu |tau_c|),   sigma2 -> k_th sigma2
//! k_pos = 1 + a sin(h th_m + phi),   k_th = exp(-kappa T)
//! tau_c = |tau_j| / N (motor side: motor bearing, gear meshing),  |tau_j| (load bearing)
//! T' = (R P - T) / tau_T,   P = |f_m th_m'| + |f_h th_m'| + |f_l th_l'|
//! ```
//!
//! `g0` is the element's own `g` of its constant levels, so that its
//! Coulomb and static levels both rise by `mu |tau_c|` (meshing friction
//! grows with the transmitted torque; Tuttle and Seering, "A nonlinear model
//! of a harmonic drive gear transmission", IEEE T-RA 12(3), 1996, fitted
//! such a rise), ripple with harmonic `h` of the motor angle (the wave
//! generator turns with the motor), and fall with the temperature rise `T`
//! (K) of a first-order thermal state driven by the dissipated friction
//! power, as the grease warms (Wolf, Iskandar and Hirzinger model the
//! thermal and load dependence of a harmonic drive's friction this way:
//! "Extending a dynamic friction model with nonlinear viscous and thermal
//! dependency for a motor and harmonic drive gear", ICRA 2018). The bristle
//! stiffness and damping do not change. With `mu = a = kappa = 0` (the
//! defaults) the element is today's constant LuGre model, to the bit. The
//! temperature is advanced once per control period (its time constant is
//! seconds to minutes), with the power at the period's end.
//!
//! # Integration
//! The torque is held over each control period, which is split into
//! substeps, each a classical RK4 step of the state
//! `(th_m, th_m', th_l, th_l', z_m, z_h, z_l)`. The bristle states are stiff
//! at speed (their rate `a = sigma0 |v| / g` reaches 10^5-10^6 1/s), far past
//! RK4's stability limit, and each is treated by its rate over the substep
//! `h` ([`Integration`]):
//!
//! - `a h <= 1` (stick, pre-sliding, reversals): *slow*, inside the RK4
//!   step, which keeps the bristle-inertia coupling (the ~870 Hz bristle
//!   resonance on the motor side) accurate;
//! - `a > slaved_rate / h_f` (`h_f = dt / substeps`, the fine substep):
//!   *slaved*. Such a state reaches its quasi-steady state within a
//!   fraction of the substep, and inside the RK4 stages it sits there, at
//!   the stage's speed;
//! - otherwise *fast*: frozen in the RK4 step and advanced by two exact half
//!   steps of its linear ODE at the current speed around it (Strang
//!   splitting), unconditionally stable, `|z| <= Fs/sigma0`.
//!
//! **The slaved state and its lag.** With `z = z_ss(v) + w`,
//! `z_ss = sgn(v) g(v) / sigma0 = v / a`, (4) is `w' = -a w - z_ss'(v) v'`,
//! so a fast-decaying `w` settles at the first-order lag
//!
//! ```text
//! z = z_ss(v) - z_ss'(v) v' / a,   z_ss'(v) = sgn(v) g'(v) / sigma0
//! f = sgn(v) g(v) + sigma2 v + m v',   m = (sigma1 - sigma0 / a) z_ss'(v)
//! ```
//!
//! (`z' = z_ss' v'` there, so `sigma0 z + sigma1 z'` gives `f`): the lag acts
//! as an inertia `m` added to the element's side, solved with the rigid
//! inertia in each RK4 stage (`J + m`, held at `J / 2` or more). The
//! levels' dependence on the load torque, the position and the temperature
//! is slow and left out of `z_ss'`. The state's initial distance `d` from
//! its quasi-steady state (after a torque step, or on becoming slaved)
//! decays exactly (`d e^{-a h}`), and the force `(sigma0 - sigma1 a) d` of
//! that transient is applied as one impulse. Without the lag
//! (`lag = false`) a slaved state sits on `z_ss` itself; that is accurate
//! only where the lag is negligible, which took `a h_f > 5` at 8 substeps.
//!
//! **The period.** A period in which every bristle state stays slaved needs
//! only the mechanics resolved, and takes `sliding_substeps` (default 1)
//! substeps. Otherwise it is taken in `slow_substeps`, and each of those in
//! which some state is fast is redone as its share of the `substeps`
//! (default 8).
//!
//! **The default and the lag.** The testbed's default is the slaving with
//! the lag ([`Integration::lagged`]): slaved from `a h_f > 1` (`a > 8000
//! 1/s`), fast where `4000 < a <= 8000 1/s`, periods between stick and
//! sliding in `slow_substeps = 4` substeps and 8 where a state is fast. The
//! lag is what lets the slaving start low enough for four substeps to serve
//! those periods. Without it ([`Integration::steady`], `[timing]
//! slow_substeps = 8`, `slaved_rate = 5.0`, `slaved_lag = false`) the
//! slaving is accurate only from `a h_f > 5`, and every period that is not
//! sliding takes 8 substeps: the lagged integration takes 0.57 of its
//! substeps (2.16 against 3.80 per period on the default testbed) with a
//! five times smaller one-period error on the load side, and one execution
//! in 0.74 of its instructions (BENCHMARKS.md).
//!
//! Slaving is what makes sliding cheap and accurate: the splitting of a
//! frozen state is formally second order, but its error constant grows with
//! `a`, so in sliding it converged only like `h`. Accuracy is checked by
//! two tests (BENCHMARKS.md gives the figures): the experiment's metrics
//! with the default and with the lagged integration are within 0.1 % of 64
//! substeps without the shortcuts on the default and four other plants,
//! with ideal sensors so that the comparison measures the integration
//! rather than the closed loop's sensitivity to quantisation; and along a
//! closed-loop run, each period integrated from the run's state, the lagged
//! integration takes at most 0.65 of the default's substeps with a smaller
//! load-side error.
//!
//! The friction elements are in `friction.rs`, the integration of a
//! control period in `integrate.rs`.

mod friction;
mod integrate;

pub use friction::{FrictionElement, Thermal};
pub use integrate::Integration;
pub(crate) use integrate::{state, substeps_for, vector};

use friction::{Curves, FastLuGre};
use integrate::{Allow, Fast};

/// Standard gravity, m/s^2.
pub const GRAVITY: f64 = 9.806_65;

/// Plant parameters (validated by the testbed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantParams {
    /// Gear ratio.
    pub n: f64,
    /// Motor-side inertia, kg m^2.
    pub j_m: f64,
    /// Load inertia, kg m^2.
    pub j_l: f64,
    /// Joint stiffness, N m/rad.
    pub k_j: f64,
    /// Joint damping, N m s/rad.
    pub d_j: f64,
    /// Motor bearing friction (motor side).
    pub motor: FrictionElement,
    /// Gear meshing friction (motor side).
    pub gear: FrictionElement,
    /// Load bearing friction (load side).
    pub load: FrictionElement,
    /// Level ratio for negative velocities (1 = symmetric).
    pub asymmetry: f64,
    /// Transmission error amplitude, rad (load side).
    pub te_amplitude: f64,
    /// Transmission error harmonic of the motor angle.
    pub te_harmonic: f64,
    /// Transmission error phase, rad.
    pub te_phase: f64,
    /// Motor torque limit, N m.
    pub u_max: f64,
    /// The drive's thermal state.
    pub thermal: Thermal,
    /// External load torque `tau_e` of (2), N m (load side).
    pub load_torque: f64,
    /// The payload's gravity torque amplitude `m g l` of (2), N m.
    pub gravity_torque: f64,
    /// `alpha` of (2), rad.
    pub gravity_offset: f64,
    /// A constant torque on the motor, N m (motor side), the same in both
    /// directions: the direction offset `b` of (31b) in the plant.
    pub offset_torque: f64,
}

/// Plant state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlantState {
    /// Motor angle, rad.
    pub theta_m: f64,
    /// Motor speed, rad/s.
    pub omega_m: f64,
    /// Load angle, rad.
    pub theta_l: f64,
    /// Load speed, rad/s.
    pub omega_l: f64,
    /// Bristle states `[motor, gear, load]`, rad.
    pub z: [f64; 3],
    /// The drive's temperature rise, K.
    pub temperature: f64,
}

/// Accelerations and forces at a state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlantForces {
    /// Motor acceleration, rad/s^2.
    pub alpha_m: f64,
    /// Load acceleration, rad/s^2.
    pub alpha_l: f64,
    /// Joint torque, N m.
    pub tau_j: f64,
    /// Frictions `[f_m, f_h, f_l]`, N m.
    pub friction: [f64; 3],
}

impl PlantParams {
    /// Transmission error `e(th_m)` and its derivative.
    #[inline]
    fn te(&self, theta_m: f64) -> (f64, f64) {
        if self.te_amplitude == 0.0 {
            return (0.0, 0.0);
        }
        let (s, c) = (self.te_harmonic * theta_m + self.te_phase).sin_cos();
        (
            self.te_amplitude * s,
            self.te_amplitude * self.te_harmonic * c,
        )
    }

    fn fast(&self) -> Fast<'_> {
        Fast {
            p: self,
            inv_n: 1.0 / self.n,
            inv_jm: 1.0 / self.j_m,
            inv_jl: 1.0 / self.j_l,
            el: [
                FastLuGre::new(&self.motor),
                FastLuGre::new(&self.gear),
                FastLuGre::new(&self.load),
            ],
            modulated: self.motor.modulated() || self.gear.modulated() || self.load.modulated(),
            slopes: false,
        }
    }

    /// Accelerations at a state with torque `u` (N m, already limited).
    #[inline]
    pub fn forces(&self, s: &PlantState, u: f64) -> PlantForces {
        let k = self.fast();
        k.forces_and_rates(s, u, [false; 3], [0.0; 3], &k.curves(s))
            .0
    }

    /// Advances by `dt` with the torque `u` held (clamped to the limit), as
    /// `integration` says (see the module documentation); returns the RK4
    /// substeps it took (those of a sliding attempt given up included).
    pub fn advance(&self, s: &mut PlantState, u: f64, dt: f64, integration: Integration) -> u32 {
        let u = u.clamp(-self.u_max, self.u_max);
        let k = Fast {
            slopes: integration.lag,
            ..self.fast()
        };
        let fine = dt / f64::from(integration.substeps);
        let slaved_above = integration.slaved_rate / fine;
        let lag = integration.lag;
        // (the testbed refuses a `slow_substeps` that does not divide
        // `substeps`; here it falls back to no shortcut)
        let slow = match integration.slow_substeps {
            n if n > 0 && integration.substeps.is_multiple_of(n) => n,
            _ => integration.substeps,
        };
        let coarse = integration.sliding_substeps;
        let mut taken = 0;
        let mut c = k.curves(s);
        let start = (*s, c);
        let mut substep = |s: &mut PlantState, c: &mut Curves, h: f64, allow: Allow| {
            let done = k.substep(s, c, u, h, slaved_above, lag, allow);
            taken += u32::from(done);
            done
        };
        // sliding: every bristle state slaved over the whole period
        let sliding = coarse < slow && {
            let h = dt / f64::from(coarse);
            (0..coarse).all(|_| substep(s, &mut c, h, Allow::Slaved))
        };
        if !sliding {
            (*s, c) = start;
            // each slow substep where no state is fast, else its share of
            // the fine ones
            let h = dt / f64::from(slow);
            let per = integration.substeps / slow;
            for _ in 0..slow {
                if per == 1 || !substep(s, &mut c, h, Allow::SlavedOrSlow) {
                    for _ in 0..per {
                        substep(s, &mut c, fine, Allow::Any);
                    }
                }
            }
        }
        self.advance_temperature(s, u, dt);
        taken
    }
}
