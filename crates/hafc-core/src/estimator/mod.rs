//! Load-side position estimator: a kinematic Kalman filter fusing payload
//! accelerometers, a gyroscope and the motor encoder (the role of the
//! paper's KKF-AG), for the estimated load angle `thhat_l` of (29).
//!
//! # Sensors and geometry
//! Two accelerometers sit on the payload's long axis at `+r` and `-r` from
//! the joint axis, mounted with the same orientation: `x` along the payload
//! (radially outwards at `+r`), `y` tangential, towards increasing `th_l`.
//! With gravity `g` in the plane of motion and `th_l = 0` where the payload's
//! `x` axis is horizontal, each measures the specific force
//!
//! ```text
//! f_i = ( -r_i th_l'^2 + g sin th_l ,  r_i th_l'' + g cos th_l ),  r_1 = +r, r_2 = -r
//! ```
//!
//! so their difference gives `th_l'' = (f_1y - f_2y) / (2 r)` (and
//! `-2 r th_l'^2`), and their half-sum the gravity vector in the payload frame,
//! an absolute angle `atan2(sx, sy)` whenever the motion plane contains
//! gravity (horizontal joint axis); see [`AccelerometerPair`]. A vertical
//! axis (motion plane horizontal) gives no gravity reference.
//!
//! # Model
//! State `x = [th_l, th_l', b_g, c]`: load angle, load rate, gyro bias, and the
//! friction part of the joint deflection, `c = f_l / k_j` (rad), entering as
//! `s c` with the friction direction `s` in `{-1, +1}` supplied per sample
//! (e.g. `sgn(th_ld')` while moving; `s = 1` throughout makes `c` a plain
//! slowly varying offset). `s = 0` says the deflection is not known at that
//! sample, as at rest, where stiction holds whatever deflection the last
//! motion left: the encoder then does not inform the load angle and its
//! update is skipped (the gyro, the accelerometers and gravity carry the
//! estimate through the dwell). The joint relation of section 7, `th_m/N - th_l = (Jl th_l'' +
//! f_l) / k_j`, becomes the encoder measurement
//!
//! ```text
//! y_e = th_m/N - (Jl/k_j) a = th_l + s c + v_e          (a: measured th_l'')
//! y_g = th_l' + b_g + v_g                                 (gyroscope)
//! y_a = atan2(sx, sy) = th_l + v_a                       (gravity angle, optional)
//! th_l'' = a + w_a,  b_g' = w_b,  c' = w_c                (random walks)
//! ```
//!
//! discretised exactly for `a` varying linearly between samples; the
//! acceleration's sampled noise enters as the matching process noise.
//!
//! # Observability (what makes the offset visible)
//! The encoder sees only `th_l + s c`. With `s` constant and no gravity
//! reference the observability matrix has rank 3: `th_l` and `c` trade
//! freely, and the offset is **not** observable. It becomes observable
//! - through a gravity reference (horizontal axis): `th_l` is measured
//!   absolutely, so `c = y_e - th_l` to the accuracy of the accelerometers'
//!   angle noise, averaged over the task; or
//! - through the friction structure: where `s` changes (a reversal, or the
//!   start and end of a dwell for friction that relaxes at rest) the encoder
//!   jumps by `c` or `2c` while `th_l` moves only as the accelerometers and the
//!   gyro say. Over the few samples around the change the twice-integrated
//!   acceleration is far more precise than the gyro's angle random walk (a
//!   0.05 deg/s/sqrt(Hz) gyro walks about 9e-4 rad in one second, an offset is
//!   a few 1e-4 rad), so each change measures `c`, and the estimate improves as
//!   changes accumulate over the repeated task. Between changes `c` is not
//!   observed and only its covariance grows. Where the deflection is unknown
//!   at rest (`s = 0` through a dwell) a reversal is bridged by integrating the
//!   inertial sensors over the whole dwell, which is far less precise. The
//!   accuracy rests on the direction model: a friction that does not change
//!   where `s` says biases `c`.
//!
//! Bias `b_g` is observable through the encoder's rate whenever `s` is
//! constant. Over long tasks without a gravity reference `th_l` can only be
//! as good as the encoder's `th_l + s c`: the filter cannot drift beyond it,
//! but a wrong `s` model (friction not of Coulomb shape) biases `c`.
//!
//! # Non-finite samples
//! A non-finite gyro, encoder or gravity sample skips that measurement's
//! update; a non-finite acceleration is replaced by the last valid one (held)
//! for the prediction. The state never sees a non-finite value; the output
//! flags say what was skipped.
//!
//! # Gating: readings that are finite but wrong
//! A gyro or gravity-angle reading is tested against its prediction before
//! it is used: its normalised innovation squared `nu^2 / S`, with `S = h P
//! h^T + r` the innovation variance the configured noise gives, above
//! [`GATE`] (25, five standard deviations: a chi-square(1) tail of 6e-7) is
//! gated, skipped like a non-finite reading and flagged in
//! [`EstimatorOutput::gated`]. A gyro reading 0 while the load moves, a
//! gravity angle from accelerometers that stopped or jumped, fail it. So that
//! a sensor whose readings changed for good (a bias step beyond the gate)
//! is not locked out, a sensor gated for [`GATE_RELEASE`] s in a row is taken
//! again: its next reading is used, and the filter follows it as it would a
//! new bias.
//!
//! A bias of the gravity angle smaller than the gate (an accelerometer's
//! offset that shifted: 0.1 m/s^2 in the half-sum errs the angle by up to
//! 0.01 rad, as it turns with the load angle) passes it reading by reading
//! and drags the load angle with it. Its innovations are then no longer
//! white with zero mean, which the bias test watches: the mean
//!
//! ```text
//! m <- m + lambda (nu - m),  lambda = dt / BIAS_TIME
//! m^2 > BIAS_LIMIT^2 lambda / (2 - lambda) S    (biased)
//! ```
//!
//! of every finite reading's innovation, held out or not, against its
//! standard deviation under white innovations of variance `S` (`lambda /
//! (2 - lambda) S`). A mean beyond the bound holds the angle out (flagged
//! in `gated`) for [`BIAS_HOLD`], and again at the end of each hold while
//! it stays beyond; once the angle reads true again the mean falls back
//! within the bound (in about `BIAS_TIME ln(m / bound)`) and the angle is
//! used from the end of that hold on. The filter meanwhile runs on the
//! encoder and the gyro, as on a joint whose motion plane does not contain
//! gravity (the steady-state gains, computed with the reference, do worse
//! without it than the full covariance). The limit (see [`BIAS_LIMIT`])
//! lies above what noise and the model errors the compensator adapts away
//! give, so that without a fault the test changes nothing; the stress
//! suite's 0.2 m/s^2 step crosses it within two seconds of its onset.
//! What the test cannot tell is which side is wrong: an encoder
//! measurement whose model is off (a payload the configuration does not
//! know) also gives the angle's innovations a mean, and a large enough one
//! is read as a biased angle. A mean still beyond the bound after the
//! first hold confirms the bias: where the offsets' stage (below) is
//! configured to start on a bias ([`OffsetStart::OnBias`]) it starts then,
//! from its prior, and explains the bias from then on (the test is not run
//! while the stage runs).
//!
//! The encoder is the filter's reference and is not gated (a
//! stuck or jumping encoder is the compensator's concern: it drives the
//! motor loop). The accelerometer pair's plausibility (gravity magnitude, a
//! stuck reading) is tested where the raw readings are, in
//! [`crate::axis`].
//!
//! # Accelerometer offsets: a second stage
//! The filter above takes the decoded acceleration as exact to its noise
//! (8.7e-4 rad/s^2/sqrt(Hz) for a low-noise pair), so an offset of one
//! accelerometer axis biases it badly: 0.2 m/s^2 on the tangential axis at
//! `+r` is `b_a = 0.5` rad/s^2 in `th_l''` (and 0.1 m/s^2 in the half-sum),
//! which the prediction integrates and the joint correction `(Jl/k_j) a`
//! carries into `y_e`; the angle estimate then errs by mrad, and the gate
//! rejects the gravity angle, the one sensor still right. With
//! [`EstimatorConfig::accel_offset_std`] non-zero the estimator also
//! estimates the pair's offsets `o = [b_a, h_x, h_y]`: the decoded
//! acceleration's and the half-sum's (`a = th_l'' + b_a`, half-sum
//! `g(sin th_l, cos th_l) + h`), as random walks.
//!
//! It does so as a second stage (B. Friedland, "Treatment of bias in
//! recursive filtering", IEEE TAC 14(4), 1969), so that the filter above is
//! the first stage unchanged, run on the raw readings, and the offsets are a
//! three-state filter on its innovations:
//!
//! ```text
//! U = F V - B e_0^T,  B = [dt^2/2, dt, 0, 0]^T      (prediction of the sensitivity)
//! S_o = h U + d                                     (the innovation's sensitivity to o)
//! o^ += K_o (nu - S_o o^),  K_o = P_o S_o^T / (s + S_o P_o S_o^T)
//! P_o -= K_o S_o P_o,  V = U - k S_o                (k, s: the first stage's gain, variance)
//! x^ = x~ + V o^,  P = P~ + V P_o V^T
//! ```
//!
//! with `d = [-Jl/k_j, 0, 0]` for the encoder (the joint correction), `0`
//! for the gyro and `J = [0, y, -x] / |g|^2` for the gravity angle, taken
//! from the half-sum less `h^` (the angle linearised in `h` about the
//! estimate, as an extended filter does). For a constant offset and linear
//! measurements the two stages are the augmented seven-state filter exactly
//! (Friedland; `tests/estimator.rs` checks it); the walk is added to `P_o`
//! alone, the usual approximation. Gating uses the corrected innovation and
//! its variance `s + S_o P_o S_o^T`, so a reading the offsets explain is
//! not gated.
//!
//! The offsets are observable through the motion: `b_a` through the gyro
//! and the encoder's rate, `h` through the gravity angle's error, which
//! turns with the load angle (`h_x cos th - h_y sin th`), against the
//! encoder. The price on a pair that has no offset is a weaker gravity
//! reference: on the testbed's calibrated accelerometers the stage costs
//! Hybrid up to 1.7 % of its load 2-norm over a family of plants, and in
//! return a bias step on one accelerometer leaves no trace (figures in the
//! docs/changing-world.md). With all of `accel_offset_std` zero the stage is
//! not run, and the estimates are the four-state filter's to the bit.
//! [`OffsetStart::OnBias`] keeps both: the stage is dormant (the estimates
//! the four-state filter's to the bit) until the bias test confirms a bias,
//! and a false finding costs no more than the stage's price. A build
//! without the stage ([`crate::HybridOnly`]) takes such a configuration
//! and holds the biased angle out instead; it refuses one that runs the
//! stage from the start.
//! `h_x` is the slowest to find: near `th_l = 0` it is an offset of the
//! angle, told from one only as the load angle turns it (tens of seconds
//! of the repeated task).
//!
//! # Steady-state variant
//! [`EstimatorConfig::try_build`] with [`Gain::SteadyState`] precomputes the
//! converged gains of the sequential updates (encoder, gyro, and the gravity
//! angle if configured) for a moving joint (`s = +1`) and for a joint at rest
//! (`s = 0`): the step then costs a few multiply-adds. For `s = -1` the
//! covariance is the `s = +1` one with `c` mirrored, so the gains of `c`
//! change sign. Reported variances are the steady-state ones. Right after a
//! change of `s` the true covariance is not yet the steady one, so the
//! variant is a little less accurate than the full filter (figures in the
//! tests). The second stage runs the same with the steady-state gains (and
//! its own `P_o`).

