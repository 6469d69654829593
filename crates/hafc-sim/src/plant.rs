//! The two-mass plant (1)-(2) with three dynamic frictions.
//!
//! ```text
//! Jm th_m'' + f_m + f_h = u - (1/N + e'(th_m)) tau_j                 (1)
//! Jl th_l''  + f_l      = tau_j                                       (2)
//! tau_j = k_j (th_m/N + e(th_m) - th_l) + d_j (th_m'/N + e'(th_m) th_m' - th_l')
//! ```
//!
//! `e(th_m)` is the harmonic drive's transmission error, a small kinematic
//! error periodic in the motor angle (`A sin(h th_m + phi)`, mainly at
//! `h = 2`, twice the wave-generator frequency); `1/N + e'` is the
//! transmission's virtual-work ratio, so the joint conserves energy.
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
//! # Integration
//! The torque is held over each control period, which is split into
//! `substeps`, each a classical RK4 step of the state
//! `(th_m, th_m', th_l, th_l', z_m, z_h, z_l)`. The bristle states are stiff
//! at speed (`sigma0 |v| / g` reaches 10^5-10^6 1/s), far past RK4's stability
//! limit, so a bristle state whose rate exceeds `1/h` over a substep is taken
//! out of the RK4 step (frozen in it) and advanced instead by two exact half
//! steps of its linear ODE at the current speed around it (Strang
//! splitting). That treatment is unconditionally stable and keeps
//! `|z| <= Fs/sigma0`; at such speeds `z` is slaved to `v`, so the splitting
//! costs no accuracy. At low speed, where the bristles and the inertia
//! interact (pre-sliding, the ~700 Hz bristle resonance on the motor side),
//! the bristle states stay inside the RK4 step. Convergence is checked by a
//! test (halving the substep changes the experiment's error metrics by less
//! than 0.1 %, with ideal sensors so that the comparison measures the
//! integration rather than the closed loop's sensitivity to quantisation).

use serde::{Deserialize, Serialize};

/// One standard LuGre friction, in the units of the side it acts on.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LuGre {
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
}

impl LuGre {
    /// `g(v)`, with the levels scaled by `asym` for `v < 0`.
    #[inline]
    pub fn g(&self, v: f64, asym: f64) -> f64 {
        FastLuGre::new(self).g(v, asym)
    }

    /// `false` for a purely viscous element (`Fc = Fs = 0`: no bristles).
    #[inline]
    fn has_bristles(&self) -> bool {
        self.fs > 0.0
    }

    /// Friction torque for speed `v` and bristle state `z`.
    #[inline]
    pub fn force(&self, v: f64, z: f64, asym: f64) -> f64 {
        FastLuGre::new(self).eval(v, z, asym).0
    }

    /// Steady-state friction at the constant speed `v`, the element's static
    /// map: `g(v) sgn(v) + sigma2 v` (`sigma2 v` without bristles).
    #[inline]
    pub fn steady(&self, v: f64, asym: f64) -> f64 {
        let coulomb = if self.has_bristles() && v != 0.0 {
            self.g(v, asym) * v.signum()
        } else {
            0.0
        };
        coulomb + self.sigma2 * v
    }

    /// Exact solution of `z' = v - sigma0 |v| / g z` over `h` with `v` held.
    #[inline]
    pub fn advance_z(&self, z: f64, v: f64, h: f64, asym: f64) -> f64 {
        FastLuGre::new(self).advance_z(z, v, h, asym)
    }
}

/// A LuGre element with its divisions precomputed (the integrator's hot
/// path evaluates each element 32 times per control period).
#[derive(Debug, Clone, Copy)]
struct FastLuGre {
    fc: f64,
    dfs: f64,
    inv_vs: f64,
    sigma0: f64,
    sigma1: f64,
    sigma2: f64,
    bristles: bool,
}

impl FastLuGre {
    fn new(e: &LuGre) -> Self {
        FastLuGre {
            fc: e.fc,
            dfs: e.fs - e.fc,
            inv_vs: 1.0 / e.vs,
            sigma0: e.sigma0,
            sigma1: e.sigma1,
            sigma2: e.sigma2,
            bristles: e.has_bristles(),
        }
    }

    #[inline]
    fn g(&self, v: f64, asym: f64) -> f64 {
        let s = if v < 0.0 { asym } else { 1.0 };
        let r = v * self.inv_vs;
        let r2 = r * r;
        // Beyond r^2 = 50 the Stribeck term is below 2e-22 of Fs: no longer
        // representable next to Fc, so skip the exp (the result is the same).
        if r2 > 50.0 {
            return s * self.fc;
        }
        s * (self.fc + self.dfs * (-r2).exp())
    }

    #[inline]
    fn eval(&self, v: f64, z: f64, asym: f64) -> (f64, f64) {
        if !self.bristles {
            return (self.sigma2 * v, 0.0);
        }
        let zd = v - self.sigma0 * v.abs() * z / self.g(v, asym);
        (self.sigma0 * z + self.sigma1 * zd + self.sigma2 * v, zd)
    }

    #[inline]
    fn advance_z(&self, z: f64, v: f64, h: f64, asym: f64) -> f64 {
        if v == 0.0 || !self.bristles {
            return z;
        }
        let g = self.g(v, asym);
        let a = self.sigma0 * v.abs() / g;
        let z_ss = v.signum() * g / self.sigma0;
        let x = a * h;
        // exp(-50) < 2e-22: the state has settled on z_ss to the last bit
        if x > 50.0 {
            return z_ss;
        }
        z_ss + (z - z_ss) * (-x).exp()
    }

