//! Sweeps: the experiment over a family of plants, schemes and noise seeds.
//!
//! A sweep varies testbed keys, each over a list of values (a grid: the
//! plants are the Cartesian product of the lists) or over a distribution
//! (`uniform [lo, hi]`, `normal [mean, std]`, `lognormal [mu, sigma]` of the
//! underlying normal), drawn `samples` times from a seeded generator. With
//! both, every grid point is combined with the same draws (common random
//! numbers, so that grid points differ by their grid values alone).
//!
//! The unit of work is a *task*: one plant and one noise seed, every scheme
//! of the sweep run on it for `executions` executions, plus No-Comp (the
//! reference of the improvements) when the sweep does not list it. A task's
//! result depends on the spec, the plant index and the seed alone, never on
//! where or in which order tasks run, so a sweep on a cluster gives the same
//! numbers as on one thread. Each plant's compensators start from the
//! friction identification on that plant, as in the paper.
//!
//! The spec as TOML (the format of `hafc sweep SPEC.toml`):
//!
//! ```toml
//! schemes = ["No-Comp", "FF-A", "Hybrid"]   # default: every scheme
//! executions = 20                           # default 20
//! seeds = [1, 2]                            # default [1]
//! samples = 100                             # draws of the distributions
//! draw_seed = 0                             # default 0
//! testbed = "my-testbed.toml"               # or a [testbed] table; default: the default testbed
//!
//! [vary]
//! "drive.j_l" = [0.0025, 0.005, 0.01]
//! "friction.load.fc" = { uniform = [0.5, 1.5] }
//! "drive.k_j" = { normal = [2000.0, 100.0] }
//! ```

use crate::error::SimError;
use crate::experiment::{run_scheme, RunOptions, SchemeRun};
use crate::keys;
use crate::setup::MapCache;
use crate::testbed::Testbed;
use hafc_core::Scheme;
use rand::SeedableRng;
use rand_distr::Distribution;
use serde::{Deserialize, Serialize};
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

/// One run: a plant, a scheme, a seed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Index of the plant in [`SweepSpec::plants`].
    pub plant: usize,
    /// The varied keys' values, in [`SweepSpec::keys`] order.
    pub values: Vec<f64>,
    /// Scheme name.
    pub scheme: String,
    /// Sensor noise seed.
    pub seed: u64,
    /// The last execution's four norms (load 2, load inf, motor 2, motor
    /// inf), rad.
    #[serde(with = "nan_as_null")]
    pub norms: [f64; 4],
    /// Their improvement over No-Comp on the same plant and seed, % (NaN
    /// for No-Comp itself).
    #[serde(with = "nan_as_null")]
    pub improvement: [f64; 4],
    /// Executions in `q1` (Hybrid; 0 for the other schemes).
    pub q1_executions: u32,
    /// First execution in `q1` (-1: never).
    pub first_q1: i64,
    /// Supervisor transitions.
    pub transitions: u32,
    /// Supervisor state of the last execution.
    pub final_state: String,
    /// Samples the compensator rejected, over the run.
    pub rejected: u64,
    /// Samples clamped at the torque limit, over the run.
    pub saturated: u64,
    /// Non-finite torque commands.
    pub non_finite_torque: u64,
    /// Commands above the limit in effect.
    pub torque_limit_violations: u64,
    /// Why the task failed (its metrics are then NaN); empty when it ran.
    pub error: String,
}

/// JSON has no NaN: written as `null`, read back as NaN.
mod nan_as_null {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(x: &[f64; 4], s: S) -> Result<S::Ok, S::Error> {
        x.map(|v| (!v.is_nan()).then_some(v)).serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 4], D::Error> {
        Ok(<[Option<f64>; 4]>::deserialize(d)?.map(|v| v.unwrap_or(f64::NAN)))
    }
}

