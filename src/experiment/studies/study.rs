//! Studies over the paper scenarios: each experiment's own seeded run, a
//! robustness study over seeds 0..N, our error at the paper's reported designs, the
//! initial-population diagnostics, and the error landscape over the enlarged interval.
//!
//! Everything here is deterministic for a given budget; wall-clock times are kept in
//! separate fields that never reach snapshot or result files other than `timing.json`.

use crate::experiment::compare::{Comparison, Plan};
use crate::experiment::file::plan::{LocalMinimaStudy, Rules};
use crate::experiment::file::study_file::LoadedStudy;
use crate::experiment::results::file_error;
use crate::experiment::studies::describe::{self, Description};
use crate::experiment::studies::identification_report::{self, IdentificationStudy};
use crate::experiment::studies::runs;
use crate::experiment::studies::stats::{median, quantile};
use crate::experiment::studies::synth::{self, SynthResult};
use crate::experiment::{Experiment, ExperimentError, LoadedExperiment};
use crate::identify::Identification;
use crate::problem::{evaluate_all, Problem, Want};
use crate::rig::fmt_num;
use crate::solve::ga::{GaResult, NoopObserver};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// How much work a reproduction does, as the study files declare it
/// ([`crate::experiment::file::plan::StudyPlan::budget`]), with the command line's overrides.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Budget {
    /// Seeds 0..seeds for the robustness study.
    pub seeds: u64,
    /// Cap on every experiment's generations; `None` runs them as written.
    pub max_generations: Option<usize>,
    /// Landscape grid points per axis.
    pub landscape: (usize, usize),
    /// The scenario whose box and target the landscape maps.
    #[serde(skip)]
    pub landscape_scenario: String,
    /// The scenario whose robustness runs give the local ends drawn on the map.
    #[serde(skip)]
    pub paths_scenario: String,
    /// The optimiser comparison (none: not run).
    #[serde(skip)]
    pub compare: Option<CompareBudget>,
    /// The identification study file (none: not run).
    #[serde(skip)]
    pub identification: Option<PathBuf>,
    /// The verdict rules and the local-minima runs of the study files (`reproduce`
    /// needs them; stored in `reproduction.json` beside the budget).
    #[serde(skip)]
    pub rules: Option<Rules>,
}

/// The optimiser comparison inside `reproduce`: the scenarios, the problem instances
/// (seeds 0..N-1) per method and the simulations per run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CompareBudget {
    pub seeds: u64,
    pub budget: u64,
    pub scenarios: Vec<String>,
}

/// The success limit (mm) of the scenarios' robustness runs: the one tolerance every
/// design variable of every scenario declares (the paper's form sets 1 mm), since the
/// report draws one success line and states one rule. `Err` names the first scenario
/// and variable that differ; NaN for no scenarios.
pub(crate) fn success_mm<'a>(
    scenarios: impl IntoIterator<Item = &'a Experiment>,
) -> Result<f64, ExperimentError> {
    let mut common: Option<(f64, String)> = None;
    for e in scenarios {
        for (d, t) in e.design.iter().zip(e.tolerances()) {
            match &common {
                None => common = Some((t, format!("{} {}", e.name, d.key))),
                Some((c, first)) if c.to_bits() != t.to_bits() => {
                    return Err(crate::experiment::invalid(
                        &format!("{}: design tolerance ({})", e.name, d.key),
                        fmt_num(t),
                        &format!(
                            "the scenarios share one success tolerance (that of {first}: {})",
                            fmt_num(*c)
                        ),
                    ))
                }
                Some(_) => {}
            }
        }
    }
    Ok(common.map_or(f64::NAN, |(t, _)| t * 1e3))
}

/// Largest length deviation max(|l1 - l1_ref|, |l2 - l2_ref|) (mm) of a design from the
/// reference (mm); NaN if either length is NaN.
pub(crate) fn deviation_mm(l_mm: [f64; 2], reference_mm: [f64; 2]) -> f64 {
    let d = [
        (l_mm[0] - reference_mm[0]).abs(),
        (l_mm[1] - reference_mm[1]).abs(),
    ];
    if d[0].is_nan() || d[1].is_nan() {
        f64::NAN
    } else {
        d[0].max(d[1])
    }
}

