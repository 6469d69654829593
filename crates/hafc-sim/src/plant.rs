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
//! - `a h <= 1` (stick, pre-sliding, reversals): inside the RK4 step, which
//!   keeps the bristle-inertia coupling (the ~870 Hz bristle resonance on
//!   the motor side) accurate;
//! - `1 < a h <= slaved_rate`: frozen in the RK4 step and advanced by two
//!   exact half steps of its linear ODE at the current speed around it
//!   (Strang splitting), unconditionally stable, `|z| <= Fs/sigma0`;
//! - `a h > slaved_rate` (sliding): *slaved*. Such a state reaches its steady
//!   state `z_ss = sign(v) g(v) / sigma0` within a fraction of the substep,
//!   so inside the RK4 stages it sits on `z_ss` at the stage's speed and its
//!   force is the static map `sign(v) g(v) + sigma2 v` (a smooth function
//!   of the speed, which RK4 integrates to its full order); its initial
//!   distance `d` from `z_ss` decays exactly (`d e^{-a h}`), and the force
//!   `(sigma0 - sigma1 a) d` of that transient is applied as one impulse.
//!
//! Slaving is what makes sliding cheap and accurate: the splitting of a
//! frozen state is formally second order, but its error constant grows with
//! `a`, so in sliding it converged only like `h` (BENCHMARKS.md gives the
//! figures). A period in which every bristle state stays slaved needs only
//! the mechanics resolved, so it is taken in `sliding_substeps` (default 1)
//! substeps, and redone with `substeps` (default 8) as soon as a state is not
//! slaved. Accuracy is checked by a test: the experiment's metrics at the
//! default settings are within 0.1 % of 64 substeps without the sliding
//! shortcut, with ideal sensors so that the comparison measures the
//! integration rather than the closed loop's sensitivity to quantisation.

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
        FastLuGre::new(self).eval(v, z, asym, &NOMINAL).0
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
        FastLuGre::new(self).advance_z(z, v, h, asym, &NOMINAL)
    }
}

/// A LuGre element with its divisions precomputed (the integrator's hot
/// path evaluates each element 32 times per control period). Its equations
/// are hafc-core's (`hafc_core::lugre`): `g` (5), the rate (4) and the
/// friction (6), the steady state and the exact step of (4), with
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

