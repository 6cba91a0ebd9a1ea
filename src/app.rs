//! The command layer of `flexcrank simulate | synth | reproduce`, without the argument
//! parser: `main.rs` parses the arguments and calls these, and the fuzz and regression
//! tests call them in-process (same code path as the binary).
//!
//! Exit codes ([`CommandError::exit_code`]): 0 success; 2 bad input, which includes a
//! rig whose simulation fails its numerical health checks and an output path that is
//! unusable before the work starts; 1 an I/O failure while writing results. A failed
//! command writes nothing: outputs are checked before the work, written to temporary
//! names (files) or a staging folder (result folders), and swapped in at the end.

use crate::experiment::{
    results::output, studies::describe, studies::study, studies::synth, verdicts::variants,
    LoadedExperiment,
};
use crate::io::{self, Staging};
use crate::mechanism::health::{self, fmt_seconds, Output};
use crate::mechanism::AnyRig;
use crate::mechanism::Simulator;
use crate::rig::Rig;
use crate::solve::ga::{GenerationRecord, NoopObserver, Observer};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Why a command failed: one line, and the exit code.
#[derive(Debug, Error)]
pub enum CommandError {
    /// Bad input or input that cannot be simulated (exit 2).
    #[error("{0}")]
    Input(String),
    /// Results could not be written (exit 1).
    #[error("{0}")]
    Io(String),
}

impl CommandError {
    pub fn exit_code(&self) -> u8 {
        match self {
            CommandError::Input(_) => 2,
            CommandError::Io(_) => 1,
        }
    }
}

fn input(e: impl std::fmt::Display) -> CommandError {
    CommandError::Input(one_line(&e.to_string()))
}

fn io_fail(what: &str, e: impl std::fmt::Display) -> CommandError {
    CommandError::Io(one_line(&format!("{what}: {e}")))
}

/// Messages are one line: inner line breaks become "; ".
fn one_line(s: &str) -> String {
    s.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ")
}

/// What `simulate` produced.
#[derive(Debug, Clone)]
pub struct SimulateOutcome {
    /// The trajectory CSV (also written to `out` when given).
    pub csv: Vec<u8>,
    /// The summary line for stderr.
    pub summary: String,
}

/// `flexcrank simulate RIG [--set ...] [--out FILE]`.
pub fn simulate(
    rig: &Path,
    set: &[String],
    out: Option<&Path>,
) -> Result<SimulateOutcome, CommandError> {
    if let Some(path) = out {
        io::check_output_file(path).map_err(input)?;
        refuse_overwriting("--out", path, &[("rig".into(), rig.to_path_buf())])?;
    }
    if declares_four_bar(rig) {
        return simulate_four_bar(rig, set, out);
    }
    let rig = Rig::load(rig, set).map_err(input)?;
    let traj = simulate_rig(&rig)?;
    let csv = io::trajectory_csv(&rig, &traj);
    if let Some(path) = out {
        io::atomic_write(path, &csv)
            .map_err(|e| io_fail(&format!("cannot write {}", path.display()), e))?;
    }
    let summary = format!(
        "{} samples, {:?} formulation, {} rhs evaluations, max |phi| = {:.1e}, max |G v - nu| = {:.1e}",
        traj.samples.len(),
        traj.formulation,
        traj.stats.rhs_evaluations,
        traj.max_position_residual,
        traj.max_velocity_residual
    );
    Ok(SimulateOutcome { csv, summary })
}

/// Whether the rig file declares `mechanism = "four-bar"` (a file that cannot be read or
/// parsed is left to the slider crank's loader, which reports it as before).
fn declares_four_bar(rig: &Path) -> bool {
    // only a regular file is read (a FIFO would block); the rig's loader names the rest
    io::read_input_to_string("rig", rig, io::MAX_TOML_BYTES)
        .ok()
        .and_then(|text| text.parse::<toml::Table>().ok())
        .and_then(|t| t.get("mechanism")?.as_str().map(|m| m == "four-bar"))
        .unwrap_or(false)
}