use crate::error::{check, Error};
use crate::joint::Joint;
use crate::Real;
use nalgebra::{Matrix3, Matrix4, Matrix4x3, RowVector3, Vector3, Vector4};

mod accelerometers;
mod config;
mod offsets;
mod sample;

pub use accelerometers::{AccelerometerPair, PairReading};
pub use config::{EstimatorConfig, OffsetStart};

/// Normalised innovation squared above which a gyro or gravity-angle
/// reading is gated (five standard deviations).
pub const GATE: f64 = 25.0;

/// Seconds a sensor may be gated in a row before its readings are taken
/// again.
pub const GATE_RELEASE: f64 = 0.1;

/// Time constant of the gravity angle's innovation mean, s (the bias test
/// in the [module documentation](self)).
pub const BIAS_TIME: f64 = 0.5;

/// The gravity angle's innovation mean, in standard deviations of the mean
/// of white innovations, beyond which the angle is biased. 100: twice the
/// largest seen where the sensors and the model are right (51, the first
/// executions of an unbalanced payload whose gravity torque (9b) is still
/// being learned; 8.5 on the family of plants without one), so that the
/// test reads as a biased angle neither noise nor the model errors the
/// compensator is still adapting away. A doubled payload the configuration
/// does not know reaches 70 to 130 (its encoder measurement is then wrong,
/// not the angle); the 0.2 m/s^2 bias step of the stress suite 64 in the
/// second of its onset and 300 to 460 from the next on.
pub const BIAS_LIMIT: f64 = 100.0;