fn bad(key: impl Into<String>, reason: impl Into<String>) -> SimError {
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

    /// [`Self::run_task`], with a failure (an identification that cannot
    /// fit this plant, say) recorded as rows with NaN metrics and the reason
    /// in [`Row::error`], so that one plant does not end a sweep. Only an
    /// interruption is an error.
    pub fn run_task_recorded(
        &self,
        plant: usize,
        seed: u64,
        maps: &MapCache,
    ) -> Result<Vec<Row>, SimError> {
        match self.run_task(plant, seed, maps) {
            Err(SimError::Interrupted) => Err(SimError::Interrupted),
            Err(e) => {
                let values = self.plants().get(plant).cloned().unwrap_or_default();
                Ok(self
                    .schemes
                    .iter()
                    .map(|s| Row {
                        plant,
                        values: values.clone(),
                        scheme: s.name().into(),
                        seed,
                        norms: [f64::NAN; 4],
                        improvement: [f64::NAN; 4],
                        q1_executions: 0,
                        first_q1: -1,
                        transitions: 0,
                        final_state: "-".into(),
                        rejected: 0,
                        saturated: 0,
                        non_finite_torque: 0,
                        torque_limit_violations: 0,
                        error: e.to_string(),
                    })
                    .collect())
            }
            ok => ok,
        }
    }

    /// Runs one task: every scheme (and No-Comp as the reference) on plant
    /// `plant` with noise seed `seed`; one row per scheme of the sweep. The
    /// plant is identified once (`maps`: the identifications of the plants
    /// this caller has run, so that other seeds of the plant reuse its map).
    pub fn run_task(&self, plant: usize, seed: u64, maps: &MapCache) -> Result<Vec<Row>, SimError> {
        let plants = self.plants();
        let values = plants.get(plant).ok_or_else(|| {
            bad(
                "plant",
                format!("no plant {plant} (the sweep has {})", plants.len()),
            )
        })?;
        let tb = self.testbed_for(values)?;
        let named = |e: SimError| match e {
            SimError::Interrupted => e,
            e => bad(format!("plant {plant}, seed {seed}"), e.to_string()),
        };
        let opts = RunOptions {
            executions: self.executions,
            seed,
        };
        let map = maps.get(&tb).map_err(named)?;
        let run =
            |s: Scheme| run_scheme(&tb, &map, s, opts, &mut |_| Ok(()), &|| {}).map_err(named);
        let reference = if self.schemes.contains(&Scheme::NoComp) {
            None
        } else {
            Some(run(Scheme::NoComp)?)
        };
        let mut runs = Vec::with_capacity(self.schemes.len());
        for &s in &self.schemes {
            runs.push(run(s)?);
        }
        let base = reference
            .as_ref()
            .or_else(|| runs.iter().find(|r| r.scheme == Scheme::NoComp))
            .expect("No-Comp ran")
            .final_norms()
            .values();
        Ok(runs
            .iter()
            .map(|r| row(plant, values, seed, r, &base))
            .collect())
    }
}

fn row(plant: usize, values: &[f64], seed: u64, r: &SchemeRun, base: &[f64; 4]) -> Row {
    let n = r.final_norms();
    let norms = n.values();
    let improvement: [f64; 4] = std::array::from_fn(|i| {
        if r.scheme == Scheme::NoComp {
            f64::NAN
        } else {
            crate::experiment::improvement(norms[i], base[i])
        }
    });
    let hybrid = r.scheme == Scheme::Hybrid;
    let modes: Vec<&str> = r.executions.iter().map(|e| e.mode).collect();
    Row {
        plant,
        values: values.to_vec(),
        scheme: r.scheme.name().into(),
        seed,
        norms,
        improvement,
        q1_executions: if hybrid {
            modes.iter().filter(|m| **m == "q1").count() as u32
        } else {
            0
        },
        first_q1: match modes.iter().position(|m| *m == "q1") {
            Some(i) if hybrid => i as i64,
            _ => -1,
        },
        transitions: if hybrid {
            modes.windows(2).filter(|w| w[0] != w[1]).count() as u32
        } else {
            0
        },
        final_state: if hybrid {
            modes.last().copied().unwrap_or("q0").into()
        } else {
            "-".into()
        },
        rejected: r.executions.iter().map(|e| u64::from(e.rejected)).sum(),
        saturated: r.executions.iter().map(|e| u64::from(e.saturated)).sum(),
        non_finite_torque: r.non_finite_torque,
        torque_limit_violations: r.torque_limit_violations,
        error: String::new(),
    }
}

/// What [`run_to_dir`] did.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// Every run's row, task by task.
    pub rows: Vec<Row>,
    /// Tasks run now.
    pub ran: usize,
    /// Tasks found finished from an earlier, interrupted invocation.
    pub resumed: usize,
}

/// The file of one finished task in `DIR/runs`.
fn task_file(out: &Path, plant: usize, seed: u64) -> std::path::PathBuf {
    out.join("runs")
        .join(format!("plant{plant:06}-seed{seed}.json"))
}

/// A finished task's rows, if its file is there and whole.
fn finished(out: &Path, plant: usize, seed: u64) -> Option<Vec<Row>> {
    let text = std::fs::read_to_string(task_file(out, plant, seed)).ok()?;
    serde_json::from_str(&text).ok()
}

