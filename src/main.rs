//! `flexcrank`: command-line front of the library (a thin clap layer).
//!
//! Exit codes: 0 success, 2 bad input (rig or experiment file, `--set`), 1 other failures.

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use flexcrank::io::{atomic_write, trajectory_csv};
use flexcrank::mechanism::simulate;
use flexcrank::rig::Rig;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "flexcrank",
    version,
    about = "Flexible slider-crank dynamics and GA length identification"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate a rig and write its trajectory as CSV.
    Simulate {
        /// Rig file (TOML), e.g. experiments/rigs/paper-rig.toml.
        rig: PathBuf,
        /// Override a rig field by its dotted name, e.g. --set rod.length=0.3.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Output CSV file (default: standard output).
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

/// An error caused by the user's input: reported on one line, exit code 2.
#[derive(Debug)]
struct InputError(String);

impl std::fmt::Display for InputError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for InputError {}

fn input<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow::Error::new(InputError(e.to_string()))
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Simulate { rig, set, out } => {
            let rig = Rig::load(&rig, &set).map_err(input)?;
            let traj = simulate(&rig).context("simulation failed")?;
            let bytes = trajectory_csv(&rig, &traj);
            match out {
                Some(path) => atomic_write(&path, &bytes)
                    .with_context(|| format!("cannot write {}", path.display()))?,
                None => std::io::stdout().write_all(&bytes)?,
            }
            eprintln!(
                "{} samples, {:?} formulation, {} rhs evaluations, max |phi| = {:.1e}, max |G v - nu| = {:.1e}",
                traj.samples.len(),
                traj.formulation,
                traj.stats.rhs_evaluations,
                traj.max_position_residual,
                traj.max_velocity_residual
            );
            Ok(())
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let code = if e.downcast_ref::<InputError>().is_some() {
                2
            } else {
                1
            };
            eprintln!("error: {e:#}");
            ExitCode::from(code)
        }
    }
}
