//! Recorded tasks: a motion that another generator made (ruckig's moves, a
//! CAM table, a trajectory recorded on another machine), read from a CSV
//! file of setpoints and streamed as a program task (`kind = "recorded"`).
//!
//! ```toml
//! [[program.tasks]]
//! name = "M"
//! kind = "recorded"
//! file = "moves.csv"     # relative to the testbed file (or the working directory)
//! ```
//!
//! A setpoint file is CSV with a header whose names carry the unit, as the
//! identification's logs do (`time [s]`, `position_deg`, `velocity (rad/s)`),
//! `#` comments, one sample per line:
//!
//! | quantity | names | units (suffix or in brackets) |
//! |---|---|---|
//! | time | `time`, `t` | `s` (default), `ms`, `us` |
//! | position (required) | `position`, `pos`, `theta`, `q` | `rad` (default), `deg` |
//! | velocity | `velocity`, `v`, `omega` | `rad/s` (default), `deg/s` |
//! | acceleration | `acceleration`, `accel`, `a` | `rad/s^2` (default), `deg/s^2` |
//! | torque feed-forward, motor side | `torque`, `tau` | `N m` (default), `mN m` |
//!
//! Positions, velocities and accelerations are the load side's (a `motor_`
//! prefix is refused: the drive's setpoints are the joint's). The samples
//! are one per control period: a time column, where there is one, must step
//! by the testbed's `timing.dt` (within 1 %); a recording at another rate
//! is refused rather than resampled, since interpolation would change the
//! derivatives the stream sees. Each execution plays the whole recording
//! from where the joint stands (its positions shifted by where the joint is
//! less the first position), as a move task starts from where the joint is;
//! a recorded task repeats the same motion, so it is tracked as a task
//! (its index in `tasks`). What the recording carries is sent, as far as
//! the program's `sends` allows; the stream derives the rest.
//!
//! The file is read when the testbed is read: the testbed then holds the
//! setpoints themselves (`recording`, which a testbed can also give inline,
//! `recording = { position = [...] }`), so that a run, a sweep's worker or
//! a fingerprint sees the motion, not a path.

use crate::error::{eng, SimError};
use crate::units::{split_name, Side};
use serde::{Deserialize, Serialize};

/// The setpoints of a recorded task, one per control period.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Recording {
    /// Load-side positions, rad.
    pub position: Vec<f64>,
    /// Load-side velocities, rad/s, if recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity: Option<Vec<f64>>,
    /// Load-side accelerations, rad/s^2, if recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub acceleration: Option<Vec<f64>>,
    /// Torque feed-forward, N m, motor side, if recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub torque: Option<Vec<f64>>,
    /// The recording's sample step, s, where its file had a time column.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step: Option<f64>,
}

#[derive(Clone, Copy, PartialEq)]
enum Quantity {
    Time,
    Position,
    Velocity,
    Acceleration,
    Torque,
}

/// A header name's quantity and factor to SI; `Err` with the reason.
fn column(name: &str) -> Result<(Quantity, f64), String> {
    let (side, base, unit) = split_name(name);
    if side == Some(Side::Motor) {
        return Err(format!(
            "{name:?}: a motor-side column (setpoints are the joint's, load side)"
        ));
    }
    let deg = std::f64::consts::PI / 180.0;
    let unit = unit.replace('^', "");
    let q = match base.as_str() {
        "time" | "t" => Quantity::Time,
        "position" | "pos" | "theta" | "q" => Quantity::Position,
        "velocity" | "v" | "omega" => Quantity::Velocity,
        "acceleration" | "accel" | "a" => Quantity::Acceleration,
        "torque" | "tau" => Quantity::Torque,
        _ => {
            return Err(format!(
            "{name:?} is not a setpoint column (time, position, velocity, acceleration, torque)"
        ))
        }
    };
    let factor = match (q, unit.as_str()) {
        (Quantity::Time, "" | "s") => 1.0,
        (Quantity::Time, "ms") => 1e-3,
        (Quantity::Time, "us") => 1e-6,
        (Quantity::Position, "" | "rad") => 1.0,
        (Quantity::Position, "deg") => deg,
        (Quantity::Velocity, "" | "rads") => 1.0,
        (Quantity::Velocity, "degs") => deg,
        (Quantity::Acceleration, "" | "rads2") => 1.0,
        (Quantity::Acceleration, "degs2") => deg,
        (Quantity::Torque, "" | "nm") => 1.0,
        (Quantity::Torque, "mnm") => 1e-3,
        _ => {
            return Err(format!(
                "{name:?}: unit {unit:?} is not one of this quantity's"
            ))
        }
    };
    Ok((q, factor))
}

