//! The compensator's friction model: the modified LuGre model (4)-(7).
//!
//! ```text
//! z'   = v - beta |v| / g(v) * z                         (4)
//! g(v) = Fc + (Fs - Fc) exp(-(v/vs)^2)                   (5)
//! F    = sigma0 z + sigma1 z' + sigma2 v                 (6)
//! F    = K^T Phi,  K   = [sigma1 + sigma2, sigma0, beta sigma1]^T
//!                  Phi = [v, z, -|v| z / g(v)]^T          (7)
//! ```
//!
//! `v` is the motor velocity (rad/s), `z` the internal (bristle) state (rad),
//! `F` the total friction referred to the motor side (N m). `beta` (N m/rad)
//! is a fixed nominal micro-stiffness, which makes `F` linear in `K`.
//!
//! # Discretisation of (4)
//!
//! With `v` held over a sample of length `dt`, (4) is linear in `z` with rate
//! `a = beta |v| / g(v)`. At motor speeds `a` reaches 10^4-10^6 1/s, far past
//! explicit Euler's stability limit `a dt < 2` at any practical sample rate.
//! hafc uses the exact solution of the held-input ODE instead
//! (an exponential integrator):
//!
//! ```text
//! z(k+1) = E z(k) + (1 - E) z_ss + D w,   E = exp(-a dt),
//! z_ss   = sgn(v) g(v) / beta,            D = (1 - E) / a  (= dt when a = 0)
//! ```
//!
//! where `w` is any additional forcing held over the sample (the observer
//! corrections of (17)-(18)). It is unconditionally stable (`0 < E <= 1`),
//! exact for constant `v`, and, because `z(k+1)` is a convex combination of
//! `z(k)` and `z_ss` with `|z_ss| <= Fs/beta`, it keeps Property 1 in floating
//! point for every speed and sample time. See [`InternalStep`].
//!
//! # The load-torque term (7a), an extension
//!
//! The meshing friction of a strain-wave gear and a bearing's friction grow
//! with the torque they carry (Tuttle and Seering, IEEE T-RA 1996, fit the
//! Coulomb level of a harmonic drive rising about linearly with the
//! transmitted torque). hafc extends (7) by one term that keeps `F` linear
//! in its parameters:
//!
//! ```text
//! F = K^T Phi + mu Phi_tau,  Phi_tau = c z,  c = beta |tau_l| / (N g(v))   (7a)
//! ```
//!
//! `tau_l` is the torque the joint transmits (load side, N m), so
//! `|tau_l|/N` is its motor-referred magnitude and `mu` (dimensionless) the
//! rise of the Coulomb level per unit of it, the load-dependent elements'
//! coefficients summed as they act on the motor side. `beta z / g` is the
//! bristle state normalised to its steady state: it is `sgn(v)` in gross
//! sliding, so there `F` gains `mu |tau_l| sgn(v) / N`, and it follows the
//! pre-sliding transition as the rest of the model does (at rest, no torque
//! from the term that the bristle has not built up). `mu = 0` is (7).

use crate::error::{check, Error};
use crate::Real;
use nalgebra::Vector3;

/// Static-map parameters of the modified LuGre model, in SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "bake", derive(databake::Bake), databake(path = hafc_core::lugre))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct LuGreConfig<T> {
    /// Nominal micro-stiffness `beta` of (4), N m/rad (the standard LuGre's
    /// `sigma0`). Positive.
    pub beta: T,
    /// Coulomb level `Fc` of (5), N m (motor side). Positive.
    pub fc: T,
    /// Static (breakaway) level `Fs` of (5), N m. `Fs >= Fc`.
    pub fs: T,
    /// Stribeck velocity `vs` of (5), rad/s. Positive.
    pub vs: T,
}

