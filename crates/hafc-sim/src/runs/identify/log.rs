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

/// Which quantity a log column holds, and its factor to SI.
#[derive(Clone, Copy, PartialEq)]
enum Quantity {
    Time,
    Position,
    Torque,
    Current,
}

/// A log column: its quantity, factor to SI (`None`: counts without
/// `counts_per_rev`), the side its name states, the joint its name numbers
/// and whether its name negates it.
struct LogColumn {
    quantity: Quantity,
    factor: Option<f64>,
    side: Option<Side>,
    joint: Option<u32>,
    negated: bool,
}

/// The quantity name `base` with a trailing joint number split off
/// (`position3` -> `position`, 3); the unit with a leading one split off
/// (`position_3_deg` splits as `position` and `3deg`).
fn numbered<'a>(base: &'a str, unit: &'a str) -> (&'a str, Option<u32>, &'a str) {
    let digits = |s: &str| s.len() - s.trim_end_matches(|c: char| c.is_ascii_digit()).len();
    let d = digits(base);
    if d > 0 && d < base.len() {
        let (b, n) = base.split_at(base.len() - d);
        return (b, n.parse().ok(), unit);
    }
    let lead = unit.len() - unit.trim_start_matches(|c: char| c.is_ascii_digit()).len();
    if lead > 0 {
        let (n, rest) = unit.split_at(lead);
        return (base, n.parse().ok(), rest);
    }
    (base, None, unit)
}

fn log_column(name: &str, spec: &LogSpec) -> Option<LogColumn> {
    let trimmed = name.trim();
    let (negated, name) = match trimmed.strip_prefix('-') {
        Some(rest) => (true, rest),
        None => (false, trimmed),
    };
    let (side, base, unit) = super::data::split_name(name);
    let (base, joint, unit) = numbered(&base, &unit);
    let q = match base {
        "t" | "time" | "timestamp" => Quantity::Time,
        "position" | "pos" | "theta" | "angle" | "q" => Quantity::Position,
        "torque" | "tau" | "u" => Quantity::Torque,
        "current" | "i" => Quantity::Current,
        _ => return None,
    };
    // `None` as the factor: counts without counts_per_rev
    let factor = match (q, unit) {
        (Quantity::Time, "" | "s") => Some(1.0),
        (Quantity::Time, "ms") => Some(1e-3),
        (Quantity::Time, "us") => Some(1e-6),
        (Quantity::Position, "" | "rad") => Some(1.0),
        (Quantity::Position, "deg") => Some(std::f64::consts::PI / 180.0),
        (Quantity::Position, "counts" | "count" | "cnt") => {
            spec.counts_per_rev.map(|c| std::f64::consts::TAU / c)
        }
        (Quantity::Torque, "" | "nm") => Some(1.0),
        (Quantity::Torque, "mnm") => Some(1e-3),
        (Quantity::Current, "" | "a") => Some(1.0),
        (Quantity::Current, "ma") => Some(1e-3),
        _ => return None,
    };
    // a negated time or position is not a convention
    if negated && !matches!(q, Quantity::Torque | Quantity::Current) {
        return None;
    }
    Some(LogColumn {
        quantity: q,
        factor,
        side,
        joint,
        negated,
    })
}

/// Reads a CSV log (module docs); `origin` names the file in errors, each of
/// which gives the line.
pub fn read_log(text: &str, origin: &str, spec: &LogSpec) -> Result<Log, SimError> {
    read_log_columns(text, origin, spec, &Columns::default())
}

