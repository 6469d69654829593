//! The plant's friction elements: each a standard LuGre model with its own
//! parameters, and the state dependence of its levels (the [plant's
//! documentation](super)).

use hafc_core::lugre::{self, Sigma};
use serde::{Deserialize, Serialize};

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

pub(super) fn default_ripple_harmonic() -> f64 {
    2.0
}

/// The drive's thermal state `T' = (R P - T) / tau_T` (see the [module
/// documentation](super)).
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
/// documentation](super)): levels `scale (g0 + add)`, viscous `visc sigma2`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Level {
    pub(super) scale: f64,
    pub(super) add: f64,
    pub(super) visc: f64,
}

/// The element's own constant levels.
pub(super) const NOMINAL: Level = Level {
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
    pub(super) fn modulated(&self) -> bool {
        self.load_coefficient != 0.0 || self.ripple != 0.0 || self.thermal_sensitivity != 0.0
    }

    /// The modulation at carried torque `tau_c`, motor angle `theta_m` and
    /// temperature rise `temp`.
    #[inline]
    pub(super) fn level(&self, tau_c: f64, theta_m: f64, temp: f64) -> Level {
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
    pub(super) fn has_bristles(&self) -> bool {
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
pub(super) struct FastLuGre {
    pub(super) fc: f64,
    pub(super) dfs: f64,
    pub(super) inv_vs2: f64,
    pub(super) sigma: Sigma<f64>,
    pub(super) inv_sigma0: f64,
    pub(super) bristles: bool,
}

/// The three elements' `g` and `sgn(v) g'` at one state, with their
/// modulation: what every evaluation at that state shares.
#[derive(Debug, Clone, Copy)]
pub(super) struct Curves {
    pub(super) lv: [Level; 3],
    pub(super) g: [f64; 3],
    pub(super) slope: [f64; 3],
}

impl FastLuGre {
    pub(super) fn new(e: &FrictionElement) -> Self {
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
    pub(super) fn curve(&self, v: f64, asym: f64, lv: &Level) -> (f64, f64) {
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
    pub(super) fn g(&self, v: f64, asym: f64, lv: &Level) -> f64 {
        self.curve(v, asym, lv).0
    }

    /// A slaved state at the speed `v` (`a > 0`), from `g(v)` and
    /// `sgn(v) g'(v)`: its steady state `z_ss`, the lag `-z_ss'(v) / a` it
    /// keeps per unit of acceleration, and the inertia
    /// `(sigma1 - sigma0 / a) z_ss'(v)` that the lag adds to its side (see
    /// the module documentation, "Integration").
    #[inline]
    pub(super) fn slaved(&self, v: f64, g: f64, slope: f64) -> Slaved {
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
    pub(super) fn sigma2(&self, lv: &Level) -> f64 {
        lv.visc * self.sigma.sigma2
    }

    /// The friction (6) and `z'` (4) at `g = g(v)`.
    #[inline]
    pub(super) fn eval(&self, v: f64, z: f64, g: f64, lv: &Level) -> (f64, f64) {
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
    pub(super) fn advance_z(&self, z: f64, v: f64, h: f64, g: f64) -> f64 {
        if v == 0.0 || !self.bristles {
            return z;
        }
        lugre::exact_step(self.sigma.sigma0, self.inv_sigma0, g, v, h).apply(z, 0.0)
    }
}

/// A slaved bristle state's quasi-steady state (see [`FastLuGre::slaved`]).
#[derive(Debug, Clone, Copy)]
pub(super) struct Slaved {
    pub(super) z_ss: f64,
    pub(super) lag: f64,
    pub(super) inertia: f64,
}
