//! The testbed's sections: each TOML table's keys, units and meaning (the
//! defaults and where they come from are in the [testbed's
//! documentation](super)).

use crate::error::SimError;
use crate::world::plant::FrictionElement;
use hafc_core::estimator::OffsetStart;
use hafc_core::load_compensation::LoadForm;
use hafc_core::observer::LoadTorqueConfig;
use serde::{Deserialize, Serialize};

/// Sample time and plant integration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Timing {
    /// Control period, s.
    pub dt: f64,
    /// Plant integration substeps per control period (RK4) where a bristle
    /// state is fast: neither slaved nor slow enough for RK4.
    pub substeps: u32,
    /// Substeps of a period where every bristle state is slaved or slow
    /// (stick, pre-sliding, reversals); a divisor of `substeps`. 4 by
    /// default; it follows a `substeps` set without it, so that a file
    /// asking for more substeps gets them everywhere (see
    /// `hafc_sim::world::plant`).
    #[serde(default = "default_slow_substeps")]
    pub slow_substeps: u32,
    /// Substeps of a period in which every bristle state stays slaved
    /// (sliding); `substeps` disables the shortcut.
    #[serde(default = "default_sliding_substeps")]
    pub sliding_substeps: u32,
    /// A bristle state is slaved to its steady state (its force the static
    /// map) when its rate `sigma0 |v| / g` times the fine substep
    /// (`dt / substeps`) exceeds this; `inf` never slaves (the integration
    /// before slaving).
    #[serde(default = "default_slaved_rate")]
    pub slaved_rate: f64,
    /// A slaved state keeps its first-order lag behind the steady state
    /// (`true`, the default; `false`: it sits on it, accurate only from
    /// `slaved_rate = 5`).
    #[serde(default = "default_slaved_lag")]
    pub slaved_lag: bool,
}

fn default_slow_substeps() -> u32 {
    crate::world::plant::Integration::lagged().slow_substeps
}

fn default_sliding_substeps() -> u32 {
    crate::world::plant::Integration::lagged().sliding_substeps
}

fn default_slaved_rate() -> f64 {
    SLAVED_RATE
}

fn default_slaved_lag() -> bool {
    crate::world::plant::Integration::lagged().lag
}

/// The default [`Timing::slaved_rate`].
pub const SLAVED_RATE: f64 = crate::world::plant::Integration::lagged().slaved_rate;

impl Timing {
    /// These settings integrating as `i` says (the sample time kept).
    pub fn integrating(self, i: crate::world::plant::Integration) -> Timing {
        Timing {
            substeps: i.substeps,
            slow_substeps: i.slow_substeps,
            sliding_substeps: i.sliding_substeps,
            slaved_rate: i.slaved_rate,
            slaved_lag: i.lag,
            ..self
        }
    }

    /// The plant integration these settings describe.
    pub fn integration(&self) -> crate::world::plant::Integration {
        crate::world::plant::Integration {
            substeps: self.substeps,
            slow_substeps: self.slow_substeps,
            sliding_substeps: self.sliding_substeps,
            slaved_rate: self.slaved_rate,
            lag: self.slaved_lag,
        }
    }
}

/// The drive train.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriveSpec {
    /// Gear ratio `N`.
    pub n: f64,
    /// Motor-side inertia `Jm`, kg m^2.
    pub j_m: f64,
    /// Load inertia `Jl`, kg m^2.
    pub j_l: f64,
    /// Joint stiffness `k_j`, N m/rad (load side).
    pub k_j: f64,
    /// Joint damping `d_j`, N m s/rad.
    pub d_j: f64,
    /// Motor torque limit, N m.
    pub u_max: f64,
    /// One-sample computation delay between measurement and torque.
    pub delay: bool,
    /// The payload's gravity torque amplitude `m g l`, N m (0: a balanced
    /// load): the joint holds `m g l cos(th_l + alpha)`, which needs
    /// gravity in the plane of motion (`sensors.gravity_in_plane`).
    #[serde(default)]
    pub gravity_torque: f64,
    /// `alpha`, rad: the centre of mass's angle from the payload's `x` axis
    /// (`th_l = 0` where that axis is horizontal).
    #[serde(default)]
    pub gravity_offset: f64,
}