/// Seconds a biased gravity angle is held out at a time (and the time
/// after a hold within which a bias still found confirms it).
pub const BIAS_HOLD: f64 = 1.0;

/// Covariance handling.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "bake", derive(databake::Bake), databake(path = hafc_core::estimator))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum Gain {
    /// Full covariance propagation and update every sample.
    #[default]
    Full,
    /// Precomputed steady-state gains (cheap on-target step).
    SteadyState,
}

/// A measurement row `h` of the filter, by its shape. The dense `P h` and
/// `h . v` multiply by `h`'s zeros, which gives exact zeros, and adding
/// them changes no value but the sign of a zero: these products are the
/// dense ones' without that work (the full update's cost on a small core),
/// tested bit for bit against them.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Row<T> {
    /// The encoder: `e0 + s e3`, `s` the friction direction.
    Encoder(T),
    /// The gyro: `e1 + e2`.
    Gyro,
    /// The gravity angle: `e0`.
    Gravity,
}

impl<T: Real> Row<T> {
    /// `P h`.
    #[inline]
    fn times(self, p: &Matrix4<T>) -> Vector4<T> {
        match self {
            Row::Encoder(s) => Vector4::from_fn(|i, _| p[(i, 0)] + p[(i, 3)] * s),
            Row::Gyro => Vector4::from_fn(|i, _| p[(i, 1)] + p[(i, 2)]),
            Row::Gravity => Vector4::from_fn(|i, _| p[(i, 0)]),
        }
    }

