//! The reproduction as its result files hold it: [`Results::load`] reads the folder that
//! `reproduce` wrote (`results/` by default) and nothing else, so every number of the
//! report and of its figures comes from a file a reader can open.
//!
//! | file | what |
//! |---|---|
//! | `reproduction.json` (`Index`) | the budget, the verdict rules of the study files, the scenarios in report order with their `[meta]`, the landscape's scenario, the compared scenarios, the local ends from the Table II chromosomes, where the paper's designs stand |
//! | `scenarios/<name>/summary.json`, `history.csv`, `response.csv` | each scenario's seeded run (the files `synth` writes) |
//! | `robustness/<name>.csv` | its runs over the seeds |
//! | `paper-designs/<name>.csv` | our response (t, w_mid) at the paper's reported design |
//! | `landscape.csv` | the error map |
//! | `compare/<name>/` | the optimiser comparison (read as `merge` reads a shard) |
//! | `identification/summary.json`, `variants/summary.json`, `four-bar/summary.json` | the studies beyond the paper |
//!
//! [`output`] writes the files of a synthesis run (`synth` and each scenario);
//! [`write_index`] the files of this list that only `reproduce` has. Numbers are
//! written in their shortest round-trip form, so a loaded value has the bits of the
//! computed one.

pub mod output;
pub(crate) mod table;

use crate::experiment::compare::Comparison;
use crate::experiment::file::meta::{Family, Kind, Meta};
use crate::experiment::file::paper_form::PaperForm;
use crate::experiment::file::plan::Rules;
use crate::experiment::studies::four_bar::FourBarResults;
use crate::experiment::studies::identification_report::IdentificationStudy;
use crate::experiment::studies::study::{
    Budget, Landscape, LocalMinimum, PaperDesignCheck, Reproduction, SeedOutcome,
};
use crate::experiment::verdicts::variants::VariantStudy;
use crate::experiment::{Experiment, ExperimentError};
use crate::io::atomic_write;
use crate::mechanism::AnyRig;
use crate::solve::ga::{GaResult, GenerationRecord, Totals};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::path::Path;
use table::Table;

/// `reproduction.json`: what the reproduction's other files do not say.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct Index {
    pub budget: Budget,
    /// The verdict rules and the local-minima runs, as the study files declare them.
    pub rules: Rules,
    /// The scenario whose box and target the landscape maps.
    pub landscape_scenario: String,
    /// Every scenario in report order.
    pub scenarios: Vec<IndexedScenario>,
    /// The scenarios of the optimiser comparison, in order (`compare/<name>/`).
    pub compared: Vec<String>,
    /// Where the local methods end from each initial chromosome of the largest enlarged
    /// population.
    pub local_minima: Vec<LocalMinimum>,
    /// The studies beyond the paper written beside ([`STUDIES`]): their files must be
    /// there.
    pub studies: Vec<String>,
}

/// The studies beyond the paper whose summary a results folder may hold, and the file.
pub(crate) const STUDIES: [(&str, &str); 3] = [
    ("identification", "identification/summary.json"),
    ("variants", VARIANTS_FILE),
    ("four-bar", "four-bar/summary.json"),
];

/// One scenario of [`Index`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct IndexedScenario {
    pub name: String,
    pub meta: Option<Meta>,
    /// The experiment file's numbers as written in the paper's form (mm), if it is in it.
    pub paper_form: Option<PaperForm>,
    /// Where the paper's reported design stands under our model (none without one).
    pub paper_check: Option<PaperDesignCheck>,
    /// Whether `paper-designs/<name>.csv` holds our response at the paper's design.
    pub paper_response: bool,
}

