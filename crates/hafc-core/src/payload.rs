//! Online estimate of the load inertia: an unknown payload, an extension of
//! F1 (10) and F2 (9).
//!
//! ```text
//! Jlhat' = -gamma_J (a_l / N) p,   while |a_l| >= a_min                 (9a)
//! Jlhat  in [J_min, J_max]
//! ```
//!
//! F1 and F2 invert the joint with the configured `Jl`: with a payload the
//! configuration does not know, F2's `(Jl/N) a_l` is short of the torque
//! the load's acceleration takes, and F1's deflection `(N/k_j) Jl th_ld''`
//! is short of the joint's. Both then use `Jlhat` instead of `Jl`, and so
//! does the load estimator's encoder measurement `th_m/N - (Jl/k_j) a`
//! ([`crate::estimator`]).
//!
//! (9a) is the gradient law of F2's inertia term, of the form of (16) with
//! the regressor `a_l / N` (`a_l` is the load acceleration F2 uses). Where
//! F2 has too little inertia, the motor lags while the load accelerates
//! (`p a_l < 0`) and `Jlhat` grows. With the measured load acceleration in
//! (9) and `k_i = 0`, the closed loop (23) gains `-(Jt/N) a_l` with
//! `Jt = Jl - Jlhat`, and adding `Jt^2 / (2 gamma_J)` to (24) leaves (26)
//! as it is: the `p` terms cancel as those of (16) do (tests/theorem1.rs
//! checks it along a closed loop).
//!
//! # Guards
//! - **Persistence of excitation.** `Jlhat` moves only while
//!   `|a_l| >= a_min`: at rest and at constant speed the regressor carries no
//!   information on the inertia, only the friction and noise that `p` also
//!   contains.
//! - **Projection** onto the configured bounds `[J_min, J_max]` (componentwise
//!   clamping, which for a scalar is the projection in the metric of
//!   `1/gamma_J`: Theorem 1's `V' <= -h p^2` still holds).
//! - It adapts where `Khat` does (FB-A, FF-A, Hybrid's `q0`) and is undone
//!   on a saturated sample like `Khat` ([`crate::compensator`]). In `q1` it
//!   is frozen: a payload that changes degrades `Theta_m`, the supervisor
//!   returns to `q0`, and both re-adapt, then settle.
//!
//! Off (the default, `gamma_J = 0`), `Jlhat = Jl` for good and nothing of it
//! is computed; a build without the extensions ([`crate::HybridOnly`])
//! contains none of it.
//!
//! # The payload's gravity torque (9b)
//! On a joint whose plane of motion contains gravity (a horizontal axis), a
//! payload whose centre of mass is off the axis needs the holding torque
//! `m g l cos(th_l + alpha)` (`th_l = 0` where the payload's `x` axis is
//! horizontal, [`crate::estimator`]; `alpha` the centre of mass's angle from
//! that axis), linear in two unknowns:
//!
//! ```text
//! tau_g  = Ghat . phi,   phi = [sin th_ld, cos th_ld]                  (9b)
//! Ghat'  = -gamma_G (phi / N) eps,   eps = -u_fb / k_v,   |Ghat| <= G_max
//! ```
//!
//! `Ghat = [G_s, G_c] = m g l [-sin alpha, cos alpha]`. F1's joint torque
//! `Jl th_ld'' + fhat_l` and F2's `(1/N) Jl a_l` gain `tau_g` (F1 with its
//! derivatives along the reference), the load-torque term's transmitted
//! torque carries it, and the load estimator's encoder measurement
//! subtracts its deflection `tau_g / k_j`.
//!
//! `eps` is the feedback torque of (11) in units of the sliding variable:
//! `eps = p + (k_i/k_v) integral(p)`. With `k_i = 0`, Theorem 1's setting,
//! `eps = p` and the law is (9a)'s with the regressor `phi / N` in place of
//! `a_l / N`, so Theorem 1 carries over with `|Gt|^2 / (2 gamma_G)` added to
//! (24); the projection onto the disk `|Ghat| <= G_max` (radial scaling, the
//! projection in the metric of `1/gamma_G`) keeps `V' <= -h p^2`. With the
//! integrator on, a law on `p` alone would share every constant torque with
//! it: the integrator holds what gravity needs and `p`, and with it the
//! adaptation, returns to zero long before `Ghat` has learned it (measured:
//! `G_c` at 2 of 10 N m after 40 executions). On `eps` the estimate takes
//! over what the feedback supplies (feedback-error learning, Kawato, Biol.
//! Cybern. 57, 1987) until the integrator holds nothing that depends on the
//! angle. The friction the feedback supplies changes sign with the motion
//! and averages out of `phi eps` over a task that passes the same angles in
//! both directions. Two guards keep other torques out of `eps`: at rest
//! (`th_ld' = 0`) stiction holds an unknown share of the torque, and while
//! the load accelerates (`|th_ld''| >= a_min`, (9a)'s threshold) the
//! feedback also supplies what an inertia error costs; `Ghat` holds still
//! in both, and learns where the joint moves at a steady speed. The known part of a joint's
//! gravity is the initial `Ghat` (`gravity`); with `gamma_G = 0` it is a
//! fixed gravity compensation. It adapts, is undone and is frozen where
//! `Jlhat` is.