/// Validated [`LuGreConfig`]: evaluates (4)-(7).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LuGre<T> {
    beta: T,
    fc: T,
    dfs: T,
    inv_vs2: T,
    inv_beta: T,
    /// `(v/vs)^2` from which `g(v)` rounds to exactly `Fc` ([`LuGre::g`]).
    flat: T,
}

impl<T: Real> LuGreConfig<T> {
    /// Validates the parameters (`beta, fc, vs > 0`, `fs >= fc`).
    ///
    /// ```
    /// use hafc_core::lugre::LuGreConfig;
    /// use hafc_core::Error;
    /// let bad = LuGreConfig { beta: 1e4, fc: 0.2, fs: 0.1, vs: 0.1 };
    /// assert_eq!(bad.try_build(), Err(Error::OutOfRange("lugre: fs < fc")));
    /// ```
    pub fn try_build(&self) -> Result<LuGre<T>, Error> {
        let beta = check::positive(self.beta, "lugre.beta")?;
        let fc = check::positive(self.fc, "lugre.fc")?;
        let fs = check::positive(self.fs, "lugre.fs")?;
        let vs = check::positive(self.vs, "lugre.vs")?;
        if fs < fc {
            return Err(Error::OutOfRange("lugre: fs < fc"));
        }
        let inv_vs2 = T::one() / (vs * vs);
        if !inv_vs2.finite() {
            return Err(Error::OutOfRange("lugre.vs: too small, 1/vs^2 overflows"));
        }
        let dfs = fs - fc;
        // (Fs - Fc) exp(-x) <= Fc eps / 16 < ulp(Fc) / 4 from x = flat on:
        // Fc plus that rounds to Fc, whatever the exponential's own rounding
        let flat = (dfs * T::of(16.0) / (fc * T::default_epsilon())).log_e();
        Ok(LuGre {
            beta,
            fc,
            dfs,
            inv_vs2,
            inv_beta: T::one() / beta,
            flat: flat.at_least(T::zero()),
        })
    }
}

/// Physical parameters `(sigma0, sigma1, sigma2)` of (6).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "bake", derive(databake::Bake), databake(path = hafc_core::lugre))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct Sigma<T> {
    /// Bristle stiffness `sigma0`, N m/rad.
    pub sigma0: T,
    /// Bristle damping `sigma1`, N m s/rad.
    pub sigma1: T,
    /// Viscous coefficient `sigma2`, N m s/rad.
    pub sigma2: T,
}

impl<T: Real> Sigma<T> {
    /// The parameter vector of (7): `K = [sigma1 + sigma2, sigma0, beta sigma1]`.
    ///
    /// ```
    /// use hafc_core::lugre::Sigma;
    /// let k = Sigma { sigma0: 2.0, sigma1: 0.5, sigma2: 0.25 }.to_k(10.0);
    /// assert_eq!((k[0], k[1], k[2]), (0.75, 2.0, 5.0));
    /// ```
    pub fn to_k(&self, beta: T) -> Vector3<T> {
        Vector3::new(self.sigma1 + self.sigma2, self.sigma0, beta * self.sigma1)
    }

    /// Inverse of [`Sigma::to_k`]: `sigma1 = k2/beta`, `sigma2 = k0 - sigma1`,
    /// `sigma0 = k1`.
    pub fn from_k(k: &Vector3<T>, beta: T) -> Self {
        let sigma1 = k[2] / beta;
        Sigma {
            sigma0: k[1],
            sigma1,
            sigma2: k[0] - sigma1,
        }
    }
}

/// The exact one-sample solution of the internal-state ODE (4) with `v` held,
/// as derived in the [module documentation](self).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InternalStep<T> {
    /// `E = exp(-a dt)`, in `(0, 1]`.
    pub decay: T,
    /// `1 - E`, computed without cancellation.
    pub gain: T,
    /// `D = integral_0^dt exp(-a s) ds = (1 - E)/a`, s.
    pub hold: T,
    /// `z_ss = sgn(v) g(v) / beta`, the steady state of (4) at speed `v`.
    pub z_ss: T,
    /// `g(v)` of (5).
    pub g: T,
}