/// One scenario as its files hold it.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioRecord {
    /// The experiment as run (`summary.json` settings, with its `[meta]`).
    pub experiment: Experiment,
    /// The rig as run.
    pub rig: AnyRig,
    /// The seed of the seeded run.
    pub seed: u64,
    /// Sample times (s), and per response column the target and the best design's
    /// response (`response.csv`).
    pub times: Vec<f64>,
    pub target: Vec<Vec<f64>>,
    pub best_response: Vec<Vec<f64>>,
    /// The seeded GA run (`summary.json` and `history.csv`).
    pub ga: GaResult,
    pub robustness: Vec<SeedOutcome>,
    pub paper_check: Option<PaperDesignCheck>,
    /// Our w_mid (m) at the paper's reported design, at `times`.
    pub paper_response: Option<Vec<f64>>,
}

impl ScenarioRecord {
    /// The scenario's `[meta]`, if it has one.
    pub(crate) fn meta(&self) -> Option<&Meta> {
        self.experiment.meta.as_ref()
    }

    /// Whether it is one of the paper's scenarios (`[meta] kind = "paper"`).
    pub(crate) fn is_paper(&self) -> bool {
        self.meta().is_some_and(|m| m.kind == Kind::Paper)
    }

    /// Its `[meta]` table ("Table I"), empty without `[meta]`.
    pub(crate) fn table(&self) -> String {
        self.meta().map_or_else(String::new, |m| m.table.clone())
    }
}

/// One problem of the optimiser comparison.
#[derive(Debug, Clone, PartialEq)]
pub struct ComparedProblem {
    pub family: Family,
    /// Index into [`Results::scenarios`].
    pub scenario: usize,
    pub comparison: Comparison,
}

/// Everything the report shows, read from the result files.
#[derive(Debug, Clone, PartialEq)]
pub struct Results {
    pub budget: Budget,
    /// The verdict rules and the local-minima runs of the study files.
    pub rules: Rules,
    pub scenarios: Vec<ScenarioRecord>,
    pub landscape: Landscape,
    /// Sample times (s) and target w_mid (m) of the landscape's scenario (Fig. 2).
    pub times: Vec<f64>,
    pub target: Vec<f64>,
    pub comparisons: Vec<ComparedProblem>,
    pub local_minima: Vec<LocalMinimum>,
    pub identification: Option<IdentificationStudy>,
    pub variants: Option<VariantStudy>,
    pub four_bar: Option<FourBarResults>,
}

/// The index file's name.
pub(crate) const INDEX_FILE: &str = "reproduction.json";
/// The variant study's file, relative to the results folder.
pub(crate) const VARIANTS_FILE: &str = "variants/summary.json";
/// The folder of the responses at the paper's designs.
pub(crate) const PAPER_DESIGNS_DIR: &str = "paper-designs";

/// Write `reproduction.json` and `paper-designs/<name>.csv` of `rep` under `dir`;
/// `beside` names the studies of `STUDIES` beyond `rep`'s identification whose files
/// are written into `dir` too (`variants`, `four-bar`).
pub fn write_index(dir: &Path, rep: &Reproduction, beside: &[&str]) -> std::io::Result<()> {
    let studies = rep
        .identification
        .as_ref()
        .map(|_| "identification")
        .into_iter()
        .chain(beside.iter().copied())
        .map(str::to_string)
        .collect();
    let rules = crate::experiment::studies::study::rules(&rep.budget)
        .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidInput, e.to_string()))?;
    let index = Index {
        budget: rep.budget.clone(),
        rules: rules.clone(),
        landscape_scenario: rep.budget.landscape_scenario.clone(),
        scenarios: rep
            .scenarios
            .iter()
            .map(|s| IndexedScenario {
                name: s.experiment.name.clone(),
                meta: s.experiment.meta.clone(),
                paper_form: s.experiment.paper_form.clone(),
                paper_check: s.paper_check.clone(),
                paper_response: s.paper_response.is_some(),
            })
            .collect(),
        compared: rep
            .comparisons
            .iter()
            .map(|c| c.comparison.manifest.experiment.clone())
            .collect(),
        local_minima: rep.local_minima.clone(),
        studies,
    };
    let sub = dir.join(PAPER_DESIGNS_DIR);
    for s in &rep.scenarios {
        if let Some(w) = &s.paper_response {
            std::fs::create_dir_all(&sub)?;
            let rows =
                (s.seeded.times.iter().zip(w)).map(|(t, w)| vec![t.to_string(), w.to_string()]);
            atomic_write(
                &sub.join(format!("{}.csv", s.experiment.name)),
                &crate::io::csv_bytes(&["t", "w_mid"], rows),
            )?;
        }
    }
    let mut bytes = serde_json::to_vec_pretty(&index).expect("the index serialises");
    bytes.push(b'\n');
    atomic_write(&dir.join(INDEX_FILE), &bytes)
}