/// Runs the sweep into `out` on `jobs` threads: `spec.toml` (the whole spec,
/// testbed inline), one `runs/plantNNNNNN-seedS.json` per finished task,
/// each written atomically as it finishes, and `sweep.csv` ([`csv`]) once
/// every task has. Rerun on the same `out`, it skips the finished tasks
/// (resume); a different spec in `out` is refused. An interruption
/// ([`crate::output::interrupt`]) stops after the tasks running finish their
/// execution, with every finished task kept and nothing half-written.
pub fn run_to_dir(
    spec: &SweepSpec,
    out: &Path,
    jobs: usize,
    progress: bool,
) -> Result<Outcome, SimError> {
    use crate::output::{check_interrupt, io, write_atomic};
    spec.validate_plants()?;
    let text = spec.to_toml();
    let runs = out.join("runs");
    std::fs::create_dir_all(&runs).map_err(io(&runs))?;
    let spec_path = out.join("spec.toml");
    match std::fs::read_to_string(&spec_path) {
        Ok(old) if old == text => {}
        Ok(_) => {
            return Err(bad(
                "--out",
                format!(
                    "{} holds a different sweep (its spec.toml differs): choose another directory or remove it",
                    out.display()
                ),
            ))
        }
        Err(_) => write_atomic(&spec_path, &text)?,
    }
    let tasks = spec.tasks();
    let todo: Vec<(usize, u64)> = tasks
        .iter()
        .copied()
        .filter(|&(p, s)| finished(out, p, s).is_none())
        .collect();
    let resumed = tasks.len() - todo.len();
    let bar = crate::output::progress_bar(tasks.len() as u64, progress, "runs");
    bar.set_position(resumed as u64);
    let maps = MapCache::new();
    let results = crate::experiment::par_map(&todo, jobs, |&(p, s)| {
        check_interrupt()?;
        let rows = spec.run_task_recorded(p, s, &maps)?;
        let json = serde_json::to_string(&rows).expect("rows are JSON");
        write_atomic(&task_file(out, p, s), &json)?;
        bar.inc(1);
        Ok::<(), SimError>(())
    });
    bar.finish_and_clear();
    // an interruption is reported as such, before any error it caused
    check_interrupt()?;
    results.into_iter().collect::<Result<Vec<()>, _>>()?;
    let mut rows = Vec::new();
    for &(p, s) in &tasks {
        rows.extend(finished(out, p, s).ok_or_else(|| {
            bad(
                "--out",
                format!(
                    "{} vanished while the sweep ran",
                    task_file(out, p, s).display()
                ),
            )
        })?);
    }
    write_atomic(&out.join("sweep.csv"), &csv(&spec.keys(), &rows))?;
    Ok(Outcome {
        rows,
        ran: todo.len(),
        resumed,
    })
}

/// Per scheme: runs, and the median, 10th and 90th percentile of the load
/// 2-norm improvement over No-Comp, as a text table.
pub fn summary_table(schemes: &[Scheme], rows: &[Row]) -> String {
    let mut t = format!(
        "{:<8} {:>6} {:>34}\n",
        "scheme", "runs", "load 2-norm improvement: median [p10, p90] %"
    );
    for s in schemes {
        let mut x: Vec<f64> = rows
            .iter()
            .filter(|r| r.scheme == s.name() && r.error.is_empty())
            .map(|r| r.improvement[0])
            .collect();
        x.sort_by(f64::total_cmp);
        let q = |f: f64| x[((x.len() - 1) as f64 * f).round() as usize];
        if *s == Scheme::NoComp || x.is_empty() {
            t += &format!("{:<8} {:>6} {:>34}\n", s.name(), x.len(), "(reference)");
        } else {
            t += &format!(
                "{:<8} {:>6} {:>22.1} [{:.1}, {:.1}]\n",
                s.name(),
                x.len(),
                q(0.5),
                q(0.1),
                q(0.9)
            );
        }
    }
    let failed = rows.iter().filter(|r| !r.error.is_empty()).count();
    if failed > 0 {
        let first = rows
            .iter()
            .find(|r| !r.error.is_empty())
            .expect("one failed");
        t += &format!(
            "{failed} runs failed (error column of sweep.csv); the first: plant {}, seed {}: {}\n",
            first.plant, first.seed, first.error
        );
    }
    t
}

/// The names of the norms, in [`Row::norms`] order.
pub const NORMS: [&str; 4] = crate::experiment::Norms::NAMES;