/// Fraction of runs that succeed ([`Experiment::is_success`]); 0 for no runs.
pub(crate) fn success_fraction(runs: &[SeedOutcome]) -> f64 {
    runs.iter().filter(|r| r.success).count() as f64 / runs.len().max(1) as f64
}

/// One robustness run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SeedOutcome {
    pub seed: u64,
    pub best_l1_mm: f64,
    pub best_l2_mm: f64,
    pub best_error_m: f64,
    pub convergence_generation: usize,
    pub evaluations: u64,
    /// Every design variable within its tolerance of the reference
    /// ([`Experiment::is_success`]; both lengths within 1 mm for the paper's form).
    pub success: bool,
}

/// Where the paper's reported design stands under our model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PaperDesignCheck {
    /// Our eq. 7 error at the paper's reported (l1, l2), in m.
    #[serde(deserialize_with = "crate::io::nan::f64")]
    pub our_error_m: f64,
    /// Index (0-based) of the initial chromosome nearest to the paper's design.
    pub nearest_initial: usize,
    /// Its distance from the paper's design (mm, Euclidean in (l1, l2)).
    #[serde(deserialize_with = "crate::io::nan::f64")]
    pub nearest_distance_mm: f64,
    /// Our error of the best chromosome of the initial population (m).
    #[serde(deserialize_with = "crate::io::nan::f64")]
    pub best_initial_error_m: f64,
    /// Index of that chromosome.
    pub best_initial: usize,
}

/// Everything computed for one scenario.
#[derive(Debug, Clone)]
pub struct ScenarioOutcome {
    pub path: PathBuf,
    pub experiment: Experiment,
    /// The run with the experiment file's own seed.
    pub seeded: SynthResult,
    /// What can be said of its best design (`summary.json`).
    pub description: Description,
    /// The scenario's identification problem.
    pub problem: Identification,
    pub robustness: Vec<SeedOutcome>,
    pub paper_check: Option<PaperDesignCheck>,
    /// Our response w_mid(t) (m) at the paper's reported design, at the seeded run's
    /// sample times (None without a paper design or if it cannot be simulated).
    pub paper_response: Option<Vec<f64>>,
    /// Wall time of the seeded run and of the robustness study (s); reports only.
    pub wall_seeded_s: f64,
    pub wall_robustness_s: f64,
}

/// Error landscape on a regular grid (paper eq. 7 over eq. 8's box).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Landscape {
    pub l1_mm: Vec<f64>,
    pub l2_mm: Vec<f64>,
    /// `error_m[i2 * l1_mm.len() + i1]`; NaN where the design cannot be simulated.
    pub error_m: Vec<f64>,
}

/// `exp` with its generations capped at `max_generations` (as [`Budget::max_generations`]).
pub(crate) fn capped(
    mut exp: LoadedExperiment,
    max_generations: Option<usize>,
) -> LoadedExperiment {
    if let Some(cap) = max_generations {
        exp.experiment.ga.generations = exp.experiment.ga.generations.min(cap);
    }
    exp
}

pub(super) fn seed_outcome(seed: u64, exp: &Experiment, ga: &GaResult) -> SeedOutcome {
    let b = &ga.best_chromosome;
    let (l1, l2) = (b[0] * 1e3, b[1] * 1e3);
    SeedOutcome {
        seed,
        best_l1_mm: l1,
        best_l2_mm: l2,
        best_error_m: ga.best_cost,
        convergence_generation: ga.convergence_generation,
        evaluations: ga.totals.evaluations,
        success: exp.is_success(b),
    }
}

/// The index and value of the first least value below infinity ((0, infinity) if none).
fn least(values: impl IntoIterator<Item = f64>) -> (usize, f64) {
    (values.into_iter().enumerate()).fold(
        (0, f64::INFINITY),
        |a, (i, v)| if v < a.1 { (i, v) } else { a },
    )
}