/// Write the variant study as `variants/summary.json` under `dir`.
pub fn write_variants(dir: &Path, study: &VariantStudy) -> std::io::Result<()> {
    std::fs::create_dir_all(dir.join("variants"))?;
    let mut bytes = serde_json::to_vec_pretty(study).expect("the variant study serialises");
    bytes.push(b'\n');
    atomic_write(&dir.join(VARIANTS_FILE), &bytes)
}

/// An [`ExperimentError::File`] naming `path`.
pub(crate) fn file_error(path: &Path, reason: impl std::fmt::Display) -> ExperimentError {
    ExperimentError::File {
        path: path.display().to_string(),
        reason: reason.to_string(),
    }
}

/// A result file's text (a regular file of at most [`crate::io::MAX_RESULT_BYTES`]);
/// the error names the file.
pub(crate) fn read_text(path: &Path) -> Result<String, ExperimentError> {
    crate::io::read_input_to_string("results", path, crate::io::MAX_RESULT_BYTES)
        .map_err(|e| file_error(path, e.rule))
}

/// A result file read as JSON ([`read_text`]).
pub(crate) fn read_json<T: DeserializeOwned>(path: &Path) -> Result<T, ExperimentError> {
    serde_json::from_str(&read_text(path)?).map_err(|e| file_error(path, e))
}

/// The identification study's grids of the sizes its figures draw.
fn check_identification(
    path: &Path,
    s: IdentificationStudy,
) -> Result<IdentificationStudy, ExperimentError> {
    let p = &s.profile;
    let profiles = p.x.len() == p.designs.len()
        && p.x.len() == p.profiles.len()
        && p.profiles.iter().all(|q| q.values.len() == q.cost.len());
    let valleys = s.valleys.iter().all(|v| {
        v.cost.len() == v.l2.len() * v.p3.len() && (v.span.is_none() || v.floor.len() >= 2)
    });
    if !(profiles && valleys) {
        return Err(file_error(
            path,
            "its profile and valley grids must have one value per design, per point and per cell",
        ));
    }
    Ok(s)
}

/// The part of a scenario's `summary.json` the report reads.
#[derive(Deserialize)]
struct ScenarioSummary {
    best: Vec<f64>,
    best_error: f64,
    evaluations: u64,
    cache_hits: u64,
    penalised: u64,
    convergence_generation: Option<usize>,
    seed: u64,
    settings: Experiment,
    rig: AnyRig,
}

/// `history.csv` as the GA's records.
fn read_history(path: &Path, keys: usize) -> Result<Vec<GenerationRecord>, ExperimentError> {
    let t = Table::read(path)?;
    let width = t.header.len();
    if width != 7 + keys {
        return Err(file_error(
            path,
            format!("has {width} columns, must have {}", 7 + keys),
        ));
    }
    t.rows()
        .map(|r| {
            let f = |k: usize| r.get::<f64>(k);
            let n = |k: usize| r.get::<u64>(k);
            Ok(GenerationRecord {
                generation: r.get(0)?,
                best: f(1)?,
                mean: f(2)?,
                worst: f(3)?,
                best_chromosome: (4..4 + keys).map(f).collect::<Result<_, _>>()?,
                evaluations: n(4 + keys)?,
                cache_hits: n(5 + keys)?,
                penalised: n(6 + keys)?,
            })
        })
        .collect()
}