    /// `h . v`.
    #[inline]
    fn dot(self, v: &Vector4<T>) -> T {
        match self {
            Row::Encoder(s) => v[0] + s * v[3],
            Row::Gyro => v[1] + v[2],
            Row::Gravity => v[0],
        }
    }
}

/// Validated estimator with its discrete model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimator<T> {
    dt: T,
    joint: Joint<T>,
    q: Matrix4<T>,
    r_enc: T,
    r_gyro: T,
    r_grav: Option<T>,
    p0: Matrix4<T>,
    steady: Option<Steady<T>>,
    release: u16,
    /// The bias test's weight `lambda = dt / BIAS_TIME`, its bound on
    /// `m^2 / S` (`BIAS_LIMIT^2 lambda / (2 - lambda)`) and its hold in
    /// samples.
    bias: (T, T, u16),
    offsets: Option<OffsetModel<T>>,
    /// The stage starts on the first bias ([`OffsetStart::OnBias`]).
    on_bias: bool,
}

/// The accelerometer offsets' model: prior covariance and walk per sample.
#[derive(Debug, Clone, Copy, PartialEq)]
struct OffsetModel<T> {
    p0: Matrix3<T>,
    q: Matrix3<T>,
}

/// The second stage: the accelerometer pair's offsets `o = [b_a, h_x, h_y]`
/// and the sensitivity of the first stage's state to them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OffsetState<T> {
    /// Estimate of `o`: rad/s^2, m/s^2, m/s^2.
    pub estimate: Vector3<T>,
    /// Its covariance.
    pub p: Matrix3<T>,
    /// `V`: the first stage's error per unit of `o`, `x = x~ + V o`.
    pub sensitivity: Matrix4x3<T>,
    /// The stage runs (from the start, or since the first bias).
    pub active: bool,
}

/// Converged gains of the sequential updates (encoder, gyro, gravity) and
/// the posterior covariance, for one friction direction held fixed.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Gains<T> {
    enc: Vector4<T>,
    gyro: Vector4<T>,
    grav: Vector4<T>,
    /// The innovation variances of the gyro and the gravity angle, times
    /// [`GATE`].
    gate: [T; 2],
    /// The innovation variances of the encoder, the gyro and the gravity
    /// angle.
    var: [T; 3],
    /// The bias test's bound on `m^2`.
    bias: T,
    p: Matrix4<T>,
}

/// Steady-state gains while moving (`s = +1`; mirrored for `s = -1`) and at
/// rest (`s = 0`).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Steady<T> {
    moving: Gains<T>,
    rest: Gains<T>,
}

/// Filter state: estimate and covariance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimatorState<T> {
    /// `[th_l, th_l', b_g, c]`.
    pub x: Vector4<T>,
    /// Covariance of `x`.
    pub p: Matrix4<T>,
    /// Last valid angular acceleration, rad/s^2.
    pub accel: T,
    /// Samples the gyro and the gravity angle have been gated in a row.
    pub gated_run: [u16; 2],
    /// The gravity angle's bias test.
    pub bias_test: BiasTest<T>,
    /// The accelerometer offsets' stage (zero and unused when none is
    /// estimated).
    pub offsets: OffsetState<T>,
}

/// The state of the gravity angle's bias test (see the [module
/// documentation](self)).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BiasTest<T> {
    /// The innovation mean `m`, rad.
    pub mean: T,
    /// Readings since the last finding of bias, counted down from twice a
    /// hold: above one hold the angle is held out, below it (and above 0) a
    /// finding confirms the bias.
    pub timer: u16,
}

impl<T> BiasTest<T> {
    /// Whether the angle is held out as biased.
    pub fn holds(&self, estimator: &Estimator<T>) -> bool {
        self.timer >= estimator.bias.2
    }
}

