//! `hafc`: the command line of the virtual testbed.

use clap::{Parser, Subcommand};
use hafc_sim::reproduce::{reproduce, Options};
use hafc_sim::signals::Signals;
use hafc_sim::sweep::SweepSpec;
use hafc_sim::{SimError, Testbed};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

/// Hybrid adaptive friction compensation: the virtual testbed.
#[derive(Parser)]
#[command(name = "hafc", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Runs the paper's comparison (its five schemes and two industrial
    /// baselines) and prints its Table 2.
    Reproduce {
        /// Testbed TOML overriding the default (any subset of keys).
        #[arg(long)]
        testbed: Option<PathBuf>,
        /// Executions of the task per scheme.
        #[arg(long, default_value_t = 40)]
        executions: u32,
        /// Output directory for summary.json, logs and figures.
        #[arg(long, default_value = "hafc-out")]
        out: PathBuf,
        /// Sensor noise seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Write no MCAP logs (summary.json and the figures only): for long
        /// runs such as a soak of 10,000 executions.
        #[arg(long, conflicts_with = "signals")]
        no_logs: bool,
        /// Log only these signals (comma-separated field paths such as
        /// `plant.theta_l,compensator.u`, or a group such as `estimator`);
        /// default: every signal.
        #[arg(long, value_delimiter = ',')]
        signals: Option<Vec<String>>,
        /// Log every k-th sample only.
        #[arg(long, default_value_t = 1)]
        every: u32,
    },
    /// Runs a sweep over a family of plants (SPEC.toml: the varied testbed
    /// keys, schemes, executions, seeds; see `hafc_sim::sweep`). Each
    /// finished run is kept in DIR/runs; a rerun resumes.
    Sweep {
        /// The sweep's spec.
        spec: PathBuf,
        /// Output directory: spec.toml, runs/, sweep.csv.
        #[arg(long)]
        out: PathBuf,
        /// Parallel runs (default: one per core).
        #[arg(long)]
        jobs: Option<usize>,
    },
    /// Runs every scheme through the built-in plant changes and sensor
    /// faults and prints what each made of them (stress.json, figures).
    Stress {
        /// Testbed TOML overriding the default (any subset of keys).
        #[arg(long)]
        testbed: Option<PathBuf>,
        /// Executions per run; the events take effect at a third of them.
        #[arg(long, default_value_t = 60)]
        executions: u32,
        /// Output directory for stress.json and the figures.
        #[arg(long, default_value = "hafc-out")]
        out: PathBuf,
        /// Sensor noise seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
    /// Identifies the static friction map (31) and sigma0: from experiments
    /// on the testbed, or from recorded data with --data.
    Identify {
        /// Testbed TOML overriding the default.
        #[arg(long)]
        testbed: Option<PathBuf>,
        /// Fit recorded data instead: a CSV of `velocity,torque` lines
        /// (rad/s, N m; optional header, `#` comments).
        #[arg(long)]
        data: Option<PathBuf>,
        /// Fit each direction on its own.
        #[arg(long)]
        asymmetric: bool,
        /// Output directory for identification.json and identification.svg.
        #[arg(long, default_value = "hafc-out")]
        out: PathBuf,
        /// Sensor noise seed (0: the identification `reproduce` starts from).
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
    /// Prints the complete default testbed as TOML.
    Testbed,
    /// Writes a joint's controller as firmware source: the Rust function
    /// `config::<T>()` returning its `AxisConfig<T>` (see
    /// crates/hafc-core/README.md, "Integration").
    FirmwareConfig {
        /// Testbed TOML overriding the default: the joint, the sensors, the
        /// gains and the task.
        #[arg(long)]
        testbed: Option<PathBuf>,
        /// The static map the observers start from: an identification.json
        /// of `hafc identify` (its `fit`, e.g. from recorded data with
        /// --data). Without it, the identification runs on the testbed.
        #[arg(long)]
        identified: Option<PathBuf>,
        /// The scheme.
        #[arg(long, default_value = "Hybrid")]
        scheme: String,
        /// Write to this file (atomically, then rustfmt if installed)
        /// instead of standard output.
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

fn firmware_config(
    testbed: Option<PathBuf>,
    identified: Option<PathBuf>,
    scheme: &str,
    out: Option<PathBuf>,
) -> Result<(), SimError> {
    let tb = load(&testbed)?;
    tb.validate()?;
    let scheme = hafc_sim::sweep::scheme_named("--scheme", scheme)?;
    let (map, origin) = match &identified {
        Some(path) => {
            let fit = hafc_sim::identify::read_identification(path)?;
            (
                fit.static_map(),
                format!("the identification {}", path.display()),
            )
        }
        None => (
            hafc_sim::identify::identified_map(&tb)?,
            match &testbed {
                Some(p) => format!("the testbed {}", p.display()),
                None => "the default testbed".into(),
            },
        ),
    };
    let config = tb.axis_from(scheme, &map)?;
    config.try_build()?;
    let text = hafc_sim::firmware::rust_config(&config, &origin);
    match out {
        None => print!("{text}"),
        Some(path) => {
            hafc_sim::output::write_atomic(&path, &text)?;
            // formatting is a courtesy: the file is valid Rust without it
            let _ = std::process::Command::new("rustfmt")
                .args(["--edition", "2021"])
                .arg(&path)
                .status();
            eprintln!("wrote {}", path.display());
        }
    }
    Ok(())
}

fn load(path: &Option<PathBuf>) -> Result<Testbed, SimError> {
    match path {
        Some(p) => Testbed::from_file(p),
        None => Ok(Testbed::default()),
    }
}

/// The fit, with columns of reference values (name, `[Fc, Fs, vs, sigma2]`).
fn print_fit(name: &str, f: &hafc_sim::identify::StaticFit, refs: &[(&str, [f64; 4])]) {
    println!(
        "{name}: {} points, RMS residual {:.3e} N m, R^2 {:.6}",
        f.points, f.rms, f.r2
    );
    let mut head = format!("{:<8} {:>12} {:>12}", "", "identified", "std. error");
    for (r, _) in refs {
        head.push_str(&format!(" {r:>16}"));
    }
    println!("{head}");
    for (i, (k, v)) in [
        ("Fc", f.fc),
        ("Fs", f.fs),
        ("vs", f.vs),
        ("sigma2", f.sigma2),
    ]
    .iter()
    .enumerate()
    {
        let mut line = format!("{k:<8} {v:>12.4e} {:>12.2e}", f.std_err[i]);
        for (_, t) in refs {
            line.push_str(&format!(" {:>16.4e}", t[i]));
        }
        println!("{line}");
    }
}

fn identify(
    testbed: Option<PathBuf>,
    data: Option<PathBuf>,
    asymmetric: bool,
    out: PathBuf,
    seed: u64,
) -> Result<(), SimError> {
    use hafc_sim::identify::*;
    let (velocity, torque, truth, best, presliding, origin) = match &data {
        Some(path) => {
            let text = std::fs::read_to_string(path).map_err(|source| SimError::Io {
                path: path.clone(),
                source,
            })?;
            let (v, u) = read_csv(&text, &path.display().to_string())?;
            (v, u, None, None, None, path.display().to_string())
        }
        None => {
            let tb = load(&testbed)?;
            eprintln!(
                "running the velocity sweep and the pre-sliding ramps and steps on the testbed"
            );
            let id = identify_testbed(&tb, tb.identify, seed)?;
            (
                id.velocity,
                id.torque,
                Some(tb.lumped_static_map()),
                Some(id.best),
                Some(id.presliding),
                "testbed".into(),
            )
        }
    };
    let fit = fit_static_map(&velocity, &torque).map_err(|e| match (&data, e) {
        (Some(p), e) => e.in_file(p),
        (None, e) => e,
    })?;
    let mut refs = Vec::new();
    if let Some(b) = &best {
        refs.push(("best (31)", [b.fc, b.fs, b.vs, b.sigma2]));
    }
    if let Some(t) = &truth {
        refs.push(("lumped sums", [t.fc, t.fs, t.vs, t.sigma2]));
    }
    print_fit("static map (31)", &fit, &refs);
    if best.is_some() {
        println!(
            "(best (31): the fit to the plant's exact steady-state friction at the same speeds, \
             what the standard errors refer to; lumped sums: the three frictions' levels added)"
        );
    }
    let mut report = serde_json::json!({
        "source": origin,
        "fit": fit,
        "points": {"velocity": velocity, "torque": torque},
    });
    if let Some(t) = &truth {
        report["true_lumped_map"] = serde_json::to_value(t).expect("serialisable");
    }
    if let Some(b) = &best {
        report["best_static_map"] = serde_json::to_value(b).expect("serialisable");
    }
    if let Some(p) = &presliding {
        report["presliding"] = serde_json::to_value(p).expect("serialisable");
        match p.sigma0 {
            Some(s) => println!("sigma0 (pre-sliding stiffness, torque ramp): {s:.4e} N m/rad"),
            None => println!(
                "sigma0: not resolved by the encoder (pre-sliding moved {:.2e} rad, one count is {:.2e} rad); sigma0 > {:.3e} N m/rad",
                p.displacement, p.resolution, p.sigma0_lower_bound
            ),
        }
        if let Some(s) = p.sigma0_steps {
            println!("sigma0 (pre-sliding stiffness, torque steps): {s:.4e} N m/rad");
        }
    }
    if asymmetric {
        let (pos, neg) = fit_asymmetric(&velocity, &torque)?;
        print_fit("positive direction", &pos, &[]);
        print_fit("negative direction", &neg, &[]);
        report["positive"] = serde_json::to_value(pos).expect("serialisable");
        report["negative"] = serde_json::to_value(neg).expect("serialisable");
    }
    let files = hafc_sim::figures::write_identification(
        &out,
        &velocity,
        &torque,
        &report,
        &fit,
        truth.as_ref(),
    )?;
    println!("wrote {} to {}", files.join(", "), out.display());
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // Ctrl-C: stop at the next execution and clean up (a second one kills)
    let _ = ctrlc::set_handler(|| {
        if hafc_sim::output::interrupted() {
            std::process::exit(130);
        }
        eprintln!("\ninterrupted: stopping and cleaning up (Ctrl-C again to kill)");
        hafc_sim::output::interrupt();
    });
    let result = match cli.command {
        Command::Identify {
            testbed,
            data,
            asymmetric,
            out,
            seed,
        } => identify(testbed, data, asymmetric, out, seed),
        Command::FirmwareConfig {
            testbed,
            identified,
            scheme,
            out,
        } => firmware_config(testbed, identified, &scheme, out),
        Command::Testbed => {
            print!("{}", Testbed::default().to_toml());
            Ok(())
        }
        Command::Stress {
            testbed,
            executions,
            out,
            seed,
        } => (|| {
            let tb = load(&testbed)?;
            let rep = hafc_sim::stress::stress(
                &tb,
                &hafc_sim::stress::StressOptions {
                    executions,
                    seed,
                    out: Some(out.clone()),
                    progress: std::io::stderr().is_terminal(),
                },
            )?;
            print!("{}", rep.table());
            println!("wrote {} files to {}", rep.files.len(), out.display());
            Ok(())
        })(),
        Command::Sweep { spec, out, jobs } => (|| {
            let spec = SweepSpec::from_file(&spec)?;
            let jobs =
                jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
            let tasks = spec.tasks().len();
            eprintln!(
                "{} plants x {} seeds, {} schemes, {} executions each: {tasks} tasks on {jobs} threads",
                spec.plants().len(),
                spec.seeds.len(),
                spec.schemes.len(),
                spec.executions
            );
            let o =
                hafc_sim::sweep::run_to_dir(&spec, &out, jobs, std::io::stderr().is_terminal())?;
            print!("{}", hafc_sim::sweep::summary_table(&spec.schemes, &o.rows));
            println!(
                "{} runs ({} tasks run now, {} resumed); wrote {}",
                o.rows.len(),
                o.ran,
                o.resumed,
                out.join("sweep.csv").display()
            );
            Ok(())
        })(),
        Command::Reproduce {
            testbed,
            executions,
            out,
            seed,
            no_logs,
            signals,
            every,
        } => (|| {
            if executions == 0 {
                return Err(SimError::Invalid {
                    origin: String::new(),
                    key: "--executions".into(),
                    reason: "must be at least 1".into(),
                });
            }
            let tb = load(&testbed)?;
            let (fa, fr) = tb.resonances();
            eprintln!(
                "testbed: anti-resonance {fa:.1} Hz, resonance {fr:.1} Hz; {executions} executions per scheme, seed {seed}"
            );
            let rep = reproduce(
                &tb,
                &Options {
                    executions,
                    seed,
                    out: Some(out.clone()),
                    progress: std::io::stderr().is_terminal(),
                    signals: match (no_logs, signals) {
                        (true, _) => Signals::none(),
                        (false, None) => Signals::all().every(every)?,
                        (false, Some(s)) => Signals::select(&s, every)?,
                    },
                },
            )?;
            print!("{}", rep.table());
            println!("wrote {} files to {}", rep.files.len(), out.display());
            Ok(())
        })(),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e @ SimError::Interrupted) => {
            eprintln!("{e}");
            ExitCode::from(130)
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
