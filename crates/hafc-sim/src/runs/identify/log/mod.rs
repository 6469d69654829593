//! From a recorded time series to constant-speed points: what a drive
//! engineer's log holds (time, position, torque or current) turned into the
//! `(v, u)` points the fit of (31) takes.
//!
//! # The log
//! CSV with a header naming its columns (any order, others ignored):
//!
//! | quantity | names | units (suffix or in brackets) |
//! |---|---|---|
//! | time | `t`, `time`, `timestamp` | `s` (default), `ms`, `us` |
//! | position | `position`, `pos`, `theta`, `angle` | `rad` (default), `deg`, `counts` (with `counts_per_rev`) |
//! | torque | `torque`, `tau`, `u` | `nm` (default), `mnm` |
//! | or current | `current`, `i` | `a` (default), `ma`; with `torque_constant` (N m/A) |
//!
//! (`q` is also a position.) A `motor_` or `joint_` prefix on the position
//! states the side. A leading `-` on the torque (or current) column's name,
//! `-torque`, says the column holds the torque with the opposite sign (as
//! `--torque-sign -1` does): sensor conventions differ between vendors.
//! Parquet or Arrow logs are read in Python (pandas or pyarrow) and passed
//! as arrays ([`points_from_arrays`]).
//!
//! **Columns by name.** Where a log's names are not these (a published
//! data set's `q2_tau_J_compensate`), [`Columns`] (`--time-column`,
//! `--position-column`, `--torque-column`) names the column of each
//! quantity; a named column is in SI units (s, rad, N m) unless its name
//! is one of the table's with a unit. [`Columns::compare`] (`--compare
//! COL,...`) names columns that hold other models' predictions of the
//! friction torque (N m, the log's side and sign convention): they are
//! carried sample by sample beside the log, for `replay` to score on the
//! same samples.
//!
//! **Several joints in one log.** Columns whose quantity carries a joint
//! number, `position_3`, `position3`, `q3`, `tau_3_nm`, belong to that
//! joint; `--joint K` ([`LogSpec::joint`]) takes joint `K`'s (a column
//! without a number serves every joint, as a shared time column does). A
//! log with several joints' columns and no `--joint` is refused, naming
//! them.
//!
//! # What is done with it
//! 1. The log is cut into segments where the time step exceeds three times
//!    its median (an interruption) and where the time starts again (a
//!    time stamp below the previous one: several recordings in one file):
//!    nothing below spans a gap or a restart. A sample whose time stamp
//!    repeats the previous one is dropped (the counts are reported).
//! 2. Velocity and acceleration at each sample: a local quadratic fit of
//!    position over time, over `window` seconds centred on the sample (a
//!    Savitzky-Golay differentiator on the actual time stamps). Differencing
//!    encoder counts directly would turn one count into a speed spike of
//!    `count / dt`; the fit over `w` samples reduces that by about `w^1.5`.
//! 3. The friction torque of each sample: the torque (or current times the
//!    torque constant) less the modelled gravity torque
//!    `m g l sin(theta_joint - angle_down)` (referred to the log's side) and
//!    the inertia torque `J a` ([`Motion`]).
//! 4. Constant-velocity windows: runs of samples in one direction whose
//!    velocity stays within `tolerance` (relative) of the run's mean, plus
//!    three times the differentiator's noise on the position quantum
//!    (`q / (window sqrt(window/dt))`), above five times that noise, at
//!    least `min_duration` long; a tenth is trimmed at each end.
//!    A run longer than `max_angle` of the joint angle (0.2 rad; where the
//!    joint angle is known) is cut into windows of equal length that each
//!    cover at most that much (and at least 10 samples), so that a torque
//!    that changes with the angle, a gravity torque, is seen rather than
//!    averaged away.
//! 5. One point per window: the velocity is the least-squares slope of
//!    position over the window, the torque the mean friction torque, with
//!    its spread, and the means of `sin` and `cos` of the joint angle (the
//!    regressors of a gravity torque fitted with the friction).

mod motion;
mod points;
mod read;

pub use motion::{motion, Motion};
pub use points::{
    points_from_arrays, points_from_log, sample_points, windows, windows_suffice, SampleSelection,
    Window, SAMPLE_BINS,
};
pub use read::{read_log, read_log_columns};

use super::Side;
use crate::error::{eng, SimError};
use serde::{Deserialize, Serialize};