use crate::error::{check, Error};
use crate::Real;

/// Gains and bounds of (9a).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "bake", derive(databake::Bake), databake(path = hafc_core::payload))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct PayloadConfig<T> {
    /// `gamma_J` of (9a), `>= 0`, kg m^2 per unit `(a_l/N) p s`; 0 turns the
    /// estimate off.
    pub gamma: T,
    /// `J_min`, kg m^2, positive, at most the configured `Jl`.
    pub j_min: T,
    /// `J_max`, kg m^2, at least the configured `Jl`.
    pub j_max: T,
    /// `a_min`, rad/s^2, `>= 0`: the load acceleration below which `Jlhat`
    /// holds.
    pub min_acceleration: T,
    /// `gamma_G` of (9b), `>= 0` (0: `Ghat` stays at `gravity`); it moves
    /// only while the reference moves with `|th_ld''| < min_acceleration`,
    /// which must then be positive.
    pub gravity_gamma: T,
    /// `G_max`, N m: the largest `|Ghat|`, positive where `gamma_G > 0`.
    pub gravity_max: T,
    /// The initial (or, with `gamma_G = 0`, the fixed) `Ghat = [G_s, G_c]`,
    /// N m (load side); `[0, 0]`: no gravity torque known.
    pub gravity: [T; 2],
}

impl<T: Real> Default for PayloadConfig<T> {
    fn default() -> Self {
        Self::off()
    }
}

impl<T: Real> PayloadConfig<T> {
    /// The estimate off (`Jlhat = Jl`; the bounds are not used).
    pub fn off() -> Self {
        PayloadConfig {
            gamma: T::zero(),
            j_min: T::zero(),
            j_max: T::zero(),
            min_acceleration: T::zero(),
            gravity_gamma: T::zero(),
            gravity_max: T::zero(),
            gravity: [T::zero(); 2],
        }
    }

    /// On when it can move: `gamma_J > 0`.
    pub fn is_on(&self) -> bool {
        self.gamma > T::zero()
    }

    /// The gravity torque (9b) is in use: adapted (`gamma_G > 0`) or a
    /// fixed `Ghat` other than zero.
    pub fn has_gravity(&self) -> bool {
        self.gravity_gamma > T::zero() || self.gravity.iter().any(|g| *g != T::zero())
    }

    /// Validates the gains for sample time `dt` (s) and the configured load
    /// inertia `j_l` (kg m^2), which the bounds must contain (where the
    /// estimate is on).
    ///
    /// ```
    /// # use hafc_core::{payload::PayloadConfig, Error};
    /// let c = PayloadConfig { gamma: 2.0, j_min: 0.5, j_max: 4.0, min_acceleration: 1.0, ..PayloadConfig::off() };
    /// assert!(c.try_build(1e-3, 1.27).is_ok());
    /// assert_eq!(c.try_build(1e-3, 5.0), Err(Error::OutOfRange("payload: j_max below joint.j_l")));
    /// ```
    pub fn try_build(&self, dt: T, j_l: T) -> Result<Payload<T>, Error> {
        let dt = check::positive(dt, "dt")?;
        let gravity = self.gravity_law(dt)?;
        let gamma = check::non_negative(self.gamma, "payload.gamma")?;
        if gamma == T::zero() {
            return Ok(Payload {
                gamma_dt: T::zero(),
                j_min: j_l,
                j_max: j_l,
                a_min: T::zero(),
                on: false,
                gravity,
            });
        }
        let j_min = check::positive(self.j_min, "payload.j_min")?;
        let j_max = check::positive(self.j_max, "payload.j_max")?;
        if j_min > j_l {
            return Err(Error::OutOfRange("payload: j_min above joint.j_l"));
        }
        if j_max < j_l {
            return Err(Error::OutOfRange("payload: j_max below joint.j_l"));
        }
        Ok(Payload {
            gamma_dt: gamma * dt,
            j_min,
            j_max,
            a_min: check::non_negative(self.min_acceleration, "payload.min_acceleration")?,
            on: true,
            gravity,
        })
    }

