//! A sweep's specification: the testbed, the keys varied and how (grids,
//! draws from distributions), the schemes, executions and seeds; each
//! plant's testbed.

use crate::error::SimError;
use crate::world::keys;
use crate::world::testbed::Testbed;
use hafc_core::Scheme;
use rand::SeedableRng;
use rand_distr::Distribution;
use std::path::Path;

/// The values a key takes.
#[derive(Debug, Clone, PartialEq)]
pub enum Values {
    /// These values, one plant each (with the other keys' values).
    Grid(Vec<f64>),
    /// Uniform on `[lo, hi)`.
    Uniform {
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
    },
    /// Normal.
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation.
        std: f64,
    },
    /// `exp` of a normal with these parameters.
    LogNormal {
        /// Mean of the logarithm.
        mu: f64,
        /// Standard deviation of the logarithm.
        sigma: f64,
    },
}

/// A sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepSpec {
    /// The testbed the keys are varied on.
    pub testbed: Testbed,
    /// The varied keys (dotted testbed keys) and their values, in key order.
    pub vary: Vec<(String, Values)>,
    /// The schemes run on every plant.
    pub schemes: Vec<Scheme>,
    /// Executions per run.
    pub executions: u32,
    /// Sensor noise seeds.
    pub seeds: Vec<u64>,
    /// Draws of the distributions (required when `vary` has one).
    pub samples: Option<u32>,
    /// Seed of the draws.
    pub draw_seed: u64,
}

pub(super) fn bad(key: impl Into<String>, reason: impl Into<String>) -> SimError {
    SimError::invalid(key, reason)
}

/// The scheme called `name` (case-insensitive); an unknown name is refused
/// under `key`, listing the names.
pub fn scheme_named(key: &str, name: &str) -> Result<Scheme, SimError> {
    Scheme::ALL
        .into_iter()
        .find(|s| s.name().eq_ignore_ascii_case(name))
        .ok_or_else(|| {
            let all: Vec<&str> = Scheme::ALL.iter().map(|s| s.name()).collect();
            bad(
                key,
                format!("unknown scheme {name:?} (one of {})", all.join(", ")),
            )
        })
}

fn number(v: &toml::Value, key: &str) -> Result<f64, SimError> {
    let x = match v {
        toml::Value::Float(x) => *x,
        toml::Value::Integer(i) => *i as f64,
        _ => return Err(bad(key, "expected a number")),
    };
    if !x.is_finite() {
        return Err(bad(key, "must be finite"));
    }
    Ok(x)
}

fn pair(v: &toml::Value, key: &str) -> Result<(f64, f64), SimError> {
    match v.as_array().map(Vec::as_slice) {
        Some([a, b]) => Ok((number(a, key)?, number(b, key)?)),
        _ => Err(bad(key, "expected two numbers")),
    }
}

impl Values {
    fn parse(key: &str, v: &toml::Value) -> Result<Self, SimError> {
        let k = format!("vary.\"{key}\"");
        match v {
            toml::Value::Array(a) => {
                if a.is_empty() {
                    return Err(bad(k, "an empty list of values"));
                }
                let xs = a
                    .iter()
                    .enumerate()
                    .map(|(i, x)| number(x, &format!("{k}[{i}]")))
                    .collect::<Result<Vec<_>, _>>()?;
                Ok(Values::Grid(xs))
            }
            toml::Value::Table(t) if t.len() == 1 => {
                let (name, p) = t.iter().next().expect("one entry");
                let kk = format!("{k}.{name}");
                let (a, b) = pair(p, &kk)?;
                match name.as_str() {
                    "uniform" if a < b => Ok(Values::Uniform { lo: a, hi: b }),
                    "uniform" => Err(bad(kk, "needs lo < hi")),
                    "normal" if b > 0.0 => Ok(Values::Normal { mean: a, std: b }),
                    "lognormal" if b > 0.0 => Ok(Values::LogNormal { mu: a, sigma: b }),
                    "normal" | "lognormal" => Err(bad(kk, "the spread must be positive")),
                    other => Err(bad(
                        k,
                        format!("unknown distribution `{other}` (uniform, normal or lognormal)"),
                    )),
                }
            }
            _ => Err(bad(
                k,
                "expected a list of values or one of { uniform = [lo, hi] }, { normal = [mean, std] }, { lognormal = [mu, sigma] }",
            )),
        }
    }

    fn to_toml(&self) -> toml::Value {
        let t = |name: &str, a: f64, b: f64| {
            let mut m = toml::Table::new();
            m.insert(name.into(), toml::Value::Array(vec![a.into(), b.into()]));
            toml::Value::Table(m)
        };
        match *self {
            Values::Grid(ref xs) => toml::Value::Array(xs.iter().map(|&x| x.into()).collect()),
            Values::Uniform { lo, hi } => t("uniform", lo, hi),
            Values::Normal { mean, std } => t("normal", mean, std),
            Values::LogNormal { mu, sigma } => t("lognormal", mu, sigma),
        }
    }

