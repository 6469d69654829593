//! Dotted keys: the one vocabulary in which the testbed TOML, its events,
//! the sweeps and Python name a parameter (`friction.load.fc`,
//! `hybrid.enter`).
//!
//! A testbed is a TOML table of sections; a dotted key is the path to one
//! value. [`get`] reads one, [`nest`] turns `(key, value)` pairs into the
//! nested table [`crate::Testbed::overridden`] takes, [`flatten`] does the
//! reverse, and [`merge`] overlays a user's table on the complete one,
//! refusing keys it does not have. (The core's errors are named by these
//! keys in [`crate::error`].)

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
