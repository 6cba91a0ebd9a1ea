//! `flexcrank`: command-line front of the library (a thin clap layer over
//! [`flexcrank::app`]).
//!
//! Exit codes: 0 success; 2 bad input (rig or experiment file, `--set`, an argument, an
//! unusable output path, a rig that fails its stability, resource or numerical health
//! checks); 1 an I/O failure while writing results; 130 interrupted (Ctrl-C, SIGTERM:
//! temporary files are removed, previous results stay).

use anyhow::Result;
use clap::{Parser, Subcommand};
use flexcrank::app::{self, CommandError};
use flexcrank::experiment::file::plan::StudyPlan;
use flexcrank::experiment::studies::study;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "flexcrank",
    version,
    about = "Flexible slider-crank dynamics and the identification of its parameters from a response"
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
    /// Identify an experiment's design variables (the paper's GA for a file in the paper's form,
    /// least squares with restarts for [[design]] files), check the best design, write the results.
    Synth {
        /// Experiment file (TOML), e.g. experiments/paper/reduced-20x250.toml.
        experiment: PathBuf,
        /// Seed of the random streams (default: the experiment's `seed`).
        #[arg(long)]
        seed: Option<u64>,
        /// Override an experiment field (ga.generations=10; a design table by its index,
        /// design.0.bounds=[0.046,0.054]) or, with the prefix `rig.`, a rig field
        /// (rig.drive.omega=150).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Output folder (default: results/synth/<experiment name>).
        #[arg(long)]
        out_dir: Option<PathBuf>,
    },
    /// Run every paper scenario, the robustness study, the landscape, the rig variants, the
    /// optimiser comparison and the identification studies; write the results and REPORT.md.
    Reproduce {
        /// Folder of the study files: what the reproduction runs (scenarios, landscape,
        /// rig variants, comparison, identification), its seeds and budgets.
        #[arg(long, default_value = "experiments/studies")]
        studies: PathBuf,
        /// Folder of the scenario files (default: the scenarios study file's
        /// `experiments`).
        #[arg(long)]
        experiments: Option<PathBuf>,
        /// Output folder.
        #[arg(long, default_value = "results")]
        out_dir: PathBuf,
        /// Robustness study: GA seeds 0 to N-1 per scenario (default: the scenarios
        /// study file's `robustness_seeds`).
        #[arg(long)]
        seeds: Option<u64>,
        /// Cap the generations of every experiment (reduced budget for tests).
        #[arg(long)]
        max_generations: Option<usize>,
        /// Landscape grid points along l1 and l2 (default: the landscape study file's
        /// `grid`).
        #[arg(long, num_args = 2, value_names = ["N1", "N2"])]
        landscape: Option<Vec<usize>>,
        #[command(flatten)]
        variants: VariantArgs,
        /// Optimiser comparison: problem instances (seeds 0 to N-1) per method (default:
        /// the comparison study file's `seeds`).
        #[arg(long)]
        compare_seeds: Option<u64>,
        /// Optimiser comparison: simulations per run (default: the comparison study
        /// file's `budget`).
        #[arg(long)]
        compare_budget: Option<u64>,
        /// Skip the four-bar study (quick runs).
        #[arg(long)]
        no_four_bar: bool,
    },
    /// Compare the optimisers at an equal budget of simulations over problem instances.
    Compare {
        /// Experiment file (TOML), e.g. experiments/paper/reduced-10x50.toml.
        experiment: PathBuf,
        /// Comma-separated methods (default: all: ga-paper, ga-modern, de, pso, cma-es,
        /// nelder-mead, levenberg-marquardt, random).
        #[arg(long)]
        methods: Option<String>,
        /// Simulations per run.
        #[arg(long, default_value_t = 1000)]
        budget: u64,
        /// Problem instances per method: seeds 0 to N-1, each a reference design drawn in
        /// the bounds with its target and an initial population (plus the experiment's
        /// own instance).
        #[arg(long, default_value_t = 20)]
        seeds: u64,
        /// Run shard K of N (the seeds s with s mod N = K - 1; shard 1 also runs the
        /// experiment's own instance).
        #[arg(long, value_name = "K/N")]
        shard: Option<String>,
        /// Output folder (default: results/comparisons/<experiment name>).
        #[arg(long)]
        out_dir: Option<PathBuf>,
        /// Check the experiment, the methods, budget, seeds, shard and output folder, then
        /// stop without simulating (exit 0 when all are valid).
        #[arg(long)]
        check: bool,
    },
    /// Make the figures, tables, claims.json and REPORT.md of a results folder again from
    /// its data files alone, without simulating (to check that the report follows from
    /// the files, or with a binary rebuilt after an edit of the report's template).
    Report {
        /// Results folder written by `reproduce`, e.g. results.
        dir: PathBuf,
    },
    /// Join the shard folders of one comparison into the files a single run writes.
    Merge {
        /// Shard folders written by `compare --shard K/N`.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Output folder.
        #[arg(long)]
        out_dir: PathBuf,
    },
}