    fn draw(&self, rng: &mut rand::rngs::StdRng) -> f64 {
        match *self {
            Values::Grid(_) => unreachable!("grids are not drawn"),
            Values::Uniform { lo, hi } => rand_distr::Uniform::new(lo, hi)
                .expect("lo < hi checked")
                .sample(rng),
            Values::Normal { mean, std } => rand_distr::Normal::new(mean, std)
                .expect("std checked positive")
                .sample(rng),
            Values::LogNormal { mu, sigma } => rand_distr::LogNormal::new(mu, sigma)
                .expect("sigma checked positive")
                .sample(rng),
        }
    }
}

impl SweepSpec {
    /// Parses a spec (see the module documentation); a `testbed` path is read
    /// relative to `dir`.
    pub fn from_toml_value(v: toml::Value, dir: &Path) -> Result<Self, SimError> {
        let toml::Value::Table(mut t) = v else {
            return Err(bad("sweep", "expected a table"));
        };
        let testbed = match t.remove("testbed") {
            None => Testbed::default(),
            Some(toml::Value::String(p)) => Testbed::from_file(&dir.join(p))?,
            Some(v @ toml::Value::Table(_)) => Testbed::default().overridden(v)?,
            Some(_) => return Err(bad("testbed", "expected a file name or a table")),
        };
        let schemes = match t.remove("schemes") {
            None => Scheme::ALL.to_vec(),
            Some(toml::Value::Array(a)) if !a.is_empty() => a
                .iter()
                .map(|s| {
                    s.as_str()
                        .ok_or_else(|| bad("schemes", "expected scheme names"))
                        .and_then(|n| scheme_named("schemes", n))
                })
                .collect::<Result<Vec<_>, _>>()?,
            Some(_) => return Err(bad("schemes", "expected a non-empty list of scheme names")),
        };
        let int = |v: &toml::Value, key: &str, min: i64| -> Result<i64, SimError> {
            match v.as_integer() {
                Some(i) if i >= min => Ok(i),
                Some(_) => Err(bad(key, format!("must be at least {min}"))),
                None => Err(bad(key, "expected an integer")),
            }
        };
        let executions = match t.remove("executions") {
            None => 20,
            Some(v) => u32::try_from(int(&v, "executions", 1)?)
                .map_err(|_| bad("executions", "too large"))?,
        };
        let seeds = match t.remove("seeds") {
            None => vec![1],
            Some(toml::Value::Array(a)) if !a.is_empty() => a
                .iter()
                .enumerate()
                .map(|(i, s)| int(s, &format!("seeds[{i}]"), 0).map(|x| x as u64))
                .collect::<Result<Vec<_>, _>>()?,
            Some(_) => return Err(bad("seeds", "expected a non-empty list of integers")),
        };
        let samples = t
            .remove("samples")
            .map(|v| {
                int(&v, "samples", 1)
                    .and_then(|x| u32::try_from(x).map_err(|_| bad("samples", "too large")))
            })
            .transpose()?;
        let draw_seed = match t.remove("draw_seed") {
            None => 0,
            Some(v) => int(&v, "draw_seed", 0)? as u64,
        };
        let vary = match t.remove("vary") {
            None => Vec::new(),
            Some(toml::Value::Table(m)) => m
                .iter()
                .map(|(k, v)| Ok((k.clone(), Values::parse(k, v)?)))
                .collect::<Result<Vec<_>, SimError>>()?,
            Some(_) => return Err(bad("vary", "expected a table of testbed keys")),
        };
        if let Some(k) = t.keys().next() {
            return Err(bad(
                k.as_str(),
                "unknown key (schemes, executions, seeds, samples, draw_seed, testbed, vary)",
            ));
        }
        let spec = SweepSpec {
            testbed,
            vary,
            schemes,
            executions,
            seeds,
            samples,
            draw_seed,
        };
        spec.check()?;
        Ok(spec)
    }

    /// Parses spec TOML text.
    pub fn from_toml(text: &str, dir: &Path) -> Result<Self, SimError> {
        let v: toml::Value = toml::from_str(text).map_err(|e| SimError::Toml {
            path: "sweep spec".into(),
            message: e.to_string(),
        })?;
        Self::from_toml_value(v, dir)
    }

    /// Reads a spec file (a `testbed` path in it is relative to the file).
    pub fn from_file(path: &Path) -> Result<Self, SimError> {
        let text = std::fs::read_to_string(path).map_err(crate::output::io(path))?;
        let dir = path.parent().unwrap_or(Path::new("."));
        Self::from_toml(&text, dir).map_err(|e| match e {
            SimError::Toml { message, .. } => SimError::Toml {
                path: path.to_path_buf(),
                message,
            },
            other => other.in_file(path),
        })
    }

