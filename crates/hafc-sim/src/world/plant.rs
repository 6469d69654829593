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

use hafc_core::lugre::{self, Sigma};
use serde::{Deserialize, Serialize};

/// Standard gravity, m/s^2.
pub const GRAVITY: f64 = 9.806_65;

/// One friction element of the plant (a standard LuGre model), in the units
/// of the side it acts on.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrictionElement {
    /// Coulomb level `Fc`, N m.
    pub fc: f64,
    /// Static level `Fs`, N m.
    pub fs: f64,
    /// Stribeck velocity `vs`, rad/s.
    pub vs: f64,
    /// Bristle stiffness `sigma0`, N m/rad.
    pub sigma0: f64,
    /// Bristle damping `sigma1`, N m s/rad.
    pub sigma1: f64,
    /// Viscous coefficient `sigma2`, N m s/rad.
    pub sigma2: f64,
    /// Rise `mu` of both levels per N m of the torque the element carries
    /// (`|tau_j| / N` on the motor side, `|tau_j|` on the load side), `>= 0`.
    #[serde(default)]
    pub load_coefficient: f64,
    /// Relative amplitude `a` of the levels' ripple with the motor angle, in
    /// `[0, 1)`.
    #[serde(default)]
    pub ripple: f64,
    /// Harmonic `h` of the motor angle of the ripple (2: twice per turn of
    /// the wave generator).
    #[serde(default = "default_ripple_harmonic")]
    pub ripple_harmonic: f64,
    /// Phase `phi` of the ripple, rad.
    #[serde(default)]
    pub ripple_phase: f64,
    /// Fall `kappa` of the levels and of `sigma2` with the drive's temperature
    /// rise, 1/K (`>= 0`): they are `exp(-kappa T)` times their cold values.
    #[serde(default)]
    pub thermal_sensitivity: f64,
}

fn default_ripple_harmonic() -> f64 {
    2.0
}

/// The drive's thermal state `T' = (R P - T) / tau_T` (see the [module
/// documentation](self)).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Thermal {
    /// Time constant `tau_T`, s, positive.
    pub time_constant: f64,
    /// Thermal resistance `R` from the friction power to the temperature
    /// rise, K/W, `>= 0` (0: the drive does not warm up).
    pub resistance: f64,
}

impl Default for Thermal {
    fn default() -> Self {
        Thermal {
            time_constant: 600.0,
            resistance: 0.0,
        }
    }
}

/// How the state modulates an element (see the [module
/// documentation](self)): levels `scale (g0 + add)`, viscous `visc sigma2`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Level {
    scale: f64,
    add: f64,
    visc: f64,
}

/// The element's own constant levels.
const NOMINAL: Level = Level {
    scale: 1.0,
    add: 0.0,
    visc: 1.0,
};

impl FrictionElement {
    /// A constant LuGre element (no load, position or temperature
    /// dependence).
    pub const fn constant(
        fc: f64,
        fs: f64,
        vs: f64,
        sigma0: f64,
        sigma1: f64,
        sigma2: f64,
    ) -> Self {
        FrictionElement {
            fc,
            fs,
            vs,
            sigma0,
            sigma1,
            sigma2,
            load_coefficient: 0.0,
            ripple: 0.0,
            ripple_harmonic: 2.0,
            ripple_phase: 0.0,
            thermal_sensitivity: 0.0,
        }
    }

    /// `true` when the element's friction depends on the state.
    fn modulated(&self) -> bool {
        self.load_coefficient != 0.0 || self.ripple != 0.0 || self.thermal_sensitivity != 0.0
    }