impl FastLuGre {
    fn new(e: &FrictionElement) -> Self {
        FastLuGre {
            fc: e.fc,
            dfs: e.fs - e.fc,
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

    /// `g(v)`, the levels scaled by `asym` for `v < 0` and modulated by
    /// `lv`.
    #[inline]
    fn g(&self, v: f64, asym: f64, lv: &Level) -> f64 {
        let s = if v < 0.0 { asym } else { 1.0 };
        // Beyond (v/vs)^2 = 50 the Stribeck term is below 2e-22 of Fs: no
        // longer representable next to Fc, so skip the exp (the result is
        // the same).
        let g0 = if v * v * self.inv_vs2 > 50.0 {
            self.fc
        } else {
            lugre::stribeck(self.fc, self.dfs, self.inv_vs2, v)
        };
        s * (lv.scale * (g0 + lv.add))
    }

    /// `sigma2` modulated by `lv`.
    #[inline]
    fn sigma2(&self, lv: &Level) -> f64 {
        lv.visc * self.sigma.sigma2
    }

    #[inline]
    fn eval(&self, v: f64, z: f64, asym: f64, lv: &Level) -> (f64, f64) {
        if !self.bristles {
            return (self.sigma2(lv) * v, 0.0);
        }
        let sigma = Sigma {
            sigma2: self.sigma2(lv),
            ..self.sigma
        };
        lugre::friction_and_rate(&sigma, sigma.sigma0, self.g(v, asym, lv), v, z)
    }

    #[inline]
    fn advance_z(&self, z: f64, v: f64, h: f64, asym: f64, lv: &Level) -> f64 {
        if v == 0.0 || !self.bristles {
            return z;
        }
        let g = self.g(v, asym, lv);
        lugre::exact_step(self.sigma.sigma0, self.inv_sigma0, g, v, h).apply(z, 0.0)
    }

    /// The steady state `sgn(v) g(v) / sigma0` at the speed `v`.
    #[inline]
    fn z_ss(&self, v: f64, asym: f64, lv: &Level) -> f64 {
        lugre::steady_state(self.inv_sigma0, self.g(v, asym, lv), v)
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
}

/// How [`PlantParams::advance`] integrates a control period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Integration {
    /// Substeps per period where a bristle state is not slaved (stick,
    /// pre-sliding, reversals).
    pub substeps: u32,
    /// Substeps per period when every bristle state is slaved throughout
    /// (sliding); `substeps` or more disables the shortcut.
    pub sliding_substeps: u32,
    /// A bristle state is slaved when its rate `sigma0 |v| / g` times the
    /// fine substep exceeds this; infinite: never (the states are then
    /// integrated, or frozen and advanced exactly, as before slaving).
    pub slaved_rate: f64,
}

impl Integration {
    /// `substeps` RK4 substeps with the stiff bristle states frozen and
    /// advanced exactly (Strang splitting), never slaved.
    pub const fn split(substeps: u32) -> Self {
        Integration {
            substeps,
            sliding_substeps: substeps,
            slaved_rate: f64::INFINITY,
        }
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
        }
    }

    /// Accelerations at a state with torque `u` (N m, already limited).
    #[inline]
    pub fn forces(&self, s: &PlantState, u: f64) -> PlantForces {
        let k = self.fast();
        k.forces_and_rates(s, u, [false; 3], &k.levels(s)).0
    }

    /// Advances by `dt` with the torque `u` held (clamped to the limit), as
    /// `integration` says (see the module documentation).
    pub fn advance(&self, s: &mut PlantState, u: f64, dt: f64, integration: Integration) {
        let u = u.clamp(-self.u_max, self.u_max);
        let k = self.fast();
        let fine = dt / f64::from(integration.substeps);
        let slaved_above = integration.slaved_rate / fine;
        let coarse = integration.sliding_substeps;
        let start = *s;
        // sliding: every bristle state slaved over the whole period
        let sliding = coarse < integration.substeps
            && k.substeps(s, u, dt / f64::from(coarse), coarse, slaved_above, true);
        if !sliding {
            *s = start;
            k.substeps(s, u, fine, integration.substeps, slaved_above, false);
        }
        let th = &self.thermal;
        if th.resistance > 0.0 {
            let f = k
                .forces_and_rates(s, u, [false; 3], &k.levels(s))
                .0
                .friction;
            let power =
                (f[0] * s.omega_m).abs() + (f[1] * s.omega_m).abs() + (f[2] * s.omega_l).abs();
            let target = th.resistance * power;
            s.temperature = target + (s.temperature - target) * (-dt / th.time_constant).exp();
        }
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

    /// Accelerations and the bristle rates `z'`, with the elements
    /// modulated by `lv` (the state's [`Self::levels`]).
    #[inline]
    fn forces_and_rates(
        &self,
        s: &PlantState,
        u: f64,
        slaved: [bool; 3],
        lv: &[Level; 3],
    ) -> (PlantForces, [f64; 3]) {
        let p = self.p;
        let (tau_j, ratio) = self.joint_torque(s);
        let eval = |i: usize, v: f64| {
            let e = &self.el[i];
            if slaved[i] {
                // on the steady state: sigma0 z_ss = sign(v) g(v), z' = 0
                (e.sigma.sigma0 * s.z[i] + e.sigma2(&lv[i]) * v, 0.0)
            } else {
                e.eval(v, s.z[i], p.asymmetry, &lv[i])
            }
        };
        let (f_m, zd_m) = eval(0, s.omega_m);
        let (f_h, zd_h) = eval(1, s.omega_m);
        let (f_l, zd_l) = eval(2, s.omega_l);
        (
            PlantForces {
                alpha_m: (u - f_m - f_h - ratio * tau_j) * self.inv_jm,
                alpha_l: (tau_j - f_l - p.load_torque - self.gravity(s.theta_l)) * self.inv_jl,
                tau_j,
                friction: [f_m, f_h, f_l],
            },
            [zd_m, zd_h, zd_l],
        )
    }

    /// `n` substeps of `h`; bristle states whose rate `sigma0 |v| / g`
    /// exceeds `slaved_above` are slaved, those above `1/h` frozen and
    /// advanced exactly, the others integrated by RK4. With `all_slaved`,
    /// returns `false` (the state then partly advanced) as soon as a bristle
    /// state is not slaved.
    fn substeps(
        &self,
        s: &mut PlantState,
        u: f64,
        h: f64,
        n: u32,
        slaved_above: f64,
        all_slaved: bool,
    ) -> bool {
        let asym = self.p.asymmetry;
        for _ in 0..n {
            let speeds = [s.omega_m, s.omega_m, s.omega_l];
            let lv = self.levels(s);
            let g: [f64; 3] = std::array::from_fn(|i| self.el[i].g(speeds[i], asym, &lv[i]));
            let rates: [f64; 3] = std::array::from_fn(|i| {
                if self.el[i].bristles {
                    lugre::decay_rate(self.el[i].sigma.sigma0, g[i], speeds[i])
                } else {
                    0.0
                }
            });
            let slaved: [bool; 3] =
                std::array::from_fn(|i| self.el[i].bristles && rates[i] > slaved_above);
            if all_slaved && (0..3).any(|i| self.el[i].bristles && !slaved[i]) {
                return false;
            }
            let frozen: [bool; 3] =
                std::array::from_fn(|i| slaved[i] || (self.el[i].bristles && rates[i] * h > 1.0));
            // a slaved state's distance d from its steady state decays within
            // the substep as the exact step of (4) says (by its E); its force
            // (sigma0 - sigma1 a) d acts as one impulse, of the integral
            // (1 - E) / a of the decay
            let mut dev = [0.0; 3];
            for i in 0..3 {
                if slaved[i] {
                    let e = &self.el[i];
                    let (sg, v) = (&e.sigma, speeds[i]);
                    let step = lugre::exact_step(sg.sigma0, e.inv_sigma0, g[i], v, h);
                    let d = s.z[i] - step.z_ss;
                    let impulse = (sg.sigma0 - sg.sigma1 * rates[i]) * d * step.hold;
                    if i < 2 {
                        s.omega_m -= impulse * self.inv_jm;
                    } else {
                        s.omega_l -= impulse * self.inv_jl;
                    }
                    dev[i] = d * step.decay;
                }
            }
            self.exact_half_steps(s, 0.5 * h, frozen, slaved);
            let y = [
                s.theta_m, s.omega_m, s.theta_l, s.omega_l, s.z[0], s.z[1], s.z[2],
            ];
            let at =
                |d: &[f64; 7], c: f64| -> [f64; 7] { std::array::from_fn(|i| y[i] + c * d[i]) };
            let k1 = self.deriv(&y, u, frozen, slaved, s.temperature);
            let k2 = self.deriv(&at(&k1, 0.5 * h), u, frozen, slaved, s.temperature);
            let k3 = self.deriv(&at(&k2, 0.5 * h), u, frozen, slaved, s.temperature);
            let k4 = self.deriv(&at(&k3, h), u, frozen, slaved, s.temperature);
            let y1: [f64; 7] = std::array::from_fn(|i| {
                y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            });
            s.theta_m = y1[0];
            s.omega_m = y1[1];
            s.theta_l = y1[2];
            s.omega_l = y1[3];
            s.z = [y1[4], y1[5], y1[6]];
            self.exact_half_steps(s, 0.5 * h, frozen, slaved);
            let speeds = [s.omega_m, s.omega_m, s.omega_l];
            let lv = self.levels(s);
            for i in 0..3 {
                if slaved[i] {
                    s.z[i] = self.el[i].z_ss(speeds[i], asym, &lv[i]) + dev[i];
                }
            }
        }
        true
    }

    /// Derivative of `[th_m, th_m', th_l, th_l', z0, z1, z2]` at the
    /// temperature rise `temperature`; the bristle
    /// states marked `frozen` get a zero derivative, and those marked
    /// `slaved` sit on their steady state at the current speed.
    #[inline]
    fn deriv(
        &self,
        y: &[f64; 7],
        u: f64,
        frozen: [bool; 3],
        slaved: [bool; 3],
        temperature: f64,
    ) -> [f64; 7] {
        let mut x = PlantState {
            theta_m: y[0],
            omega_m: y[1],
            theta_l: y[2],
            omega_l: y[3],
            z: [y[4], y[5], y[6]],
            temperature,
        };
        let lv = self.levels(&x);
        let speeds = [x.omega_m, x.omega_m, x.omega_l];
        for i in 0..3 {
            if slaved[i] {
                x.z[i] = self.el[i].z_ss(speeds[i], self.p.asymmetry, &lv[i]);
            }
        }
        let (f, zd) = self.forces_and_rates(&x, u, slaved, &lv);
        let mut d = [y[1], f.alpha_m, y[3], f.alpha_l, 0.0, 0.0, 0.0];
        for i in 0..3 {
            if !frozen[i] {
                d[4 + i] = zd[i];
            }
        }
        d
    }

    fn exact_half_steps(&self, s: &mut PlantState, h: f64, frozen: [bool; 3], slaved: [bool; 3]) {
        let speeds = [s.omega_m, s.omega_m, s.omega_l];
        let lv = self.levels(s);
        for i in 0..3 {
            if frozen[i] && !slaved[i] {
                s.z[i] = self.el[i].advance_z(s.z[i], speeds[i], h, self.p.asymmetry, &lv[i]);
            }
        }
    }
}
