//! Constant-speed points from a file: units, the side of the reducer they
//! were measured on, and the refusals that name the line.
//!
//! A points file is CSV: one `velocity,torque` pair per line, `#` comments,
//! and an optional header whose column names may carry the unit and the
//! side, e.g. `motor_velocity_rad_s,torque_nm`, `joint_speed_rpm,torque_mnm`
//! or `velocity (deg/s),torque (N m)`:
//!
//! | quantity | names | units (suffix or in brackets) |
//! |---|---|---|
//! | velocity | `velocity`, `speed`, `omega`, `v` | `rad_s` (default), `rpm`, `deg_s` |
//! | torque | `torque`, `tau`, `u` | `nm` (default), `mnm` |
//! | load torque (optional) | `load`, `load_torque` | `nm` (default), `mnm` |
//!
//! A `motor_` or `joint_` prefix states the side; without one the side
//! comes from the command line (`--side`) or stays unknown, and a map of
//! unknown side is refused where a side matters (`firmware-config`).
//!
//! A load column gives, per point, the torque the joint's output delivered
//! to a load while the point was measured (a rig's load motor or brake, a
//! weight), at the output unless named `motor_load`; the torque column is
//! then the drive's whole torque, and the friction is the torque less the
//! load referred to the torque's side ([`Points::friction`]). With the load
//! dependence asked for, the load's magnitude is the regressor of (31a).

use crate::error::SimError;
use crate::units::split_name;
pub use crate::units::Side;

/// Constant-speed points in SI units (rad/s, N m), each with the line it
/// came from.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Points {
    /// Velocities, rad/s.
    pub velocity: Vec<f64>,
    /// Torques, N m.
    pub torque: Vec<f64>,
    /// The load torque of each point, N m, where the file has a load
    /// column (on the side `load_side` names).
    pub load: Option<Vec<f64>>,
    /// The side of the load column: the output (`Joint`) unless it is
    /// named `motor_load`.
    pub load_side: Side,
    /// The line of each point (from 1).
    pub line: Vec<usize>,
    /// The side the header names, if it does.
    pub side: Option<Side>,
    /// The units the file was written in, as read (e.g. `"rpm, N m"`).
    pub units: String,
}

/// The quantity of a column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Quantity {
    Velocity,
    Torque,
    Load,
}

impl Points {
    /// The friction torque of each point and the magnitude of its load,
    /// both on the torque's side `side` (the load referred with the gear
    /// ratio `ratio` where its side differs): the torque less the load, and
    /// `|load|`. Without a load column, the torques and no loads. Refused: a
    /// load on the other side than the torque without a ratio.
    pub fn friction(
        &self,
        side: Option<Side>,
        ratio: Option<f64>,
    ) -> Result<(Vec<f64>, Option<Vec<f64>>), SimError> {
        let Some(load) = &self.load else {
            return Ok((self.torque.clone(), None));
        };
        let factor = match (side, self.load_side) {
            (Some(a), b) if a == b => 1.0,
            (None, _) => {
                return Err(SimError::invalid(
                    "side",
                    "a load column needs the torque's side to be referred to it (--side motor|joint, or a motor_/joint_ column)",
                ))
            }
            (Some(a), b) => match ratio {
                Some(r) => match a {
                    Side::Motor => 1.0 / r,
                    Side::Joint => r,
                },
                None => {
                    return Err(SimError::invalid(
                        "--ratio",
                        format!("the load column is on the {b} side, the torque on the {a} side: the gear ratio refers one to the other"),
                    ))
                }
            },
        };
        let referred: Vec<f64> = load.iter().map(|l| l * factor).collect();
        let friction = self
            .torque
            .iter()
            .zip(&referred)
            .map(|(u, l)| u - l)
            .collect();
        Ok((friction, Some(referred.iter().map(|l| l.abs()).collect())))
    }
}

/// A recognised column: which quantity, its factor to SI, its side.
struct Column {
    quantity: Quantity,
    factor: f64,
    unit: &'static str,
    side: Option<Side>,
}

/// Classifies a header name; `None`: not a velocity, torque or load
/// column.
fn column(name: &str) -> Option<Column> {
    let (side, base, unit) = split_name(name);
    let (quantity, unit) = match base.as_str() {
        "velocity" | "speed" | "omega" | "v" => (Quantity::Velocity, unit),
        "torque" | "tau" | "u" => (Quantity::Torque, unit),
        // `load_torque_nm` splits as `load` with the unit `torquenm`
        "load" => (
            Quantity::Load,
            unit.strip_prefix("torque").unwrap_or(&unit).to_string(),
        ),
        _ => return None,
    };
    let velocity = quantity == Quantity::Velocity;
    let (factor, unit) = match (velocity, unit.as_str()) {
        (true, "" | "rads" | "radps" | "radpers") => (1.0, "rad/s"),
        (true, "rpm") => (std::f64::consts::TAU / 60.0, "rpm"),
        (true, "degs" | "degps" | "degpers") => (std::f64::consts::PI / 180.0, "deg/s"),
        (false, "" | "nm") => (1.0, "N m"),
        (false, "mnm") => (1e-3, "mN m"),
        _ => return None,
    };
    Some(Column {
        quantity,
        factor,
        unit,
        side,
    })
}