    /// The validated (9b).
    fn gravity_law(&self, dt: T) -> Result<Gravity<T>, Error> {
        let g0 = [
            check::finite(self.gravity[0], "payload.gravity")?,
            check::finite(self.gravity[1], "payload.gravity")?,
        ];
        let gamma = check::non_negative(self.gravity_gamma, "payload.gravity_gamma")?;
        let (max, a_max) = if gamma > T::zero() {
            let m = check::positive(self.gravity_max, "payload.gravity_max")?;
            let a = check::positive(self.min_acceleration, "payload.min_acceleration")?;
            if crate::float::sqrt_once(g0[0] * g0[0] + g0[1] * g0[1]) > m {
                return Err(Error::OutOfRange(
                    "payload.gravity: outside payload.gravity_max",
                ));
            }
            (m, a)
        } else {
            (T::zero(), T::zero())
        };
        Ok(Gravity {
            gamma_dt: gamma * dt,
            max,
            a_max,
            initial: g0,
            on: self.has_gravity(),
        })
    }
}

/// Validated (9b).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gravity<T> {
    gamma_dt: T,
    max: T,
    a_max: T,
    initial: [T; 2],
    on: bool,
}

/// The gravity regressor `phi = [sin th, cos th]` of (9b) at one load angle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GravityRegressor<T> {
    sin: T,
    cos: T,
}

impl<T: Real> GravityRegressor<T> {
    /// `phi` at the load angle `theta` (rad), by [`sin_cos`].
    #[inline]
    pub fn at(theta: T) -> Self {
        let (sin, cos) = sin_cos(theta);
        GravityRegressor { sin, cos }
    }
}