/// The cost of `problem` at each of `designs` (in one batch over the worker threads),
/// `failed` where the design cannot be simulated.
pub(crate) fn costs<P: Problem + ?Sized>(
    problem: &P,
    designs: &[impl AsRef<[f64]>],
    failed: f64,
) -> Vec<f64> {
    let xs: Vec<&[f64]> = designs.iter().map(AsRef::as_ref).collect();
    evaluate_all(problem, &xs, Want::Cost)
        .into_iter()
        .map(|e| e.map_or(failed, |e| e.cost))
        .collect()
}

/// Our view of the paper's reported design for a scenario.
pub(crate) fn paper_check(exp: &Experiment, problem: &Identification) -> Option<PaperDesignCheck> {
    let paper = exp.paper.as_ref()?;
    let initial = exp.initial_chromosomes()?;
    let x = [paper.l1_mm * 1e-3, paper.l2_mm * 1e-3];
    let dist = |c: &Vec<f64>| ((c[0] - x[0]).powi(2) + (c[1] - x[1]).powi(2)).sqrt() * 1e3;
    let (nearest, nearest_distance_mm) = least(initial.iter().map(dist));
    let (best_initial, best_initial_error_m) = least(costs(problem, &initial, f64::INFINITY));
    Some(PaperDesignCheck {
        our_error_m: problem.cost(&x).unwrap_or(f64::NAN),
        nearest_initial: nearest,
        nearest_distance_mm,
        best_initial_error_m,
        best_initial,
    })
}

/// Progress of a reproduction (called from worker threads; never affects results).
pub trait StudyProgress: Sync {
    /// Robustness group `index` of `total` starts (scenarios sharing runs, named by
    /// `name`), with `seeds` runs.
    fn scenario(&self, _name: &str, _index: usize, _total: usize, _seeds: u64) {}
    /// One robustness run finished.
    fn seed_done(&self) {}
    /// A later stage starts (the landscape, the identification studies, ...).
    fn stage(&self, _name: &str) {}
    /// A stage ended after `seconds` of wall time.
    fn stage_done(&self, _name: &str, _seconds: f64) {}
}

/// No progress reporting.
pub struct Silent;
impl StudyProgress for Silent {}

fn load_scenario(path: &Path, budget: &Budget) -> Result<runs::Loaded, ExperimentError> {
    let loaded = runs::load(capped(
        LoadedExperiment::load(path, &[])?,
        budget.max_generations,
    ))?;
    crate::mechanism::any::expect(
        &loaded.1,
        crate::mechanism::any::SLIDER_CRANK,
        "a scenario of the reproduction identifies the paper's slider crank",
    )?;
    Ok(loaded)
}

/// The seeded run and the paper-design checks of a scenario whose robustness runs are done.
fn finish_scenario(
    (exp, rig, problem): runs::Loaded,
    robustness: Vec<SeedOutcome>,
    wall_robustness_s: f64,
) -> Result<ScenarioOutcome, ExperimentError> {
    let start = Instant::now();
    let seeded = synth::run_with(&exp, &rig, &problem, exp.experiment.seed, &mut NoopObserver)?;
    if seeded.solution.ga.is_none() {
        return Err(crate::experiment::invalid(
            "optimizer.method",
            seeded.solution.method.clone(),
            "a scenario of the reproduction runs the paper's GA (ga-paper)",
        ));
    }
    let description = describe::describe(&problem, seeded.best(), seeded.solution.cost);
    let wall_seeded_s = start.elapsed().as_secs_f64();
    let paper_response = exp
        .experiment
        .paper
        .as_ref()
        .and_then(|p| problem.response(&[p.l1_mm * 1e-3, p.l2_mm * 1e-3]).ok())
        .and_then(|mut r| r.pop());
    Ok(ScenarioOutcome {
        path: exp.path.clone(),
        paper_check: paper_check(&exp.experiment, &problem),
        paper_response,
        experiment: exp.experiment,
        seeded,
        description,
        problem,
        robustness,
        wall_seeded_s,
        wall_robustness_s,
    })
}

