//! Reading a CSV log: its columns by name, unit and joint, or as named.

use super::*;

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
    let (side, base, unit) = crate::units::split_name(name);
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

/// Where a log's quantities are: each one's column and factor to SI, the
/// torque's sign and torque constant, the side the position's name states,
/// the compared columns, and the number of columns.
struct Layout {
    time: (usize, f64),
    position: (usize, f64),
    torque: (usize, f64),
    kt: f64,
    sign: f64,
    side: Option<Side>,
    compare: Vec<(String, usize)>,
    width: usize,
}

/// The quantities' slots (time, position, torque, current) as the header's
/// names give them, for the joint `spec` chooses; the torque's sign and the
/// position's side.
type Slots = ([Option<(usize, f64)>; 4], f64, Option<Side>);

/// Refuses a header with several joints' columns and no (or another)
/// `--joint`.
fn check_joints(
    parsed: &[Option<LogColumn>],
    spec: &LogSpec,
    at: &str,
    header: &str,
    origin: &str,
) -> Result<(), SimError> {
    let mut joints: Vec<u32> = parsed.iter().flatten().filter_map(|c| c.joint).collect();
    joints.sort_unstable();
    joints.dedup();
    match (spec.joint, joints.as_slice()) {
        (None, [_, _, ..]) => Err(SimError::invalid(
            at,
            format!("the log has the columns of joints {joints:?}: choose one with --joint K"),
        )),
        (Some(k), _) if !joints.contains(&k) => Err(SimError::invalid(
            "--joint",
            format!(
                "joint {k}: the log {origin} numbers the columns of joints {joints:?} in its header {header:?}"
            ),
        )),
        _ => Ok(()),
    }
}

/// The slots from the header's names (module docs: the first column of each
/// quantity; a leading `-` negates the torque).
fn slots_of_names(
    names: &[&str],
    parsed: &[Option<LogColumn>],
    spec: &LogSpec,
    at: &str,
) -> Result<Slots, SimError> {
    let mut cols: [Option<(usize, f64)>; 4] = [None; 4];
    let (mut sign, mut side) = (1.0, None);
    for (k, (name, c)) in names.iter().zip(parsed).enumerate() {
        let Some(c) = c else {
            continue;
        };
        if c.joint.is_some() && c.joint != spec.joint.or(c.joint) {
            continue;
        }
        let Some(factor) = c.factor else {
            return Err(SimError::invalid(
                at,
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
    Ok((cols, sign, side))
}

/// Where the quantities of a log with this header are (module docs,
/// "Columns by name": the columns the user named take their quantity's
/// slot).
fn layout(
    header: &str,
    hline: usize,
    origin: &str,
    spec: &LogSpec,
    named: &Columns,
) -> Result<Layout, SimError> {
    let at = format!("{origin} line {hline}");
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let parsed: Vec<Option<LogColumn>> = names.iter().map(|n| log_column(n, spec)).collect();
    check_joints(&parsed, spec, &at, header, origin)?;
    let (mut cols, mut sign, mut side) = slots_of_names(&names, &parsed, spec, &at)?;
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
        let Some(name) = name else {
            continue;
        };
        let k = find(key, name)?;
        // a name of the table keeps its unit and its negation; any other is SI
        let parsed = parsed[k].as_ref().filter(|c| c.quantity == q);
        if q == Quantity::Torque {
            // the named column's own convention replaces the header's
            sign = if parsed.is_some_and(|c| c.negated) {
                -1.0
            } else {
                1.0
            };
            cols[Quantity::Current as usize] = None;
        }
        cols[q as usize] = Some((k, parsed.and_then(|c| c.factor).unwrap_or(1.0)));
        if q == Quantity::Position {
            side = parsed.and_then(|c| c.side);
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
                &at,
                format!("no {what} column in the header {header:?} (names: time, position, torque or current; see `hafc identify --help`)"),
            )
        })
    };
    let time = need(Quantity::Time, "time")?;
    let position = need(Quantity::Position, "position")?;
    let (torque, kt) = match (cols[Quantity::Torque as usize], cols[Quantity::Current as usize]) {
        (Some(c), _) => (c, 1.0),
        (None, Some(c)) => match spec.torque_constant {
            Some(kt) => (c, kt),
            None => {
                return Err(SimError::invalid(
                    &at,
                    "the log has a current but no torque column: give the torque constant (--torque-constant, N m/A)",
                ))
            }
        },
        (None, None) => return Err(need(Quantity::Torque, "torque (or current)").unwrap_err()),
    };
    Ok(Layout {
        time,
        position,
        torque,
        kt,
        sign,
        side,
        compare,
        width: names.len(),
    })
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
    let lay = layout(header, hline, origin, spec, named)?;
    let mut log = Log {
        side: lay.side,
        compare: lay
            .compare
            .iter()
            .map(|(c, _)| (c.clone(), Vec::new()))
            .collect(),
        ..Log::default()
    };
    for (line, l) in lines {
        let f: Vec<&str> = l.split(',').map(str::trim).collect();
        if f.len() != lay.width {
            return Err(SimError::invalid(
                at(line),
                format!("{} columns, the header has {}", f.len(), lay.width),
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
        log.time.push(num(lay.time, "time")?);
        log.position.push(num(lay.position, "position")?);
        log.torque
            .push(num(lay.torque, "torque")? * lay.kt * lay.sign);
        for ((name, k), (_, c)) in lay.compare.iter().zip(&mut log.compare) {
            c.push(num((*k, 1.0), &format!("prediction {name:?}"))? * lay.sign);
        }
    }
    Ok(log)
}
