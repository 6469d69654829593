//! The reproduction of the paper's comparison, with two industrial baselines
//! beside its five schemes: the table
//! (Table 2 for this testbed), `summary.json`, one MCAP log per scheme and
//! the figures, all written atomically ([`crate::output`]: an error or Ctrl-C
//! leaves `DIR` as it was, never a half-written file in it; only a killed
//! process can leave the hidden staging directory `.hafc-*` beside it).

use crate::control::map::FrictionMap;
use crate::error::SimError;
use crate::output::Staging;
use crate::record::log::{McapLog, RunRecord};
use crate::record::signals::Signals;
use crate::runs::experiment::{improvement, run_scheme, Norms, RunOptions, SchemeRun};
use crate::world::testbed::Testbed;
use hafc_core::Scheme;
use serde_json::{json, Map, Value};
use std::path::PathBuf;

/// Options of a reproduction.
#[derive(Debug, Clone)]
pub struct Options {
    /// Executions per scheme.
    pub executions: u32,
    /// Sensor noise seed.
    pub seed: u64,
    /// Output directory; `None` runs without writing anything.
    pub out: Option<PathBuf>,
    /// The signals the MCAP logs carry ([`Signals::all`] by default); with
    /// [`Signals::none`] no log is written, so that long runs (a soak of
    /// 10,000 executions) stay small.
    pub signals: Signals,
    /// Show a progress bar.
    pub progress: bool,
    /// The friction map the observers start from; `None`: identified on
    /// the testbed first ([`crate::runs::identify::identify_map`]).
    pub map: Option<FrictionMap>,
}

/// A finished reproduction.
#[derive(Debug, Clone)]
pub struct Reproduction {
    /// The testbed used.
    pub testbed: Testbed,
    /// Seed used.
    pub seed: u64,
    /// One run per scheme, in the paper's order.
    pub runs: Vec<SchemeRun>,
    /// Files written into the output directory.
    pub files: Vec<String>,
}

fn norms_json(n: &Norms) -> Value {
    json!({
        "load_2norm": n.load_2norm,
        "load_infnorm": n.load_infnorm,
        "motor_2norm": n.motor_2norm,
        "motor_infnorm": n.motor_infnorm,
    })
}

impl Reproduction {
    /// The run of `scheme`.
    pub fn run(&self, scheme: Scheme) -> &SchemeRun {
        self.runs
            .iter()
            .find(|r| r.scheme == scheme)
            .expect("every scheme runs")
    }

    /// Improvement over No-Comp of the last execution's four norms, %.
    pub fn improvement(&self, scheme: Scheme) -> [f64; 4] {
        let b = self.run(Scheme::NoComp).final_norms();
        let n = self.run(scheme).final_norms();
        [
            improvement(n.load_2norm, b.load_2norm),
            improvement(n.load_infnorm, b.load_infnorm),
            improvement(n.motor_2norm, b.motor_2norm),
            improvement(n.motor_infnorm, b.motor_infnorm),
        ]
    }

    /// `summary.json`'s content.
    pub fn summary(&self) -> Value {
        let mut schemes = Map::new();
        for r in &self.runs {
            let mut s = norms_json(&r.final_norms())
                .as_object()
                .cloned()
                .expect("object");
            if r.scheme != Scheme::NoComp {
                let i = self.improvement(r.scheme);
                s.insert(
                    "improvement_percent".into(),
                    json!({"load_2norm": i[0], "load_infnorm": i[1], "motor_2norm": i[2], "motor_infnorm": i[3]}),
                );
            }
            s.insert(
                "per_execution".into(),
                Value::Array(
                    r.executions
                        .iter()
                        .map(|e| serde_json::to_value(e).expect("serialisable"))
                        .collect(),
                ),
            );
            if r.scheme == Scheme::Hybrid {
                s.insert(
                    "supervisor_states".into(),
                    Value::Array(r.executions.iter().map(|e| json!(e.mode)).collect()),
                );
            }
            schemes.insert(r.scheme.name().into(), Value::Object(s));
        }
        json!({
            "schemes": schemes,
            "testbed": serde_json::to_value(&self.testbed).expect("serialisable"),
            "seed": self.seed,
            "executions": self.runs.first().map_or(0, |r| r.executions.len()),
        })
    }

