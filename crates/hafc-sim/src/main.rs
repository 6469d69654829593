//! `hafc`: the command line of the virtual testbed.

mod commands;

use clap::{Args, Parser, Subcommand};
use hafc_sim::record::signals::Signals;
use hafc_sim::runs::identify;
use hafc_sim::runs::reproduce::{reproduce, Options};
use hafc_sim::runs::sweep::SweepSpec;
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
    /// An arm's rigid-body model (a shipped arm or a URDF): prints its
    /// joints, masses and tool point, and with --export-urdf writes the
    /// model back as a URDF (fixed links and the payload merged).
    Arm {
        /// A shipped arm: iiwa14 or manutec_r3.
        #[arg(long, conflicts_with = "urdf")]
        arm: Option<String>,
        /// A URDF file (a serial chain of revolute joints).
        #[arg(long)]
        urdf: Option<PathBuf>,
        /// A payload at the tool frame, kg (a point mass at --payload-com).
        #[arg(long, default_value_t = 0.0)]
        payload_mass: f64,
        /// The payload's centre of mass in the tool frame, m: `x,y,z`.
        #[arg(long, value_delimiter = ',', default_value = "0,0,0")]
        payload_com: Vec<f64>,
        /// Write the model as a URDF to this file (atomically).
        #[arg(long)]
        export_urdf: Option<PathBuf>,
        /// Run the arm in closed loop with these schemes (comma separated:
        /// No-Comp, FF-C, FF-S, DOB, FB-A, FF-A, Hybrid), a hafc axis in
        /// every joint; the arm's drives from --arm (manutec_r3) or
        /// --testbed.
        #[arg(long, value_delimiter = ',')]
        run: Vec<String>,
        /// An arm file (a testbed TOML with [arm] and [[arm.joints]]) for
        /// --run.
        #[arg(long, conflicts_with_all = ["arm", "urdf"])]
        testbed: Option<PathBuf>,
        /// Executions of the joints' tasks for --run.
        #[arg(long, default_value_t = 2)]
        executions: u32,
        /// --run without the motion controller's joint torque (each axis on
        /// its own load model).
        #[arg(long)]
        no_joint_torque: bool,
    },
    /// Runs the paper's comparison (its five schemes and two industrial
    /// baselines) and prints its Table 2.
    Reproduce(ReproduceArgs),
    /// Runs a sweep over a family of plants (SPEC.toml: the varied testbed
    /// keys, schemes, executions, seeds; see `hafc_sim::runs::sweep`). Each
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
    /// Identifies the static friction map (31): from experiments on the
    /// testbed (with sigma0 from pre-sliding), from constant-speed points
    /// (--data) or from a recorded time series (--log). The fit stays
    /// physical (Fc >= 0, Fs >= Fc, vs > 0, sigma2 >= 0) and falls back to
    /// Coulomb + viscous where the data do not determine the Stribeck drop.
    Identify {
        /// Testbed TOML overriding the default.
        #[arg(long, conflicts_with_all = ["data", "log"])]
        testbed: Option<PathBuf>,
        /// Fit constant-speed points: a CSV of `velocity,torque` lines
        /// (rad/s, N m unless the header names other units, e.g.
        /// `joint_speed_rpm,torque_mnm`; `#` comments).
        #[arg(long, conflicts_with = "log")]
        data: Option<PathBuf>,
        /// Fit a recorded time series: a CSV with a header naming time,
        /// position and torque (or current, with --torque-constant)
        /// columns; its constant-speed windows are found and written to
        /// points.csv.
        #[arg(long)]
        log: Option<PathBuf>,
        /// The side of the reducer the data were measured on (recorded in
        /// identification.json; firmware-config converts a joint-side map).
        #[arg(long)]
        side: Option<identify::Side>,
        /// The gear ratio, recorded with the map (and needed for gravity on
        /// a motor-side log).
        #[arg(long)]
        ratio: Option<f64>,
        /// Fit each direction on its own as well.
        #[arg(long)]
        asymmetric: bool,
        /// Fit the rise of friction with the transmitted torque (31a) as
        /// well: the testbed's sweep repeated against the load torques of
        /// `identify.load_torque` and `load_levels`, a points file's load
        /// column, or a log's gravity torque (--gravity).
        #[arg(long)]
        load_dependence: bool,
        /// Output directory for identification.json and identification.svg.
        #[arg(long, default_value = "hafc-out")]
        out: PathBuf,
        /// Sensor noise seed (0: the identification `reproduce` starts from).
        #[arg(long, default_value_t = 0)]
        seed: u64,
        #[command(flatten)]
        log_args: commands::LogArgs,
    },
    /// Replays the observers FF-A, FB-A and FF-S offline on a recorded log
    /// (time, position, torque or current) and reports how well each
    /// predicts its friction torque (replay.json, replay.svg).
    Replay {
        /// The log: CSV as for `identify --log`.
        #[arg(long)]
        log: PathBuf,
        /// Testbed TOML describing the joint: its gear ratio, inertias and
        /// the observers' gains.
        #[arg(long)]
        testbed: Option<PathBuf>,
        /// The map the observers start from: an identification.json;
        /// without it, the map is identified from the log's constant-speed
        /// windows.
        #[arg(long)]
        identified: Option<PathBuf>,
        /// The side of the reducer the log was recorded on.
        #[arg(long)]
        side: Option<identify::Side>,
        /// The gear ratio (must match the testbed's drive.n).
        #[arg(long)]
        ratio: Option<f64>,
        /// Output directory.
        #[arg(long, default_value = "hafc-out")]
        out: PathBuf,
        #[command(flatten)]
        log_args: commands::LogArgs,
    },
    /// Prints the complete default testbed as TOML.
    Testbed,
    /// Writes a joint's controller as firmware source: its `AxisConfig` as
    /// a constant of either float type, `<f32 as Configured>::AXIS` and
    /// `config::<T>()` (see crates/hafc-core/README.md, "Integration").
    FirmwareConfig {
        /// Testbed TOML overriding the default: the joint, the sensors, the
        /// gains and the task.
        #[arg(long)]
        testbed: Option<PathBuf>,
        /// The static map the observers start from: an identification.json
        /// of `hafc identify` (its `fit`, e.g. from recorded data with
        /// --data or --log), converted to the motor side if it is the
        /// joint's; a map whose side is not recorded is refused. Without
        /// it, the identification runs on the testbed.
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
    let scheme = hafc_sim::runs::sweep::scheme_named("--scheme", scheme)?;
    let (map, origin) = match &identified {
        Some(path) => (
            identify::read_identification(path)?.motor_map(tb.drive.n)?,
            format!("the identification {}", path.display()),
        ),
        None => (
            hafc_sim::runs::identify::identify_map(&tb)?,
            match &testbed {
                Some(p) => format!("the testbed {}", p.display()),
                None => "the default testbed".into(),
            },
        ),
    };
    let config = hafc_sim::control::setup::axis(&tb, scheme, &map)?;
    config.try_build()?;
    let text = hafc_sim::control::firmware_config::rust_config(&config, &origin);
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

/// `hafc reproduce`'s arguments.
#[derive(Args, Debug)]
struct ReproduceArgs {
    /// Testbed TOML overriding the default (any subset of keys).
    #[arg(long, conflicts_with = "from_log")]
    testbed: Option<PathBuf>,
    /// Run again what an MCAP log of `hafc reproduce` describes (its
    /// testbed, identified map, seed and executions), every scheme.
    #[arg(long, conflicts_with_all = ["executions", "seed"])]
    from_log: Option<PathBuf>,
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
}

fn load(path: &Option<PathBuf>) -> Result<Testbed, SimError> {
    match path {
        Some(p) => Testbed::from_file(p),
        None => Ok(Testbed::default()),
    }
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
            log,
            side,
            ratio,
            asymmetric,
            load_dependence,
            out,
            seed,
            log_args,
        } => {
            let source = match (data, log) {
                (Some(d), _) => commands::Source::Data(d),
                (None, Some(l)) => commands::Source::Log(l, Box::new(log_args)),
                (None, None) => commands::Source::Testbed(testbed),
            };
            commands::identify(source, side, ratio, asymmetric, load_dependence, out, seed)
        }
        Command::Replay {
            log,
            testbed,
            identified,
            side,
            ratio,
            out,
            log_args,
        } => commands::replay(log, testbed, identified, side, ratio, log_args, out),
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
        Command::Arm {
            arm,
            urdf,
            payload_mass,
            payload_com,
            export_urdf,
            run,
            testbed,
            executions,
            no_joint_torque,
        } => {
            if run.is_empty() {
                commands::arm(arm, urdf, payload_mass, &payload_com, export_urdf)
            } else {
                commands::arm_run(arm, testbed, &run, executions, !no_joint_torque)
            }
        }
        Command::Stress {
            testbed,
            executions,
            out,
            seed,
        } => stress(testbed, executions, out, seed),
        Command::Sweep { spec, out, jobs } => sweep(spec, out, jobs),
        Command::Reproduce(args) => reproduce_command(args),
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

/// `hafc stress`.
fn stress(
    testbed: Option<PathBuf>,
    executions: u32,
    out: PathBuf,
    seed: u64,
) -> Result<(), SimError> {
    let tb = load(&testbed)?;
    let rep = hafc_sim::runs::stress::stress(
        &tb,
        &hafc_sim::runs::stress::StressOptions {
            executions,
            seed,
            out: Some(out.clone()),
            progress: std::io::stderr().is_terminal(),
        },
    )?;
    print!("{}", rep.table());
    println!("wrote {} files to {}", rep.files.len(), out.display());
    Ok(())
}

/// `hafc sweep`.
fn sweep(spec: PathBuf, out: PathBuf, jobs: Option<usize>) -> Result<(), SimError> {
    let spec = SweepSpec::from_file(&spec)?;
    let jobs = jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let tasks = spec.tasks().len();
    eprintln!(
        "{} plants x {} seeds, {} schemes, {} executions each: {tasks} tasks on {jobs} threads",
        spec.plants().len(),
        spec.seeds.len(),
        spec.schemes.len(),
        spec.executions
    );
    let o = hafc_sim::runs::sweep::run_to_dir(&spec, &out, jobs, std::io::stderr().is_terminal())?;
    print!(
        "{}",
        hafc_sim::runs::sweep::summary_table(&spec.schemes, &o.rows)
    );
    println!(
        "{} runs ({} tasks run now, {} resumed); wrote {}",
        o.rows.len(),
        o.ran,
        o.resumed,
        out.join("sweep.csv").display()
    );
    Ok(())
}

/// `hafc reproduce`.
fn reproduce_command(args: ReproduceArgs) -> Result<(), SimError> {
    let ReproduceArgs {
        testbed,
        from_log,
        executions,
        out,
        seed,
        no_logs,
        signals,
        every,
    } = args;
    if executions == 0 {
        return Err(SimError::invalid("--executions", "must be at least 1"));
    }
    let (tb, executions, seed, map) = match &from_log {
        Some(path) => {
            let run = hafc_sim::record::log::read_run(path)?;
            let here = env!("CARGO_PKG_VERSION");
            if run.version != here {
                eprintln!(
                    "{}: written by hafc {}, rerun by {here}: results may differ",
                    path.display(),
                    run.version
                );
            }
            let tb = Testbed::from_toml(&run.testbed).map_err(|e| e.in_file(path))?;
            (tb, run.executions, run.seed, Some(run.map))
        }
        None => (load(&testbed)?, executions, seed, None),
    };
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
            map,
        },
    )?;
    print!("{}", rep.table());
    println!("wrote {} files to {}", rep.files.len(), out.display());
    Ok(())
}