/// The rig-variant study of `reproduce`.
#[derive(clap::Args, Debug, Clone)]
struct VariantArgs {
    /// Folder of the rig variant files (default: the variants study file's `rigs`).
    #[arg(long = "variants")]
    dir: Option<PathBuf>,
    /// GA seeds 0 to N-1 per paper scenario and rig variant (default: the variants
    /// study file's `seeds`).
    #[arg(long)]
    variant_seeds: Option<u64>,
    /// Skip the rig-variant study (quick runs).
    #[arg(long)]
    no_variants: bool,
}

fn run(cli: Cli) -> Result<(), CommandError> {
    match cli.command {
        Command::Simulate { rig, set, out } => {
            let o = app::simulate(&rig, &set, out.as_deref())?;
            if out.is_none() {
                std::io::stdout().write_all(&o.csv).map_err(|e| {
                    CommandError::Io(format!("cannot write to standard output: {e}"))
                })?;
            }
            eprintln!("{}", o.summary);
            Ok(())
        }
        Command::Synth {
            experiment,
            seed,
            set,
            out_dir,
        } => {
            let line = app::synth(&experiment, seed, &set, out_dir.as_deref(), true)?.line();
            eprintln!("{line}");
            Ok(())
        }
        Command::Reproduce {
            studies,
            experiments,
            out_dir,
            seeds,
            max_generations,
            landscape,
            variants: va,
            compare_seeds,
            compare_budget,
            no_four_bar,
        } => reproduce(ReproduceArgs {
            studies,
            experiments,
            out_dir,
            seeds,
            max_generations,
            landscape,
            va,
            compare_seeds,
            compare_budget,
            no_four_bar,
        }),
        Command::Compare {
            experiment,
            methods,
            budget,
            seeds,
            shard,
            out_dir,
            check,
        } => {
            if check {
                app::check_compare(
                    &experiment,
                    methods.as_deref(),
                    budget,
                    seeds,
                    shard.as_deref(),
                    out_dir.as_deref(),
                )?;
                eprintln!("compare: the experiment, methods, budget, seeds, shard and output folder are valid; nothing was run");
                return Ok(());
            }
            let o = app::compare(
                &experiment,
                methods.as_deref(),
                budget,
                seeds,
                shard.as_deref(),
                out_dir.as_deref(),
            )?;
            report_compare(&o);
            Ok(())
        }
        Command::Report { dir } => {
            let files = app::report(&dir)?;
            eprintln!(
                "{} and {} figures made from the data files of {}",
                files.report.display(),
                files.figures.len(),
                dir.display()
            );
            Ok(())
        }
        Command::Merge { dirs, out_dir } => {
            let o = app::merge(&dirs, &out_dir)?;
            eprintln!(
                "{} runs merged from {} shards -> {}",
                o.comparison.runs.len(),
                dirs.len(),
                o.dir.display()
            );
            Ok(())
        }
    }
}

/// One line on stderr about a finished `compare`.
fn report_compare(o: &app::CompareOutcome) {
    if let Some(t) = &o.timing {
        eprintln!(
            "{}: {} runs in {:.2} s ({:.2} s simulating on {} thread{}, overhead {:.1} %) -> {}",
            o.comparison.manifest.experiment,
            o.comparison.runs.len(),
            t.wall_s,
            t.simulation_s,
            t.threads,
            if t.threads == 1 { "" } else { "s" },
            100.0 * t.overhead_fraction,
            o.dir.display()
        );
    }
}