    /// The paper's Table 2 for this testbed, as text.
    pub fn table(&self) -> String {
        let mut t = String::new();
        t.push_str(&format!(
            "{:<8} {:>24} {:>24} {:>24} {:>24}\n",
            "scheme",
            "load 2-norm (rad)",
            "load inf-norm (rad)",
            "motor 2-norm (rad)",
            "motor inf-norm (rad)"
        ));
        for r in &self.runs {
            let n = r.final_norms();
            let v = n.values();
            let cells: Vec<String> = if r.scheme == Scheme::NoComp {
                v.iter().map(|x| format!("{x:.3e}")).collect()
            } else {
                let i = self.improvement(r.scheme);
                v.iter()
                    .zip(i)
                    .map(|(x, p)| format!("{x:.3e} ({p:+6.1} %)"))
                    .collect()
            };
            t.push_str(&format!(
                "{:<8} {:>24} {:>24} {:>24} {:>24}\n",
                r.scheme.name(),
                cells[0],
                cells[1],
                cells[2],
                cells[3]
            ));
        }
        t.push_str("(percentages: improvement over No-Comp in the last execution)\n");
        t
    }
}

/// Runs the seven schemes (two at a time on two cores) and, with an output
/// directory, writes everything there atomically (the MCAP logs with the
/// signals [`Options::signals`] keeps, none when it keeps none).
pub fn reproduce(tb: &Testbed, opts: &Options) -> Result<Reproduction, SimError> {
    tb.validate()?;
    // Prepare the output first, so that an unwritable DIR fails before the run.
    let staging = opts.out.as_deref().map(Staging::new).transpose()?;
    let bar = crate::output::progress_bar(
        u64::from(opts.executions) * Scheme::ALL.len() as u64,
        opts.progress,
        "executions",
    );
    let run_opts = RunOptions {
        executions: opts.executions,
        seed: opts.seed,
    };
    let stage_dir = staging
        .as_ref()
        .filter(|_| !opts.signals.is_empty())
        .map(|t| t.path().to_path_buf());
    // the joint is identified once; every scheme starts from that map
    let map = match opts.map {
        Some(m) => m,
        None => crate::runs::identify::identify_map(tb)?,
    };
    let one = |scheme: &Scheme| -> Result<SchemeRun, SimError> {
        let scheme = *scheme;
        let tick = || bar.inc(1);
        match &stage_dir {
            Some(dir) => {
                let path = dir.join(format!("{}.mcap", scheme.name()));
                let run = RunRecord {
                    version: env!("CARGO_PKG_VERSION").into(),
                    scheme: scheme.name().into(),
                    testbed: tb.to_toml(),
                    map,
                    seed: opts.seed,
                    executions: opts.executions,
                };
                let mut log = McapLog::create(&path, &run, &opts.signals)?;
                let run = run_scheme(tb, &map, scheme, run_opts, &mut |s| log.write(s), &tick)?;
                log.finish()?;
                Ok(run)
            }
            None => run_scheme(tb, &map, scheme, run_opts, &mut |_| Ok(()), &tick),
        }
    };
    let results = crate::runs::experiment::par_map(&Scheme::ALL, 2, one);
    bar.finish_and_clear();
    let runs = results.into_iter().collect::<Result<Vec<_>, _>>()?;
    let mut rep = Reproduction {
        testbed: tb.clone(),
        seed: opts.seed,
        runs,
        files: Vec::new(),
    };
    if let Some(staging) = staging {
        let summary = serde_json::to_string_pretty(&rep.summary()).expect("serialisable") + "\n";
        staging.write("summary.json", &summary)?;
        let mut files = vec!["summary.json".to_string()];
        if !opts.signals.is_empty() {
            files.extend(Scheme::ALL.iter().map(|s| format!("{}.mcap", s.name())));
        }
        files.extend(crate::runs::figures::write_all(staging.path(), &rep.runs)?);
        staging.commit(&files)?;
        rep.files = files;
    }
    Ok(rep)
}
