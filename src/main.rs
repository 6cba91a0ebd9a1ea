//! `flexcrank`: command-line front of the library (a thin clap layer).
//!
//! Exit codes: 0 success, 2 bad input (rig or experiment file, `--set`), 1 other failures.

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use flexcrank::experiment::model::ReportModel;
use flexcrank::experiment::{output, study, synth, variants, LoadedExperiment};
use flexcrank::ga::{GenerationRecord, Observer};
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
    /// Identify (l1, l2) with the genetic algorithm of an experiment file.
    Synth {
        /// Experiment file (TOML), e.g. experiments/paper/reduced-20x250.toml.
        experiment: PathBuf,
        /// Seed of the random streams (default: the experiment's `seed`).
        #[arg(long)]
        seed: Option<u64>,
        /// Override an experiment field (ga.generations=10) or, with the prefix `rig.`,
        /// a rig field (rig.drive.omega=150).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Output folder (default: results/synth/<experiment name>).
        #[arg(long)]
        out_dir: Option<PathBuf>,
    },
    /// Run every paper scenario, the robustness study and the landscape; write results.
    Reproduce {
        /// Folder of the paper experiment files.
        #[arg(long, default_value = "experiments/paper")]
        experiments: PathBuf,
        /// Output folder.
        #[arg(long, default_value = "results")]
        out_dir: PathBuf,
        /// Robustness seeds 0..N.
        #[arg(long, default_value_t = 100)]
        seeds: u64,
        /// Cap the generations of every experiment (reduced budget for tests).
        #[arg(long)]
        max_generations: Option<usize>,
        /// Landscape grid points along l1 and l2.
        #[arg(long, num_args = 2, value_names = ["N1", "N2"], default_values_t = [121, 101])]
        landscape: Vec<usize>,
        #[command(flatten)]
        variants: VariantArgs,
    },
}

/// The rig-variant study of `reproduce` (issue 10).
#[derive(clap::Args, Debug, Clone)]
struct VariantArgs {
    /// Folder of the rig variant files.
    #[arg(long = "variants", default_value = "experiments/variants/rigs")]
    dir: PathBuf,
    /// Seeds 0..N per paper scenario and rig variant.
    #[arg(long, default_value_t = variants::DEFAULT_VARIANT_SEEDS)]
    variant_seeds: u64,
    /// Skip the rig-variant study (quick runs).
    #[arg(long)]
    no_variants: bool,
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
        Command::Synth {
            experiment,
            seed,
            set,
            out_dir,
        } => run_synth(experiment, seed, set, out_dir),
        Command::Reproduce {
            experiments,
            out_dir,
            seeds,
            max_generations,
            landscape,
            variants,
        } => run_reproduce(
            experiments,
            out_dir,
            (seeds, max_generations, landscape),
            variants,
        ),
    }
}

/// One line per 10 % of the generations on stderr.
struct Progress {
    name: String,
    generations: usize,
}

impl Observer for Progress {
    fn on_generation(&mut self, g: &GenerationRecord) {
        let step = (self.generations / 10).max(1);
        if g.generation % step == 0 || g.generation == self.generations {
            eprintln!(
                "{}: generation {}/{} best error {:.4e} m at l1 = {:.3} mm, l2 = {:.3} mm",
                self.name,
                g.generation,
                self.generations,
                g.best,
                g.best_chromosome[0] * 1e3,
                g.best_chromosome[1] * 1e3
            );
        }
    }
}

fn run_synth(
    experiment: PathBuf,
    seed: Option<u64>,
    set: Vec<String>,
    out_dir: Option<PathBuf>,
) -> Result<()> {
    let exp = LoadedExperiment::load(&experiment, &set).map_err(input)?;
    let e = &exp.experiment;
    let seed = seed.unwrap_or(e.seed);
    let start = std::time::Instant::now();
    let (rig, problem) = synth::problem_for(&exp).map_err(input)?;
    let mut progress = Progress {
        name: e.name.clone(),
        generations: e.ga.generations,
    };
    let result = synth::run_with(&exp, &rig, &problem, seed, &mut progress).map_err(input)?;
    let timing = output::Timing {
        wall_s: start.elapsed().as_secs_f64(),
        threads: rayon::current_num_threads(),
    };
    let dir = out_dir.unwrap_or_else(|| PathBuf::from("results/synth").join(&e.name));
    output::write_all(&dir, e, &result, &timing)
        .with_context(|| format!("cannot write results into {}", dir.display()))?;
    eprintln!(
        "{}: best l1 = {:.3} mm, l2 = {:.3} mm, error {:.4e} m, {} evaluations, {:.2} s -> {}",
        e.name,
        result.ga.best_chromosome[0] * 1e3,
        result.ga.best_chromosome[1] * 1e3,
        result.ga.best_cost,
        result.ga.totals.evaluations,
        timing.wall_s,
        dir.display()
    );
    Ok(())
}