/// [`read_log`] with the columns named by `named` (module docs, "Columns by
/// name").
pub fn read_log_columns(
    text: &str,
    origin: &str,
    spec: &LogSpec,
    named: &Columns,
) -> Result<Log, SimError> {
    let at = |line: usize| format!("{origin} line {line}");
    if text.trim_start().starts_with('{') || text.trim_start().starts_with('[') {
        return Err(SimError::invalid(
            origin,
            "a JSON file: a log is CSV with a header (time, position, torque or current); convert it, or pass its columns as arrays from Python (hafc.points_from_log)",
        ));
    }
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.split('#').next().unwrap_or("").trim()))
        .filter(|(_, l)| !l.is_empty());
    let Some((hline, header)) = lines.next() else {
        return Err(SimError::invalid(origin, "empty: no header and no samples"));
    };
    let mut cols: [Option<(usize, f64)>; 4] = [None; 4];
    let mut side = None;
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let parsed: Vec<Option<LogColumn>> = names.iter().map(|n| log_column(n, spec)).collect();
    let mut joints: Vec<u32> = parsed.iter().flatten().filter_map(|c| c.joint).collect();
    joints.sort_unstable();
    joints.dedup();
    match (spec.joint, joints.as_slice()) {
        (None, [_, _, ..]) => {
            return Err(SimError::invalid(
                at(hline),
                format!(
                    "the log has the columns of joints {joints:?}: choose one with --joint K"
                ),
            ))
        }
        (Some(k), _) if !joints.contains(&k) => {
            return Err(SimError::invalid(
                "--joint",
                format!(
                    "joint {k}: the log {origin} numbers the columns of joints {joints:?} in its header {header:?}"
                ),
            ))
        }
        _ => {}
    }
    let mut sign = 1.0;
    for (k, (name, c)) in names.iter().zip(&parsed).enumerate() {
        let Some(c) = c else {
            continue;
        };
        if c.joint.is_some() && c.joint != spec.joint.or(c.joint) {
            continue;
        }
        let Some(factor) = c.factor else {
            return Err(SimError::invalid(
                at(hline),
                format!(
                    "column {name:?} is in encoder counts: give counts_per_rev (--counts-per-rev)"
                ),
            ));
        };
        let slot = &mut cols[c.quantity as usize];
        if slot.is_none() {
            *slot = Some((k, factor));
            if c.quantity == Quantity::Position {
                side = c.side;
            }
            if c.negated {
                sign = -sign;
            }
        }
    }
    // the columns the user named take their quantity's slot
    let find = |key: &str, name: &str| {
        names.iter().position(|n| *n == name).ok_or_else(|| {
            SimError::invalid(
                key,
                format!("{name:?}: no such column in the header {header:?} of {origin}"),
            )
        })
    };
    for (key, q, name) in [
        ("--time-column", Quantity::Time, &named.time),
        ("--position-column", Quantity::Position, &named.position),
        ("--torque-column", Quantity::Torque, &named.torque),
    ] {
        if let Some(name) = name {
            let k = find(key, name)?;
            // a name of the table keeps its unit and its negation; any other is SI
            let parsed = parsed[k].as_ref().filter(|c| c.quantity == q);
            let factor = parsed.and_then(|c| c.factor).unwrap_or(1.0);
            if q == Quantity::Torque {
                // the named column's own convention replaces the header's
                sign = if parsed.is_some_and(|c| c.negated) {
                    -1.0
                } else {
                    1.0
                };
                cols[Quantity::Current as usize] = None;
            }
            cols[q as usize] = Some((k, factor));
            if q == Quantity::Position {
                side = parsed.and_then(|c| c.side);
            }
        }
    }
    let compare: Vec<(String, usize)> = named
        .compare
        .iter()
        .map(|c| find("--compare", c).map(|k| (c.clone(), k)))
        .collect::<Result<_, _>>()?;
    let need = |q: Quantity, what: &str| {
        cols[q as usize].ok_or_else(|| {
            SimError::invalid(
                at(hline),
                format!("no {what} column in the header {header:?} (names: time, position, torque or current; see `hafc identify --help`)"),
            )
        })
    };
    let time = need(Quantity::Time, "time")?;
    let pos = need(Quantity::Position, "position")?;
    let (tor, kt) = match (cols[Quantity::Torque as usize], cols[Quantity::Current as usize]) {
        (Some(c), _) => (c, 1.0),
        (None, Some(c)) => match spec.torque_constant {
            Some(kt) => (c, kt),
            None => {
                return Err(SimError::invalid(
                    at(hline),
                    "the log has a current but no torque column: give the torque constant (--torque-constant, N m/A)",
                ))
            }
        },
        (None, None) => return Err(need(Quantity::Torque, "torque (or current)").unwrap_err()),
    };
    let mut log = Log {
        side,
        compare: compare
            .iter()
            .map(|(c, _)| (c.clone(), Vec::new()))
            .collect(),
        ..Log::default()
    };
    for (line, l) in lines {
        let f: Vec<&str> = l.split(',').map(str::trim).collect();
        if f.len() != names.len() {
            return Err(SimError::invalid(
                at(line),
                format!("{} columns, the header has {}", f.len(), names.len()),
            ));
        }
        let num = |(k, factor): (usize, f64), what: &str| -> Result<f64, SimError> {
            match f[k].parse::<f64>() {
                Ok(x) if x.is_finite() => Ok(x * factor),
                Ok(x) => Err(SimError::invalid(
                    at(line),
                    format!("the {what} is not finite ({})", eng(x)),
                )),
                Err(_) => Err(SimError::invalid(
                    at(line),
                    format!("the {what} {:?} is not a number", f[k]),
                )),
            }
        };
        log.time.push(num(time, "time")?);
        log.position.push(num(pos, "position")?);
        log.torque.push(num(tor, "torque")? * kt * sign);
        for ((name, k), (_, c)) in compare.iter().zip(&mut log.compare) {
            c.push(num((*k, 1.0), &format!("prediction {name:?}"))? * sign);
        }
    }
    Ok(log)
}