/// Rows as CSV: `plant`, the varied keys, `scheme`, `seed`, the norms, their
/// improvements (`*_improvement_percent`, empty for No-Comp) and the
/// supervisor and safety counts.
pub fn csv(keys: &[String], rows: &[Row]) -> String {
    let mut head: Vec<String> = vec!["plant".into()];
    head.extend(keys.iter().cloned());
    head.extend(["scheme", "seed"].map(String::from));
    head.extend(NORMS.map(String::from));
    head.extend(NORMS.map(|n| format!("{n}_improvement_percent")));
    head.extend(
        [
            "q1_executions",
            "first_q1",
            "transitions",
            "final_state",
            "rejected",
            "saturated",
            "non_finite_torque",
            "torque_limit_violations",
            "error",
        ]
        .map(String::from),
    );
    let mut out = head.join(",") + "\n";
    for r in rows {
        let mut cells: Vec<String> = vec![r.plant.to_string()];
        cells.extend(r.values.iter().map(|x| format!("{x:e}")));
        cells.push(r.scheme.clone());
        cells.push(r.seed.to_string());
        cells.extend(r.norms.iter().map(|x| format!("{x:e}")));
        cells.extend(r.improvement.iter().map(|x| {
            if x.is_nan() {
                String::new()
            } else {
                format!("{x}")
            }
        }));
        cells.extend([
            r.q1_executions.to_string(),
            r.first_q1.to_string(),
            r.transitions.to_string(),
            r.final_state.clone(),
            r.rejected.to_string(),
            r.saturated.to_string(),
            r.non_finite_torque.to_string(),
            r.torque_limit_violations.to_string(),
            // one line per row: the reason quoted, its quotes doubled
            if r.error.is_empty() {
                String::new()
            } else {
                format!("\"{}\"", r.error.replace('"', "\"\"").replace('\n', " "))
            },
        ]);
        out += &(cells.join(",") + "\n");
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(text: &str) -> Result<SweepSpec, SimError> {
        SweepSpec::from_toml(text, Path::new("."))
    }

    #[test]
    fn grids_multiply_and_draws_repeat() {
        let s = spec(
            r#"
            seeds = [1, 2]
            samples = 3
            [vary]
            "drive.j_l" = [0.004, 0.006]
            "friction.load.sigma2" = { uniform = [0.0, 0.01] }
            "sensors.encoder_counts" = [4096, 8192]
            "#,
        )
        .unwrap();
        assert_eq!(s.keys()[0], "drive.j_l");
        let p = s.plants();
        assert_eq!(p.len(), 2 * 2 * 3);
        assert_eq!(s.tasks().len(), 24);
        // the draws are the same at every grid point, and reproducible
        assert_eq!(p[0][1], p[3][1]);
        assert_ne!(p[0][1], p[1][1]);
        assert_eq!(p, s.plants());
        assert!(p.iter().all(|x| (0.0..0.01).contains(&x[1])));
        let tb = s.testbed_for(&p[4]).unwrap();
        assert_eq!(tb.sensors.encoder_counts, 8192);
        assert_eq!(tb.drive.j_l, 0.004);
        // the canonical TOML round-trips
        assert_eq!(spec(&s.to_toml()).unwrap(), s);
    }

    #[test]
    fn errors_name_the_key() {
        let e = |t: &str| spec(t).unwrap_err().to_string();
        assert_eq!(
            e(r#"vary = { "drive.jl" = [1.0] }"#),
            "vary.\"drive.jl\": unknown testbed key"
        );
        assert_eq!(
            e(r#"vary = { "drive.j_l" = { uniform = [1.0] } }"#),
            "vary.\"drive.j_l\".uniform: expected two numbers"
        );
        assert_eq!(
            e(r#"vary = { "drive.j_l" = { gamma = [1.0, 2.0] } }"#),
            "vary.\"drive.j_l\": unknown distribution `gamma` (uniform, normal or lognormal)"
        );
        assert_eq!(
            e(r#"vary = { "drive.j_l" = { normal = [1.0, 0.5] } }"#),
            "samples: required: vary has distributions to draw from"
        );
        assert!(e(r#"schemes = ["FF-B"]"#).starts_with("schemes: unknown scheme \"FF-B\""));
        assert_eq!(e("executions = 0"), "executions: must be at least 1");
        assert!(e("sample = 3").starts_with("sample: unknown key"));
        let s = spec(r#"vary = { "friction.load.fc" = [-1.0] }"#).unwrap();
        assert_eq!(
            s.validate_plants().unwrap_err().to_string(),
            "plant (friction.load.fc = -1): friction.load.fc: must be positive"
        );
        let s = spec(r#"vary = { "sensors.encoder_counts" = [100.5] }"#).unwrap();
        assert!(s
            .validate_plants()
            .unwrap_err()
            .to_string()
            .contains("not an integer"));
    }
}
