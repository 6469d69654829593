//! How a recorded log is read (`--log` and its options).

use super::*;
use clap::Args;

/// How to read a recorded log (`--log`).
#[derive(Args, Clone, Debug)]
pub struct LogArgs {
    /// Torque constant, N m/A, for a log of current (on the log's side).
    #[arg(long)]
    pub(super) torque_constant: Option<f64>,
    /// Encoder counts per revolution, for a position column in counts.
    #[arg(long)]
    pub(super) counts_per_rev: Option<f64>,
    /// Gravity torque amplitude m g l of the load, N m (at the joint), or
    /// `fit`: a gravity torque `G_s sin + G_c cos` of the joint angle, and
    /// a constant torque, fitted with the friction.
    #[arg(long, default_value = "0")]
    pub(super) gravity: GravityArg,
    /// Joint angle at which the load hangs straight down, rad.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub(super) angle_down: f64,
    /// Inertia on the log's side, kg m^2, whose torque J a is subtracted
    /// (identify: 0; replay: the testbed's Jm + Jl/N^2).
    #[arg(long)]
    pub(super) inertia: Option<f64>,
    /// Differentiation window, s.
    #[arg(long, default_value_t = 0.05)]
    pub(super) window: f64,
    /// Shortest constant-speed window, s.
    #[arg(long, default_value_t = 0.3)]
    pub(super) min_duration: f64,
    /// Largest relative deviation of the speed within a window.
    #[arg(long, default_value_t = 0.05)]
    pub(super) tolerance: f64,
    /// The sign the torque (or current) column is taken with: -1 for a
    /// sensor whose positive torque opposes the positive position (a
    /// leading `-` on the column's name says the same).
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    pub(super) torque_sign: f64,
    /// The joint whose columns are read, in a log of several joints'
    /// (columns numbered `position_3`, `q3`, `tau_3`, ...).
    #[arg(long)]
    pub(super) joint: Option<u32>,
    /// The longest span of the joint angle one window averages over, rad
    /// (longer constant-speed runs give several windows).
    #[arg(long, default_value_t = hafc_sim::runs::identify::log::MAX_ANGLE)]
    pub(super) max_angle: f64,
    /// The points fitted: the constant-speed `windows`, the moving
    /// `samples` themselves (binned by speed; for excitation trajectories
    /// and production cycles), or `auto`: the windows, and the samples
    /// where the windows are too few or in one direction.
    #[arg(long, value_enum, default_value_t = FitFrom::Auto)]
    pub(super) fit: FitFrom,
    /// The time column, where the header's names do not say it (SI units
    /// unless the name is one the reader knows with a unit).
    #[arg(long)]
    pub(super) time_column: Option<String>,
    /// The position column (rad unless its name carries a unit).
    #[arg(long)]
    pub(super) position_column: Option<String>,
    /// The torque column (N m unless its name carries a unit): e.g. a
    /// published data set's friction torque column.
    #[arg(long)]
    pub(super) torque_column: Option<String>,
    /// replay: columns of other models' friction predictions (N m, the
    /// torque's side and sign), scored on the same samples as the
    /// observers: `--compare CV,LuGre`.
    #[arg(long, value_delimiter = ',')]
    pub(super) compare: Vec<String>,
    /// Fit the LuGre model's sigma0 and sigma1 (with the static map) by
    /// output error along the log's motion as well; replay then starts the
    /// observers from it and scores it (`LuGre`).
    #[arg(long)]
    pub(super) dynamic: bool,
}

/// `--fit`: what a log's map is fitted to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FitFrom {
    /// The windows, else the samples.
    Auto,
    /// The constant-speed windows.
    Windows,
    /// The moving samples, binned by speed.
    Samples,
}

/// `--gravity`: a known amplitude, or `fit`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GravityArg {
    /// `m g l`, N m (0: none).
    Known(f64),
    /// Fitted with the friction.
    Fit,
}

impl std::str::FromStr for GravityArg {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        if s == "fit" {
            return Ok(GravityArg::Fit);
        }
        s.parse::<f64>()
            .map(GravityArg::Known)
            .map_err(|_| format!("{s:?}: a torque in N m, or `fit`"))
    }
}

impl GravityArg {
    /// The known amplitude (0 when fitted).
    pub(super) fn known(self) -> f64 {
        match self {
            GravityArg::Known(g) => g,
            GravityArg::Fit => 0.0,
        }
    }
}

impl LogArgs {
    /// The columns named on the command line.
    pub(super) fn columns(&self) -> Columns {
        Columns {
            time: self.time_column.clone(),
            position: self.position_column.clone(),
            torque: self.torque_column.clone(),
            compare: self.compare.clone(),
        }
    }

    /// Reads the log at `path` with these options.
    pub(super) fn read(&self, path: &Path, spec: &LogSpec) -> Result<Log, SimError> {
        let name = path.display().to_string();
        read_log_columns(&read(path)?, &name, spec, &self.columns())
    }

    pub(super) fn spec(&self, side: Option<Side>, ratio: Option<f64>, inertia: f64) -> LogSpec {
        LogSpec {
            torque_constant: self.torque_constant,
            counts_per_rev: self.counts_per_rev,
            gravity: self.gravity.known(),
            angle_down: self.angle_down,
            inertia: self.inertia.unwrap_or(inertia),
            ratio,
            side,
            window: self.window,
            min_duration: self.min_duration,
            tolerance: self.tolerance,
            torque_sign: self.torque_sign,
            joint: self.joint,
            max_angle: self.max_angle,
        }
    }
}