    /// The spec as self-contained TOML (the whole testbed inline): what a
    /// task needs to run anywhere, and what a resumed sweep is compared with.
    pub fn to_toml(&self) -> String {
        let mut t = toml::Table::new();
        t.insert(
            "schemes".into(),
            toml::Value::Array(self.schemes.iter().map(|s| s.name().into()).collect()),
        );
        t.insert("executions".into(), i64::from(self.executions).into());
        t.insert(
            "seeds".into(),
            toml::Value::Array(self.seeds.iter().map(|&s| (s as i64).into()).collect()),
        );
        if let Some(n) = self.samples {
            t.insert("samples".into(), i64::from(n).into());
        }
        t.insert("draw_seed".into(), (self.draw_seed as i64).into());
        let vary: toml::Table = self
            .vary
            .iter()
            .map(|(k, v)| (k.clone(), v.to_toml()))
            .collect();
        t.insert("vary".into(), toml::Value::Table(vary));
        t.insert(
            "testbed".into(),
            toml::Value::try_from(&self.testbed).expect("a testbed is TOML"),
        );
        toml::to_string(&t).expect("a table is TOML")
    }

    fn check(&self) -> Result<(), SimError> {
        let dists = self.vary.iter().any(|(_, v)| !matches!(v, Values::Grid(_)));
        match (dists, self.samples) {
            (true, None) => {
                return Err(bad(
                    "samples",
                    "required: vary has distributions to draw from",
                ))
            }
            (false, Some(_)) => {
                return Err(bad(
                    "samples",
                    "vary has no distribution to draw from (lists are grids)",
                ))
            }
            _ => {}
        }
        let base = toml::Value::try_from(self.testbed.without_events()).expect("TOML");
        for (k, _) in &self.vary {
            match keys::get(&base, k) {
                Some(toml::Value::Float(_) | toml::Value::Integer(_)) => {}
                Some(_) => return Err(bad(format!("vary.\"{k}\""), "not a numeric testbed key")),
                None => return Err(bad(format!("vary.\"{k}\""), "unknown testbed key")),
            }
        }
        Ok(())
    }

    /// The varied keys, in the order of a plant's values.
    pub fn keys(&self) -> Vec<String> {
        self.vary.iter().map(|(k, _)| k.clone()).collect()
    }

    /// Every plant's values (in [`Self::keys`] order): the grid's product
    /// (last key fastest), each with the same `samples` draws.
    pub fn plants(&self) -> Vec<Vec<f64>> {
        let mut rng = rand::rngs::StdRng::seed_from_u64(self.draw_seed);
        let draws: Vec<Vec<f64>> = (0..self.samples.unwrap_or(1))
            .map(|_| {
                self.vary
                    .iter()
                    .filter(|(_, v)| !matches!(v, Values::Grid(_)))
                    .map(|(_, v)| v.draw(&mut rng))
                    .collect()
            })
            .collect();
        let mut grid: Vec<Vec<f64>> = vec![Vec::new()];
        for (_, v) in &self.vary {
            if let Values::Grid(xs) = v {
                grid = grid
                    .iter()
                    .flat_map(|g| {
                        xs.iter().map(move |&x| {
                            let mut g = g.clone();
                            g.push(x);
                            g
                        })
                    })
                    .collect();
            }
        }
        let mut plants = Vec::with_capacity(grid.len() * draws.len());
        for g in &grid {
            for d in &draws {
                let (mut gi, mut di) = (g.iter(), d.iter());
                plants.push(
                    self.vary
                        .iter()
                        .map(|(_, v)| match v {
                            Values::Grid(_) => *gi.next().expect("one per grid key"),
                            _ => *di.next().expect("one per distribution"),
                        })
                        .collect(),
                );
            }
        }
        plants
    }

    /// Every task `(plant, seed)`, plant-major.
    pub fn tasks(&self) -> Vec<(usize, u64)> {
        let n = self.plants().len();
        (0..n)
            .flat_map(|p| self.seeds.iter().map(move |&s| (p, s)))
            .collect()
    }

    /// The testbed of one plant, validated; an error names the plant and its
    /// values.
    pub fn testbed_for(&self, values: &[f64]) -> Result<Testbed, SimError> {
        let base = toml::Value::try_from(self.testbed.without_events()).expect("TOML");
        let mut pairs = Vec::with_capacity(values.len());
        for ((k, _), &x) in self.vary.iter().zip(values) {
            let v = match keys::get(&base, k) {
                Some(toml::Value::Integer(_)) if x.fract() == 0.0 => toml::Value::Integer(x as i64),
                Some(toml::Value::Integer(_)) => {
                    return Err(bad(
                        format!("vary.\"{k}\""),
                        format!("{x} is not an integer, which this key needs"),
                    ))
                }
                _ => toml::Value::Float(x),
            };
            pairs.push((k.as_str(), v));
        }
        let user = keys::nest(pairs).map_err(|e| bad("vary", e))?;
        self.testbed.overridden(user).map_err(|e| {
            let vals: Vec<String> = self
                .vary
                .iter()
                .zip(values)
                .map(|((k, _), x)| format!("{k} = {x}"))
                .collect();
            bad(format!("plant ({})", vals.join(", ")), e.to_string())
        })
    }

    /// Checks every plant's testbed before anything runs.
    pub fn validate_plants(&self) -> Result<(), SimError> {
        for p in self.plants() {
            self.testbed_for(&p)?;
        }
        Ok(())
    }
}