/// `flexcrank simulate` of a four-bar rig (`mechanism::four_bar`): its trajectory CSV.
fn simulate_four_bar(
    rig: &Path,
    set: &[String],
    out: Option<&Path>,
) -> Result<SimulateOutcome, CommandError> {
    use crate::mechanism::four_bar::{simulate, FourBarRig};
    let rig = FourBarRig::load(rig, set).map_err(input)?;
    let traj = simulate(&rig).map_err(input)?;
    let csv = traj.to_csv();
    if let Some(path) = out {
        io::atomic_write(path, &csv)
            .map_err(|e| io_fail(&format!("cannot write {}", path.display()), e))?;
    }
    let summary = format!(
        "{} samples, four-bar ({} branch), {} rhs evaluations, {} projections, max |phi| = {:.1e}, max |G v - nu| = {:.1e}",
        traj.samples.len(),
        rig.initial.branch.name(),
        traj.stats.rhs_evaluations,
        traj.stats.projections,
        traj.max_position_residual,
        traj.max_velocity_residual
    );
    Ok(SimulateOutcome { csv, summary })
}

/// The trajectory of a loaded rig, after the health checks `simulate` makes (the
/// command's simulation, also called by the Python bindings).
pub fn simulate_rig(rig: &Rig) -> Result<crate::mechanism::Trajectory, CommandError> {
    health::check_run(rig, Output::Trajectory).map_err(input)?;
    Simulator::new(rig).run().map_err(input)
}

/// A command error from any displayable error: its message on one line (bad input).
pub fn input_error(e: impl std::fmt::Display) -> CommandError {
    input(e)
}

/// What `synth` produced.
#[derive(Debug, Clone)]
pub struct SynthOutcome {
    pub result: synth::SynthResult,
    pub summary: output::Summary,
    pub dir: PathBuf,
    pub wall_s: f64,
    pub name: String,
}

impl SynthOutcome {
    /// The line `flexcrank synth` prints on stderr.
    pub fn line(&self) -> String {
        format!(
            "{}, {:.2} s -> {}",
            self.summary.line(),
            self.wall_s,
            self.dir.display()
        )
    }
}

/// Estimated single-core time above which `synth` says how long it will take.
pub(crate) const ANNOUNCE_S: f64 = 60.0;

/// GA options that a `synth` of another method would not read: a `--set ga.*` other
/// than the population's size (its initial designs) and the penalty (every method's
/// failed designs) is refused rather than ignored. (The file's own `[ga]` stays: the
/// comparison's `ga-paper` runs read it.)
fn refuse_unread_ga(method: &str, set: &[String]) -> Result<(), CommandError> {
    const READ_BY_ALL: [&str; 2] = ["ga.population_size", "ga.penalty_cost"];
    if method == "ga-paper" {
        return Ok(());
    }
    let unread = set.iter().find(|s| {
        let key = s.split_once('=').map_or(s.as_str(), |(k, _)| k).trim();
        (key == "ga" || key.starts_with("ga.")) && !READ_BY_ALL.contains(&key)
    });
    match unread {
        Some(s) => Err(CommandError::Input(format!(
            "--set {s}: this experiment's method is {method}, which does not read it (only ga-paper runs the GA's options; ga.population_size and ga.penalty_cost are read by every method)"
        ))),
        None => Ok(()),
    }
}

/// `flexcrank synth EXPERIMENT [--seed N] [--set ...] [--out-dir DIR]`, the same for
/// every experiment: the experiment's method on its design, the description of the best
/// design, the result folder. The default folder is `results/synth/<name>` (the name is
/// checked to be a plain file name).
pub fn synth(
    experiment: &Path,
    seed: Option<u64>,
    set: &[String],
    out_dir: Option<&Path>,
    progress: bool,
) -> Result<SynthOutcome, CommandError> {
    if let Some(dir) = out_dir {
        io::check_output_dir(dir).map_err(input)?;
    }
    let exp = LoadedExperiment::load(experiment, set).map_err(input)?;
    let e = &exp.experiment;
    refuse_unread_ga(e.method(), set)?;
    let dir = out_dir.map_or_else(
        || PathBuf::from("results/synth").join(&e.name),
        Path::to_path_buf,
    );
    io::check_output_dir(&dir).map_err(input)?;
    refuse_overwriting("--out-dir", &dir, &experiment_inputs(&exp))?;
    let seed = seed.unwrap_or(e.seed);
    let start = std::time::Instant::now();
    let (rig, problem) = synth::problem_for(&exp).map_err(input)?;
    announce(&exp, &rig);
    let mut lines = Progress {
        name: e.name.clone(),
        generations: e.ga.generations,
        keys: e.keys().iter().map(|k| k.to_string()).collect(),
    };
    let mut quiet = NoopObserver;
    let observer: &mut dyn Observer = if progress { &mut lines } else { &mut quiet };
    let (result, summary) = synth_run(&exp, &rig, &problem, seed, observer)?;
    let timing = output::Timing {
        wall_s: start.elapsed().as_secs_f64(),
        threads: rayon::current_num_threads(),
    };
    let fail =
        |e: std::io::Error| io_fail(&format!("cannot write results into {}", dir.display()), e);
    let staging = Staging::begin(&dir).map_err(fail)?;
    output::write_all(staging.path(), &summary, &result, &timing).map_err(fail)?;
    staging.commit().map_err(fail)?;
    Ok(SynthOutcome {
        wall_s: timing.wall_s,
        name: e.name.clone(),
        result,
        summary,
        dir,
    })
}

