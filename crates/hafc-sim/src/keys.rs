//! Dotted keys: the one vocabulary in which the testbed TOML, its events,
//! the sweeps and Python name a parameter (`friction.load.fc`,
//! `hybrid.enter`), and the translation of the core's configuration errors
//! into the key the user wrote.
//!
//! A testbed is a TOML table of sections; a dotted key is the path to one
//! value. [`get`] reads one, [`nest`] turns `(key, value)` pairs into the
//! nested table [`crate::Testbed::overridden`] takes, [`flatten`] does the
//! reverse, and [`merge`] overlays a user's table on the complete one,
//! refusing keys it does not have.
//!
//! The core validates the configuration it is given (`try_build`), under
//! its own field names (`supervisor.enter`, `reference.filter_hz`);
//! [`from_core`] names the testbed key each one comes from, so that
//! `hybrid.enter = 1.5` is refused as `hybrid.enter: out of range ...`.

use crate::error::SimError;
use toml::Value;

/// The value at a dotted key of a TOML table.
pub fn get<'a>(root: &'a Value, key: &str) -> Option<&'a Value> {
    key.split('.').try_fold(root, |v, part| v.get(part))
}

/// `(dotted key, value)` pairs as one nested table; a later pair of the same
/// key replaces an earlier one. A key that is both a value and a table's
/// prefix (`a = 1` and `a.b = 2`) is an error naming it.
pub fn nest<'a>(pairs: impl IntoIterator<Item = (&'a str, Value)>) -> Result<Value, String> {
    let mut root = toml::Table::new();
    for (key, value) in pairs {
        let parts: Vec<&str> = key.split('.').collect();
        let (last, path) = parts.split_last().expect("split gives at least one part");
        let mut cur = &mut root;
        for p in path {
            cur = cur
                .entry(*p)
                .or_insert_with(|| Value::Table(toml::Table::new()))
                .as_table_mut()
                .ok_or_else(|| format!("`{key}`: `{p}` is a value, not a section"))?;
        }
        cur.insert((*last).to_string(), value);
    }
    Ok(Value::Table(root))
}

/// Every value of a nested table with its dotted key, below `prefix`
/// (empty: the root), in the table's order.
pub fn flatten(prefix: &str, v: Value, out: &mut Vec<(String, Value)>) {
    match v {
        Value::Table(t) => {
            for (k, x) in t {
                let key = if prefix.is_empty() {
                    k
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&key, x, out);
            }
        }
        x => out.push((prefix.to_string(), x)),
    }
}

/// Overlays `user` on `base` (both below the dotted key `path`); a key
/// absent from `base` is an error naming it. An integer where `base` holds
/// a float is taken as that float.
pub fn merge(base: &mut Value, user: Value, path: &str) -> Result<(), String> {
    match (base, user) {
        (Value::Table(b), Value::Table(u)) => {
            for (k, v) in u {
                let key = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                match b.get_mut(&k) {
                    Some(slot) => merge(slot, v, &key)?,
                    None => return Err(format!("unknown key `{key}`")),
                }
            }
            Ok(())
        }
        (slot, v) => {
            *slot = match (&slot, v) {
                (Value::Float(_), Value::Integer(i)) => Value::Float(i as f64),
                (_, v) => v,
            };
            Ok(())
        }
    }
}