    /// The modulation at carried torque `tau_c`, motor angle `theta_m` and
    /// temperature rise `temp`.
    #[inline]
    fn level(&self, tau_c: f64, theta_m: f64, temp: f64) -> Level {
        let thermal = if self.thermal_sensitivity == 0.0 {
            1.0
        } else {
            (-self.thermal_sensitivity * temp).exp()
        };
        let position = if self.ripple == 0.0 {
            1.0
        } else {
            1.0 + self.ripple * (self.ripple_harmonic * theta_m + self.ripple_phase).sin()
        };
        Level {
            scale: thermal * position,
            add: self.load_coefficient * tau_c.abs(),
            visc: thermal,
        }
    }
}

impl FrictionElement {
    /// `g(v)`, with the levels scaled by `asym` for `v < 0`.
    #[inline]
    pub fn g(&self, v: f64, asym: f64) -> f64 {
        FastLuGre::new(self).g(v, asym, &NOMINAL)
    }

    /// `false` for a purely viscous element (`Fc = Fs = 0`: no bristles).
    #[inline]
    fn has_bristles(&self) -> bool {
        self.fs > 0.0
    }

    /// Friction torque for speed `v` and bristle state `z` (at the
    /// element's constant levels).
    #[inline]
    pub fn force(&self, v: f64, z: f64, asym: f64) -> f64 {
        let e = FastLuGre::new(self);
        e.eval(v, z, e.g(v, asym, &NOMINAL), &NOMINAL).0
    }

    /// Steady-state friction at the constant speed `v`, the element's static
    /// map (31) (hafc-core's): `g(v) sgn(v) + sigma2 v` (`sigma2 v` without
    /// bristles), at its constant levels.
    #[inline]
    pub fn steady(&self, v: f64, asym: f64) -> f64 {
        self.steady_carrying(v, asym, 0.0)
    }

    /// [`Self::steady`] while the element carries the torque `tau_c` (its
    /// levels risen by `mu |tau_c|`; the ripple averages out over a turn and
    /// the drive is cold).
    #[inline]
    pub fn steady_carrying(&self, v: f64, asym: f64, tau_c: f64) -> f64 {
        let lv = Level {
            add: self.load_coefficient * tau_c.abs(),
            ..NOMINAL
        };
        let g = if self.has_bristles() {
            FastLuGre::new(self).g(v, asym, &lv)
        } else {
            0.0
        };
        lugre::static_map(g, self.sigma2, v)
    }

    /// Exact solution of `z' = v - sigma0 |v| / g z` over `h` with `v` held.
    #[inline]
    pub fn advance_z(&self, z: f64, v: f64, h: f64, asym: f64) -> f64 {
        let e = FastLuGre::new(self);
        e.advance_z(z, v, h, e.g(v, asym, &NOMINAL))
    }
}

/// A LuGre element with its divisions precomputed (the integrator's hot
/// path evaluates each element some 14 times per substep). Its equations
/// are hafc-core's (`hafc_core::lugre`): `g` (5) and its slope, the rate (4)
/// and the friction (6), the steady state and the exact step of (4), with
/// `beta = sigma0`.
#[derive(Debug, Clone, Copy)]
struct FastLuGre {
    fc: f64,
    dfs: f64,
    inv_vs2: f64,
    sigma: Sigma<f64>,
    inv_sigma0: f64,
    bristles: bool,
}

/// The three elements' `g` and `sgn(v) g'` at one state, with their
/// modulation: what every evaluation at that state shares.
#[derive(Debug, Clone, Copy)]
struct Curves {
    lv: [Level; 3],
    g: [f64; 3],
    slope: [f64; 3],
}

impl FastLuGre {
    fn new(e: &FrictionElement) -> Self {
        let dfs = e.fs - e.fc;
        FastLuGre {
            fc: e.fc,
            dfs,
            inv_vs2: 1.0 / (e.vs * e.vs),
            sigma: Sigma {
                sigma0: e.sigma0,
                sigma1: e.sigma1,
                sigma2: e.sigma2,
            },
            inv_sigma0: 1.0 / e.sigma0,
            bristles: e.has_bristles(),
        }
    }