/// The run of `synth` without its folder: the method with `seed` on the experiment's
/// problem, the description of the best design and what `summary.json` holds.
pub fn synth_run(
    exp: &LoadedExperiment,
    rig: &AnyRig,
    problem: &crate::identify::Identification,
    seed: u64,
    observer: &mut dyn Observer,
) -> Result<(synth::SynthResult, output::Summary), CommandError> {
    let result = synth::run_with(exp, rig, problem, seed, observer).map_err(input)?;
    let description = describe::describe(problem, result.best(), result.solution.cost);
    let summary = output::Summary::new(&exp.experiment, &result, description);
    Ok((result, summary))
}

/// One line per 10 % of the generations on stderr (GA runs).
pub(crate) struct Progress {
    pub name: String,
    pub generations: usize,
    /// The design keys.
    pub keys: Vec<String>,
}

impl Observer for Progress {
    fn on_generation(&mut self, g: &GenerationRecord) {
        let step = (self.generations / 10).max(1);
        if g.generation % step == 0 || g.generation == self.generations {
            let at: Vec<String> = self
                .keys
                .iter()
                .zip(&g.best_chromosome)
                .map(|(k, v)| match k.as_str() {
                    "crank.length" | "rod.length" => format!("{k} = {:.3} mm", v * 1e3),
                    _ => format!("{k} = {v:.6e}"),
                })
                .collect();
            eprintln!(
                "{}: generation {}/{} best error {:.4e} at {}",
                self.name,
                g.generation,
                self.generations,
                g.best,
                at.join(", ")
            );
        }
    }
}

/// Say on stderr how long a long run will take (estimate, single core).
fn announce(exp: &LoadedExperiment, rig: &AnyRig) {
    let per_eval = rig.estimate(Output::Response);
    if let Ok(est) = synth::check_budget(&exp.experiment, &per_eval) {
        if est.seconds > ANNOUNCE_S {
            eprintln!(
                "{}: estimated {} on one core",
                exp.experiment.name,
                fmt_seconds(est.seconds),
            );
        }
    }
}

/// Largest robustness study and landscape grid `reproduce` accepts (memory and time).
pub const MAX_SEEDS: u64 = 10_000;
pub const MAX_LANDSCAPE: usize = 2_000;