impl<T: Real> InternalStep<T> {
    /// `z(k+1)` of (4) from `z(k)`, with an extra held forcing `w` (rad/s):
    /// `E z + (1 - E) z_ss + D w`.
    #[inline]
    pub fn apply(&self, z: T, w: T) -> T {
        self.decay * z + self.gain * self.z_ss + self.hold * w
    }

    /// The regressor (7) at the step's speed `v`, with the `g(v)` the step
    /// has already evaluated: `[v, z, -|v| z_third / g]`. The observers pass
    /// their internal state as `z` and `z_third` (FB-A's (16) passes
    /// `zhat0` and `zhat1`, FF-A's (27) `zhat_d` twice).
    #[inline]
    pub fn regressor(&self, v: T, z: T, z_third: T) -> Vector3<T> {
        regressor(v, z, z_third, self.g)
    }

    /// `c` of (7a) at the step's speed for the motor-referred transmitted
    /// torque `tau` (N m), with the model's `beta`.
    #[inline]
    pub fn load_weight(&self, beta: T, tau: T) -> T {
        load_weight(beta, self.g, tau)
    }
}

/// `g(v) = Fc + (Fs - Fc) exp(-(v/vs)^2)` of (5) from `Fc`, `Fs - Fc` and
/// `1/vs^2`, N m, unvalidated (for parameters that move freely, as in a
/// fit); [`LuGre::g`] evaluates (5) through it.
#[inline]
pub fn stribeck<T: Real>(fc: T, dfs: T, inv_vs2: T, v: T) -> T {
    fc + dfs * (-(v * v) * inv_vs2).exp_fast()
}

/// [`stribeck`] and its slope `g'(v) = -2 v / vs^2 (Fs - Fc) exp(-(v/vs)^2)`,
/// N m s/rad, with one exponential (the testbed's plant slaves a fast
/// bristle state with its first-order lag, which needs `z_ss'(v)`).
#[inline]
pub fn stribeck_and_slope<T: Real>(fc: T, dfs: T, inv_vs2: T, v: T) -> (T, T) {
    let e = dfs * (-(v * v) * inv_vs2).exp_fast();
    (fc + e, -(v + v) * inv_vs2 * e)
}

/// The static map (31), `g sgn(v) + sigma2 v`, N m, from `g = g(v)`.
/// `sgn(0) = 0`: no torque at rest.
#[inline]
pub fn static_map<T: Real>(g: T, sigma2: T, v: T) -> T {
    g * v.sgn() + sigma2 * v
}

/// `z' = v - beta |v| z / g` of (4), rad/s, from `g = g(v)`.
#[inline]
pub fn z_rate<T: Real>(beta: T, g: T, v: T, z: T) -> T {
    v - beta * v.abs() * z / g
}

/// `(F, z')`: the friction (6) `sigma0 z + sigma1 z' + sigma2 v`, N m, and
/// the rate (4) it uses, from `g = g(v)`. The plant's standard LuGre
/// elements evaluate it with `beta = sigma0`.
#[inline]
pub fn friction_and_rate<T: Real>(s: &Sigma<T>, beta: T, g: T, v: T, z: T) -> (T, T) {
    let z_dot = z_rate(beta, g, v, z);
    (s.sigma0 * z + s.sigma1 * z_dot + s.sigma2 * v, z_dot)
}

/// The rate `a = beta |v| / g` at which (4) relaxes towards its steady
/// state at a held speed `v`, 1/s, from `g = g(v)`.
#[inline]
pub fn decay_rate<T: Real>(beta: T, g: T, v: T) -> T {
    beta * v.abs() / g
}

/// The steady state of (4) at a constant speed `v`,
/// `z_ss = sgn(v) g / beta`, rad, from `g = g(v)` and `1/beta`.
#[inline]
pub fn steady_state<T: Real>(inv_beta: T, g: T, v: T) -> T {
    v.sgn() * g * inv_beta
}