/// The arguments of `reproduce`, gathered for [`reproduce`].
struct ReproduceArgs {
    studies: PathBuf,
    experiments: Option<PathBuf>,
    out_dir: PathBuf,
    seeds: Option<u64>,
    max_generations: Option<usize>,
    landscape: Option<Vec<usize>>,
    va: VariantArgs,
    compare_seeds: Option<u64>,
    compare_budget: Option<u64>,
    no_four_bar: bool,
}

/// `flexcrank reproduce`: the study files, the command line's overrides, a progress bar,
/// [`app::reproduce`].
fn reproduce(a: ReproduceArgs) -> Result<(), CommandError> {
    app::refuse_overwriting(
        "--out-dir",
        &a.out_dir,
        &[("--studies".to_string(), a.studies.clone())],
    )?;
    let plan = StudyPlan::load(&a.studies).map_err(|e| CommandError::Input(e.to_string()))?;
    let experiments = a.experiments.unwrap_or(plan.scenarios.experiments.clone());
    let mut budget = plan.budget();
    budget.seeds = a.seeds.unwrap_or(budget.seeds);
    budget.max_generations = a.max_generations;
    if let Some(l) = &a.landscape {
        budget.landscape = (l[0], l[1]);
    }
    if let Some(c) = &mut budget.compare {
        c.seeds = a.compare_seeds.unwrap_or(c.seeds);
        c.budget = a.compare_budget.unwrap_or(c.budget);
    }
    let variant_plan = plan
        .variant_budget()
        .filter(|_| !a.va.no_variants)
        .map(|(dir, mut vb)| {
            vb.seeds = a.va.variant_seeds.unwrap_or(vb.seeds);
            vb.max_generations = a.max_generations;
            (a.va.dir.clone().unwrap_or(dir), vb)
        });
    let variant_study = variant_plan.as_ref().map(|(d, vb)| (d.as_path(), vb));
    let start = std::time::Instant::now();
    let progress = StudyBar::new(
        study::scenario_files(&experiments).map_or(0, |f| f.len()) as u64
            * budget.seeds.min(app::MAX_SEEDS),
    );
    let result = app::reproduce(
        &experiments,
        &a.out_dir,
        &budget,
        variant_study,
        plan.four_bar.as_deref().filter(|_| !a.no_four_bar),
        &progress,
    );
    progress.finish();
    result?;
    eprintln!(
        "[{:6.1} s] results written to {}",
        start.elapsed().as_secs_f64(),
        a.out_dir.display()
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
                "[{:6.1} s] robustness {}/{total}: {name} ({seeds} seeds)",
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
    fn stage(&self, name: &str) {
        match &self.bar {
            Some(b) => b.set_message(name.to_string()),
            None => eprintln!("[{:6.1} s] {name}", self.start.elapsed().as_secs_f64()),
        }
    }
    fn stage_done(&self, name: &str, seconds: f64) {
        let line = format!(
            "[{:6.1} s] {name}: {}",
            self.start.elapsed().as_secs_f64(),
            wall(seconds)
        );
        match &self.bar {
            Some(b) => b.println(line),
            None => eprintln!("{line}"),
        }
    }
}

/// A stage's wall time with the digits it needs (never "0.00 s" for a stage that ran).
fn wall(seconds: f64) -> String {
    if seconds >= 0.1 {
        format!("{seconds:.2} s")
    } else {
        format!("{:.2} ms", seconds * 1e3)
    }
}

/// A command-line argument clap refuses: one line (the error, its tip, where the usage
/// is), exit 2, like every other bad input; help and version print as clap has them.
fn argument_error(e: clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    if matches!(
        e.kind(),
        ErrorKind::DisplayHelp
            | ErrorKind::DisplayVersion
            | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
    ) {
        e.exit();
    }
    let text = e.render().to_string();
    let mut parts: Vec<&str> = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with("For more information"))
        .collect();
    let usage = parts.iter().position(|l| l.starts_with("Usage:"));
    let usage = usage.map(|i| parts.remove(i));
    let mut line = String::new();
    for p in parts {
        if !line.is_empty() {
            line.push_str(if line.ends_with(':') { " " } else { "; " });
        }
        line.push_str(p);
    }
    if let Some(u) = usage {
        line.push_str(&format!(" ({u}; --help for more)"));
    }
    eprintln!("{line}");
    ExitCode::from(2)
}

fn main() -> ExitCode {
    flexcrank::io::install_interrupt_handler();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => return argument_error(e),
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