/// `flexcrank reproduce`: every scenario, the robustness study, the landscape, the
/// report; the whole folder is replaced at once.
pub fn reproduce(
    experiments: &Path,
    out_dir: &Path,
    budget: &study::Budget,
    variant_study: Option<(&Path, &variants::VariantBudget)>,
    four_bar_study: Option<&Path>,
    progress: &dyn study::StudyProgress,
) -> Result<study::Reproduction, CommandError> {
    let started = std::time::Instant::now();
    let (n1, n2) = budget.landscape;
    if !(1..=MAX_SEEDS).contains(&budget.seeds)
        || !(2..=MAX_LANDSCAPE).contains(&n1)
        || !(2..=MAX_LANDSCAPE).contains(&n2)
        || budget.max_generations == Some(0)
    {
        return Err(CommandError::Input(format!(
            "--seeds = {}, --landscape = {n1} {n2}, --max-generations = {:?}: seeds must lie in 1..={MAX_SEEDS}, generations be at least 1, landscape points in 2..={MAX_LANDSCAPE} per axis",
            budget.seeds, budget.max_generations
        )));
    }
    if let Some((dir, vb)) = variant_study {
        if !(1..=MAX_SEEDS).contains(&vb.seeds) {
            return Err(CommandError::Input(format!(
                "--variant-seeds = {}: must lie in 1..={MAX_SEEDS} (or use --no-variants)",
                vb.seeds
            )));
        }
        variants::load_variants(dir).map_err(input)?;
    }
    let plan = study::compare_plan(budget).map_err(input)?;
    io::check_output_dir(out_dir).map_err(input)?;
    let mut inputs = vec![("--experiments".to_string(), experiments.to_path_buf())];
    if let Some((dir, _)) = variant_study {
        inputs.push(("--variants".into(), dir.to_path_buf()));
    }
    if let Some(path) = four_bar_study {
        inputs.push(("four-bar study".into(), path.to_path_buf()));
    }
    for f in study::scenario_files(experiments).map_err(input)? {
        let exp = LoadedExperiment::load(&f, &[]).map_err(input)?;
        inputs.extend(experiment_inputs(&exp));
    }
    refuse_overwriting("--out-dir", out_dir, &inputs)?;
    if let Some(plan) = &plan {
        check_comparison_resources(experiments, budget, plan)?;
    }
    let rep = study::reproduce(experiments, budget, progress).map_err(input)?;
    let mut later: Vec<(String, f64)> = Vec::new();
    let mut variant_results = None;
    if let Some((dir, vb)) = variant_study {
        let clock = std::time::Instant::now();
        let mut known = variants::KnownRuns::of(&rep);
        // the matrix is decided by the reproduction's own thresholds
        let vb = variants::VariantBudget {
            claims: study::rules(budget).map_err(input)?.claims,
            ..*vb
        };
        let (vs, _) =
            variants::run_with(experiments, dir, &vb, &mut known, progress).map_err(input)?;
        for name in &vs.shared {
            eprintln!("[variant] {name}: every run shared with the main study (no new simulation)");
        }
        variant_results = Some(vs);
        later.push(("variants".into(), clock.elapsed().as_secs_f64()));
    }
    let mut four_bar = None;
    if let Some(path) = four_bar_study {
        progress.stage("four-bar");
        let clock = std::time::Instant::now();
        four_bar = Some(crate::experiment::studies::four_bar::run(path).map_err(input)?);
        let s = clock.elapsed().as_secs_f64();
        progress.stage_done("four-bar", s);
        later.push(("four-bar".into(), s));
    }
    let fail = |e: String| {
        CommandError::Io(one_line(&format!(
            "cannot write results into {}: {e}",
            out_dir.display()
        )))
    };
    let mut stage = |name: &str, f: &mut dyn FnMut() -> Result<(), CommandError>| {
        progress.stage(name);
        let clock = std::time::Instant::now();
        f()?;
        let s = clock.elapsed().as_secs_f64();
        progress.stage_done(name, s);
        later.push((name.to_string(), s));
        Ok::<(), CommandError>(())
    };
    let staging = Staging::begin(out_dir).map_err(|e| fail(e.to_string()))?;
    stage("writing the data", &mut || {
        output::write_reproduction(staging.path(), &rep).map_err(|e| fail(e.to_string()))?;
        if let Some(vs) = &variant_results {
            crate::experiment::results::write_variants(staging.path(), vs)
                .map_err(|e| fail(e.to_string()))?;
        }
        if let Some(r) = &four_bar {
            crate::experiment::studies::four_bar::write(staging.path(), r)
                .map_err(|e| fail(e.to_string()))?;
        }
        let beside: Vec<&str> = [
            variant_results.as_ref().map(|_| "variants"),
            four_bar.as_ref().map(|_| "four-bar"),
        ]
        .into_iter()
        .flatten()
        .collect();
        crate::experiment::results::write_index(staging.path(), &rep, &beside)
            .map_err(|e| fail(e.to_string()))
    })?;
    // the figures and the report are made from the files just written, and from nothing else
    stage("figures and report", &mut || {
        crate::report::render(staging.path())
            .map(|_| ())
            .map_err(|e| {
                CommandError::Io(one_line(&format!(
                    "cannot make the report from the files just written into {}: {e}",
                    out_dir.display()
                )))
            })
    })?;
    output::write_stage_timing(
        staging.path(),
        &rep,
        &later,
        started.elapsed().as_secs_f64(),
    )
    .map_err(|e| fail(e.to_string()))?;
    staging.commit().map_err(|e| fail(e.to_string()))?;
    Ok(rep)
}

/// The time and memory of `reproduce`'s optimiser comparison on each scenario it
/// compares, estimated without simulating (before any work).
fn check_comparison_resources(
    experiments: &Path,
    budget: &study::Budget,
    plan: &crate::experiment::compare::Plan,
) -> Result<(), CommandError> {
    let compared = budget.compare.iter().flat_map(|c| &c.scenarios);
    for f in study::scenario_files(experiments).map_err(input)? {
        let exp = LoadedExperiment::load(&f, &[]).map_err(input)?;
        if compared.clone().any(|s| *s == exp.experiment.name) {
            crate::experiment::compare::check_plan(&exp, plan).map_err(input)?;
        }
    }
    Ok(())
}