/// Progress of `reproduce`: an indicatif bar on a terminal, one line per scenario otherwise.
struct StudyBar {
    bar: Option<indicatif::ProgressBar>,
    start: std::time::Instant,
}

impl StudyBar {
    fn new(total_runs: u64) -> Self {
        use std::io::IsTerminal;
        let bar = std::io::stderr().is_terminal().then(|| {
            let b = indicatif::ProgressBar::new(total_runs);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{elapsed_precise} [{bar:40}] {pos}/{len} runs {msg}",
                )
                .expect("valid template")
                .progress_chars("=> "),
            );
            b
        });
        Self {
            bar,
            start: std::time::Instant::now(),
        }
    }

    fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

impl study::StudyProgress for StudyBar {
    fn scenario(&self, name: &str, index: usize, total: usize, seeds: u64) {
        match &self.bar {
            Some(b) => b.set_message(format!("{name} ({}/{total})", index + 1)),
            None => eprintln!(
                "[{:6.1} s] scenario {}/{total}: {name} (seeded run + {seeds} seeds)",
                self.start.elapsed().as_secs_f64(),
                index + 1
            ),
        }
    }
    fn seed_done(&self) {
        if let Some(b) = &self.bar {
            b.inc(1);
        }
    }
    fn landscape(&self) {
        match &self.bar {
            Some(b) => b.set_message("landscape"),
            None => eprintln!("[{:6.1} s] landscape", self.start.elapsed().as_secs_f64()),
        }
    }
}

fn run_reproduce(
    experiments: PathBuf,
    out_dir: PathBuf,
    (seeds, max_generations, landscape): (u64, Option<usize>, Vec<usize>),
    va: VariantArgs,
) -> Result<()> {
    if !va.no_variants && va.variant_seeds == 0 {
        return Err(input(
            "--variant-seeds = 0: must be at least 1 (or use --no-variants)",
        ));
    }
    if seeds == 0 || landscape.iter().any(|&n| n < 2) || max_generations == Some(0) {
        return Err(input(format!(
            "--seeds = {seeds}, --landscape = {landscape:?}, --max-generations = {max_generations:?}: seeds and generations must be at least 1, landscape at least 2 x 2"
        )));
    }
    let budget = study::Budget {
        seeds,
        max_generations,
        landscape: (landscape[0], landscape[1]),
    };
    let start = std::time::Instant::now();
    let progress =
        StudyBar::new(study::scenario_files(&experiments).map_or(0, |f| f.len()) as u64 * seeds);
    let rep = study::reproduce(&experiments, &budget, &progress).map_err(input)?;
    progress.finish();
    let mut model = ReportModel::new(&rep);
    if !va.no_variants {
        let vb = variants::VariantBudget {
            seeds: va.variant_seeds,
            max_generations,
        };
        let (vs, times) = variants::run(&experiments, &va.dir, &vb).map_err(input)?;
        for (name, s) in &times {
            eprintln!("[variant] {name}: {s:.2} s wall");
        }
        model = model.with_variants(vs);
    }
    output::write_reproduction(&out_dir, &rep)
        .with_context(|| format!("cannot write results into {}", out_dir.display()))?;
    flexcrank::report::write_model(&out_dir, &model, Some(&rep))
        .with_context(|| format!("cannot write the report into {}", out_dir.display()))?;
    eprintln!(
        "[{:6.1} s] results written to {}",
        start.elapsed().as_secs_f64(),
        out_dir.display()
    );
    Ok(())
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