/// The exact step of (4) over `dt` seconds at held speed `v` (the module
/// documentation derives it), from `g = g(v)`, `beta` and `1/beta`.
/// [`LuGre::internal_step`] is this at the model's `g`; the testbed's plant
/// advances its standard LuGre elements with it (`beta = sigma0`).
#[inline]
pub fn exact_step<T: Real>(beta: T, inv_beta: T, g: T, v: T, dt: T) -> InternalStep<T> {
    let z_ss = steady_state(inv_beta, g, v);
    let a = decay_rate(beta, g, v);
    // past `EXPM1_SATURATED` the exponential is below the rounding of 1: the
    // same bits without the call (most samples of a fast bristle)
    let x = a * dt;
    let gain = if x > T::EXPM1_SATURATED {
        T::one()
    } else {
        -(-x).exp_m1_fast()
    };
    let hold = if a > T::zero() { gain / a } else { dt };
    InternalStep {
        decay: T::one() - gain,
        gain,
        hold,
        z_ss,
        g,
    }
}

/// `c = beta |tau| / g` of (7a), 1/rad, from `g = g(v)` and the
/// motor-referred transmitted torque `tau = tau_l / N` (N m): the load-torque
/// regressor is `Phi_tau = c z`.
#[inline]
pub fn load_weight<T: Real>(beta: T, g: T, tau: T) -> T {
    beta * tau.abs() / g
}

/// The regressor `Phi = [v, z, -|v| z_third / g]` of (7) from `g = g(v)`
/// (`z_third = z` in (7) itself; see [`InternalStep::regressor`]).
#[inline]
pub fn regressor<T: Real>(v: T, z: T, z_third: T, g: T) -> Vector3<T> {
    Vector3::new(v, z, -v.abs() * z_third / g)
}

impl<T: Real> LuGre<T> {
    /// `g(v) = Fc + (Fs - Fc) exp(-(v/vs)^2)`, (5), N m.
    ///
    /// ```
    /// # use hafc_core::lugre::LuGreConfig;
    /// let m = LuGreConfig { beta: 1e4, fc: 0.1, fs: 0.3, vs: 2.0 }.try_build().unwrap();
    /// assert_eq!(m.g(0.0), 0.3);
    /// // v = vs: 0.1 + 0.2 e^-1
    /// assert!((m.g(2.0) - (0.1 + 0.2 * (-1.0f64).exp())).abs() < 1e-15);
    /// ```
    #[inline]
    pub fn g(&self, v: T) -> T {
        // Beyond a few `vs` the Stribeck term is below the rounding of `Fc`:
        // the same bits without the exponential (most samples in motion).
        if v * v * self.inv_vs2 >= self.flat {
            self.fc
        } else {
            stribeck(self.fc, self.dfs, self.inv_vs2, v)
        }
    }

    /// The gross-sliding steady state (`z' = 0`) of (4)-(6): the static map
    /// `g(v) sgn(v) + sigma2 v`, (31), N m, with the viscous coefficient
    /// `sigma2` (N m s/rad). `sgn(0) = 0`: no torque at rest.
    ///
    /// ```
    /// # use hafc_core::lugre::LuGreConfig;
    /// let m = LuGreConfig { beta: 1e4, fc: 0.1, fs: 0.3, vs: 2.0 }.try_build().unwrap();
    /// // v = -2: -(0.1 + 0.2 e^-1) - 0.01 * 2
    /// let want = -(0.1 + 0.2 * (-1.0f64).exp()) - 0.02;
    /// assert!((m.static_map(-2.0, 0.01) - want).abs() < 1e-15);
    /// assert_eq!(m.static_map(0.0, 0.01), 0.0);
    /// ```
    #[inline]
    pub fn static_map(&self, v: T, sigma2: T) -> T {
        static_map(self.g(v), sigma2, v)
    }