    #[inline]
    fn stiff(&self, v: f64, h: f64, asym: f64) -> bool {
        self.bristles && self.sigma0 * v.abs() * h > self.g(v, asym)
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
    pub motor: LuGre,
    /// Gear meshing friction (motor side).
    pub gear: LuGre,
    /// Load bearing friction (load side).
    pub load: LuGre,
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
        }
    }

    /// Accelerations at a state with torque `u` (N m, already limited).
    #[inline]
    pub fn forces(&self, s: &PlantState, u: f64) -> PlantForces {
        self.fast().forces_and_rates(s, u).0
    }

    /// Advances by `dt` with the torque `u` held (clamped to the limit), in
    /// `substeps` substeps (see the module documentation).
    pub fn advance(&self, s: &mut PlantState, u: f64, dt: f64, substeps: u32) {
        let u = u.clamp(-self.u_max, self.u_max);
        let h = dt / f64::from(substeps);
        let k = self.fast();
        for _ in 0..substeps {
            // Which bristle states are stiff over this substep: rate
            // sigma0 |v| / g above 1/h. Those take exact half steps at the
            // current speed around an RK4 step in which they are frozen; the
            // others are integrated by RK4 with the mechanics, which keeps
            // the bristle-inertia coupling of pre-sliding accurate.
            let speeds = [s.omega_m, s.omega_m, s.omega_l];
            let frozen: [bool; 3] =
                std::array::from_fn(|i| k.el[i].stiff(speeds[i], h, self.asymmetry));
            k.exact_half_steps(s, 0.5 * h, frozen);
            let y = [
                s.theta_m, s.omega_m, s.theta_l, s.omega_l, s.z[0], s.z[1], s.z[2],
            ];
            let at =
                |d: &[f64; 7], c: f64| -> [f64; 7] { std::array::from_fn(|i| y[i] + c * d[i]) };
            let k1 = k.deriv(&y, u, frozen);
            let k2 = k.deriv(&at(&k1, 0.5 * h), u, frozen);
            let k3 = k.deriv(&at(&k2, 0.5 * h), u, frozen);
            let k4 = k.deriv(&at(&k3, h), u, frozen);
            let y1: [f64; 7] = std::array::from_fn(|i| {
                y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            });
            s.theta_m = y1[0];
            s.omega_m = y1[1];
            s.theta_l = y1[2];
            s.omega_l = y1[3];
            s.z = [y1[4], y1[5], y1[6]];
            k.exact_half_steps(s, 0.5 * h, frozen);
        }
    }

    /// Total energy (kinetic plus joint spring), J, for tests.
    pub fn energy(&self, s: &PlantState) -> f64 {
        let (e, _) = self.te(s.theta_m);
        let defl = s.theta_m / self.n + e - s.theta_l;
        0.5 * self.j_m * s.omega_m * s.omega_m
            + 0.5 * self.j_l * s.omega_l * s.omega_l
            + 0.5 * self.k_j * defl * defl
    }
}

impl Fast<'_> {
    /// Accelerations and the bristle rates `z'`.
    #[inline]
    fn forces_and_rates(&self, s: &PlantState, u: f64) -> (PlantForces, [f64; 3]) {
        let p = self.p;
        let (e, de) = p.te(s.theta_m);
        let ratio = self.inv_n + de;
        let defl = s.theta_m * self.inv_n + e - s.theta_l;
        let rate = ratio * s.omega_m - s.omega_l;
        let tau_j = p.k_j * defl + p.d_j * rate;
        let (f_m, zd_m) = self.el[0].eval(s.omega_m, s.z[0], p.asymmetry);
        let (f_h, zd_h) = self.el[1].eval(s.omega_m, s.z[1], p.asymmetry);
        let (f_l, zd_l) = self.el[2].eval(s.omega_l, s.z[2], p.asymmetry);
        (
            PlantForces {
                alpha_m: (u - f_m - f_h - ratio * tau_j) * self.inv_jm,
                alpha_l: (tau_j - f_l) * self.inv_jl,
                tau_j,
                friction: [f_m, f_h, f_l],
            },
            [zd_m, zd_h, zd_l],
        )
    }

    /// Derivative of `[th_m, th_m', th_l, th_l', z0, z1, z2]`; the bristle
    /// states marked `frozen` get a zero derivative.
    #[inline]
    fn deriv(&self, y: &[f64; 7], u: f64, frozen: [bool; 3]) -> [f64; 7] {
        let x = PlantState {
            theta_m: y[0],
            omega_m: y[1],
            theta_l: y[2],
            omega_l: y[3],
            z: [y[4], y[5], y[6]],
        };
        let (f, zd) = self.forces_and_rates(&x, u);
        let mut d = [y[1], f.alpha_m, y[3], f.alpha_l, 0.0, 0.0, 0.0];
        for i in 0..3 {
            if !frozen[i] {
                d[4 + i] = zd[i];
            }
        }
        d
    }

    fn exact_half_steps(&self, s: &mut PlantState, h: f64, frozen: [bool; 3]) {
        let speeds = [s.omega_m, s.omega_m, s.omega_l];
        for i in 0..3 {
            if frozen[i] {
                s.z[i] = self.el[i].advance_z(s.z[i], speeds[i], h, self.p.asymmetry);
            }
        }
    }
}