/// The three frictions of the plant.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Friction {
    /// Motor bearing (motor side).
    pub motor: FrictionElement,
    /// Gear meshing (motor side).
    pub gear: FrictionElement,
    /// Load bearing (load side).
    pub load: FrictionElement,
    /// Ratio of the friction levels for negative over positive velocities.
    pub asymmetry: f64,
    /// A constant torque on the motor, the same in both directions, N m
    /// (motor side): the direction offset `b` of (31b) in the plant (cable
    /// drag, a spring's preload near its middle). 0 by default.
    #[serde(default)]
    pub offset: f64,
    /// The drive's thermal state, which the elements'
    /// `thermal_sensitivity` follows.
    #[serde(default)]
    pub thermal: crate::world::plant::Thermal,
}

/// Harmonic-drive transmission error `A sin(h th_m + phi)` (load side).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransmissionError {
    /// Amplitude `A`, rad (0 disables it).
    pub amplitude: f64,
    /// Harmonic `h` of the motor angle (2: twice the wave generator's).
    pub harmonic: f64,
    /// Phase `phi`, rad.
    pub phase: f64,
}

/// Sensors.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorSpec {
    /// Motor encoder counts per revolution.
    pub encoder_counts: u32,
    /// Load encoder counts per revolution (evaluation only).
    pub load_encoder_counts: u32,
    /// Gyro noise density, (rad/s)/sqrt(Hz).
    pub gyro_noise: f64,
    /// Gyro bias at start, rad/s.
    pub gyro_bias: f64,
    /// Gyro bias random walk, (rad/s)/sqrt(s).
    pub gyro_bias_walk: f64,
    /// Accelerometer noise density per axis, (m/s^2)/sqrt(Hz).
    pub accel_noise: f64,
    /// Distance of each accelerometer from the axis, m.
    pub accel_radius: f64,
    /// Horizontal joint axis: gravity lies in the plane of motion.
    pub gravity_in_plane: bool,
    /// Ideal sensors: no quantisation, noise or bias (for numerical studies;
    /// the estimator keeps the configured noise levels as its model).
    pub ideal: bool,
}

/// Feedback gains of (11).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerGains {
    /// `k_p`, 1/s.
    pub k_p: f64,
    /// `k_v`, N m s/rad.
    pub k_v: f64,
    /// `k_i`, N m/rad.
    pub k_i: f64,
}

/// Observer gains (the initial values come from the identification).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObserverGains {
    /// Nominal micro-stiffness `beta`, N m/rad.
    pub beta: f64,
    /// `Gamma = diag(gamma0, gamma1, gamma2)`.
    pub gamma: [f64; 3],
    /// `gamma3` of (17).
    pub gamma3: f64,
    /// `gamma4` of (18).
    pub gamma4: f64,
    /// `k_s`, 1/s.
    pub k_s: f64,
    /// The load-torque term (7a) of the compensator's friction model
    /// (`[observer.load_torque]`, the core's own type; off unless a gain or
    /// `initial` is set).
    #[serde(default)]
    pub load_torque: LoadTorqueConfig<f64>,
}

/// The payload estimate (9a) ([`hafc_core::payload`]): `gamma = 0` (the
/// default) keeps the configured `drive.j_l`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PayloadGains {
    /// `gamma_J` of (9a).
    pub gamma: f64,
    /// `J_min` as a factor of `drive.j_l`, in `(0, 1]`.
    pub min_factor: f64,
    /// `J_max` as a factor of `drive.j_l`, at least 1.
    pub max_factor: f64,
    /// `a_min` of (9a), rad/s^2.
    pub min_acceleration: f64,
    /// `gamma_G` of the gravity torque (9b) (0: `Ghat` stays at `gravity`).
    pub gravity_gamma: f64,
    /// `G_max` of (9b), N m: the largest gravity torque amplitude the
    /// estimate may reach.
    pub gravity_max: f64,
    /// The initial (with `gravity_gamma = 0`, fixed) `Ghat = [G_s, G_c]`,
    /// N m: the gravity torque known of the joint (`m g l [-sin alpha, cos
    /// alpha]`), `[0, 0]` where none is.
    pub gravity: [f64; 2],
}

