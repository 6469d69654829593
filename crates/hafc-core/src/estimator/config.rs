//! The estimator's configuration: noise levels, model parameters and when
//! the offsets' stage starts, validated into an [`Estimator`] with its
//! discrete model and, for the steady-state variant, its converged gains.

use super::*;

/// Sensor noise levels and model parameters, in SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "bake", derive(databake::Bake), databake(path = hafc_core::estimator))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct EstimatorConfig<T> {
    /// Gyro rate noise density, (rad/s)/sqrt(Hz), positive. Sampled noise
    /// has standard deviation `density * sqrt(fs / 2)`.
    pub gyro_noise: T,
    /// Gyro bias random walk, (rad/s)/sqrt(s), `>= 0`.
    pub gyro_bias_walk: T,
    /// Noise density of the decoded angular acceleration,
    /// (rad/s^2)/sqrt(Hz), positive.
    pub accel_noise: T,
    /// Motor encoder resolution, rad per count (motor side), positive:
    /// quantisation noise `resolution / (N sqrt(12))` on the load side.
    pub encoder_resolution: T,
    /// Random walk of the deflection offset `c`, rad/sqrt(s), `>= 0`.
    pub offset_walk: T,
    /// Standard deviation of one gravity-angle sample, rad (`0`: none is used).
    pub gravity_angle_noise: T,
    /// Initial standard deviations of `[th_l, th_l', b_g, c]`, positive.
    pub initial_std: [T; 4],
    /// Initial standard deviations of the accelerometer pair's offsets
    /// `o = [b_a, h_x, h_y]`: the decoded angular acceleration's (rad/s^2)
    /// and the half-sum's two axes (m/s^2), each `>= 0`. All zero estimates
    /// none (the four-state filter alone, to the bit); see
    /// [the accelerometer offsets](super#accelerometer-offsets-a-second-stage).
    pub accel_offset_std: [T; 3],
    /// Random walks of `o`, per sqrt(s) in the units of
    /// [`Self::accel_offset_std`], each `>= 0`.
    pub accel_offset_walk: [T; 3],
    /// When the offsets' stage starts, where `accel_offset_std` configures
    /// one.
    pub offsets_start: OffsetStart,
    /// Full or steady-state covariance.
    pub gain: Gain,
}

/// When the accelerometer offsets' stage starts (see
/// [the accelerometer offsets](super#accelerometer-offsets-a-second-stage)).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "bake", derive(databake::Bake), databake(path = hafc_core::estimator))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum OffsetStart {
    /// At the first sample: the offsets are estimated throughout.
    #[default]
    Always,
    /// At the first gravity-angle reading the bias test finds biased; until
    /// then the four-state filter runs alone (its estimates to the bit)
    /// and the bias test watches.
    OnBias,
}

impl<T: Real> EstimatorConfig<T> {
    /// Validates and builds the discrete model for sample time `dt` (s) on
    /// `joint` (the compensator's, so that F1 and the estimator share it).
    pub fn try_build(&self, dt: T, joint: &Joint<T>) -> Result<Estimator<T>, Error> {
        let dt = check::positive(dt, "dt")?;
        let gn = check::positive(self.gyro_noise, "estimator.gyro_noise")?;
        let bw = check::non_negative(self.gyro_bias_walk, "estimator.gyro_bias_walk")?;
        let an = check::positive(self.accel_noise, "estimator.accel_noise")?;
        let res = check::positive(self.encoder_resolution, "estimator.encoder_resolution")?;
        let cw = check::non_negative(self.offset_walk, "estimator.offset_walk")?;
        let ga = check::non_negative(self.gravity_angle_noise, "estimator.gravity_angle_noise")?;
        const OFFSET_NAMES: [[&str; 3]; 2] = [
            [
                "estimator.accel_offset_std[0]",
                "estimator.accel_offset_std[1]",
                "estimator.accel_offset_std[2]",
            ],
            [
                "estimator.accel_offset_walk[0]",
                "estimator.accel_offset_walk[1]",
                "estimator.accel_offset_walk[2]",
            ],
        ];
        let (mut o0, mut oq) = (Matrix3::zeros(), Matrix3::zeros());
        for i in 0..3 {
            let sd = check::non_negative(self.accel_offset_std[i], OFFSET_NAMES[0][i])?;
            let w = check::non_negative(self.accel_offset_walk[i], OFFSET_NAMES[1][i])?;
            o0[(i, i)] = sd * sd;
            oq[(i, i)] = w * w * dt;
        }
        const NAMES: [&str; 4] = [
            "estimator.initial_std[0]",
            "estimator.initial_std[1]",
            "estimator.initial_std[2]",
            "estimator.initial_std[3]",
        ];
        let mut p0 = Matrix4::zeros();
        for i in 0..4 {
            let s = check::positive(self.initial_std[i], NAMES[i])?;
            p0[(i, i)] = s * s;
        }
        let half = T::of(0.5);
        // The decoded acceleration carries sampled noise of variance
        // an^2 fs/2 per sample. Through the piecewise-linear prediction each
        // sample's noise enters two consecutive steps with half weight; over
        // many steps (a dwell bridged by the inertial sensors alone) that
        // adds up like one full-weight entry per step, [dt^2/2, dt], which is
        // the process noise used (the filter has no state for the shared
        // sample, so the short-term correlation is not modelled).
        let var_a = an * an * half / dt;
        let g = [dt * dt * half, dt];
        let mut q = Matrix4::zeros();
        for i in 0..2 {
            for j in 0..2 {
                q[(i, j)] = var_a * g[i] * g[j];
            }
        }
        q[(2, 2)] = bw * bw * dt;
        q[(3, 3)] = cw * cw * dt;
        let q_enc = res / joint.n();
        let jl_over_kj = joint.jl_over_kj();
        let samples = |t: f64| {
            (T::of(t) / dt)
                .round()
                .count()
                .unwrap_or(u32::MAX)
                .min(u32::from(u16::MAX)) as u16
        };
        let lambda = (dt / T::of(BIAS_TIME)).at_most(T::one());
        let mut est = Estimator {
            dt,
            joint: *joint,
            q,
            // quantisation, plus the acceleration noise that the joint
            // correction (Jl/k_j) a carries into y_e
            r_enc: q_enc * q_enc / T::of(12.0) + jl_over_kj * jl_over_kj * var_a,
            r_gyro: gn * gn * half / dt,
            r_grav: if ga > T::zero() { Some(ga * ga) } else { None },
            p0,
            steady: None,
            release: samples(GATE_RELEASE),
            bias: (
                lambda,
                T::of(BIAS_LIMIT * BIAS_LIMIT) * lambda / (T::of(2.0) - lambda),
                samples(BIAS_HOLD),
            ),
            offsets: if o0.iter().any(|&v| v > T::zero()) {
                Some(OffsetModel { p0: o0, q: oq })
            } else {
                None
            },
            on_bias: self.offsets_start == OffsetStart::OnBias,
        };
        if self.gain == Gain::SteadyState {
            est.steady = Some(est.steady_gains()?);
        }
        Ok(est)
    }
}