/// The motion and friction torque at every sample of a log.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Motion {
    /// Time, s.
    pub time: Vec<f64>,
    /// Position, rad.
    pub position: Vec<f64>,
    /// Velocity (local quadratic fit), rad/s.
    pub velocity: Vec<f64>,
    /// Acceleration (local quadratic fit), rad/s^2.
    pub acceleration: Vec<f64>,
    /// Torque less gravity and inertia torque, N m.
    pub friction: Vec<f64>,
    /// The gravity and inertia torque removed, N m (the log's side): the
    /// torque the joint transmits besides its friction.
    pub load: Vec<f64>,
    /// Segment of each sample (a new one after each interruption and each
    /// restart of the time).
    pub segment: Vec<u32>,
    /// Median time step, s.
    pub dt: f64,
    /// Smallest position step seen (the encoder's quantum, for a quantised
    /// log), rad.
    pub quantum: f64,
    /// Where the log's time started again (several recordings in one
    /// file): each begins a segment.
    pub restarts: u32,
    /// Interruptions (a time step above three times the median): each
    /// begins a segment.
    pub gaps: u32,
    /// Samples dropped because their time stamp repeated the previous one.
    pub duplicates: u32,
    /// The factor from the log's angle to the joint's (`N` on the motor
    /// side, 1 on the joint side; `None`: a motor-side log without its
    /// gear ratio, or a log of unknown side).
    pub to_joint: Option<f64>,
    /// The log's other friction predictions at the same samples (N m, with
    /// the torque's sign), by column name ([`Columns::compare`]).
    pub compare: Vec<(String, Vec<f64>)>,
}