impl Default for PayloadGains {
    fn default() -> Self {
        PayloadGains {
            gamma: 0.0,
            min_factor: 0.5,
            max_factor: 4.0,
            min_acceleration: 1.0,
            gravity_gamma: 0.0,
            gravity_max: 50.0,
            gravity: [0.0, 0.0],
        }
    }
}

/// The supervisor's switching rule ([`hafc_core::supervisor`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SupervisorRule {
    /// Relative enter/leave conditions against the level of `q1` (default).
    Settling,
    /// Section 8 literally: `|Theta_m,k+1 - Theta_m,k| < delta`.
    Literal,
}

/// Load-side compensation and supervisor.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Hybrid {
    /// `gamma_rl` of (29).
    pub gamma_rl: f64,
    /// Smoothing filter of `fhat_l` in F1, Hz.
    pub filter_hz: f64,
    /// Form of (28)-(29): `"anticipating"` (the default) or `"paper"`.
    pub load_form: LoadForm,
    /// Supervisor rule.
    pub rule: SupervisorRule,
    /// Settling rule: relative change of `Theta_m` that counts as converged.
    pub enter: f64,
    /// Settling rule: relative rise above the level of `q1` that counts as a
    /// degradation.
    pub leave: f64,
    /// Literal rule: threshold `delta`, rad.
    pub delta: f64,
}

/// The disturbance observer baseline (DOB).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DobTuning {
    /// Natural frequency of the Q-filter, Hz (its nominal inertia is the
    /// rigid-body `Jm + Jl/N^2`).
    pub bandwidth_hz: f64,
}

fn on_bias() -> OffsetStart {
    OffsetStart::OnBias
}

pub(super) fn default_accel_offset_walk() -> f64 {
    1e-4
}

pub(super) fn default_accel_offset() -> f64 {
    0.1
}

/// Load-position estimator tuning.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EstimatorTuning {
    /// Random walk of the deflection offset, rad/sqrt(s).
    pub offset_walk: f64,
    /// Offset the estimator allows each accelerometer axis, m/s^2 (the
    /// prior standard deviation of its offsets, `hafc_core::estimator`,
    /// accelerometer offsets): `0` estimates none.
    #[serde(default = "default_accel_offset")]
    pub accel_offset: f64,
    /// Random walk of each axis's offset, (m/s^2)/sqrt(s).
    #[serde(default = "default_accel_offset_walk")]
    pub accel_offset_walk: f64,
    /// When the offsets are estimated, with `accel_offset` above 0:
    /// `"on_bias"` (the default: from the first gravity angle the
    /// estimator's bias test finds biased, so that without a fault the
    /// estimates are those of `accel_offset = 0`), or `"always"`.
    #[serde(default = "on_bias")]
    pub accel_offset_start: OffsetStart,
    /// Load speed above which the load counts as sliding, so that its
    /// friction has the direction of its motion, rad/s (the load bearing's
    /// Stribeck velocity); below it the deflection counts as unknown.
    pub sliding_speed: f64,
    /// Use the true load angle instead of the estimate (separates estimator
    /// error from compensation error).
    pub oracle: bool,
}