    /// `g(v)` and `sgn(v) g'(v)` (the slope towards larger `|v|`, `<= 0`
    /// where the levels fall with the speed), the levels scaled by `asym`
    /// for `v < 0` and modulated by `lv`.
    #[inline]
    fn curve(&self, v: f64, asym: f64, lv: &Level) -> (f64, f64) {
        let s = if v < 0.0 { asym } else { 1.0 };
        // Beyond (v/vs)^2 = 50 the Stribeck term is below 2e-22 of Fs: no
        // longer representable next to Fc, so skip the exp (the result is
        // the same).
        let (g0, slope) = if v * v * self.inv_vs2 > 50.0 {
            (self.fc, 0.0)
        } else {
            lugre::stribeck_and_slope(self.fc, self.dfs, self.inv_vs2, v)
        };
        (
            s * (lv.scale * (g0 + lv.add)),
            s * (lv.scale * slope) * v.signum(),
        )
    }

    /// `g(v)` alone (the slope's arithmetic folds away).
    #[inline]
    fn g(&self, v: f64, asym: f64, lv: &Level) -> f64 {
        self.curve(v, asym, lv).0
    }

    /// A slaved state at the speed `v` (`a > 0`), from `g(v)` and
    /// `sgn(v) g'(v)`: its steady state `z_ss`, the lag `-z_ss'(v) / a` it
    /// keeps per unit of acceleration, and the inertia
    /// `(sigma1 - sigma0 / a) z_ss'(v)` that the lag adds to its side (see
    /// the module documentation, "Integration").
    #[inline]
    fn slaved(&self, v: f64, g: f64, slope: f64) -> Slaved {
        // z_ss' = sgn(v) g' / sigma0, sigma0 / a = g / |v|
        let dz = slope * self.inv_sigma0;
        let per_rate = g / v.abs();
        Slaved {
            z_ss: lugre::steady_state(self.inv_sigma0, g, v),
            lag: -dz * per_rate * self.inv_sigma0,
            inertia: (self.sigma.sigma1 - per_rate) * dz,
        }
    }

    /// `sigma2` modulated by `lv`.
    #[inline]
    fn sigma2(&self, lv: &Level) -> f64 {
        lv.visc * self.sigma.sigma2
    }

    /// The friction (6) and `z'` (4) at `g = g(v)`.
    #[inline]
    fn eval(&self, v: f64, z: f64, g: f64, lv: &Level) -> (f64, f64) {
        if !self.bristles {
            return (self.sigma2(lv) * v, 0.0);
        }
        let sigma = Sigma {
            sigma2: self.sigma2(lv),
            ..self.sigma
        };
        lugre::friction_and_rate(&sigma, sigma.sigma0, g, v, z)
    }

    /// The exact step of (4) over `h` at `g = g(v)`.
    #[inline]
    fn advance_z(&self, z: f64, v: f64, h: f64, g: f64) -> f64 {
        if v == 0.0 || !self.bristles {
            return z;
        }
        lugre::exact_step(self.sigma.sigma0, self.inv_sigma0, g, v, h).apply(z, 0.0)
    }
}

/// The plant with its divisions precomputed.
#[derive(Debug, Clone, Copy)]
struct Fast<'a> {
    p: &'a PlantParams,
    inv_n: f64,
    inv_jm: f64,
    inv_jl: f64,
    // motor bearing, gear meshing (at th_m'), load bearing (at th_l')
    el: [FastLuGre; 3],
    /// Some element's friction depends on the state.
    modulated: bool,
    /// The curves carry their slopes (for the slaved states' lag).
    slopes: bool,
}

/// A slaved bristle state's quasi-steady state (see [`FastLuGre::slaved`]).
#[derive(Debug, Clone, Copy)]
struct Slaved {
    z_ss: f64,
    lag: f64,
    inertia: f64,
}