/// How to read a log and find its constant-speed windows.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LogSpec {
    /// Torque constant, N m/A, for a log of current instead of torque (on
    /// the log's side: for a joint-side log, including the gear ratio).
    pub torque_constant: Option<f64>,
    /// Encoder counts per revolution, for a position column in counts.
    pub counts_per_rev: Option<f64>,
    /// Gravity torque amplitude `m g l` of the load, N m, at the joint.
    pub gravity: f64,
    /// Joint angle at which the load hangs straight down, rad.
    pub angle_down: f64,
    /// Inertia on the log's side, kg m^2 (the torque `J a` is subtracted).
    pub inertia: f64,
    /// Gear ratio, for gravity on a motor-side log (and for a map's
    /// conversion to the motor side).
    pub ratio: Option<f64>,
    /// The side of the log, where its header does not say it.
    pub side: Option<Side>,
    /// Differentiation window, s.
    pub window: f64,
    /// Shortest constant-speed window, s.
    pub min_duration: f64,
    /// Largest relative deviation of the velocity from the window's mean.
    pub tolerance: f64,
    /// The sign the log's torque is taken with: `1`, or `-1` for a sensor
    /// whose positive torque opposes the positive position (also a leading
    /// `-` on the column's name).
    #[serde(default = "plus_one")]
    pub torque_sign: f64,
    /// The joint whose columns are read in a log of several joints'.
    #[serde(default)]
    pub joint: Option<u32>,
    /// The longest span of the joint angle one window averages over, rad
    /// (where the joint angle is known): a longer constant-speed run gives
    /// several windows, so that a torque that changes with the angle (a
    /// gravity torque) is seen rather than averaged away.
    #[serde(default = "default_max_angle")]
    pub max_angle: f64,
}

/// The default [`LogSpec::max_angle`], rad.
pub const MAX_ANGLE: f64 = 0.2;

fn default_max_angle() -> f64 {
    MAX_ANGLE
}

fn plus_one() -> f64 {
    1.0
}

impl Default for LogSpec {
    fn default() -> Self {
        LogSpec {
            torque_constant: None,
            counts_per_rev: None,
            gravity: 0.0,
            angle_down: 0.0,
            inertia: 0.0,
            ratio: None,
            side: None,
            window: 0.05,
            min_duration: 0.3,
            tolerance: 0.05,
            torque_sign: 1.0,
            joint: None,
            max_angle: MAX_ANGLE,
        }
    }
}

impl LogSpec {
    /// Checks the settings; errors name the option.
    pub fn validate(&self) -> Result<(), SimError> {
        let bad = |k: &str, r: &str| Err(SimError::invalid(k, r));
        for (k, x) in [
            ("window", self.window),
            ("min_duration", self.min_duration),
            ("tolerance", self.tolerance),
        ] {
            if !(x.is_finite() && x > 0.0) {
                return bad(k, "must be positive and finite");
            }
        }
        if self.max_angle.is_nan() || self.max_angle <= 0.0 {
            return bad("max_angle", "must be positive (inf: no limit)");
        }
        for (k, x) in [
            ("gravity", self.gravity),
            ("angle_down", self.angle_down),
            ("inertia", self.inertia),
        ] {
            if !x.is_finite() {
                return bad(k, "must be finite");
            }
        }
        if self.inertia < 0.0 {
            return bad("inertia", "must not be negative");
        }
        if self.torque_sign != 1.0 && self.torque_sign != -1.0 {
            return bad("torque_sign", "must be 1 or -1");
        }
        for (k, x) in [
            ("torque_constant", self.torque_constant),
            ("counts_per_rev", self.counts_per_rev),
            ("ratio", self.ratio),
        ] {
            if let Some(x) = x {
                if !(x.is_finite() && x > 0.0) {
                    return bad(k, "must be positive and finite");
                }
            }
        }
        Ok(())
    }
}

/// A recorded time series in SI units.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Log {
    /// Time, s.
    pub time: Vec<f64>,
    /// Position, rad.
    pub position: Vec<f64>,
    /// Torque, N m (current already multiplied by the torque constant).
    pub torque: Vec<f64>,
    /// The side the header names, if it does.
    pub side: Option<Side>,
    /// Other models' predictions of the friction torque, by column name
    /// (N m, the torque's side and sign convention; [`Columns::compare`]).
    pub compare: Vec<(String, Vec<f64>)>,
}

/// Which of a log's columns hold what, where the names do not say it
/// (module docs, "Columns by name"). The default reads the header's names.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Columns {
    /// The time column.
    pub time: Option<String>,
    /// The position column.
    pub position: Option<String>,
    /// The torque column.
    pub torque: Option<String>,
    /// Columns of other models' friction predictions, scored by `replay`.
    pub compare: Vec<String>,
}