/// What a file that is not a points file looks like, if it is recognisably
/// something else.
fn not_points(text: &str, cols: &[&str]) -> Option<&'static str> {
    let start = text.trim_start();
    if start.starts_with('{') || start.starts_with('[') {
        return Some("a JSON file");
    }
    if text.as_bytes().starts_with(b"\x89MCAP") {
        return Some("an MCAP log");
    }
    if text.as_bytes().starts_with(b"PAR1") {
        return Some("a Parquet file");
    }
    let lower: Vec<String> = cols.iter().map(|c| c.trim().to_ascii_lowercase()).collect();
    let timed = lower
        .iter()
        .any(|c| c == "t" || c.starts_with("time") || c.starts_with("timestamp"));
    timed.then_some("a time series (it has a time column)")
}

fn is_number(s: &str) -> bool {
    s.trim().parse::<f64>().is_ok()
}

/// Reads constant-speed points from CSV text (module docs); `origin` names
/// the file in errors, each of which gives the line.
///
/// ```
/// # use hafc_sim::runs::identify::{read_points, Side};
/// let p = read_points("joint_speed_rpm,torque_mnm\n60,500\n-60,-500\n", "f.csv").unwrap();
/// assert!((p.velocity[0] - std::f64::consts::TAU).abs() < 1e-12 && p.torque[1] == -0.5);
/// assert_eq!((p.side, p.line[1]), (Some(Side::Joint), 3));
/// ```
pub fn read_points(text: &str, origin: &str) -> Result<Points, SimError> {
    let at = |line: usize| format!("{origin} line {line}");
    let log_hint = |what: &str| {
        SimError::invalid(
            origin,
            format!(
                "this is {what}, not constant-speed points: for a recorded time series (time, position, torque or current) use --log, which finds the constant-speed windows itself"
            ),
        )
    };
    let mut p = Points::default();
    // (velocity column, torque column, their factors, width), set by the
    // header; the load column and its factor
    let mut layout: Option<(usize, usize, f64, f64, usize)> = None;
    let mut load_col: Option<(usize, f64)> = None;
    for (i, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let cols: Vec<&str> = line.split(',').map(str::trim).collect();
        if layout.is_none() && p.velocity.is_empty() && !cols.iter().all(|c| is_number(c)) {
            if let Some(what) = not_points(text, &cols) {
                return Err(log_hint(what));
            }
            // a header
            let found: Vec<(usize, Column)> = cols
                .iter()
                .enumerate()
                .filter_map(|(k, c)| column(c).map(|c| (k, c)))
                .collect();
            let vel = found.iter().find(|(_, c)| c.quantity == Quantity::Velocity);
            let tor = found.iter().find(|(_, c)| c.quantity == Quantity::Torque);
            if let Some((k, c)) = found.iter().find(|(_, c)| c.quantity == Quantity::Load) {
                load_col = Some((*k, c.factor));
                p.load_side = c.side.unwrap_or(Side::Joint);
                p.load = Some(Vec::new());
            }
            let (Some((kv, cv)), Some((kt, ct))) = (vel, tor) else {
                return Err(SimError::invalid(
                    at(i + 1),
                    format!(
                        "a header without a velocity and a torque column ({line:?}); name them e.g. velocity_rad_s,torque_nm (units: rad_s, rpm, deg_s; nm, mnm)"
                    ),
                ));
            };
            let side = match (cv.side, ct.side) {
                (Some(a), Some(b)) if a != b => {
                    return Err(SimError::invalid(
                        at(i + 1),
                        format!("the velocity is on the {a} side but the torque on the {b} side"),
                    ))
                }
                (a, b) => a.or(b),
            };
            p.side = side;
            p.units = format!("{}, {}", cv.unit, ct.unit);
            layout = Some((*kv, *kt, cv.factor, ct.factor, cols.len()));
            continue;
        }
        let (kv, kt, fv, ft, width) = *layout.get_or_insert_with(|| {
            p.units = "rad/s, N m".into();
            (0, 1, 1.0, 1.0, 2)
        });
        if cols.len() != width {
            return Err(SimError::invalid(
                at(i + 1),
                format!(
                    "{} columns, expected {width} (velocity in rad/s, torque in N m, unless a header says otherwise)",
                    cols.len()
                ),
            ));
        }
        let num = |k: usize, what: &str| -> Result<f64, SimError> {
            let x: f64 = cols[k].parse().map_err(|_| {
                SimError::invalid(
                    at(i + 1),
                    format!("the {what} {:?} is not a number", cols[k]),
                )
            })?;
            if x.is_finite() {
                Ok(x)
            } else {
                Err(SimError::invalid(
                    at(i + 1),
                    format!("the {what} is not finite ({})", crate::error::eng(x)),
                ))
            }
        };
        p.velocity.push(num(kv, "velocity")? * fv);
        p.torque.push(num(kt, "torque")? * ft);
        if let (Some((kl, fl)), Some(load)) = (load_col, p.load.as_mut()) {
            load.push(num(kl, "load torque")? * fl);
        }
        p.line.push(i + 1);
    }
    if p.velocity.is_empty() {
        if let Some(what) = not_points(text, &[]) {
            return Err(log_hint(what));
        }
    }
    Ok(p)
}
