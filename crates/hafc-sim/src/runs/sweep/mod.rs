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
use crate::runs::experiment::{run_scheme, RunOptions, SchemeRun};
use crate::runs::identify::MapCache;
use hafc_core::Scheme;
use serde::{Deserialize, Serialize};
use std::path::Path;

mod spec;
use spec::bad;
pub use spec::{scheme_named, SweepSpec, Values};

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

impl SweepSpec {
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
            crate::runs::experiment::improvement(norms[i], base[i])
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
    let results = crate::runs::experiment::par_map(&todo, jobs, |&(p, s)| {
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
pub const NORMS: [&str; 4] = crate::runs::experiment::Norms::NAMES;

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