/// Measurements of one sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EstimatorInput<T> {
    /// Motor encoder angle `th_m`, rad (motor side).
    pub theta_m: T,
    /// Gyroscope rate, rad/s.
    pub gyro: T,
    /// Load angular acceleration from the accelerometer pair, rad/s^2.
    pub angular_acceleration: T,
    /// Friction direction `s` in `{-1, 1}`, or `0` where the deflection is
    /// unknown (at rest): the encoder update is then skipped. Values in
    /// between scale the offset; values outside are clamped.
    pub friction_direction: T,
    /// The accelerometer pair's half-sum `[x, y]`, m/s^2 (gravity in the
    /// payload frame, [`PairReading::gravity`]), where the motion plane
    /// contains gravity: the filter takes the absolute load angle
    /// `atan2(x, y)` from it.
    pub gravity: Option<[T; 2]>,
}

/// Estimates after one sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EstimatorOutput<T> {
    /// `thhat_l`, rad.
    pub theta_l: T,
    /// Load rate estimate, rad/s.
    pub omega_l: T,
    /// Gyro bias estimate, rad/s.
    pub gyro_bias: T,
    /// Deflection offset `c = f_l / k_j` estimate, rad.
    pub offset: T,
    /// The accelerometer pair's offsets `[b_a, h_x, h_y]` (rad/s^2, m/s^2,
    /// m/s^2; zero when none is estimated).
    pub accel_offset: [T; 3],
    /// Variance of `thhat_l`, rad^2.
    pub var_theta_l: T,
    /// Variance of the rate estimate, rad^2/s^2.
    pub var_omega_l: T,
    /// Variance of the offset, rad^2.
    pub var_offset: T,
    /// Measurements skipped as non-finite: encoder, gyro, acceleration, gravity.
    pub skipped: [bool; 4],
    /// Readings gated as implausible (see the [module documentation](self)),
    /// in the same order: the gyro and the gravity angle here, the
    /// acceleration by the axis's plausibility test; the encoder never.
    pub gated: [bool; 4],
}

/// Wraps an angle difference to `(-pi, pi]`.
fn wrap<T: Real>(x: T) -> T {
    let two_pi = T::two_pi();
    x - two_pi * (x / two_pi).round()
}

impl<T: Real> Estimator<T> {
    /// The initial state, with the load angle taken from the encoder
    /// (`th_m / N`) and the rest zero.
    pub fn state(&self, theta_m: T) -> EstimatorState<T> {
        let mut x = Vector4::zeros();
        x[0] = self.joint.load_angle(theta_m, T::zero());
        EstimatorState {
            x,
            p: self.steady.map_or(self.p0, |s| s.moving.p),
            accel: T::zero(),
            gated_run: [0; 2],
            bias_test: BiasTest::default(),
            offsets: self.offsets_prior(self.offsets.is_some() && !self.on_bias),
        }
    }

    /// Prediction over one sample with the acceleration varying linearly
    /// from `a0` (previous sample) to `a1` (this sample): exact for a
    /// piecewise-linear acceleration, so a jerking motion leaves no
    /// systematic error (a held `a0` would err by `dt^2 jerk / 2` in the rate
    /// every sample).
    fn predict(&self, x: &mut Vector4<T>, p: Option<&mut Matrix4<T>>, a0: T, a1: T) {
        let dt = self.dt;
        let w = x[1];
        x[0] += dt * w + dt * dt * (a0 + a0 + a1) / T::of(6.0);
        x[1] = w + dt * (a0 + a1) * T::of(0.5);
        if let Some(p) = p {
            // F P F^T + Q with F = I + dt e0 e1^T: F adds dt times row 1
            // to row 0, F^T dt times column 1 to column 0; the other
            // products of the dense form are by exact zeros and ones
            for j in 0..4 {
                let below = p[(1, j)];
                p[(0, j)] += dt * below;
            }
            for i in 0..4 {
                let right = p[(i, 1)];
                p[(i, 0)] += dt * right;
            }
            *p += self.q;
        }
    }