/// `response.csv`: times, then target and best per column (`target_<c>`, `best_<c>`).
type Responses = (Vec<f64>, Vec<Vec<f64>>, Vec<Vec<f64>>);

fn read_response(path: &Path) -> Result<Responses, ExperimentError> {
    let t = Table::read(path)?;
    let header = &t.header;
    let cols: Vec<&str> = header.iter().skip(1).map(String::as_str).collect();
    let paired = cols.chunks(2).all(|p| {
        p.len() == 2
            && p[0]
                .strip_prefix("target_")
                .is_some_and(|c| p[1].strip_prefix("best_") == Some(c))
    });
    if header.first().map(String::as_str) != Some("t") || cols.is_empty() || !paired {
        return Err(file_error(
            path,
            "must have the columns t, then target_<column>, best_<column> per response column",
        ));
    }
    let mut all: Vec<&str> = vec!["t"];
    all.extend(&cols);
    let mut v = t.columns::<f64>(&all)?.into_iter();
    let times = v.next().unwrap_or_default();
    let (mut target, mut best) = (Vec::new(), Vec::new());
    while let (Some(a), Some(b)) = (v.next(), v.next()) {
        target.push(a);
        best.push(b);
    }
    Ok((times, target, best))
}

/// The robustness runs of `path`, each `success` flag checked against the experiment's
/// own test (its reference and tolerances).
fn read_robustness(path: &Path, exp: &Experiment) -> Result<Vec<SeedOutcome>, ExperimentError> {
    let t = Table::read(path)?;
    let want = output::ROBUSTNESS_HEADER;
    if t.header != want {
        return Err(file_error(
            path,
            format!("must have the columns {}", want.join(",")),
        ));
    }
    t.rows()
        .map(|r| {
            let f = |k: usize| r.get::<f64>(k);
            Ok(SeedOutcome {
                seed: r.get(0)?,
                best_l1_mm: f(1)?,
                best_l2_mm: f(2)?,
                best_error_m: f(3)?,
                convergence_generation: r.get(4)?,
                evaluations: r.get(5)?,
                success: r.get(6)?,
            })
            .and_then(|o| check_success(path, r.n, exp, o))
        })
        .collect()
}

/// A seeded GA run's `history.csv` as `reproduce` writes it: one row per generation
/// 0 to `generations` in order, finite non-negative errors, and a lowest best error
/// (the last one where the best is kept) equal to `summary.json`'s `best_error` (the
/// same run).
fn check_history(
    path: &Path,
    history: &[GenerationRecord],
    generations: usize,
    best_error: f64,
) -> Result<(), ExperimentError> {
    if history.len() != generations + 1 {
        return Err(file_error(
            path,
            format!(
                "has {} rows; must have one per generation 0 to {generations} (settings.ga.generations of summary.json), {} rows",
                history.len(),
                generations + 1
            ),
        ));
    }
    for (i, r) in history.iter().enumerate() {
        if r.generation != i {
            return Err(file_error(
                path,
                format!(
                    "line {}: generation = {}: must be {i} (generations 0 to {generations} in order, once each)",
                    i + 2,
                    r.generation
                ),
            ));
        }
        let errors = [
            ("best_error", r.best),
            ("mean_error", r.mean),
            ("worst_error", r.worst),
        ];
        finite(path, i + 2, errors, true)?;
        let design = r.best_chromosome.iter().map(|v| ("best design", *v));
        finite(path, i + 2, design, false)?;
    }
    // the run's best is the lowest generation best (first met), as the GA reports it
    let (at, lowest) = history
        .iter()
        .enumerate()
        .fold((0, f64::INFINITY), |(k, b), (i, r)| {
            if r.best < b {
                (i, r.best)
            } else {
                (k, b)
            }
        });
    if lowest != best_error {
        return Err(file_error(
            path,
            format!(
                "line {}: best_error = {lowest} is the lowest of the run; it must equal summary.json's best_error = {best_error} (the same run)",
                at + 2
            ),
        ));
    }
    Ok(())
}