    /// `z' = v - beta |v| z / g(v)`, (4), rad/s.
    #[inline]
    pub fn z_dot(&self, v: T, z: T) -> T {
        z_rate(self.beta, self.g(v), v, z)
    }

    /// The regressor `Phi = [v, z, -|v| z / g(v)]`, (7).
    #[inline]
    pub fn regressor(&self, v: T, z: T) -> Vector3<T> {
        regressor(v, z, z, self.g(v))
    }

    /// Friction `F = sigma0 z + sigma1 z' + sigma2 v`, (6), N m.
    #[inline]
    pub fn friction(&self, s: &Sigma<T>, v: T, z: T) -> T {
        self.friction_and_rate(s, v, z).0
    }

    /// `(F, z')`: the friction (6) and the internal-state rate (4) it uses.
    #[inline]
    pub fn friction_and_rate(&self, s: &Sigma<T>, v: T, z: T) -> (T, T) {
        friction_and_rate(s, self.beta, self.g(v), v, z)
    }

    /// Property 1's bound on the internal state: `|z| <= Fs/beta`, rad.
    #[inline]
    pub fn z_bound(&self) -> T {
        (self.fc + self.dfs) * self.inv_beta
    }

    /// `beta`, N m/rad.
    #[inline]
    pub fn beta(&self) -> T {
        self.beta
    }

    /// The exact step of (4) over `dt` seconds at held speed `v`.
    ///
    /// ```
    /// # use hafc_core::lugre::LuGreConfig;
    /// let m = LuGreConfig { beta: 1e4f64, fc: 0.1, fs: 0.1, vs: 1.0 }.try_build().unwrap();
    /// // a = beta |v| / g = 1e4 * 1 / 0.1 = 1e5 1/s: Euler at 1 kHz (a dt = 100) would
    /// // explode; the exact step lands on z_ss = g / beta = 1e-5 rad.
    /// let s = m.internal_step(1.0, 1e-3);
    /// assert!((s.apply(0.0, 0.0) - 1e-5).abs() < 1e-18);
    /// ```
    #[inline]
    pub fn internal_step(&self, v: T, dt: T) -> InternalStep<T> {
        exact_step(self.beta, self.inv_beta, self.g(v), v, dt)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn model<T: Real>() -> LuGre<T> {
        LuGreConfig {
            beta: T::of(1e4),
            fc: T::of(0.1),
            fs: T::of(0.3),
            vs: T::of(2.0),
        }
        .try_build()
        .unwrap()
    }

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * (1.0 + b.abs())
    }

    fn hand_values<T: Real>(tol: f64) {
        let m = model::<T>();
        // g(1) = 0.1 + 0.2 exp(-1/4) = 0.1 + 0.2 * 0.778800783 = 0.255760157
        assert!(close(m.g(T::of(1.0)).to_f64(), 0.255_760_156_7, tol));
        assert!(close(m.g(T::of(-1.0)).to_f64(), 0.255_760_156_7, tol));
        // z' at v = 1, z = 1e-5: 1 - 1e4 * 1 * 1e-5 / 0.255760157 = 1 - 0.390991 = 0.609009
        assert!(close(
            m.z_dot(T::of(1.0), T::of(1e-5)).to_f64(),
            0.609_009_4,
            tol.max(1e-6)
        ));
        // F with sigma = (1e4, 2, 0.05): 1e4*1e-5 + 2*0.609009 + 0.05 = 0.1 + 1.218019 + 0.05
        let s = Sigma {
            sigma0: T::of(1e4),
            sigma1: T::of(2.0),
            sigma2: T::of(0.05),
        };
        assert!(close(
            m.friction(&s, T::of(1.0), T::of(1e-5)).to_f64(),
            1.368_018_8,
            tol.max(1e-6)
        ));
        // Property 1 bound: Fs / beta = 0.3 / 1e4
        assert!(close(m.z_bound().to_f64(), 3e-5, tol));
        // K <-> sigma round trip
        let back = Sigma::from_k(&s.to_k(m.beta()), m.beta());
        assert!(close(back.sigma1.to_f64(), 2.0, tol));
        assert!(close(back.sigma2.to_f64(), 0.05, tol.max(1e-6)));
    }

