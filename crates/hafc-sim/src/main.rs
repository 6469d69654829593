//! `hafc`: the command line of the virtual testbed.

use clap::{Parser, Subcommand};
use hafc_sim::reproduce::{reproduce, Options};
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
    /// Runs the paper's five-scheme comparison and prints its Table 2.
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
    },
    /// Prints the complete default testbed as TOML.
    Testbed,
}

fn load(path: &Option<PathBuf>) -> Result<Testbed, SimError> {
    match path {
        Some(p) => Testbed::from_file(p),
        None => Ok(Testbed::default()),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Testbed => {
            print!("{}", Testbed::default().to_toml());
            Ok(())
        }
        Command::Reproduce {
            testbed,
            executions,
            out,
            seed,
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
                },
            )?;
            print!("{}", rep.table());
            println!("wrote {} files to {}", rep.files.len(), out.display());
            Ok(())
        })(),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