/// Error landscape of `problem` (a paper design) on an n1 x n2 grid over its bounds.
pub(crate) fn landscape(problem: &Identification, (n1, n2): (usize, usize)) -> Landscape {
    let b = problem.bounds();
    let mm = |x: Vec<f64>| -> Vec<f64> { x.iter().map(|v| v * 1e3).collect() };
    let (l1_mm, l2_mm) = (mm(b[0].grid(n1)), mm(b[1].grid(n2)));
    let cells: Vec<[f64; 2]> = (0..n1 * n2)
        .map(|k| [l1_mm[k % n1] * 1e-3, l2_mm[k / n1] * 1e-3])
        .collect();
    Landscape {
        error_m: costs(problem, &cells, f64::NAN),
        l1_mm,
        l2_mm,
    }
}

/// Robustness statistics of one scenario over its seeds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobustnessSummary {
    pub seeds: usize,
    pub median_error_m: f64,
    pub q1_error_m: f64,
    pub q3_error_m: f64,
    /// Fraction of runs that succeed (every design variable within its tolerance of the
    /// reference; both lengths within 1 mm in the paper's form).
    pub success_fraction: f64,
    pub median_convergence_generation: f64,
    pub median_evaluations: f64,
}

impl RobustnessSummary {
    pub fn new(runs: &[SeedOutcome]) -> Self {
        let mut err: Vec<f64> = runs.iter().map(|r| r.best_error_m).collect();
        err.sort_by(f64::total_cmp);
        let median = |f: fn(&SeedOutcome) -> f64| median(&runs.iter().map(f).collect::<Vec<_>>());
        Self {
            seeds: runs.len(),
            median_error_m: quantile(&err, 0.5),
            q1_error_m: quantile(&err, 0.25),
            q3_error_m: quantile(&err, 0.75),
            success_fraction: success_fraction(runs),
            median_convergence_generation: median(|r| r.convergence_generation as f64),
            median_evaluations: median(|r| r.evaluations as f64),
        }
    }
}

/// The whole reproduction: every scenario, the landscape, the target.
#[derive(Debug, Clone)]
pub struct Reproduction {
    pub budget: Budget,
    /// Every scenario, in report order ([`scenario_files`]).
    pub scenarios: Vec<ScenarioOutcome>,
    /// Landscape over the enlarged interval of the first enlarged scenario.
    pub landscape: Landscape,
    /// Wall time of the landscape (s); timing only.
    pub landscape_s: f64,
    /// Sample times (s) and target response w_mid (m) of the reference design (Fig. 2).
    pub times: Vec<f64>,
    pub target: Vec<f64>,
    /// The optimiser comparison on each family's 10-chromosome 50-generation paper scenario.
    pub comparisons: Vec<FamilyComparison>,
    /// Local minima the local methods find from each initial chromosome of the largest
    /// enlarged paper population (Table II), drawn on the landscape.
    pub local_minima: Vec<LocalMinimum>,
    pub wall_total_s: f64,
    /// Wall time of each stage, in order (robustness, landscape, identification,
    /// comparison, local minima), s.
    pub stage_s: Vec<(String, f64)>,
    /// The identification studies (`None` without `../rigs/paper-rig.toml` and
    /// `../../golden/peer` next to the experiments folder).
    pub identification: Option<IdentificationStudy>,
}

/// Where a local method ends from one initial chromosome.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LocalMinimum {
    pub method: String,
    /// 1-based chromosome number (C1, C2, ...).
    pub chromosome: usize,
    pub l1_mm: f64,
    pub l2_mm: f64,
    pub error_m: f64,
}

/// Run each method of `study` from each initial chromosome of `s` alone.
fn local_minima(s: &ScenarioOutcome, study: &LocalMinimaStudy) -> Vec<LocalMinimum> {
    let e = &s.experiment;
    let Some(initial) = e.initial_chromosomes() else {
        return Vec::new();
    };
    let problem = &s.problem;
    let tasks: Vec<(&str, usize)> = study
        .methods
        .iter()
        .flat_map(|m| (0..initial.len()).map(move |k| (m.as_str(), k)))
        .collect();
    tasks
        .par_iter()
        .filter_map(|&(name, k)| {
            let m = crate::solve::METHODS.iter().find(|m| m.name == name)?;
            let start = vec![initial[k].clone()];
            let setup = crate::solve::Setup::new(&e.bounds(), start, e.seed, e.ga.clone());
            let out = crate::solve::run_method(
                m,
                problem,
                &setup,
                study.budget,
                &mut crate::solve::Silent,
            );
            let (x, cost) = out.best?;
            Some(LocalMinimum {
                method: name.to_string(),
                chromosome: k + 1,
                l1_mm: x[0] * 1e3,
                l2_mm: x[1] * 1e3,
                error_m: cost,
            })
        })
        .collect()
}