    #[test]
    fn hand_values_f32() {
        hand_values::<f32>(1e-5);
    }
    #[test]
    fn hand_values_f64() {
        hand_values::<f64>(1e-9);
    }

    fn exact_step_matches_ode<T: Real>(tol: f64) {
        // Slow case (a dt = 0.0391): compare with the closed form
        // z(dt) = z_ss + (z0 - z_ss) exp(-a dt).
        let m = model::<T>();
        let (v, dt, z0) = (1e-3, 1e-3, -2e-5);
        let g = 0.1 + 0.2 * (-(v * v) / 4.0f64).exp();
        let a = 1e4 * v / g;
        let zss = g / 1e4;
        let want = zss + (z0 - zss) * (-a * dt).exp();
        let got = m
            .internal_step(T::of(v), T::of(dt))
            .apply(T::of(z0), T::zero());
        assert!(close(got.to_f64(), want, tol), "{got:?} vs {want}");
        // At rest the state holds and a forcing integrates as w dt.
        let s = m.internal_step(T::zero(), T::of(dt));
        assert_eq!(s.decay, T::one());
        assert!(close(
            s.apply(T::of(z0), T::of(2.0)).to_f64(),
            z0 + 2e-3,
            tol
        ));
    }
    #[test]
    fn exact_step_f32() {
        exact_step_matches_ode::<f32>(1e-5);
    }
    #[test]
    fn exact_step_f64() {
        exact_step_matches_ode::<f64>(1e-12);
    }

    /// The skips of `g` (past the Stribeck term's rounding) and of the
    /// exact step (past the exponential's) change no bit: against the full
    /// evaluation on a fine grid through both thresholds, for models from
    /// no Stribeck hump to a large one, in `f32` and `f64`.
    fn skips_are_exact<T: Real>() {
        for (fc, fs, vs) in [
            (0.1, 0.3, 2.0),
            (0.081, 0.122, 4.28),
            (0.05, 0.05, 1.0),
            (1e-3, 2.0, 0.01),
        ] {
            let m = LuGreConfig {
                beta: T::of(1e4),
                fc: T::of(fc),
                fs: T::of(fs),
                vs: T::of(vs),
            }
            .try_build()
            .unwrap();
            let dt = T::of(1e-3);
            for i in 0..20_000 {
                let v = T::of(vs * 20.0 * (f64::from(i) / 20_000.0 - 0.5));
                let full = stribeck(m.fc, m.dfs, m.inv_vs2, v);
                assert_eq!(
                    m.g(v).to_f64().to_bits(),
                    full.to_f64().to_bits(),
                    "g({v:?})"
                );
                let s = m.internal_step(v, dt);
                let a = decay_rate(m.beta, m.g(v), v);
                let gain = -(-(a * dt)).exp_m1_fast();
                assert_eq!(
                    s.gain.to_f64().to_bits(),
                    gain.to_f64().to_bits(),
                    "gain at {v:?}"
                );
            }
        }
        // the step's own threshold, approached from both sides
        for k in -2000..2000 {
            let x = T::EXPM1_SATURATED * (T::one() + T::of(f64::from(k) * 1e-5));
            let s = exact_step(T::one(), T::one(), T::one(), x, T::one());
            assert_eq!(s.gain.to_f64(), (-(-x).exp_m1_fast()).to_f64(), "x = {x:?}");
        }
    }

    #[test]
    fn skips_are_exact_f32() {
        skips_are_exact::<f32>();
    }

    #[test]
    fn skips_are_exact_f64() {
        skips_are_exact::<f64>();
    }