    /// Scalar update with measurement row `h`, innovation `nu`, variance `r`;
    /// returns the gain and the innovation variance. Inline: `P` stays in
    /// registers through the step's three updates (on the Cortex-M4F the
    /// full step takes 1225 instructions inline and 1469 with one copy
    /// called, at 1.3 KB more flash in an image with the offsets' stage,
    /// whose four builds of the step each carry it).
    #[inline]
    fn update(x: &mut Vector4<T>, p: &mut Matrix4<T>, h: Row<T>, nu: T, r: T) -> (Vector4<T>, T) {
        let ph = h.times(p);
        let s = h.dot(&ph) + r;
        let k = ph / s;
        *x += k * nu;
        // (I - k h^T) P, symmetrised: each pair (i, j), (j, i) once, as
        // `(a_ij + a_ji) / 2` of the dense form (`a_ii` on the diagonal)
        let half = T::of(0.5);
        for i in 0..4 {
            p[(i, i)] -= k[i] * ph[i];
            for j in i + 1..4 {
                let a = p[(i, j)] - k[i] * ph[j];
                let b = p[(j, i)] - k[j] * ph[i];
                let v = (a + b) * half;
                p[(i, j)] = v;
                p[(j, i)] = v;
            }
        }
        (k, s)
    }

    /// One scalar correction: the full update, or the steady-state gain
    /// with its `c` entry scaled by `s` (the covariance for `s = -1` is the
    /// one for `s = 1` with `c` mirrored; for `s = 0` `c` is not observed).
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn correct(
        gains: Option<&Gains<T>>,
        x: &mut Vector4<T>,
        p: &mut Matrix4<T>,
        h: Row<T>,
        nu: T,
        r: T,
        s: T,
        pick: fn(&Gains<T>) -> (Vector4<T>, T),
    ) -> (Vector4<T>, T) {
        match gains {
            None => Self::update(x, p, h, nu, r),
            Some(g) => {
                let (mut k, var) = pick(g);
                k[3] *= s;
                *x += k * nu;
                (k, var)
            }
        }
    }

    /// The gate of (`which`) 0 the gyro or 1 the gravity angle: `true`
    /// (use the reading) when `nu^2 <= GATE S` or the sensor has been gated
    /// for the release time in a row; counts the run of gated readings.
    /// `extra`: the variance the accelerometer offsets add to `S`.
    /// `S` is the innovation variance: the steady-state one, or from the
    /// covariance, `P11 + 2 P12 + P22 + r` for the gyro (`h = e1 + e2`) and
    /// `P00 + r` for the gravity angle (`h = e0`).
    #[inline]
    #[allow(clippy::too_many_arguments)]
    fn gate(
        &self,
        gains: Option<&Gains<T>>,
        p: &Matrix4<T>,
        run: &mut u16,
        which: usize,
        nu: T,
        r: T,
        extra: Option<T>,
    ) -> bool {
        let mut bound = match gains {
            Some(g) => g.gate[which],
            None => {
                let var = match which {
                    0 => p[(1, 1)] + p[(1, 2)] + p[(1, 2)] + p[(2, 2)] + r,
                    _ => p[(0, 0)] + r,
                };
                T::of(GATE) * var
            }
        };
        if let Some(v) = extra {
            bound += T::of(GATE) * v;
        }
        if nu * nu <= bound || *run >= self.release {
            *run = 0;
            true
        } else {
            *run += 1;
            false
        }
    }

    /// The bias test of the gravity angle's innovation `nu` (variance as
    /// in [`Self::gate`]). Returns whether to leave the reading out, and
    /// whether to start the offsets' stage (`dormant`: configured to start
    /// on a bias, in a build that has it). Every reading updates the mean
    /// `m += lambda (nu - m)`, held out or not. A mean beyond the bound
    /// holds the angle out for [`BIAS_HOLD`], and again at the end of the
    /// hold while it stays beyond; one still beyond a hold after the first
    /// finding confirms the bias, and a dormant stage then starts instead.
    #[inline]
    fn biased(
        &self,
        gains: Option<&Gains<T>>,
        p: &Matrix4<T>,
        t: &mut BiasTest<T>,
        nu: T,
        r: T,
        dormant: bool,
    ) -> (bool, bool) {
        let (lambda, bound, hold) = self.bias;
        t.mean += lambda * (nu - t.mean);
        t.timer = t.timer.saturating_sub(1);
        if t.timer >= hold {
            return (true, false);
        }
        let bound = match gains {
            Some(g) => g.bias,
            None => bound * (p[(0, 0)] + r),
        };
        if t.mean * t.mean <= bound {
            (false, false)
        } else if t.timer > 0 && dormant {
            t.timer = 0;
            (true, true)
        } else {
            t.timer = hold.saturating_mul(2);
            (true, false)
        }
    }

    fn steady_gains(&self) -> Result<Steady<T>, Error> {
        Ok(Steady {
            moving: self.converge(T::one())?,
            rest: self.converge(T::zero())?,
        })
    }