/// One problem of the optimiser comparison.
#[derive(Debug, Clone)]
pub struct FamilyComparison {
    pub family: crate::experiment::file::meta::Family,
    /// Index into [`Reproduction::scenarios`] of the scenario compared on.
    pub scenario: usize,
    pub comparison: Comparison,
    pub wall_s: f64,
}

/// The comparison's plan from `reproduce`'s options (named as `reproduce` spells them);
/// none without a comparison study.
pub(crate) fn compare_plan(budget: &Budget) -> Result<Option<Plan>, ExperimentError> {
    (budget.compare.as_ref())
        .map(|c| Plan::reproduce(c.budget, c.seeds))
        .transpose()
}

/// The scenarios at `compared` (indices into `scenarios`, in the order of the comparison
/// study), each compared with every method at `budget.compare`.
fn comparisons(
    scenarios: &[ScenarioOutcome],
    files: &[PathBuf],
    compared: &[usize],
    budget: &Budget,
) -> Result<Vec<FamilyComparison>, ExperimentError> {
    let Some(plan) = compare_plan(budget)? else {
        return Ok(Vec::new());
    };
    (compared.iter())
        .map(|&i| {
            let e = &scenarios[i].experiment;
            let family = (e.meta.as_ref().map(|m| m.family)).ok_or_else(|| {
                crate::experiment::invalid("comparison: scenarios", &e.name, "needs a [meta] table")
            })?;
            let exp = LoadedExperiment::load(&files[i], &[])?;
            let (comparison, timing) = crate::experiment::compare::run(&exp, &plan)?;
            Ok(FamilyComparison {
                family,
                scenario: i,
                comparison,
                wall_s: timing.wall_s,
            })
        })
        .collect()
}

/// The `*.toml` entries of `dir`, sorted by name; one that is not a regular file is
/// refused when it is read, not skipped.
pub(crate) fn toml_files(dir: &Path) -> Result<Vec<PathBuf>, ExperimentError> {
    let entries = std::fs::read_dir(dir).map_err(|e| file_error(dir, e))?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    Ok(files)
}

/// Every experiment file of `experiments_dir` and its `variants/` folder (if present), in
/// report order (`Meta::order_key`, then name). Every
/// file needs a valid `[meta]` table; names must be unique.
pub fn scenario_files(experiments_dir: &Path) -> Result<Vec<PathBuf>, ExperimentError> {
    let mut files = toml_files(experiments_dir)?;
    let variants = experiments_dir.join("variants");
    if variants.is_dir() {
        files.extend(toml_files(&variants)?);
    }
    let mut keyed = Vec::new();
    for f in files {
        let exp = LoadedExperiment::load(&f, &[])?.experiment;
        let meta = crate::experiment::file::meta::required(&exp).map_err(|e| file_error(&f, e))?;
        keyed.push((meta.order_key(), exp.name.clone(), f, exp));
    }
    keyed.sort_by(|a, b| (&a.0, &a.1, &a.2).cmp(&(&b.0, &b.1, &b.2)));
    success_mm(keyed.iter().map(|k| &k.3))?;
    if let Some(w) = keyed.windows(2).find(|w| w[0].1 == w[1].1) {
        return Err(crate::experiment::invalid(
            "name",
            &w[0].1,
            "two experiment files use the same scenario name",
        ));
    }
    Ok(keyed.into_iter().map(|(_, _, f, _)| f).collect())
}