/// Differentiates a log and removes the modelled gravity and inertia
/// torques (module docs, steps 1-3).
pub fn motion(log: &Log, spec: &LogSpec) -> Result<Motion, SimError> {
    spec.validate()?;
    let n = log.time.len();
    if n < 10 || log.position.len() != n || log.torque.len() != n {
        return Err(SimError::invalid(
            "log",
            format!(
                "{n} time stamps, {} positions, {} torques: at least 10 samples of each, as many of each",
                log.position.len(),
                log.torque.len()
            ),
        ));
    }
    if let Some((c, _)) = log.compare.iter().find(|(_, x)| x.len() != n) {
        return Err(SimError::invalid(
            "compare",
            format!("the column {c:?} has not one value per sample ({n})"),
        ));
    }
    if let Some((c, i)) = log
        .compare
        .iter()
        .find_map(|(c, x)| x.iter().position(|v| !v.is_finite()).map(|i| (c, i)))
    {
        return Err(SimError::invalid(
            "compare",
            format!("sample {i}: the prediction {c:?} is not finite"),
        ));
    }
    for (k, name) in [
        (&log.time, "time"),
        (&log.position, "position"),
        (&log.torque, "torque"),
    ] {
        if let Some(i) = k.iter().position(|x| !x.is_finite()) {
            return Err(SimError::invalid(
                "log",
                format!("sample {i}: the {name} is not finite"),
            ));
        }
    }
    // a repeated time stamp: the sample is dropped; a time below the
    // previous one: a new recording, a new segment
    let keep: Vec<usize> = (0..n)
        .filter(|&i| i == 0 || log.time[i] != log.time[i - 1])
        .collect();
    let duplicates = (n - keep.len()) as u32;
    let log = Log {
        time: keep.iter().map(|&i| log.time[i]).collect(),
        position: keep.iter().map(|&i| log.position[i]).collect(),
        torque: keep
            .iter()
            .map(|&i| spec.torque_sign * log.torque[i])
            .collect(),
        side: log.side,
        compare: log
            .compare
            .iter()
            .map(|(c, x)| {
                let kept = keep.iter().map(|&i| spec.torque_sign * x[i]).collect();
                (c.clone(), kept)
            })
            .collect(),
    };
    let n = log.time.len();
    let side = spec.side.or(log.side);
    let to_joint = match (side, spec.ratio) {
        (Some(Side::Joint), _) => Some(1.0),
        (Some(Side::Motor), r) => r,
        (None, _) => None,
    };
    let gravity_to_joint = match side {
        _ if spec.gravity == 0.0 => 1.0,
        Some(_) => to_joint.ok_or_else(|| {
            SimError::invalid(
                "ratio",
                "a gravity torque on a motor-side log needs the gear ratio (--ratio)",
            )
        })?,
        None => {
            return Err(SimError::invalid(
                "side",
                "a gravity torque needs the log's side (--side motor|joint, or a motor_/joint_ position column)",
            ))
        }
    };
    let mut steps: Vec<f64> = log
        .time
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| *d > 0.0)
        .collect();
    if steps.is_empty() {
        return Err(SimError::invalid(
            "log",
            "the time never increases from one sample to the next",
        ));
    }
    steps.sort_by(f64::total_cmp);
    let dt = steps[steps.len() / 2];
    let mut segment = vec![0u32; n];
    let (mut restarts, mut gaps) = (0u32, 0u32);
    for i in 1..n {
        let step = log.time[i] - log.time[i - 1];
        let (restart, gap) = (step < 0.0, step > 3.0 * dt);
        restarts += u32::from(restart);
        gaps += u32::from(gap);
        segment[i] = segment[i - 1] + u32::from(restart || gap);
    }
    let quantum = log
        .position
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .filter(|d| *d > 0.0)
        .fold(f64::INFINITY, f64::min);
    let half = 0.5 * spec.window;
    let (mut velocity, mut acceleration) = (vec![0.0; n], vec![0.0; n]);
    let mut a = 0;
    let mut b = 0;
    for i in 0..n {
        while log.time[i] - log.time[a] > half || segment[a] != segment[i] {
            a += 1;
        }
        while b + 1 < n && log.time[b + 1] - log.time[i] <= half && segment[b + 1] == segment[i] {
            b += 1;
        }
        (velocity[i], acceleration[i]) = local_quadratic(
            &log.time[a..=b],
            &log.position[a..=b],
            log.time[i],
            log.position[i],
        );
    }
    let load: Vec<f64> = (0..n)
        .map(|i| {
            let joint = log.position[i] / gravity_to_joint;
            let gravity = spec.gravity * (joint - spec.angle_down).sin() / gravity_to_joint;
            gravity + spec.inertia * acceleration[i]
        })
        .collect();
    let friction = (0..n).map(|i| log.torque[i] - load[i]).collect();
    Ok(Motion {
        time: log.time.clone(),
        position: log.position.clone(),
        velocity,
        acceleration,
        friction,
        load,
        segment,
        dt,
        quantum: if quantum.is_finite() { quantum } else { 0.0 },
        restarts,
        gaps,
        duplicates,
        to_joint,
        compare: log.compare,
    })
}