/// Every `(name, value)` of line `line` of `path` finite (and not negative if
/// `non_negative`); the error names the first that is not.
fn finite<'a>(
    path: &Path,
    line: usize,
    values: impl IntoIterator<Item = (&'a str, f64)>,
    non_negative: bool,
) -> Result<(), ExperimentError> {
    let mut values = values.into_iter();
    let Some((name, v)) = values.find(|(_, v)| !v.is_finite() || (non_negative && *v < 0.0)) else {
        return Ok(());
    };
    let sign = if non_negative {
        " and non-negative"
    } else {
        ""
    };
    Err(file_error(
        path,
        format!("line {line}: {name} = {v}: must be finite{sign}"),
    ))
}

/// The robustness runs as `reproduce` writes them: one row per seed 0 to `seeds` - 1
/// (`reproduction.json` budget.seeds), each once; finite lengths, a finite non-negative
/// error, a convergence generation within 0..=`generations`, at least one simulation.
fn check_robustness(
    path: &Path,
    runs: &[SeedOutcome],
    seeds: u64,
    generations: usize,
) -> Result<(), ExperimentError> {
    let declared = || {
        format!(
            "reproduction.json budget.seeds = {seeds} declares seeds 0 to {}, one row each",
            seeds.saturating_sub(1)
        )
    };
    let mut seen = std::collections::BTreeSet::new();
    for (i, o) in runs.iter().enumerate() {
        let line = i + 2;
        if o.seed >= seeds || !seen.insert(o.seed) {
            return Err(file_error(
                path,
                format!(
                    "line {line}: seed = {}: {}{}",
                    o.seed,
                    if o.seed >= seeds {
                        "is not a declared seed; "
                    } else {
                        "is listed twice; "
                    },
                    declared()
                ),
            ));
        }
        let values = [
            ("best_l1_mm", o.best_l1_mm),
            ("best_l2_mm", o.best_l2_mm),
            ("best_error_m", o.best_error_m),
        ];
        finite(path, line, values, true)?;
        if o.convergence_generation > generations {
            return Err(file_error(
                path,
                format!(
                    "line {line}: convergence_generation = {}: must lie in 0..={generations} (the scenario's ga.generations)",
                    o.convergence_generation
                ),
            ));
        }
        if o.evaluations == 0 {
            return Err(file_error(
                path,
                format!("line {line}: evaluations = 0: a run simulates at least one design"),
            ));
        }
    }
    if runs.len() as u64 != seeds {
        return Err(file_error(
            path,
            format!("has {} rows; {}", runs.len(), declared()),
        ));
    }
    Ok(())
}

/// `o` if its `success` flag is what `exp`'s success test ([`Experiment::is_success`])
/// says of its lengths.
fn check_success(
    path: &Path,
    line: usize,
    exp: &Experiment,
    o: SeedOutcome,
) -> Result<SeedOutcome, ExperimentError> {
    let x = [o.best_l1_mm * 1e-3, o.best_l2_mm * 1e-3];
    let within = exp.is_success(&x);
    // the file holds the lengths in mm: within 1e-12 m of a tolerance's edge, either flag
    let on_edge = exp.reference().is_some_and(|r| {
        (x.iter().zip(&r).zip(exp.tolerances()))
            .any(|((x, r), t)| ((x - r).abs() - t).abs() <= 1e-12)
    });
    if o.success == within || on_edge {
        return Ok(o);
    }
    Err(file_error(
        path,
        format!(
            "line {}: success = {}, but ({}, {}) mm is {}within the tolerance of the reference {} mm",
            line,
            o.success,
            o.best_l1_mm,
            o.best_l2_mm,
            if within { "" } else { "not " },
            crate::experiment::model::format::mm_pair(exp.reference_mm())
        ),
    ))
}