/// Run every scenario under `experiments_dir`, their robustness study, the landscape of
/// `budget.landscape_scenario`, the comparison and the identification studies.
pub fn reproduce(
    experiments_dir: &Path,
    budget: &Budget,
    progress: &dyn StudyProgress,
) -> Result<Reproduction, ExperimentError> {
    let start = Instant::now();
    let files = scenario_files(experiments_dir)?;
    let loaded: Vec<runs::Loaded> = files
        .iter()
        .map(|f| load_scenario(f, budget))
        .collect::<Result<_, _>>()?;
    // every scenario the study files name exists (checked before any work)
    let names: Vec<&str> = (loaded.iter())
        .map(|l| l.0.experiment.name.as_str())
        .collect();
    let pick = |field: &str, name: &str| {
        let rule = format!(
            "must name a scenario of the reproduction: {}",
            names.join(", ")
        );
        (names.iter().position(|n| *n == name))
            .ok_or_else(|| crate::experiment::invalid(field, name, &rule))
    };
    let mapped = pick("landscape: scenario", &budget.landscape_scenario)?;
    let paths = pick("landscape: paths", &budget.paths_scenario)?;
    let compared = (budget.compare.iter().flat_map(|c| &c.scenarios))
        .map(|c| pick("comparison: scenarios", c))
        .collect::<Result<Vec<_>, _>>()?;
    let rules = rules(budget)?;
    rules.check(Path::new("budget.rules"))?;
    if budget.compare.is_some() && rules.cheapest.is_none() {
        return Err(crate::experiment::invalid(
            "budget.rules.cheapest",
            "(none)",
            "the optimiser comparison needs the rule of its cheapest method ([cheapest] of the comparison study)",
        ));
    }
    let mut stage_s = Vec::new();
    let mut clock = Instant::now();
    let mut done = |name: &str| {
        let s = clock.elapsed().as_secs_f64();
        progress.stage_done(name, s);
        stage_s.push((name.to_string(), s));
        clock = Instant::now();
    };
    let robustness = runs::robustness(&loaded.iter().collect::<Vec<_>>(), budget.seeds, progress)?;
    let mut scenarios = Vec::new();
    for (l, (runs, wall)) in loaded.into_iter().zip(robustness) {
        scenarios.push(finish_scenario(l, runs, wall)?);
    }
    done("robustness");
    progress.stage("landscape");
    let mapped = &scenarios[mapped];
    let landscape_clock = Instant::now();
    let landscape = landscape(&mapped.problem, budget.landscape);
    let landscape_s = landscape_clock.elapsed().as_secs_f64();
    let (times, target) = (mapped.seeded.times.clone(), mapped.seeded.target[0].clone());
    done("landscape");
    progress.stage("identification studies");
    let identification = identification(budget.identification.as_deref())?;
    done("identification studies");
    progress.stage("optimiser comparison");
    let comparisons = comparisons(&scenarios, &files, &compared, budget)?;
    done("optimiser comparison");
    progress.stage("local minima");
    let local_minima = local_minima(&scenarios[paths], &rules.local_minima);
    done("local minima");
    Ok(Reproduction {
        budget: budget.clone(),
        scenarios,
        landscape,
        landscape_s,
        times,
        target,
        comparisons,
        local_minima,
        wall_total_s: start.elapsed().as_secs_f64(),
        stage_s,
        identification,
    })
}

/// The study files' rules in `budget` (a budget made by
/// [`crate::experiment::file::plan::StudyPlan::budget`] has them).
pub(crate) fn rules(budget: &Budget) -> Result<&Rules, ExperimentError> {
    budget.rules.as_ref().ok_or_else(|| {
        crate::experiment::invalid(
            "budget.rules",
            "(none)",
            "a reproduction needs the rules of its study files (StudyPlan::budget)",
        )
    })
}

/// The identification studies declared by the study file `path` (none without it).
fn identification(path: Option<&Path>) -> Result<Option<IdentificationStudy>, ExperimentError> {
    let Some(loaded) = path.map(LoadedStudy::load).transpose()? else {
        return Ok(None);
    };
    let rig = crate::rig::Rig::load(&loaded.rig_path(), &[])?;
    Ok(Some(identification_report::study(
        &rig,
        &loaded.study,
        &loaded.peer_dir(),
    )?))
}