/// How a substep treats each bristle state (see [`Fast::substep`]).
#[derive(Debug, Clone, Copy)]
struct Treatment {
    /// Frozen in the RK4 stages (fast, advanced exactly around them, or
    /// slaved).
    frozen: [bool; 3],
    /// On its (quasi-)steady state.
    slaved: [bool; 3],
    /// The slaved states keep their lag.
    lag: bool,
}

/// What a substep may meet (see [`Fast::substep`]).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Allow {
    /// Every bristle state slaved.
    Slaved,
    /// No fast state.
    SlavedOrSlow,
    /// Anything.
    Any,
}

/// How [`PlantParams::advance`] integrates a control period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Integration {
    /// Substeps per period where a bristle state is fast: neither slaved
    /// nor slow enough for RK4 (`1 < a h`).
    pub substeps: u32,
    /// Substeps per period where every bristle state is slaved or slow
    /// (stick, pre-sliding, reversals); a divisor of `substeps`, which
    /// disables the shortcut.
    pub slow_substeps: u32,
    /// Substeps per period when every bristle state is slaved throughout
    /// (sliding); `slow_substeps` or more disables the shortcut.
    pub sliding_substeps: u32,
    /// A bristle state is slaved when its rate `sigma0 |v| / g` times the
    /// fine substep (`dt / substeps`) exceeds this; infinite: never (the
    /// states are then integrated, or frozen and advanced exactly).
    pub slaved_rate: f64,
    /// A slaved state keeps its first-order lag behind the steady state
    /// (and the inertia the lag adds); `false`: it sits on the steady state.
    pub lag: bool,
}

impl Integration {
    /// `substeps` RK4 substeps with the stiff bristle states frozen and
    /// advanced exactly (Strang splitting), never slaved.
    pub const fn split(substeps: u32) -> Self {
        Integration {
            substeps,
            slow_substeps: substeps,
            sliding_substeps: substeps,
            slaved_rate: f64::INFINITY,
            lag: false,
        }
    }

    /// The slaved states with their lag, the testbed's default: periods
    /// where no bristle state is fast in 4 substeps, 8 where one is, sliding
    /// periods in 1; slaved from `a h_f > 1` (`h_f = dt / 8`).
    pub const fn lagged() -> Self {
        Integration {
            substeps: 8,
            slow_substeps: 4,
            sliding_substeps: 1,
            slaved_rate: 1.0,
            lag: true,
        }
    }

    /// The slaved states on their steady state, without the lag: 8
    /// substeps wherever a state is not slaved, sliding periods in 1,
    /// slaved from `a h_f > 5` (the baseline the lagged integration is
    /// measured against).
    pub const fn steady() -> Self {
        Integration {
            substeps: 8,
            slow_substeps: 8,
            sliding_substeps: 1,
            slaved_rate: 5.0,
            lag: false,
        }
    }
}

impl Default for Integration {
    fn default() -> Self {
        Integration::lagged()
    }
}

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
        let th = &self.thermal;
        if th.resistance > 0.0 {
            let f = k
                .forces_and_rates(s, u, [false; 3], [0.0; 3], &k.curves(s))
                .0
                .friction;
            let power =
                (f[0] * s.omega_m).abs() + (f[1] * s.omega_m).abs() + (f[2] * s.omega_l).abs();
            let target = th.resistance * power;
            s.temperature = target + (s.temperature - target) * (-dt / th.time_constant).exp();
        }
        taken
    }
}