fn read_scenario(
    dir: &Path,
    s: &IndexedScenario,
    seeds: u64,
) -> Result<ScenarioRecord, ExperimentError> {
    crate::experiment::file::experiment::validate_name(&s.name)
        .map_err(|e| file_error(&dir.join(INDEX_FILE), e))?;
    let sub = dir.join("scenarios").join(&s.name);
    let summary_path = sub.join("summary.json");
    let summary: ScenarioSummary = read_json(&summary_path)?;
    let mut experiment = summary.settings;
    experiment.meta = s.meta.clone();
    experiment.paper_form = s.paper_form.clone();
    check_scenario(&experiment, &summary.best, &summary.rig, &s.name)
        .map_err(|e| file_error(&summary_path, e))?;
    let (times, target, best_response) = read_response(&sub.join("response.csv"))?;
    let generations = experiment.ga.generations;
    if !(summary.best_error.is_finite() && summary.best_error >= 0.0) {
        return Err(file_error(
            &summary_path,
            format!(
                "best_error = {}: must be finite and non-negative (an RMS error in m)",
                summary.best_error
            ),
        ));
    }
    if let Some(g) = summary.convergence_generation.filter(|g| *g > generations) {
        return Err(file_error(
            &summary_path,
            format!("convergence_generation = {g}: must lie in 0..={generations} (settings.ga.generations)"),
        ));
    }
    let history_path = sub.join("history.csv");
    let history = read_history(&history_path, summary.best.len())?;
    check_history(&history_path, &history, generations, summary.best_error)?;
    let robustness_path = dir.join("robustness").join(format!("{}.csv", s.name));
    let robustness = read_robustness(&robustness_path, &experiment)?;
    check_robustness(&robustness_path, &robustness, seeds, generations)?;
    let paper_response = if s.paper_response {
        let paper = dir.join(PAPER_DESIGNS_DIR).join(format!("{}.csv", s.name));
        let mut c = Table::read(&paper)?.columns::<f64>(&["t", "w_mid"])?;
        if c[0] != times {
            return Err(file_error(
                &paper,
                "its times must be those of the scenario's response.csv",
            ));
        }
        c.pop()
    } else {
        None
    };
    if let Some(pc) = &s.paper_check {
        let n = experiment.population_size();
        if pc.nearest_initial >= n || pc.best_initial >= n {
            return Err(file_error(
                &dir.join(INDEX_FILE),
                format!(
                    "scenario {:?}: paper_check names chromosomes {} and {}, its population has {n}",
                    s.name, pc.nearest_initial, pc.best_initial
                ),
            ));
        }
    }
    if times.is_empty()
        || target
            .iter()
            .chain(&best_response)
            .any(|c| c.len() != times.len())
    {
        return Err(file_error(
            &sub.join("response.csv"),
            "must have at least one sample",
        ));
    }
    Ok(ScenarioRecord {
        experiment,
        rig: summary.rig,
        seed: summary.seed,
        times,
        target,
        best_response,
        ga: GaResult {
            best_chromosome: summary.best,
            best_cost: summary.best_error,
            history,
            totals: Totals {
                evaluations: summary.evaluations,
                cache_hits: summary.cache_hits,
                penalised: summary.penalised,
            },
            convergence_generation: summary.convergence_generation.unwrap_or(0),
        },
        robustness,
        paper_check: s.paper_check.clone(),
        paper_response,
    })
}

/// A scenario's summary as `reproduce` writes it: a valid experiment with the paper's
/// two design variables, its best design of that size, a slider-crank rig.
fn check_scenario(e: &Experiment, best: &[f64], rig: &AnyRig, name: &str) -> Result<(), String> {
    if e.name != name {
        return Err(format!(
            "names the experiment {:?}, expected {name:?}",
            e.name
        ));
    }
    e.validate().map_err(|err| err.to_string())?;
    if !e.is_paper_design() || best.len() != e.design.len() || rig.slider_crank().is_none() {
        return Err(format!(
            "must hold a slider-crank scenario over {} with one best value per key ({} given)",
            crate::experiment::file::experiment::PAPER_KEYS.join(" and "),
            best.len()
        ));
    }
    if let Some(initial) = e.initial_chromosomes() {
        if initial.iter().any(|c| c.len() != best.len()) {
            return Err("every initial design must have one value per key".into());
        }
    }
    Ok(())
}