/// `(sin x, cos x)` in the float's own arithmetic, within 2e-7 absolute
/// for `|x| < 1e4` rad: the quadrant `q = round(2x/pi)`, the remainder
/// `y = x - q pi/2` by a three-part `pi/2` (exact products in `f32`), and
/// Cephes' single-precision minimax polynomials on `|y| <= pi/4`. `libm`'s
/// `sinf`/`cosf` evaluate in double precision, which a Cortex-M4F's FPU does
/// not have: in software they cost some 1,800 instructions a sample, this
/// about 40.
#[inline]
pub fn sin_cos<T: Real>(x: T) -> (T, T) {
    let q = (x * T::of(core::f64::consts::FRAC_2_PI)).round();
    let y = ((x - q * T::of(1.5703125)) - q * T::of(4.837_512_969_970_703e-4))
        - q * T::of(7.549789954891882e-8);
    let z = y * y;
    let s = y + y
        * z
        * (T::of(-1.666_665_461_1e-1)
            + z * (T::of(8.332_160_873_6e-3) + z * T::of(-1.951_529_589_1e-4)));
    let c = T::one() - T::of(0.5) * z
        + z * z
            * (T::of(4.166_664_568_298_827e-2)
                + z * (T::of(-1.388_731_625_493_765e-3) + z * T::of(2.443_315_711_809_948e-5)));
    // the quadrant, from the rounded quotient (exact in an i32 to 2^24)
    match (q.to_f32() as i32) & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

impl<T: Real> Gravity<T> {
    /// The torque (9b) is in use.
    #[inline]
    pub fn is_on(&self) -> bool {
        self.on
    }

    /// `Ghat` adapts (`gamma_G > 0`).
    #[inline]
    pub fn adapts(&self) -> bool {
        self.gamma_dt > T::zero()
    }

    /// The initial `Ghat`, N m.
    pub fn initial(&self) -> [T; 2] {
        self.initial
    }

    /// `G_max`, N m (0 where `Ghat` does not adapt).
    pub fn max(&self) -> T {
        self.max
    }

    /// `Ghat` learns at this reference velocity and acceleration (the
    /// guards of the module documentation): the load moves, not
    /// accelerating.
    #[inline]
    pub fn learns_at(&self, velocity: T, acceleration: T) -> bool {
        velocity != T::zero() && acceleration.abs() < self.a_max
    }

    /// `tau_g = Ghat . phi` (N m, load side) and its first two time
    /// derivatives along a reference at velocity `w` and acceleration `a`
    /// (rad/s, rad/s^2), with `Ghat` held.
    ///
    /// ```
    /// # use hafc_core::payload::{GravityRegressor, PayloadConfig};
    /// let c = PayloadConfig { gravity: [0.0, 10.0], ..PayloadConfig::off() };
    /// let law = c.try_build(1e-3, 1.0f64).unwrap();
    /// let phi = GravityRegressor::at(0.5f64);
    /// let [t, t1, t2] = law.gravity().torque([0.0, 10.0], &phi, 2.0, 0.0);
    /// // (phi to within 2e-7, [`sin_cos`])
    /// assert!((t - 10.0 * 0.5f64.cos()).abs() < 1e-5);
    /// assert!((t1 + 20.0 * 0.5f64.sin()).abs() < 1e-5);
    /// assert!((t2 + 40.0 * 0.5f64.cos()).abs() < 1e-5);
    /// ```
    #[inline]
    pub fn torque(&self, g: [T; 2], phi: &GravityRegressor<T>, w: T, a: T) -> [T; 3] {
        let value = g[0] * phi.sin + g[1] * phi.cos;
        // d/dth of Ghat . phi
        let slope = g[0] * phi.cos - g[1] * phi.sin;
        [value, slope * w, slope * a - value * w * w]
    }

    /// One forward-Euler sample of (9b) on `g` with `1/N` and the error
    /// `eps = -u_fb / k_v` (rad/s), projected onto `|Ghat| <= G_max`.
    ///
    /// ```
    /// # use hafc_core::payload::{GravityRegressor, PayloadConfig};
    /// let c = PayloadConfig {
    ///     gravity_gamma: 100.0, gravity_max: 5.0, min_acceleration: 1.0, ..PayloadConfig::off()
    /// };
    /// let law = *c.try_build(1e-3, 1.0f64).unwrap().gravity();
    /// let (phi, mut g) = (GravityRegressor::at(0.0f64), [0.0, 0.0]);
    /// // the motor lags (p < 0) while the arm is horizontal: more holding torque
    /// law.adapt(&mut g, &phi, 1.0 / 80.0, -2.0);
    /// assert!(g[0] == 0.0 && (g[1] - 1e-3 * 100.0 * 2.0 / 80.0).abs() < 1e-15);
    /// for _ in 0..1_000_000 { law.adapt(&mut g, &phi, 1.0 / 80.0, -2.0); }
    /// assert!((g[1] - 5.0).abs() < 1e-12, "held at G_max");
    /// ```
    #[inline]
    pub fn adapt(&self, g: &mut [T; 2], phi: &GravityRegressor<T>, inv_n: T, eps: T) {
        let k = self.gamma_dt * inv_n * eps;
        let next = [g[0] - k * phi.sin, g[1] - k * phi.cos];
        let norm2 = next[0] * next[0] + next[1] * next[1];
        // `!(norm2 <= max^2)` also lets a NaN through to the caller's check
        *g = if norm2 <= self.max * self.max {
            next
        } else {
            let scale = self.max / norm2.sqrt_fast();
            [next[0] * scale, next[1] * scale]
        };
    }
}

/// Validated (9a).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Payload<T> {
    gamma_dt: T,
    j_min: T,
    j_max: T,
    a_min: T,
    on: bool,
    gravity: Gravity<T>,
}

impl<T: Real> Payload<T> {
    /// The estimate moves (`gamma_J > 0`).
    #[inline]
    pub fn is_on(&self) -> bool {
        self.on
    }