/// Settings of the identification experiments: the `[identify]` section of
/// the testbed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IdentifySpec {
    /// Slowest motor speed of the grid, rad/s.
    pub slowest: f64,
    /// Fastest motor speed, rad/s.
    pub fastest: f64,
    /// Grid points per direction.
    pub per_direction: usize,
    /// Largest distance of each point, rad (motor side).
    pub distance: f64,
    /// Motion time of each point, s: a point moves `|v|` times this, up to
    /// `distance`, so that a slow point takes as long as a fast one instead
    /// of crossing the whole distance. `4` (the default,
    /// [`SHORT_DURATION`]): 24 times less motion than the whole distance on
    /// the default testbed, every parameter within 0.08 standard errors of
    /// the whole distance's. `0` ([`WHOLE_DISTANCE`]): every point the
    /// whole distance.
    #[serde(default = "default_duration")]
    pub duration: f64,
    /// Time after the end of the acceleration, s, before the torque is
    /// averaged (at least 20 % of the constant-velocity part is skipped in
    /// any case): the joint's resonance, excited by the acceleration, rings
    /// through the window until it has decayed (time constant
    /// `2 Jl / d_j`, 0.29 s on the default testbed).
    pub settle: f64,
    /// Largest external load torque of the loaded sweeps (`hafc identify
    /// --load-dependence`), N m, load side: a load motor in torque control
    /// holds it against the joint while the sweep repeats. 20 N m is about
    /// twice the default task's peak transmitted torque (`J_l` times its
    /// acceleration plus the load bearing's Coulomb level, 11.4 N m), so
    /// that the sweeps cover the torques the task reaches.
    #[serde(default = "default_load_torque")]
    pub load_torque: f64,
    /// Load torques of the loaded sweeps, evenly spaced from 0 to
    /// `load_torque` (at least 2).
    #[serde(default = "default_load_levels")]
    pub load_levels: usize,
    /// Fit the direction offset `b` of `u = (31) + b` with the map (kept
    /// where the sweep determines it, as a log's or a points file's fit
    /// always tries it). Off by default: the testbed's friction is
    /// symmetric unless configured otherwise, and on a plant with an
    /// unmodelled gravity torque the sweep's points carry a mean gravity
    /// torque that an offset would take for friction.
    #[serde(default)]
    pub offset: bool,
}

fn default_duration() -> f64 {
    DURATION
}

/// The default [`IdentifySpec::duration`]: the short protocol.
pub const DURATION: f64 = SHORT_DURATION;

/// The short protocol's [`IdentifySpec::duration`], s.
pub const SHORT_DURATION: f64 = 4.0;

/// The [`IdentifySpec::duration`] that moves every point the whole
/// `distance`.
pub const WHOLE_DISTANCE: f64 = 0.0;

fn default_load_torque() -> f64 {
    20.0
}

fn default_load_levels() -> usize {
    3
}

impl IdentifySpec {
    /// Checks the settings; the error names the key (`identify.*`).
    pub fn validate(&self) -> Result<(), SimError> {
        let bad =
            |key: &str, reason: &str| Err(SimError::invalid(format!("identify.{key}"), reason));
        for (key, x) in [
            ("slowest", self.slowest),
            ("fastest", self.fastest),
            ("distance", self.distance),
        ] {
            if !(x.is_finite() && x > 0.0) {
                return bad(key, "must be positive and finite");
            }
        }
        if !(self.duration.is_finite() && self.duration >= 0.0) {
            return bad(
                "duration",
                "must be finite and not negative (0: every point the whole distance)",
            );
        }
        if !(self.settle.is_finite() && self.settle >= 0.0) {
            return bad("settle", "must be finite and not negative");
        }
        if self.fastest <= self.slowest {
            return bad("fastest", "must exceed identify.slowest");
        }
        if self.per_direction < 4 {
            return bad(
                "per_direction",
                "at least 4 points per direction fit four parameters",
            );
        }
        if !(self.load_torque.is_finite() && self.load_torque > 0.0) {
            return bad("load_torque", "must be positive and finite");
        }
        if self.load_levels < 2 {
            return bad(
                "load_levels",
                "at least 2 load torques tell a load dependence from a Coulomb level",
            );
        }
        Ok(())
    }

    /// The external load torques of the loaded sweeps, N m (load side):
    /// `load_levels` from 0 to `load_torque`.
    pub fn load_torques(&self) -> Vec<f64> {
        let n = self.load_levels.max(2);
        (0..n)
            .map(|i| self.load_torque * i as f64 / (n - 1) as f64)
            .collect()
    }
}

impl Default for IdentifySpec {
    fn default() -> Self {
        // motor speeds of the task reach 64 rad/s; the Stribeck drop lives
        // below a few rad/s
        IdentifySpec {
            slowest: 0.2,
            fastest: 80.0,
            per_direction: 16,
            distance: 100.0,
            duration: DURATION,
            settle: 0.0,
            load_torque: default_load_torque(),
            load_levels: default_load_levels(),
            offset: false,
        }
    }
}