fn read_landscape(path: &Path) -> Result<Landscape, ExperimentError> {
    let c = Table::read(path)?.columns::<f64>(&["l1_mm", "l2_mm", "error_m"])?;
    let (l1, l2, error_m) = (&c[0], &c[1], c[2].clone());
    // row-major, l1 fastest: the first row holds every l1, every n1-th value every l2
    let n1 = l1
        .iter()
        .skip(1)
        .position(|v| *v == l1[0])
        .map_or(l1.len(), |k| k + 1);
    let l1_mm: Vec<f64> = l1.iter().take(n1).copied().collect();
    let l2_mm: Vec<f64> = l2.iter().step_by(n1.max(1)).copied().collect();
    let ascending =
        |v: &[f64]| v.iter().all(|x| x.is_finite()) && v.windows(2).all(|w| w[0] < w[1]);
    let full = l1_mm.len() >= 2 && l2_mm.len() >= 2 && l1_mm.len() * l2_mm.len() == error_m.len();
    let grid = full && (0..error_m.len()).all(|k| l1[k] == l1_mm[k % n1] && l2[k] == l2_mm[k / n1]);
    if !(grid && ascending(&l1_mm) && ascending(&l2_mm)) {
        return Err(file_error(
            path,
            "must be a full l1 x l2 grid (l1 fastest, at least 2 finite ascending values per axis)",
        ));
    }
    Ok(Landscape {
        l1_mm,
        l2_mm,
        error_m,
    })
}

/// The variant study decided its verdicts by the reproduction's thresholds.
fn check_variants(
    path: &Path,
    v: VariantStudy,
    rules: &Rules,
) -> Result<VariantStudy, ExperimentError> {
    if v.claims != rules.claims {
        return Err(file_error(
            path,
            format!(
                "claims = {:?}: the variant verdicts were decided by other thresholds than those of {INDEX_FILE} ({:?})",
                v.claims, rules.claims
            ),
        ));
    }
    Ok(v)
}

impl Results {
    /// The scenarios' success limit (mm): the one tolerance of their design variables
    /// (checked when the folder is read); NaN for no scenarios.
    pub(crate) fn success_mm(&self) -> f64 {
        crate::experiment::studies::study::success_mm(self.scenarios.iter().map(|s| &s.experiment))
            .unwrap_or(f64::NAN)
    }

    /// The reference design (mm) of the landscape's scenario: the design Fig. 2's target
    /// is simulated at and the landscape maps are centred on (none without it).
    pub(crate) fn landscape_reference_mm(&self) -> Option<[f64; 2]> {
        self.scenarios
            .iter()
            .find(|s| s.experiment.name == self.budget.landscape_scenario)
            .map(|s| s.experiment.reference_mm())
    }

