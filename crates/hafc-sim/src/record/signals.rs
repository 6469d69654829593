//! Which signals a run keeps: none (metrics only), all, or a list of field
//! paths, every `k`-th sample.
//!
//! A run's metrics never depend on this choice; only what is stored (the
//! arrays `hafc.simulate` returns, the MCAP logs `hafc reproduce` writes) does.
//! Names are the logged field paths ([`Sample::field_names`] without the
//! array index: `plant.theta_l`, `plant.z` for the three bristle states,
//! `compensator` for every compensator term); the time `t` is always kept
//! with any other signal.

use crate::error::SimError;
use crate::runs::experiment::Sample;
use serde_json::Value;

/// A choice of signals and a decimation.
#[derive(Debug, Clone, PartialEq)]
pub struct Signals {
    /// Indices into [`Sample::field_names`] of the kept columns, ascending;
    /// empty keeps none.
    columns: Vec<usize>,
    /// The chosen field paths (`None`: every field).
    paths: Option<Vec<String>>,
    every: u32,
}

impl Signals {
    /// Every signal of every sample.
    pub fn all() -> Self {
        Signals {
            columns: (0..Sample::field_names().len()).collect(),
            paths: None,
            every: 1,
        }
    }

    /// No signal: metrics only.
    pub fn none() -> Self {
        Signals {
            columns: Vec::new(),
            paths: Some(Vec::new()),
            every: 1,
        }
    }

    /// The fields `paths` (and `t`), every `every`-th sample. An unknown
    /// path, an array element (`plant.z[0]`) or `every = 0` is refused,
    /// naming `signals` or `every`.
    pub fn select<S: AsRef<str>>(paths: &[S], every: u32) -> Result<Self, SimError> {
        if every == 0 {
            return Err(SimError::invalid("every", "must be at least 1"));
        }
        let names = Sample::field_names();
        let mut keep = vec![false; names.len()];
        let mut chosen = Vec::new();
        for p in paths {
            let p = p.as_ref().trim();
            if p.contains('[') {
                return Err(SimError::invalid(
                    "signals",
                    format!(
                        "`{p}`: name the field (`{}`), not an element of it",
                        p.split('[').next().unwrap_or(p)
                    ),
                ));
            }
            let mut found = false;
            for (i, n) in names.iter().enumerate() {
                if within(n, p) {
                    keep[i] = true;
                    found = true;
                }
            }
            if !found {
                return Err(SimError::invalid(
                    "signals",
                    format!("unknown signal `{p}`; known: {}", Self::known().join(", ")),
                ));
            }
            chosen.push(p.to_string());
        }
        if chosen.is_empty() {
            return Ok(Signals {
                every,
                ..Self::none()
            });
        }
        // the time goes with every selection
        keep[0] = true;
        if !chosen.iter().any(|c| c == "t") {
            chosen.insert(0, "t".into());
        }
        Ok(Signals {
            columns: (0..names.len()).filter(|&i| keep[i]).collect(),
            paths: Some(chosen),
            every,
        })
    }

    /// The same choice, every `every`-th sample.
    pub fn every(self, every: u32) -> Result<Self, SimError> {
        if every == 0 {
            return Err(SimError::invalid("every", "must be at least 1"));
        }
        Ok(Signals { every, ..self })
    }

    /// The leaf field paths a selection may name (`plant.z` for the array).
    pub fn known() -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        for n in Sample::field_names() {
            let base = n.split('[').next().unwrap_or(&n).to_string();
            if out.last() != Some(&base) {
                out.push(base);
            }
        }
        out
    }

    /// Every field is kept (no pruning needed).
    pub fn keeps_every_field(&self) -> bool {
        self.paths.is_none()
    }

    /// Nothing is kept.
    pub fn is_empty(&self) -> bool {
        self.columns.is_empty()
    }

    /// The decimation.
    pub fn decimation(&self) -> u32 {
        self.every
    }

    /// Whether the `k`-th sample of a run (from 0) is kept.
    pub fn keeps(&self, k: u64) -> bool {
        !self.is_empty() && k.is_multiple_of(u64::from(self.every))
    }

    /// The kept columns' flattened names, in [`Signals::pick`]'s order.
    pub fn names(&self) -> Vec<String> {
        let all = Sample::field_names();
        self.columns.iter().map(|&i| all[i].clone()).collect()
    }

    /// The kept values of a flattened sample ([`Sample::flatten`]).
    pub fn pick<'a>(&'a self, flat: &'a [f64]) -> impl Iterator<Item = f64> + 'a {
        self.columns.iter().map(move |&i| flat[i])
    }

    /// The kept part of a sample's JSON (the MCAP message): every field when
    /// all are kept, otherwise only the chosen paths, nested as in the full
    /// message.
    pub fn prune(&self, v: Value) -> Value {
        match &self.paths {
            None => v,
            Some(paths) => {
                let mut out = Value::Object(Default::default());
                for p in paths {
                    let mut src = &v;
                    let parts: Vec<&str> = p.split('.').collect();
                    for part in &parts {
                        src = &src[*part];
                    }
                    let mut dst = &mut out;
                    for part in &parts[..parts.len() - 1] {
                        dst = dst
                            .as_object_mut()
                            .expect("objects on the path")
                            .entry(*part)
                            .or_insert_with(|| Value::Object(Default::default()));
                    }
                    dst[parts[parts.len() - 1]] = src.clone();
                }
                out
            }
        }
    }
}

/// `name` (a flattened name) lies at or below the field path `path`.
fn within(name: &str, path: &str) -> bool {
    name == path
        || name
            .strip_prefix(path)
            .is_some_and(|rest| rest.starts_with('.') || rest.starts_with('['))
}