/// Slope and twice the curvature of the least-squares quadratic through
/// `(t, x)` around `(t0, x0)`; a line where three samples cannot carry a
/// curvature, zero where there is a single sample.
fn local_quadratic(t: &[f64], x: &[f64], t0: f64, x0: f64) -> (f64, f64) {
    let mut s = [0.0; 5];
    let mut r = [0.0; 3];
    for (&ti, &xi) in t.iter().zip(x) {
        let (d, y) = (ti - t0, xi - x0);
        let mut p = 1.0;
        for (k, sk) in s.iter_mut().enumerate() {
            *sk += p;
            if k < 3 {
                r[k] += p * y;
            }
            p *= d;
        }
    }
    if t.len() >= 5 {
        let m = nalgebra::Matrix3::new(s[0], s[1], s[2], s[1], s[2], s[3], s[2], s[3], s[4]);
        if let Some(c) = m.lu().solve(&nalgebra::Vector3::new(r[0], r[1], r[2])) {
            if c.iter().all(|v| v.is_finite()) {
                return (c[1], 2.0 * c[2]);
            }
        }
    }
    let det = s[0] * s[2] - s[1] * s[1];
    if t.len() >= 2 && det > 0.0 {
        ((s[0] * r[1] - s[1] * r[0]) / det, 0.0)
    } else {
        (0.0, 0.0)
    }
}

/// One constant-speed window of a log.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Window {
    /// Start and end, s.
    pub t: [f64; 2],
    /// Samples averaged.
    pub samples: usize,
    /// Velocity: slope of position over the window, rad/s.
    pub velocity: f64,
    /// Mean friction torque, N m.
    pub torque: f64,
    /// Standard deviation of the friction torque over the window, N m.
    pub torque_std: f64,
    /// Mean magnitude of the gravity and inertia torque over the window,
    /// N m: the load the joint carried, the regressor of (31a).
    #[serde(default)]
    pub load: f64,
    /// The means of `sin` and `cos` of the joint angle over the window,
    /// referred to the log's side (divided by `N` on the motor side): the
    /// regressors of a gravity torque `G_s sin + G_c cos` in the fit
    /// (`None` where the joint angle is not known: a log of unknown side,
    /// or a motor-side log without its ratio).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gravity: Option<[f64; 2]>,
}

/// The constant-velocity windows of a differentiated log (module docs,
/// steps 4 and 5).
pub fn windows(m: &Motion, spec: &LogSpec) -> Vec<Window> {
    let n = m.time.len();
    // the speed noise of the differentiator on a quantised position: the
    // quantisation error (std q/sqrt(12)) through a slope fitted over w =
    // window/dt samples spanning the window, q / (window sqrt(w))
    let w = (spec.window / m.dt).max(1.0);
    let noise = m.quantum / (spec.window * w.sqrt());
    let v_min = (5.0 * noise).max(1e-9);
    let mut out = Vec::new();
    let mut i = 0;
    while i < n {
        let v0 = m.velocity[i];
        if v0.abs() < v_min {
            i += 1;
            continue;
        }
        let (mut j, mut sum) = (i, v0);
        while j + 1 < n
            && m.segment[j + 1] == m.segment[i]
            && m.velocity[j + 1] * v0 > 0.0
            && m.velocity[j + 1].abs() >= v_min
        {
            let mean = sum / (j - i + 1) as f64;
            if (m.velocity[j + 1] - mean).abs() > spec.tolerance * mean.abs() + 3.0 * noise {
                break;
            }
            j += 1;
            sum += m.velocity[j];
        }
        if m.time[j] - m.time[i] >= spec.min_duration {
            let trim = (j - i) / 10;
            let (a, b) = (i + trim, j - trim);
            // at most max_angle of the joint angle per window, in pieces of
            // equal length
            let span = m
                .to_joint
                .map_or(0.0, |n| (m.position[b] - m.position[a]).abs() / n);
            let pieces = ((span / spec.max_angle).ceil() as usize).clamp(1, (b + 1 - a) / 10 + 1);
            for p in 0..pieces {
                let lo = a + (b + 1 - a) * p / pieces;
                let hi = a + (b + 1 - a) * (p + 1) / pieces - 1;
                if let Some(w) = window(m, lo, hi) {
                    out.push(w);
                }
            }
        }
        i = j + 1;
    }
    out
}