/// The core's configuration fields and the testbed keys they are built from
/// (in `setup`). A field built from several keys names them all; one built
/// from the identified map names the map.
const CORE_FIELDS: &[(&str, &str)] = &[
    ("dt", "timing.dt"),
    ("joint.n", "drive.n"),
    ("joint.k_j", "drive.k_j"),
    ("joint.d_j", "drive.d_j"),
    ("joint.j_m", "drive.j_m"),
    ("joint.j_l", "drive.j_l"),
    ("controller.k_p", "controller.k_p"),
    ("controller.k_v", "controller.k_v"),
    ("controller.k_i", "controller.k_i"),
    ("controller.u_max", "drive.u_max"),
    (
        "controller",
        "controller.k_p, controller.k_v, controller.k_i",
    ),
    ("lugre.beta", "observer.beta"),
    ("lugre.fc", "identified map: fc"),
    ("lugre.fs", "identified map: fs"),
    ("lugre.vs", "identified map: vs"),
    ("lugre", "identified map"),
    ("coulomb_fc", "identified map: fc"),
    ("observer.gamma[0]", "observer.gamma"),
    ("observer.gamma[1]", "observer.gamma"),
    ("observer.gamma[2]", "observer.gamma"),
    ("observer.gamma3", "observer.gamma3"),
    ("observer.gamma4", "observer.gamma4"),
    ("observer.k_s", "observer.k_s"),
    ("reference.filter_hz", "hybrid.filter_hz"),
    ("supervisor.enter", "hybrid.enter"),
    ("supervisor.leave", "hybrid.leave"),
    ("supervisor.delta", "hybrid.delta"),
    ("load.gamma_rl", "hybrid.gamma_rl"),
    ("dob.bandwidth_hz", "dob.bandwidth_hz"),
    ("dob.inertia", "drive.j_m, drive.j_l"),
    ("dob", "dob.bandwidth_hz"),
    ("trajectory.target", "task.distance"),
    ("trajectory.velocity", "task.velocity"),
    ("trajectory.acceleration", "task.acceleration"),
    ("trajectory.jerk", "task.jerk"),
    ("trajectory.snap", "task.snap"),
    ("trajectory.dwell", "task.dwell"),
    ("trajectory", "task.distance"),
    // relations the core states without a field of their own
    ("task.period < dt", "task"),
    ("task.period / dt > u32::MAX", "task"),
    ("jm", "drive.j_m"),
    ("n", "drive.n"),
    ("observer.initial.sigma0", "observer.beta"),
    ("observer.initial.sigma2", "identified map: sigma2"),
    ("static_sigma2", "identified map: sigma2"),
    ("offset.b", "identified map: offset"),
    ("offset", "identified map: offset"),
    ("estimator.gravity_angle_noise", "sensors.accel_noise"),
    ("accelerometers.radius", "sensors.accel_radius"),
    ("axis.sliding_speed", "estimator.sliding_speed"),
    ("estimator.gyro_noise", "sensors.gyro_noise"),
    ("estimator.gyro_bias_walk", "sensors.gyro_bias_walk"),
    ("estimator.accel_noise", "sensors.accel_noise"),
    ("estimator.encoder_resolution", "sensors.encoder_counts"),
    ("estimator.offset_walk", "estimator.offset_walk"),
    ("estimator.accel_offset_std", "estimator.accel_offset"),
    ("estimator.accel_offset_walk", "estimator.accel_offset_walk"),
    ("estimator.offsets_start", "estimator.accel_offset_start"),
    ("stream.depth", "program.depth"),
    ("stream.derivative_step", "program.derivative_step"),
];

/// The testbed key a core field is built from (`None`: a field with no
/// testbed key).
pub fn testbed_key(core_field: &str) -> Option<&'static str> {
    CORE_FIELDS
        .iter()
        .find(|(f, _)| *f == core_field)
        .map(|(_, k)| *k)
}

/// A core configuration error, named by the testbed key the field comes
/// from; the core's own name stays in the reason where it differs.
pub fn from_core(e: hafc_core::Error) -> SimError {
    use hafc_core::Error::*;
    let field = e.field();
    let reason = match e {
        OutOfRange(_) => format!("out of range: {}", e.reason()),
        Unstable(_) => format!("unstable: {}", e.reason()),
        _ => e.reason().to_string(),
    };
    match testbed_key(field) {
        Some(key) if key == field => SimError::invalid(key, reason),
        Some(key) => SimError::invalid(key, format!("{reason} (the core's {field})")),
        None => SimError::invalid("configuration", e.to_string()),
    }
}