    /// Iterates the covariance recursion with friction direction `s` held
    /// until the gains settle.
    fn converge(&self, s: T) -> Result<Gains<T>, Error> {
        let mut p = self.p0;
        let mut x = Vector4::zeros();
        let (h_enc, h_gyro, h_grav) = (Row::Encoder(s), Row::Gyro, Row::Gravity);
        let mut last = [Vector4::zeros(); 3];
        let var = |p: &Matrix4<T>, h: Row<T>, r: T| h.dot(&h.times(p)) + r;
        for i in 0..200_000u32 {
            self.predict(&mut x, Some(&mut p), T::zero(), T::zero());
            let (ke, var_enc) = if s == T::zero() {
                (Vector4::zeros(), T::zero())
            } else {
                Self::update(&mut x, &mut p, h_enc, T::zero(), self.r_enc)
            };
            let var_gyro = var(&p, h_gyro, self.r_gyro);
            let (kg, _) = Self::update(&mut x, &mut p, h_gyro, T::zero(), self.r_gyro);
            let var_grav = self.r_grav.map_or(T::zero(), |r| var(&p, h_grav, r));
            let ka = match self.r_grav {
                Some(r) => Self::update(&mut x, &mut p, h_grav, T::zero(), r).0,
                None => Vector4::zeros(),
            };
            let k = [ke, kg, ka];
            let change: T = (0..3)
                .map(|j| crate::float::sqrt_once((k[j] - last[j]).norm_squared()))
                .fold(T::zero(), |a, b| a + b);
            let scale: T = k
                .iter()
                .map(|v| crate::float::sqrt_once(v.norm_squared()))
                .fold(T::zero(), |a, b| a + b);
            last = k;
            if i > 10 && change <= T::of(1e-9) * scale {
                return Ok(Gains {
                    enc: ke,
                    gyro: kg,
                    grav: ka,
                    gate: [T::of(GATE) * var_gyro, T::of(GATE) * var_grav],
                    var: [var_enc, var_gyro, var_grav],
                    bias: self.bias.1 * var_grav,
                    p,
                });
            }
        }
        Err(Error::OutOfRange(
            "estimator: steady-state gains do not converge",
        ))
    }

    /// One sample: predict with the measured acceleration, then update with
    /// the encoder, the gyro and (if given) the gravity angle.
    #[inline]
    pub fn step(
        &self,
        st: &mut EstimatorState<T>,
        input: &EstimatorInput<T>,
    ) -> EstimatorOutput<T> {
        self.step_with(st, input, self.joint.jl_over_kj(), T::zero())
    }

    /// [`Self::step`] with `Jl/k_j` given as `jl_over_kj` (s^2) in the
    /// encoder measurement (an estimated payload's, [`crate::payload`]) and
    /// the joint's deflection under the payload's gravity torque,
    /// `tau_g / k_j` (rad), subtracted from it. The body is taken once per
    /// kind of gain: the compiler then specialises each copy (the
    /// steady-state one drops the covariance's copies and branches).
    #[inline(always)]
    pub fn step_with(
        &self,
        st: &mut EstimatorState<T>,
        input: &EstimatorInput<T>,
        jl_over_kj: T,
        deflection: T,
    ) -> EstimatorOutput<T> {
        self.step_for(st, input, jl_over_kj, deflection, true)
    }

    /// [`Self::step_with`] in a build that contains the accelerometer
    /// offsets' stage if `offsets` (a constant of the build: without it the
    /// stage is not compiled; [`crate::AxisConfig::try_build_for`] refuses a
    /// configuration that estimates offsets from the start then, and one
    /// that starts them on a bias holds the biased angle out instead).
    #[inline(always)]
    pub(crate) fn step_for(
        &self,
        st: &mut EstimatorState<T>,
        input: &EstimatorInput<T>,
        jl_over_kj: T,
        deflection: T,
        offsets: bool,
    ) -> EstimatorOutput<T> {
        // one copy of the body per kind of gain and with or without the
        // offsets' stage, each specialised by the compiler (the copies
        // without the stage are the four-state filter's code alone)
        // the stage this build can run, and whether it runs
        let stage = if offsets { self.offsets.as_ref() } else { None };
        let model = stage.filter(|_| st.offsets.active);
        let dormant = stage.is_some() && !st.offsets.active;
        let (j, d) = (jl_over_kj, deflection);
        match (&self.steady, model) {
            (Some(g), None) => self.advance(st, input, j, d, Some(g), None, dormant),
            (None, None) => self.advance(st, input, j, d, None, None, dormant),
            (Some(g), Some(m)) => self.advance(st, input, j, d, Some(g), Some(m), false),
            (None, Some(m)) => self.advance(st, input, j, d, None, Some(m), false),
        }
    }

    /// Whether the accelerometer offsets' stage is configured.
    pub fn estimates_offsets(&self) -> bool {
        self.offsets.is_some()
    }

