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
//! A `motor_` or `joint_` prefix on the position states the side. Parquet
//! or Arrow logs are read in Python (pandas or pyarrow) and passed as arrays
//! ([`points_from_arrays`]).
//!
//! # What is done with it
//! 1. The log is cut into segments where the time step exceeds three times
//!    its median (an interruption): nothing below spans a gap.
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
//! 5. One point per window: the velocity is the least-squares slope of
//!    position over the window, the torque the mean friction torque, with
//!    its spread.

use super::Side;
use crate::error::SimError;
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
}

/// Which quantity a log column holds, and its factor to SI.
#[derive(Clone, Copy, PartialEq)]
enum Quantity {
    Time,
    Position,
    Torque,
    Current,
}

fn log_column(name: &str, spec: &LogSpec) -> Option<(Quantity, Option<f64>, Option<Side>)> {
    let (side, base, unit) = super::data::split_name(name);
    let q = match base.as_str() {
        "t" | "time" | "timestamp" => Quantity::Time,
        "position" | "pos" | "theta" | "angle" => Quantity::Position,
        "torque" | "tau" | "u" => Quantity::Torque,
        "current" | "i" => Quantity::Current,
        _ => return None,
    };
    // `None` as the factor: counts without counts_per_rev
    let factor = match (q, unit.as_str()) {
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
    Some((q, factor, side))
}

/// Reads a CSV log (module docs); `origin` names the file in errors, each of
/// which gives the line.
pub fn read_log(text: &str, origin: &str, spec: &LogSpec) -> Result<Log, SimError> {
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
    for (k, name) in names.iter().enumerate() {
        let Some((q, factor, s)) = log_column(name, spec) else {
            continue;
        };
        let Some(factor) = factor else {
            return Err(SimError::invalid(
                at(hline),
                format!(
                    "column {name:?} is in encoder counts: give counts_per_rev (--counts-per-rev)"
                ),
            ));
        };
        let slot = &mut cols[q as usize];
        if slot.is_none() {
            *slot = Some((k, factor));
            if q == Quantity::Position {
                side = s;
            }
        }
    }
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
                    format!("the {what} is not finite ({x})"),
                )),
                Err(_) => Err(SimError::invalid(
                    at(line),
                    format!("the {what} {:?} is not a number", f[k]),
                )),
            }
        };
        let t = num(time, "time")?;
        if let Some(&prev) = log.time.last() {
            if t <= prev {
                return Err(SimError::invalid(
                    at(line),
                    format!("the time {t} s does not increase (previous sample {prev} s)"),
                ));
            }
        }
        log.time.push(t);
        log.position.push(num(pos, "position")?);
        log.torque.push(num(tor, "torque")? * kt);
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
    /// Segment of each sample (a new one after each interruption).
    pub segment: Vec<u32>,
    /// Median time step, s.
    pub dt: f64,
    /// Smallest position step seen (the encoder's quantum, for a quantised
    /// log), rad.
    pub quantum: f64,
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
    if let Some(i) = (1..n).find(|&i| log.time[i] <= log.time[i - 1]) {
        return Err(SimError::invalid(
            "log",
            format!("sample {i}: the time does not increase"),
        ));
    }
    let side = spec.side.or(log.side);
    let to_joint = match side {
        Some(Side::Joint) => 1.0,
        _ if spec.gravity == 0.0 => 1.0,
        Some(Side::Motor) => match spec.ratio {
            Some(r) => r,
            None => {
                return Err(SimError::invalid(
                    "ratio",
                    "a gravity torque on a motor-side log needs the gear ratio (--ratio)",
                ))
            }
        },
        None => {
            return Err(SimError::invalid(
                "side",
                "a gravity torque needs the log's side (--side motor|joint, or a motor_/joint_ position column)",
            ))
        }
    };
    let mut steps: Vec<f64> = log.time.windows(2).map(|w| w[1] - w[0]).collect();
    steps.sort_by(f64::total_cmp);
    let dt = steps[steps.len() / 2];
    let mut segment = vec![0u32; n];
    for i in 1..n {
        segment[i] = segment[i - 1] + u32::from(log.time[i] - log.time[i - 1] > 3.0 * dt);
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
            let joint = log.position[i] / to_joint;
            let gravity = spec.gravity * (joint - spec.angle_down).sin() / to_joint;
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
            if let Some(w) = window(m, i + trim, j - trim) {
                out.push(w);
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
    })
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
        },
        spec,
    )
}