/// `flexcrank report DIR`: the figures, tables, `claims.json` and `REPORT.md` of a
/// results folder made again from its data files only; nothing is simulated. A missing
/// or broken data file is an input error naming it, and then nothing is written.
pub fn report(dir: &Path) -> Result<crate::report::ReportFiles, CommandError> {
    if !dir.is_dir() {
        return Err(CommandError::Input(format!(
            "{}: must be a results folder written by `flexcrank reproduce`",
            dir.display()
        )));
    }
    crate::report::render(dir).map_err(|e| match e {
        crate::report::ReportError::Results { .. }
        | crate::report::ReportError::InvalidData { .. } => {
            CommandError::Input(one_line(&e.to_string()))
        }
        other => CommandError::Io(one_line(&other.to_string())),
    })
}

/// What `compare` or `merge` produced.
#[derive(Debug)]
pub struct CompareOutcome {
    pub comparison: crate::experiment::compare::Comparison,
    pub timing: Option<crate::experiment::compare::CompareTiming>,
    pub dir: PathBuf,
}

/// `flexcrank compare EXPERIMENT [--methods ...] [--budget N] [--seeds N] [--shard K/N]
/// [--out-dir DIR]`: every argument is checked, and the output folder too,
/// before any simulation; the folder is replaced at once (staging folder).
pub fn compare(
    experiment: &Path,
    methods: Option<&str>,
    budget: u64,
    seeds: u64,
    shard: Option<&str>,
    out_dir: Option<&Path>,
) -> Result<CompareOutcome, CommandError> {
    use crate::experiment::compare;
    let (exp, plan, dir) = check_compare(experiment, methods, budget, seeds, shard, out_dir)?;
    let (comparison, timing) = compare::run(&exp, &plan).map_err(input)?;
    write_comparison(&comparison, Some(&timing), &dir)?;
    Ok(CompareOutcome {
        comparison,
        timing: Some(timing),
        dir,
    })
}