    #[test]
    fn rejects_invalid() {
        let ok = LuGreConfig {
            beta: 1.0,
            fc: 1.0,
            fs: 1.0,
            vs: 1.0,
        };
        assert!(ok.try_build().is_ok());
        let cases = [
            (
                LuGreConfig { beta: 0.0, ..ok },
                Error::NonPositive("lugre.beta"),
            ),
            (
                LuGreConfig { fc: -1.0, ..ok },
                Error::NonPositive("lugre.fc"),
            ),
            (
                LuGreConfig { fs: f64::NAN, ..ok },
                Error::NonFinite("lugre.fs"),
            ),
            (
                LuGreConfig {
                    vs: f64::INFINITY,
                    ..ok
                },
                Error::NonFinite("lugre.vs"),
            ),
            (
                LuGreConfig { fs: 0.5, ..ok },
                Error::OutOfRange("lugre: fs < fc"),
            ),
        ];
        for (c, e) in cases {
            assert_eq!(c.try_build(), Err(e));
        }
    }

    /// `g(v)` of (5) and the solution of (4) over `dt` with `v` held,
    /// transcribed here from the method: `z_ss + (z - z_ss) exp(-a dt)`,
    /// `z_ss = sgn(v) g / beta`, `a = beta |v| / g` (for the model of
    /// [`model`]).
    fn g_formula(v: f64) -> f64 {
        0.1 + (0.3 - 0.1) * (-(v / 2.0) * (v / 2.0)).exp()
    }

    fn solution(v: f64, dt: f64, z: f64) -> f64 {
        let g = g_formula(v);
        let z_ss = v.signum() * g / 1e4;
        z_ss + (z - z_ss) * (-1e4 * v.abs() / g * dt).exp()
    }

    /// Speeds log-uniform over `1e-6..1e4` rad/s, either sign.
    fn speed() -> impl Strategy<Value = f64> {
        (-6.0f64..4.0, any::<bool>())
            .prop_map(|(l, neg)| if neg { -10f64.powf(l) } else { 10f64.powf(l) })
    }