    /// Whether the stage is configured to run from the first sample
    /// ([`OffsetStart::Always`]): a build without the stage cannot run such
    /// a configuration. One that starts on a bias runs there with the
    /// biased angle held out instead.
    pub fn offsets_from_start(&self) -> bool {
        self.offsets.is_some() && !self.on_bias
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::joint::JointConfig;

    /// The prediction's covariance step is the dense `F P F^T + Q` to the
    /// bit, on a full symmetric `P`.
    #[test]
    fn the_sparse_prediction_is_the_dense_one() {
        let joint = JointConfig {
            n: 80.0,
            k_j: 6000.0,
            d_j: 0.0,
            j_m: 1e-4,
            j_l: 1.27,
        }
        .try_build()
        .unwrap();
        let est = EstimatorConfig {
            gyro_noise: 8.7e-4,
            gyro_bias_walk: 1e-4,
            accel_noise: 8.7e-4,
            encoder_resolution: 3.1e-4,
            offset_walk: 3e-5,
            gravity_angle_noise: 4e-4,
            initial_std: [1e-3, 1e-2, 1e-2, 1e-3],
            accel_offset_std: [0.0; 3],
            accel_offset_walk: [0.0; 3],
            offsets_start: OffsetStart::Always,
            gain: Gain::Full,
        }
        .try_build(1e-3, &joint)
        .unwrap();
        let m = Matrix4::from_fn(|i, j| 1e-3 * (1.0 + (3 * i + 7 * j) as f64).sin());
        let mut p = m * m.transpose() + Matrix4::identity() * 1e-6;
        let mut f = Matrix4::identity();
        f[(0, 1)] = 1e-3;
        let dense = f * p * f.transpose() + est.q;
        est.predict(&mut Vector4::zeros(), Some(&mut p), 0.0, 0.0);
        assert_eq!(p, dense);
    }

    /// The scalar update is the dense `P h`, `h . P h`, `k = P h / S`,
    /// `x + k nu` and the symmetrised `(I - k h^T) P` to the bit, for the
    /// three measurement rows, on symmetric `P` with zeros among its
    /// entries (as the prior's off-diagonal starts), in `f32` and `f64`.
    fn sparse_update_is_dense<T: Real>() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        for trial in 0..2000 {
            let mut p = Matrix4::<T>::zeros();
            for i in 0..4 {
                p[(i, i)] = T::of(rng.random_range(1e-8..1e-2));
                for j in i + 1..4 {
                    let v = if trial % 3 == 0 && rng.random_bool(0.5) {
                        T::zero()
                    } else {
                        T::of(rng.random_range(-1e-4..1e-4))
                    };
                    p[(i, j)] = v;
                    p[(j, i)] = v;
                }
            }
            let x0 = Vector4::from_fn(|_, _| T::of(rng.random_range(-1.0..1.0)));
            let s = [T::one(), -T::one(), T::of(0.3)][trial % 3];
            for h in [Row::Encoder(s), Row::Gyro, Row::Gravity] {
                let hv = match h {
                    Row::Encoder(s) => Vector4::new(T::one(), T::zero(), T::zero(), s),
                    Row::Gyro => Vector4::new(T::zero(), T::one(), T::one(), T::zero()),
                    Row::Gravity => Vector4::new(T::one(), T::zero(), T::zero(), T::zero()),
                };
                let (nu, r) = (T::of(rng.random_range(-1e-3..1e-3)), T::of(1e-7));
                // the dense form
                let ph = p * hv;
                let var = hv.dot(&ph) + r;
                let k = ph / var;
                let xd = x0 + k * nu;
                let mut pd = p - k * ph.transpose();
                pd = (pd + pd.transpose()) * T::of(0.5);
                let (mut x, mut ps) = (x0, p);
                let (ks, vs) = Estimator::update(&mut x, &mut ps, h, nu, r);
                assert_eq!((ks, vs, x), (k, var, xd), "{h:?}, trial {trial}");
                // equal as numbers (a zero's sign aside), to the bit otherwise
                for (a, b) in ps.iter().zip(pd.iter()) {
                    assert!(
                        a == b && (*a == T::zero() || a.to_f64().to_bits() == b.to_f64().to_bits()),
                        "{h:?}, trial {trial}: {ps:?} {pd:?}"
                    );
                }
            }
        }
    }
    #[test]
    fn the_sparse_update_is_the_dense_one_f32() {
        sparse_update_is_dense::<f32>();
    }
    #[test]
    fn the_sparse_update_is_the_dense_one_f64() {
        sparse_update_is_dense::<f64>();
    }
}