    /// Read the results folder `dir` (module docs); an error names the file and what is
    /// wrong with it.
    pub fn load(dir: &Path) -> Result<Results, ExperimentError> {
        let index_file = dir.join(INDEX_FILE);
        let index: Index = read_json(&index_file)?;
        index.rules.check(&index_file)?;
        if let Some(bad) = index
            .studies
            .iter()
            .find(|s| !STUDIES.iter().any(|(n, _)| n == s))
        {
            return Err(file_error(
                &index_file,
                format!(
                    "studies names {bad:?}; known: {}",
                    STUDIES.map(|(n, _)| n).join(", ")
                ),
            ));
        }
        // the file of a study the index lists (None: not run)
        let study = |name: &str| {
            let listed = index.studies.iter().any(|s| s == name);
            let file = STUDIES.iter().find(|(n, _)| *n == name).map(|(_, f)| *f);
            file.filter(|_| listed).map(|f| dir.join(f))
        };
        let scenarios: Vec<ScenarioRecord> = index
            .scenarios
            .iter()
            .map(|s| read_scenario(dir, s, index.budget.seeds))
            .collect::<Result<_, _>>()?;
        crate::experiment::studies::study::success_mm(scenarios.iter().map(|s| &s.experiment))
            .map_err(|e| file_error(&index_file, e.to_string()))?;
        let mapped = scenarios
            .iter()
            .find(|s| s.experiment.name == index.landscape_scenario)
            .ok_or_else(|| {
                file_error(
                    &index_file,
                    format!(
                        "landscape_scenario {:?} is not a scenario",
                        index.landscape_scenario
                    ),
                )
            })?;
        let (times, target) = (
            mapped.times.clone(),
            mapped.target.first().cloned().unwrap_or_default(),
        );
        if !index.compared.is_empty() && index.rules.cheapest.is_none() {
            return Err(file_error(
                &index_file,
                "rules.cheapest is null, but the folder holds an optimiser comparison (its rule of the cheapest method is needed)",
            ));
        }
        let comparisons = index
            .compared
            .iter()
            .map(|name| {
                let i = scenarios.iter().position(|s| s.experiment.name == *name);
                let family = i.and_then(|i| scenarios[i].meta().map(|m| m.family));
                let (Some(i), Some(family)) = (i, family) else {
                    return Err(file_error(
                        &index_file,
                        format!("compared scenario {name:?} is not a scenario with [meta]"),
                    ));
                };
                let sub = dir.join("compare").join(name);
                let comparison = crate::experiment::compare::read(&sub)?;
                if comparison.manifest.experiment != *name {
                    return Err(file_error(
                        &sub.join("manifest.json"),
                        format!(
                            "names the experiment {:?}, expected {name:?}",
                            comparison.manifest.experiment
                        ),
                    ));
                }
                Ok(ComparedProblem {
                    family,
                    scenario: i,
                    comparison,
                })
            })
            .collect::<Result<_, ExperimentError>>()?;
        let budget = Budget {
            landscape_scenario: index.landscape_scenario.clone(),
            ..index.budget
        };
        Ok(Results {
            budget,
            rules: index.rules.clone(),
            landscape: read_landscape(&dir.join("landscape.csv"))?,
            scenarios,
            times,
            target,
            comparisons,
            local_minima: index.local_minima,
            identification: study("identification")
                .map(|p| read_json(&p).and_then(|s| check_identification(&p, s)))
                .transpose()?,
            variants: study("variants")
                .map(|p| {
                    read_json::<VariantStudy>(&p).and_then(|v| check_variants(&p, v, &index.rules))
                })
                .transpose()?,
            four_bar: study("four-bar")
                .map(|p| {
                    read_json(&p).and_then(|r| {
                        crate::experiment::studies::four_bar::check_read(
                            &p,
                            r,
                            &dir.join("four-bar").join("compare"),
                        )
                    })
                })
                .transpose()?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_variant_matrix_decided_by_other_thresholds_is_refused() {
        let rules =
            crate::experiment::file::plan::StudyPlan::load(Path::new("experiments/studies"))
                .unwrap()
                .budget()
                .rules
                .unwrap();
        let study = |claims| VariantStudy {
            seeds: 1,
            max_generations: None,
            claims,
            scenarios: Vec::new(),
            variants: Vec::new(),
            rows: Vec::new(),
            shared: Vec::new(),
        };
        let path = Path::new("variants/summary.json");
        assert!(check_variants(path, study(rules.claims), &rules).is_ok());
        let other = crate::experiment::file::plan::ClaimRules {
            c5_alpha: 0.01,
            ..rules.claims
        };
        let e = check_variants(path, study(other), &rules)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("variants/summary.json") && e.contains("other thresholds"),
            "{e}"
        );
    }
}