    /// Property 1 along `steps` samples of `dt` from `frac` of the bound,
    /// the speed reversed every `reverse_every` samples; each step equals
    /// the ODE's solution from the same state.
    fn property1<T: Real>(
        v: f64,
        dt: f64,
        frac: f64,
        steps: usize,
        reverse_every: usize,
    ) -> Result<(), TestCaseError> {
        let m = model::<T>();
        let bound = m.z_bound();
        let tol = if core::mem::size_of::<T>() == 8 {
            1e-12
        } else {
            2e-6
        };
        let mut z = T::of(frac) * bound;
        for i in 0..steps {
            let vi = if (i / reverse_every) % 2 == 1 { -v } else { v };
            let next = m.internal_step(T::of(vi), T::of(dt)).apply(z, T::zero());
            prop_assert!(next.finite());
            prop_assert!(next.abs() <= bound, "z = {:?} > {:?}", next, bound);
            let exact = solution(T::of(vi).to_f64(), T::of(dt).to_f64(), z.to_f64());
            prop_assert!(
                (next.to_f64() - exact).abs() <= tol * bound.to_f64(),
                "step {}: {:?} against the solution {}",
                i,
                next,
                exact
            );
            z = next;
        }
        Ok(())
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(512))]

        /// Property 1 survives the discrete update for any speed, sample time
        /// and initial state within the bound, in f32 and f64, with each
        /// step the exact solution of (4). The sample time is drawn through
        /// `a dt`, log-uniform over `1e-4..1e2`, so that most cases leave
        /// the bristle state between its start and its steady state (a draw
        /// of `dt` alone almost always saturates it, where the bound holds
        /// trivially); the speed reverses every 1 to 5 samples.
        #[test]
        fn property1_discrete(v in speed(), ldt in -4.0f64..2.0, frac in -1.0f64..=1.0,
                              steps in 1usize..50, reverse_every in 1usize..6) {
            let dt = 10f64.powf(ldt) * g_formula(v) / (1e4 * v.abs());
            property1::<f64>(v, dt, frac, steps, reverse_every)?;
            property1::<f32>(v, dt, frac, steps, reverse_every)?;
        }

        /// The same at speeds around the Stribeck speed, where g(v) falls
        /// fastest (`|v|` within a factor 3 of `vs`).
        #[test]
        fn property1_near_the_stribeck_speed(r in 0.33f64..3.0, neg in any::<bool>(),
                                             ldt in -4.0f64..2.0, frac in -1.0f64..=1.0,
                                             steps in 1usize..50, reverse_every in 1usize..6) {
            let v = if neg { -2.0 * r } else { 2.0 * r };
            let dt = 10f64.powf(ldt) * g_formula(v) / (1e4 * v.abs());
            property1::<f64>(v, dt, frac, steps, reverse_every)?;
            property1::<f32>(v, dt, frac, steps, reverse_every)?;
        }

        /// F = K^T Phi equals (6) for every state.
        #[test]
        fn k_phi_identity(v in -1e3f64..1e3, zf in -1.0f64..1.0,
                          s0 in 0.0f64..1e5, s1 in 0.0f64..10.0, s2 in 0.0f64..1.0) {
            let m = model::<f64>();
            let z = zf * m.z_bound();
            let s = Sigma { sigma0: s0, sigma1: s1, sigma2: s2 };
            let f6 = m.friction(&s, v, z);
            let f7 = s.to_k(m.beta()).dot(&m.regressor(v, z));
            prop_assert!((f6 - f7).abs() <= 1e-9 * (1.0 + f6.abs()));
            // the observers' form: the regressor of the exact step, with its g
            let phi = m.internal_step(v, 1e-3).regressor(v, z, z);
            prop_assert_eq!(phi, m.regressor(v, z));
            let m32 = model::<f32>();
            let s32 = Sigma { sigma0: s0 as f32, sigma1: s1 as f32, sigma2: s2 as f32 };
            let (v32, z32) = (v as f32, z as f32);
            let a = m32.friction(&s32, v32, z32);
            let b = s32.to_k(m32.beta()).dot(&m32.regressor(v32, z32));
            prop_assert!((a - b).abs() <= 1e-3 * (1.0 + a.abs()));
        }

        /// Fc <= g(v) <= Fs everywhere, and g is (5): speeds log-uniform
        /// over `1e-6..1e6` (half the cases below `10 vs`, where the
        /// Stribeck term is felt) and within a factor 3 of `vs`.
        #[test]
        fn g_bounds(v in speed().prop_map(|v| v * 100.0), r in 0.33f64..3.0) {
            for v in [v, 2.0 * r, -2.0 * r] {
                let m = model::<f64>();
                prop_assert!(m.g(v) >= 0.1 && m.g(v) <= 0.3);
                prop_assert!((m.g(v) - g_formula(v)).abs() <= 1e-15, "g({}) = {}", v, m.g(v));
                let m = model::<f32>();
                let g = m.g(v as f32);
                prop_assert!((0.1..=0.3).contains(&g));
                prop_assert!((f64::from(g) - g_formula(v)).abs() <= 1e-7, "g({}) = {}", v, g);
            }
        }

        /// Invalid configurations are always rejected.
        #[test]
        fn invalid_rejected(beta in -1.0f64..0.0, fc in 0.1f64..1.0, d in 1e-6f64..1.0) {
            let c = LuGreConfig { beta, fc, fs: fc + d, vs: 1.0 };
            prop_assert!(c.try_build().is_err());
            let c = LuGreConfig { beta: 1.0, fc: fc + d, fs: fc, vs: 1.0 };
            prop_assert!(c.try_build().is_err());
        }
    }
}