fn window(m: &Motion, a: usize, b: usize) -> Option<Window> {
    let k = (b + 1 - a) as f64;
    if k < 3.0 {
        return None;
    }
    let t = &m.time[a..=b];
    let x = &m.position[a..=b];
    let tm = t.iter().sum::<f64>() / k;
    let xm = x.iter().sum::<f64>() / k;
    let stt: f64 = t.iter().map(|ti| (ti - tm) * (ti - tm)).sum();
    let stx: f64 = t.iter().zip(x).map(|(ti, xi)| (ti - tm) * (xi - xm)).sum();
    let f = &m.friction[a..=b];
    let mean = f.iter().sum::<f64>() / k;
    let var = f.iter().map(|y| (y - mean) * (y - mean)).sum::<f64>() / (k - 1.0);
    (stt > 0.0).then(|| Window {
        t: [m.time[a], m.time[b]],
        samples: b + 1 - a,
        velocity: stx / stt,
        torque: mean,
        torque_std: var.sqrt(),
        load: m.load[a..=b].iter().map(|l| l.abs()).sum::<f64>() / k,
        gravity: m.to_joint.map(|n| {
            let (sn, cs) = x.iter().fold((0.0, 0.0), |(a, b), xi| {
                let (s, c) = (xi / n).sin_cos();
                (a + s, b + c)
            });
            [sn / (k * n), cs / (k * n)]
        }),
    })
}

/// Whether a log's constant-speed windows suffice for the fit: at least 8,
/// in both directions, and reaching half the median speed of the log's
/// moving samples (a log that moves fast and holds a constant speed only
/// when slow is described by its samples); else `--fit auto` and `replay`
/// take the moving samples, [`sample_points`].
pub fn windows_suffice(w: &[Window], m: &Motion) -> bool {
    let mut moving: Vec<f64> = m
        .velocity
        .iter()
        .map(|v| v.abs())
        .filter(|v| *v > 0.0)
        .collect();
    moving.sort_by(f64::total_cmp);
    let median = moving.get(moving.len() / 2).copied().unwrap_or(0.0);
    let fastest = w.iter().fold(0.0f64, |a, x| a.max(x.velocity.abs()));
    w.len() >= 8
        && w.iter().any(|x| x.velocity > 0.0)
        && w.iter().any(|x| x.velocity < 0.0)
        && fastest >= 0.5 * median
}

/// Which samples a fit to the moving samples used, and why the others were
/// left out ([`sample_points`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SampleSelection {
    /// Samples in the log (after repeated time stamps were dropped).
    pub samples: usize,
    /// Left out: slower than the differentiator's noise floor (`5 q /
    /// (window sqrt(window / dt))`, as the windows' rule), rad/s.
    pub slow: usize,
    /// Left out: within `window` seconds after a reversal of the velocity
    /// (pre-sliding and the Stribeck transient, which the static map does
    /// not describe).
    pub after_reversal: usize,
    /// Used.
    pub used: usize,
    /// The speed below which samples were left out, rad/s.
    pub slowest: f64,
}

/// Speed bins per direction of [`sample_points`].
pub const SAMPLE_BINS: usize = 24;