/// The comparison of `compare` without its folder (no shard): every check `compare`
/// makes before its first simulation, then the runs, with the hooks of
/// `crate::experiment::compare::run_watched`:
/// `on_run` after each run (on its worker thread), `stop` polled before every run and
/// every simulation (true: the runs end at once and the result is to be discarded).
pub fn compare_runs_watched(
    experiment: &Path,
    methods: Option<&str>,
    budget: u64,
    seeds: u64,
    on_run: &(dyn Fn(crate::experiment::compare::RunDone<'_>) + Sync),
    stop: &(dyn Fn() -> bool + Sync),
) -> Result<crate::experiment::compare::Comparison, CommandError> {
    use crate::experiment::compare;
    let plan = compare::Plan::new(methods, budget, seeds, None).map_err(input)?;
    let exp = LoadedExperiment::load(experiment, &[]).map_err(input)?;
    compare::check_plan(&exp, &plan).map_err(input)?;
    let (comparison, _) = compare::run_watched(&exp, &plan, on_run, stop).map_err(input)?;
    Ok(comparison)
}

/// `flexcrank compare ... --check`: every check `compare` makes before its first
/// simulation (the experiment, the methods, budget, seeds and shard, the output folder),
/// and nothing else; the experiment, the plan and the output folder.
pub fn check_compare(
    experiment: &Path,
    methods: Option<&str>,
    budget: u64,
    seeds: u64,
    shard: Option<&str>,
    out_dir: Option<&Path>,
) -> Result<(LoadedExperiment, crate::experiment::compare::Plan, PathBuf), CommandError> {
    let plan =
        crate::experiment::compare::Plan::new(methods, budget, seeds, shard).map_err(input)?;
    if let Some(dir) = out_dir {
        io::check_output_dir(dir).map_err(input)?;
    }
    let exp = LoadedExperiment::load(experiment, &[]).map_err(input)?;
    let dir = out_dir.map_or_else(
        || PathBuf::from(COMPARE_DIR).join(&exp.experiment.name),
        Path::to_path_buf,
    );
    io::check_output_dir(&dir).map_err(input)?;
    refuse_overwriting("--out-dir", &dir, &experiment_inputs(&exp))?;
    crate::experiment::compare::check_plan(&exp, &plan).map_err(input)?;
    Ok((exp, plan, dir))
}

/// Default folder of `compare` (`<folder>/<experiment name>`): apart from what
/// `reproduce` writes (its `compare/` inside its own folder), so that no command's
/// default output replaces another's.
pub const COMPARE_DIR: &str = "results/comparisons";

/// `flexcrank merge DIR... --out-dir DIR`: join the shards of one comparison. The output
/// folder may be none of the inputs, nor hold one (the swap would replace it).
pub fn merge(dirs: &[PathBuf], out_dir: &Path) -> Result<CompareOutcome, CommandError> {
    use crate::experiment::compare;
    io::check_output_dir(out_dir).map_err(input)?;
    let out = absolute(out_dir);
    for d in dirs {
        let d_abs = absolute(d);
        if d_abs.starts_with(&out) || out.starts_with(&d_abs) {
            return Err(CommandError::Input(format!(
                "--out-dir = {}: must be none of the shard folders and hold none of them ({} is one)",
                out_dir.display(),
                d.display()
            )));
        }
    }
    let refs: Vec<&Path> = dirs.iter().map(PathBuf::as_path).collect();
    let comparison = compare::merge(&refs).map_err(input)?;
    write_comparison(&comparison, None, out_dir)?;
    Ok(CompareOutcome {
        comparison,
        timing: None,
        dir: out_dir.to_path_buf(),
    })
}

/// The files an experiment's run reads: the experiment file, its rig file and its CSV
/// target (for `kind = "csv"`), each with the field that names it.
pub(crate) fn experiment_inputs(exp: &LoadedExperiment) -> Vec<(String, PathBuf)> {
    let mut out = vec![
        ("experiment".to_string(), exp.path.clone()),
        ("rig".to_string(), exp.rig_path()),
    ];
    if let Some(t) = &exp.experiment.target {
        if let Some(p) = &t.path {
            let dir = exp.path.parent().unwrap_or(Path::new("."));
            out.push(("target.path".to_string(), dir.join(p)));
        }
    }
    out
}

/// Refuse an output (`option` = `--out` for a file, `--out-dir` for a folder, which is
/// replaced as a whole) that is, or holds, one of the files or folders the command reads
/// (`inputs`: the field naming each, its path): symlinks are followed and a hard link to
/// an input counts as the input. Checked before any work.
pub fn refuse_overwriting(
    option: &str,
    out: &Path,
    inputs: &[(String, PathBuf)],
) -> Result<(), CommandError> {
    let out_abs = absolute(out);
    for (field, p) in inputs {
        if absolute(p).starts_with(&out_abs) || same_file(out, p) {
            let what = if out_abs.is_dir() || option == "--out-dir" {
                "holds"
            } else {
                "is"
            };
            return Err(CommandError::Input(format!(
                "{option} {}: {what} {field} = {}, which this run reads, and the results would replace it; write them elsewhere",
                out.display(),
                p.display()
            )));
        }
    }
    Ok(())
}

/// Whether two existing paths are the same file (same device and inode: a hard link or
/// a symlink to it too).
fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let (Ok(x), Ok(y)) = (std::fs::metadata(a), std::fs::metadata(b)) {
            return x.dev() == y.dev() && x.ino() == y.ino();
        }
    }
    let _ = (a, b);
    false
}

/// `path` made absolute and resolved as far as it exists (symlinks followed), for
/// comparing folders.
fn absolute(path: &Path) -> PathBuf {
    let abs = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    let mut existing = abs.clone();
    let mut rest = Vec::new();
    while !existing.exists() {
        match (existing.parent(), existing.file_name()) {
            (Some(p), Some(n)) => {
                rest.push(n.to_os_string());
                existing = p.to_path_buf();
            }
            _ => return abs,
        }
    }
    let mut out = existing.canonicalize().unwrap_or(existing);
    for n in rest.iter().rev() {
        out.push(n);
    }
    out
}

fn write_comparison(
    comparison: &crate::experiment::compare::Comparison,
    timing: Option<&crate::experiment::compare::CompareTiming>,
    dir: &Path,
) -> Result<(), CommandError> {
    let fail = |e: String| io_fail(&format!("cannot write results into {}", dir.display()), e);
    let mut staging = Staging::begin(dir).map_err(|e| fail(e.to_string()))?;
    staging.owns("timing.json");
    comparison
        .write(staging.path(), timing)
        .map_err(|e| fail(e.to_string()))?;
    staging.commit().map_err(|e| fail(e.to_string()))?;
    Ok(())
}