    /// One forward-Euler sample of (9a) on `j_l_hat` at F2's load
    /// acceleration `a_l` (rad/s^2), `1/N` and sliding variable `p`, under
    /// its guards.
    ///
    /// ```
    /// # use hafc_core::payload::PayloadConfig;
    /// let c = PayloadConfig { gamma: 10.0, j_min: 0.5, j_max: 4.0, min_acceleration: 1.0, ..PayloadConfig::off() };
    /// let law = c.try_build(1e-3, 1.0f64).unwrap();
    /// let mut j = 1.0;
    /// // the motor lags (p < 0) while the load accelerates: more inertia
    /// law.adapt(&mut j, 8.0, 1.0 / 80.0, -2.0);
    /// assert!((j - (1.0 + 1e-3 * 10.0 * 0.1 * 2.0)).abs() < 1e-15);
    /// // below a_min it holds
    /// law.adapt(&mut j, 0.5, 1.0 / 80.0, -2.0);
    /// assert!((j - 1.002).abs() < 1e-15);
    /// ```
    #[inline]
    pub fn adapt(&self, j_l_hat: &mut T, a_l: T, inv_n: T, p: T) {
        if a_l.abs() >= self.a_min {
            *j_l_hat = (*j_l_hat - self.gamma_dt * a_l * inv_n * p).within(self.j_min, self.j_max);
        }
    }

    /// `[J_min, J_max]`, kg m^2.
    pub fn bounds(&self) -> (T, T) {
        (self.j_min, self.j_max)
    }

    /// The gravity torque's law (9b).
    #[inline]
    pub fn gravity(&self) -> &Gravity<T> {
        &self.gravity
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sin_cos_within_2e_7() {
        let mut worst = [0.0f64; 2];
        for i in -200_000..=200_000 {
            let x = f64::from(i) * 5e-4 + 1e-5;
            let (s, c) = sin_cos(x);
            let (es, ec) = x.sin_cos();
            worst[0] = worst[0].max((s - es).abs()).max((c - ec).abs());
            // against the sine of the f32 argument itself
            let x32 = x as f32;
            let (s32, c32) = sin_cos(x32);
            let (es, ec) = f64::from(x32).sin_cos();
            worst[1] = worst[1]
                .max((f64::from(s32) - es).abs())
                .max((f64::from(c32) - ec).abs());
        }
        // far angles: the remainder stays exact
        let (s, c) = sin_cos(1000.0f64);
        let (es, ec) = 1000.0f64.sin_cos();
        worst[0] = worst[0].max((s - es).abs()).max((c - ec).abs());
        assert!(worst[0] < 2e-7 && worst[1] < 2e-7, "{worst:?}");
    }

    #[test]
    fn projection_and_guard() {
        let c = PayloadConfig {
            gamma: 1e3f32,
            j_min: 0.5,
            j_max: 2.0,
            min_acceleration: 1.0,
            ..PayloadConfig::off()
        };
        let law = c.try_build(1e-3, 1.0).unwrap();
        let mut j = 1.0;
        for _ in 0..10_000 {
            law.adapt(&mut j, 8.0, 1.0 / 80.0, -5.0);
        }
        assert_eq!(j, 2.0, "held at j_max");
        for _ in 0..10_000 {
            law.adapt(&mut j, -8.0, 1.0 / 80.0, -5.0);
        }
        assert_eq!(j, 0.5, "held at j_min");
        // a NaN stays visible (the compensator rejects the sample)
        law.adapt(&mut j, 8.0, 1.0 / 80.0, f32::NAN);
        assert!(j.is_nan());
    }

    #[test]
    fn rejects_bounds_that_miss_the_configuration() {
        let ok = PayloadConfig {
            gamma: 1.0,
            j_min: 0.5,
            j_max: 2.0,
            min_acceleration: 1.0,
            ..PayloadConfig::off()
        };
        assert_eq!(
            PayloadConfig { j_min: 1.5, ..ok }.try_build(1e-3, 1.0),
            Err(Error::OutOfRange("payload: j_min above joint.j_l"))
        );
        assert_eq!(
            PayloadConfig { gamma: -1.0, ..ok }.try_build(1e-3, 1.0),
            Err(Error::Negative("payload.gamma"))
        );
        assert_eq!(
            PayloadConfig { j_min: 0.0, ..ok }.try_build(1e-3, 1.0),
            Err(Error::NonPositive("payload.j_min"))
        );
        assert!(PayloadConfig::<f64>::off().try_build(1e-3, 1.0).is_ok());
    }
}