/// Reads a setpoint file (module docs); `origin` names it in errors, each
/// of which gives the line.
pub fn read_recording(text: &str, origin: &str) -> Result<Recording, SimError> {
    let at = |line: usize| format!("{origin} line {line}");
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.split('#').next().unwrap_or("").trim()))
        .filter(|(_, l)| !l.is_empty());
    let Some((hline, header)) = lines.next() else {
        return Err(SimError::invalid(origin, "empty: no header and no samples"));
    };
    let mut cols: Vec<(Quantity, f64)> = Vec::new();
    for name in header.split(',') {
        let c = column(name).map_err(|r| SimError::invalid(at(hline), r))?;
        if cols.iter().any(|(q, _)| *q == c.0) {
            return Err(SimError::invalid(
                at(hline),
                format!("{:?}: the quantity is given twice", name.trim()),
            ));
        }
        cols.push(c);
    }
    if !cols.iter().any(|(q, _)| *q == Quantity::Position) {
        return Err(SimError::invalid(at(hline), "no position column"));
    }
    let mut values: Vec<Vec<f64>> = vec![Vec::new(); cols.len()];
    for (line, l) in lines {
        let f: Vec<&str> = l.split(',').map(str::trim).collect();
        if f.len() != cols.len() {
            return Err(SimError::invalid(
                at(line),
                format!("{} columns, the header has {}", f.len(), cols.len()),
            ));
        }
        for ((s, (_, factor)), v) in f.iter().zip(&cols).zip(&mut values) {
            match s.parse::<f64>() {
                Ok(x) if x.is_finite() => v.push(x * factor),
                Ok(x) => {
                    return Err(SimError::invalid(
                        at(line),
                        format!("{} is not finite", eng(x)),
                    ))
                }
                Err(_) => {
                    return Err(SimError::invalid(
                        at(line),
                        format!("{s:?} is not a number"),
                    ))
                }
            }
        }
    }
    let take = |q: Quantity| {
        cols.iter()
            .position(|(c, _)| *c == q)
            .map(|k| values[k].clone())
    };
    let step = match take(Quantity::Time) {
        Some(t) => Some(uniform_step(&t, origin, hline)?),
        None => None,
    };
    let rec = Recording {
        position: take(Quantity::Position).unwrap_or_default(),
        velocity: take(Quantity::Velocity),
        acceleration: take(Quantity::Acceleration),
        torque: take(Quantity::Torque),
        step,
    };
    if rec.position.is_empty() {
        return Err(SimError::invalid(origin, "no samples"));
    }
    Ok(rec)
}

/// The step of the time column `t`: its mean, every step within 1 % of it
/// (the line of the first that is not).
fn uniform_step(t: &[f64], origin: &str, hline: usize) -> Result<f64, SimError> {
    if t.len() < 2 {
        return Ok(f64::NAN);
    }
    let mean = (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64;
    for (k, w) in t.windows(2).enumerate() {
        let d = w[1] - w[0];
        if !(mean > 0.0 && (d - mean).abs() <= 0.01 * mean) {
            return Err(SimError::invalid(
                format!("{origin} line {}", hline + k + 2),
                format!(
                    "the time steps by {} s where the recording's mean step is {} s: setpoints are one per control period",
                    eng(d),
                    eng(mean)
                ),
            ));
        }
    }
    Ok(mean)
}

impl Recording {
    /// Checks the recording for a testbed of period `dt`; errors name
    /// `key.COLUMN`.
    pub fn validate(&self, key: &str, dt: f64) -> Result<(), SimError> {
        let k = |c: &str| format!("{key}.{c}");
        if self.position.is_empty() {
            return Err(SimError::invalid(k("position"), "no samples"));
        }
        for (name, col) in [
            ("position", Some(&self.position)),
            ("velocity", self.velocity.as_ref()),
            ("acceleration", self.acceleration.as_ref()),
            ("torque", self.torque.as_ref()),
        ] {
            let Some(col) = col else { continue };
            if col.len() != self.position.len() {
                return Err(SimError::invalid(
                    k(name),
                    format!(
                        "{} samples for {} positions",
                        col.len(),
                        self.position.len()
                    ),
                ));
            }
            if let Some(i) = col.iter().position(|x| !x.is_finite()) {
                return Err(SimError::invalid(
                    k(name),
                    format!("sample {i} is not finite"),
                ));
            }
        }
        if let Some(step) = self.step.filter(|s| s.is_finite()) {
            if (step - dt).abs() > 0.01 * dt {
                return Err(SimError::invalid(
                    k("step"),
                    format!(
                        "the recording steps by {} s, the testbed's timing.dt is {} s: record (or resample) it at dt",
                        eng(step),
                        eng(dt)
                    ),
                ));
            }
        }
        Ok(())
    }
}