impl Fast<'_> {
    /// The joint torque `tau_j` and the transmission ratio `1/N + e'`.
    #[inline]
    fn joint_torque(&self, s: &PlantState) -> (f64, f64) {
        let p = self.p;
        let (e, de) = p.te(s.theta_m);
        let ratio = self.inv_n + de;
        let defl = s.theta_m * self.inv_n + e - s.theta_l;
        let rate = ratio * s.omega_m - s.omega_l;
        (p.k_j * defl + p.d_j * rate, ratio)
    }

    /// The payload's gravity torque `m g l cos(th_l + alpha)` of (2), N m.
    #[inline]
    fn gravity(&self, theta_l: f64) -> f64 {
        let p = self.p;
        if p.gravity_torque == 0.0 {
            0.0
        } else {
            p.gravity_torque * (theta_l + p.gravity_offset).cos()
        }
    }

    /// Each element's modulation at the state `s`.
    #[inline]
    fn levels(&self, s: &PlantState) -> [Level; 3] {
        if !self.modulated {
            return [NOMINAL; 3];
        }
        let p = self.p;
        let tau = self.joint_torque(s).0.abs();
        let carried = [tau * self.inv_n, tau * self.inv_n, tau];
        let el = [&p.motor, &p.gear, &p.load];
        std::array::from_fn(|i| el[i].level(carried[i], s.theta_m, s.temperature))
    }

    /// `1 / (J + m)` of a side of inertia `J` (`1 / J` given) with the slaved
    /// states' added inertia `m`, at least `J / 2`.
    #[inline]
    fn inverse_inertia(&self, inv_j: f64, j: f64, m: f64) -> f64 {
        if m == 0.0 {
            inv_j
        } else {
            1.0 / (j + m).max(0.5 * j)
        }
    }

    /// The elements' curves at the state `s`.
    #[inline]
    fn curves(&self, s: &PlantState) -> Curves {
        let lv = self.levels(s);
        let speeds = [s.omega_m, s.omega_m, s.omega_l];
        let mut c = Curves {
            lv,
            g: [0.0; 3],
            slope: [0.0; 3],
        };
        for i in 0..3 {
            if self.el[i].bristles {
                let (e, v) = (&self.el[i], speeds[i]);
                if self.slopes {
                    (c.g[i], c.slope[i]) = e.curve(v, self.p.asymmetry, &lv[i]);
                } else {
                    c.g[i] = e.g(v, self.p.asymmetry, &lv[i]);
                }
            }
        }
        c
    }

    /// Accelerations and the bristle rates `z'` at the curves `c` of the
    /// state `s`; the states marked `slaved` sit on their steady state, with
    /// the added inertia `inertia`.
    #[inline]
    fn forces_and_rates(
        &self,
        s: &PlantState,
        u: f64,
        slaved: [bool; 3],
        inertia: [f64; 3],
        c: &Curves,
    ) -> (PlantForces, [f64; 3]) {
        let p = self.p;
        let (tau_j, ratio) = self.joint_torque(s);
        let eval = |i: usize, v: f64| {
            let e = &self.el[i];
            if slaved[i] {
                // on the steady state: sigma0 z_ss = sign(v) g(v), z' = 0
                (e.sigma.sigma0 * s.z[i] + e.sigma2(&c.lv[i]) * v, 0.0)
            } else {
                e.eval(v, s.z[i], c.g[i], &c.lv[i])
            }
        };
        let (f_m, zd_m) = eval(0, s.omega_m);
        let (f_h, zd_h) = eval(1, s.omega_m);
        let (f_l, zd_l) = eval(2, s.omega_l);
        (
            PlantForces {
                alpha_m: (u - f_m - f_h - p.offset_torque - ratio * tau_j)
                    * self.inverse_inertia(self.inv_jm, p.j_m, inertia[0] + inertia[1]),
                alpha_l: (tau_j - f_l - p.load_torque - self.gravity(s.theta_l))
                    * self.inverse_inertia(self.inv_jl, p.j_l, inertia[2]),
                tau_j,
                friction: [f_m, f_h, f_l],
            },
            [zd_m, zd_h, zd_l],
        )
    }

    /// One RK4 substep of `h` from `s`, whose curves are `c` (updated to
    /// the end's). A bristle state whose rate `a = sigma0 |v| / g` exceeds
    /// `slaved_above` is slaved, one with `a h > 1` otherwise is *fast*:
    /// frozen in the RK4 stages and advanced exactly around them. Returns
    /// `false`, the state untouched, when `allow` refuses what it found.
    #[allow(clippy::too_many_arguments)]
    fn substep(
        &self,
        s: &mut PlantState,
        c: &mut Curves,
        u: f64,
        h: f64,
        slaved_above: f64,
        lag: bool,
        allow: Allow,
    ) -> bool {
        let speeds = [s.omega_m, s.omega_m, s.omega_l];
        let rates: [f64; 3] = std::array::from_fn(|i| {
            if self.el[i].bristles {
                lugre::decay_rate(self.el[i].sigma.sigma0, c.g[i], speeds[i])
            } else {
                0.0
            }
        });
        let slaved: [bool; 3] =
            std::array::from_fn(|i| self.el[i].bristles && rates[i] > slaved_above);
        let frozen: [bool; 3] =
            std::array::from_fn(|i| slaved[i] || (self.el[i].bristles && rates[i] * h > 1.0));
        let t = Treatment {
            frozen,
            slaved,
            lag,
        };
        let refused = match allow {
            Allow::Slaved => (0..3).any(|i| self.el[i].bristles && !slaved[i]),
            Allow::SlavedOrSlow => (0..3).any(|i| frozen[i] && !slaved[i]),
            Allow::Any => false,
        };
        if refused {
            return false;
        }
        // a slaved state's distance d from its (quasi-)steady state decays
        // within the substep as the exact step of (4) says (by its E); its
        // force (sigma0 - sigma1 a) d acts as one impulse, of the integral
        // (1 - E) / a of the decay, at the substep's start. With the lag the
        // quasi-steady state needs the acceleration, which the first RK4
        // stage gives before the impulse (its speeds then take the impulse);
        // without it the impulse comes first, as it always did, so that the
        // integration without the lag is what it was to the bit.
        let impulses = |s: &mut PlantState, accel: [f64; 3]| {
            let mut dev = [0.0; 3];
            let mut dv = [0.0; 2];
            for i in 0..3 {
                if slaved[i] {
                    let e = &self.el[i];
                    let (sg, v) = (&e.sigma, speeds[i]);
                    let step = lugre::exact_step(sg.sigma0, e.inv_sigma0, c.g[i], v, h);
                    let mut z_q = step.z_ss;
                    if lag {
                        z_q += e.slaved(v, c.g[i], c.slope[i]).lag * accel[i];
                    }
                    let d = s.z[i] - z_q;
                    let impulse = (sg.sigma0 - sg.sigma1 * rates[i]) * d * step.hold;
                    if i < 2 {
                        s.omega_m -= impulse * self.inv_jm;
                        dv[0] -= impulse * self.inv_jm;
                    } else {
                        s.omega_l -= impulse * self.inv_jl;
                        dv[1] -= impulse * self.inv_jl;
                    }
                    dev[i] = d * step.decay;
                }
            }
            (dev, dv)
        };
        let (dev, y, k1) = if lag {
            // the half step moves only the fast states: the curves stay
            self.exact_half_steps(s, c, 0.5 * h, &t);
            let y0 = vector(s);
            let mut k1 = self.deriv_at(&y0, c, u, &t, s.temperature);
            let (dev, dv) = impulses(s, [k1[1], k1[1], k1[3]]);
            k1[0] += dv[0];
            k1[2] += dv[1];
            (dev, vector(s), k1)
        } else {
            let (dev, _) = impulses(s, [0.0; 3]);
            if slaved.iter().any(|&x| x) {
                *c = self.curves(s);
            }
            self.exact_half_steps(s, c, 0.5 * h, &t);
            let y = vector(s);
            let k1 = self.deriv_at(&y, c, u, &t, s.temperature);
            (dev, y, k1)
        };
        let at = |d: &[f64; 7], c: f64| -> [f64; 7] { std::array::from_fn(|i| y[i] + c * d[i]) };
        let k2 = self.deriv(&at(&k1, 0.5 * h), u, &t, s.temperature);
        let k3 = self.deriv(&at(&k2, 0.5 * h), u, &t, s.temperature);
        let k4 = self.deriv(&at(&k3, h), u, &t, s.temperature);
        let y1: [f64; 7] =
            std::array::from_fn(|i| y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
        s.theta_m = y1[0];
        s.omega_m = y1[1];
        s.theta_l = y1[2];
        s.omega_l = y1[3];
        s.z = [y1[4], y1[5], y1[6]];
        *c = self.curves(s);
        self.exact_half_steps(s, c, 0.5 * h, &t);
        let speeds = [s.omega_m, s.omega_m, s.omega_l];
        let accel = [k4[1], k4[1], k4[3]];
        for i in 0..3 {
            if slaved[i] {
                let q = self.el[i].slaved(speeds[i], c.g[i], c.slope[i]);
                s.z[i] = q.z_ss + dev[i];
                if lag {
                    s.z[i] += q.lag * accel[i];
                }
            }
        }
        true
    }

    /// Derivative of `[th_m, th_m', th_l, th_l', z0, z1, z2]` at the
    /// temperature rise `temperature`; the bristle states `t` marks frozen
    /// get a zero derivative, and those it marks slaved sit on their steady
    /// state at the current speed, with their lag's inertia if it says so.
    #[inline]
    fn deriv(&self, y: &[f64; 7], u: f64, t: &Treatment, temperature: f64) -> [f64; 7] {
        let x = state(y, temperature);
        self.deriv_at(y, &self.curves(&x), u, t, temperature)
    }

    /// [`Self::deriv`] at the curves `c` of `y`.
    #[inline]
    fn deriv_at(
        &self,
        y: &[f64; 7],
        c: &Curves,
        u: f64,
        t: &Treatment,
        temperature: f64,
    ) -> [f64; 7] {
        let Treatment {
            frozen,
            slaved,
            lag,
        } = *t;
        let mut x = state(y, temperature);
        let speeds = [x.omega_m, x.omega_m, x.omega_l];
        let mut inertia = [0.0; 3];
        for i in 0..3 {
            if slaved[i] {
                let q = self.el[i].slaved(speeds[i], c.g[i], c.slope[i]);
                x.z[i] = q.z_ss;
                if lag {
                    inertia[i] = q.inertia;
                }
            }
        }
        let (f, zd) = self.forces_and_rates(&x, u, slaved, inertia, c);
        let mut d = [y[1], f.alpha_m, y[3], f.alpha_l, 0.0, 0.0, 0.0];
        for i in 0..3 {
            if !frozen[i] {
                d[4 + i] = zd[i];
            }
        }
        d
    }

    /// The fast states (frozen, not slaved) advanced exactly over `h` at
    /// the curves `c` of `s`.
    fn exact_half_steps(&self, s: &mut PlantState, c: &Curves, h: f64, t: &Treatment) {
        let speeds = [s.omega_m, s.omega_m, s.omega_l];
        for (i, &v) in speeds.iter().enumerate() {
            if t.frozen[i] && !t.slaved[i] {
                s.z[i] = self.el[i].advance_z(s.z[i], v, h, c.g[i]);
            }
        }
    }
}

/// `[th_m, th_m', th_l, th_l', z0, z1, z2]` of `s`.
#[inline]
fn vector(s: &PlantState) -> [f64; 7] {
    [
        s.theta_m, s.omega_m, s.theta_l, s.omega_l, s.z[0], s.z[1], s.z[2],
    ]
}

/// The state of `[th_m, th_m', th_l, th_l', z0, z1, z2]` at the temperature
/// rise `temperature`.
#[inline]
fn state(y: &[f64; 7], temperature: f64) -> PlantState {
    PlantState {
        theta_m: y[0],
        omega_m: y[1],
        theta_l: y[2],
        omega_l: y[3],
        z: [y[4], y[5], y[6]],
        temperature,
    }
}