/// Points from the moving samples themselves, for logs of excitation
/// trajectories, teleoperation or production cycles, which have few or no
/// constant-speed windows: the samples that move (faster than the
/// differentiator's noise floor, and not within `window` seconds after a
/// reversal: [`SampleSelection`]), in [`SAMPLE_BINS`] bins of equal count
/// per direction by speed; each bin is one point, its mean velocity and
/// friction torque (the torque less the modelled gravity and inertia
/// torques, as for the windows), the spread, the mean load and the gravity
/// regressors, as a [`Window`] (its `t` the bin's first and last sample
/// times, in the log's order). Nothing is invented: a direction with fewer
/// samples than bins gives one point per sample.
pub fn sample_points(m: &Motion, spec: &LogSpec) -> (Vec<Window>, SampleSelection) {
    let n = m.time.len();
    let w = (spec.window / m.dt).max(1.0);
    let noise = m.quantum / (spec.window * w.sqrt());
    let v_min = (5.0 * noise).max(1e-9);
    let mut sel = SampleSelection {
        samples: n,
        slow: 0,
        after_reversal: 0,
        used: 0,
        slowest: v_min,
    };
    let mut last_reversal: Option<f64> = None;
    let mut keep: [Vec<usize>; 2] = [Vec::new(), Vec::new()];
    for i in 0..n {
        // a segment's start counts as a reversal: its motion's history is
        // not in the log
        let new_segment = i == 0 || m.segment[i] != m.segment[i - 1];
        if new_segment || m.velocity[i] * m.velocity[i - 1] < 0.0 {
            last_reversal = Some(m.time[i]);
        }
        let v = m.velocity[i];
        if v.abs() < v_min {
            sel.slow += 1;
        } else if last_reversal.is_some_and(|t| m.time[i] - t < spec.window) {
            sel.after_reversal += 1;
        } else {
            keep[usize::from(v < 0.0)].push(i);
        }
    }
    sel.used = keep[0].len() + keep[1].len();
    let mut out = Vec::new();
    for mut idx in keep {
        idx.sort_by(|&a, &b| m.velocity[a].abs().total_cmp(&m.velocity[b].abs()));
        let bins = SAMPLE_BINS.min(idx.len());
        for b in 0..bins {
            let part = &idx[idx.len() * b / bins..idx.len() * (b + 1) / bins];
            let k = part.len() as f64;
            let mean = |f: &dyn Fn(usize) -> f64| part.iter().map(|&i| f(i)).sum::<f64>() / k;
            let torque = mean(&|i| m.friction[i]);
            let var = if part.len() > 1 {
                part.iter()
                    .map(|&i| (m.friction[i] - torque).powi(2))
                    .sum::<f64>()
                    / (k - 1.0)
            } else {
                0.0
            };
            let (first, last) = part
                .iter()
                .fold((usize::MAX, 0), |(a, b), &i| (a.min(i), b.max(i)));
            out.push(Window {
                t: [m.time[first], m.time[last]],
                samples: part.len(),
                velocity: mean(&|i| m.velocity[i]),
                torque,
                torque_std: var.sqrt(),
                load: mean(&|i| m.load[i].abs()),
                gravity: m.to_joint.map(|nj| {
                    [
                        mean(&|i| (m.position[i] / nj).sin()) / nj,
                        mean(&|i| (m.position[i] / nj).cos()) / nj,
                    ]
                }),
            });
        }
    }
    (out, sel)
}

/// The constant-speed points of a log, with the motion they came from.
pub fn points_from_log(log: &Log, spec: &LogSpec) -> Result<(Vec<Window>, Motion), SimError> {
    let m = motion(log, spec)?;
    let w = windows(&m, spec);
    Ok((w, m))
}

/// [`points_from_log`] on arrays (time s, position rad, torque N m), as
/// Python passes them.
pub fn points_from_arrays(
    time: &[f64],
    position: &[f64],
    torque: &[f64],
    spec: &LogSpec,
) -> Result<(Vec<Window>, Motion), SimError> {
    points_from_log(
        &Log {
            time: time.to_vec(),
            position: position.to_vec(),
            torque: torque.to_vec(),
            side: None,
            compare: Vec::new(),
        },
        spec,
    )
}
