//! Verdicts across rig assumptions. The paper gives only the
//! reference lengths of its rig (sec. II, Table I); everything else in
//! `experiments/rigs/paper-rig.toml` is our assumption. Each rig variant
//! (`experiments/variants/rigs/*.toml`) is a documented override set on the rig the
//! paper scenarios use; for each variant this study reruns the paper scenarios at seeds
//! 0..N and evaluates the claims C1-C5 with the same declaration (`claims`, with the thresholds of the scenarios study) and code
//! (`claims::evaluate`) as REPORT.md sec. 5. The result is a verdict matrix (claims x
//! variants), a figure and one sentence per claim, all computed from the runs.
//!
//! Deterministic: the (variant, scenario, seed) runs are collected in order, so the
//! bytes do not depend on the thread count.

use crate::experiment::file::meta::Kind;
use crate::experiment::model::figures::{Category, Drawing, FigureSpec, Heatmap};
use crate::experiment::results::file_error;
use crate::experiment::studies::runs::{self, Loaded};
use crate::experiment::studies::study::{self, Reproduction, SeedOutcome};
use crate::experiment::verdicts::claims::{self, ScenarioRuns, Verdict};
use crate::experiment::{invalid, Experiment, ExperimentError, LoadedExperiment};
use crate::mechanism::AnyRig;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// One rig variant file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigVariant {
    /// Named by what it sets, e.g. "stiffening = rigid".
    pub name: String,
    /// What it changes, in words.
    pub changes: String,
    /// Why this assumption is worth testing.
    pub why: String,
    /// Rig overrides `dotted.key=value`, applied to every paper scenario's rig.
    pub set: Vec<String>,
}

/// How much work the variant study does.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct VariantBudget {
    pub seeds: u64,
    /// Cap on the generations (as [`study::Budget::max_generations`]).
    pub max_generations: Option<usize>,
    /// The claims' thresholds (the scenarios study's `[claims]`).
    pub claims: claims::ClaimRules,
}

/// One cell of the matrix: the verdict and its key statistic.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VariantCell {
    pub verdict: Verdict,
    /// The claim's key statistic in words (`claims::ClaimResult::key_statistic`).
    pub statistic: String,
}

/// One claim (on one family) across the variants.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VariantRow {
    pub id: String,
    pub claim: String,
    pub family: String,
    pub cells: Vec<VariantCell>,
    /// Robust to every variant, or which assumptions flip it (computed from `cells`).
    pub sentence: String,
}

/// The whole study, as the report shows it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VariantStudy {
    pub seeds: u64,
    pub max_generations: Option<usize>,
    /// The claims' thresholds the verdicts were decided by (those of the reproduction:
    /// a results folder whose index states others is refused).
    pub claims: claims::ClaimRules,
    /// The paper scenarios run under every variant.
    pub scenarios: Vec<String>,
    pub variants: Vec<RigVariant>,
    pub rows: Vec<VariantRow>,
    /// Variants whose every run was already known (the preset's runs are the main
    /// study's seeds 0..N; a variant with the same rigs as an earlier one shares its runs).
    pub shared: Vec<String>,
}

/// Wall time (s) per variant; for `timing.json` / stderr only, never the report.
pub(crate) type VariantTimes = Vec<(String, f64)>;

/// Read every `*.toml` of `dir` (sorted by file name) as a [`RigVariant`].
pub(crate) fn load_variants(dir: &Path) -> Result<Vec<RigVariant>, ExperimentError> {
    let mut out: Vec<RigVariant> = Vec::new();
    for f in study::toml_files(dir)? {
        let text = crate::io::read_input_to_string("rig variant", &f, crate::io::MAX_TOML_BYTES)
            .map_err(|e| file_error(&f, e.rule))?;
        let v: RigVariant =
            crate::experiment::file::from_toml(&text).map_err(|e| file_error(&f, e))?;
        if out.iter().any(|o| o.name == v.name) {
            return Err(invalid(
                "name",
                &v.name,
                "two rig variants use the same name",
            ));
        }
        out.push(v);
    }
    if out.len() < 2 {
        return Err(invalid(
            "variants",
            out.len(),
            "the study needs at least 2 rig variants",
        ));
    }
    Ok(out)
}

/// The paper scenario `files`, loaded under `variant`.
fn scenarios_under(
    files: &[PathBuf],
    variant: &RigVariant,
    budget: &VariantBudget,
) -> Result<Vec<Loaded>, ExperimentError> {
    let set: Vec<String> = variant.set.iter().map(|s| format!("rig.{s}")).collect();
    let mut out = Vec::new();
    for f in files {
        let named = |e: &dyn std::fmt::Display| {
            invalid(
                "set",
                variant.set.join(", "),
                &format!("variant \"{}\": {e}", variant.name),
            )
        };
        let exp = LoadedExperiment::load(f, &set).map_err(|e| named(&e))?;
        let exp = study::capped(exp, budget.max_generations);
        out.push(runs::load(exp).map_err(|e| named(&e))?);
    }
    Ok(out)
}

/// GA runs already made, keyed by what a run is a function of: the experiment (without
/// its rig overrides, which only matter through the rig) and the resolved rig; the seed
/// is the index. Filled from the main study's robustness seeds and from every variant
/// run, so a variant whose rigs equal the preset's (or an earlier variant's) is not run
/// again: its runs would be the same bits.
#[derive(Default)]
pub struct KnownRuns {
    entries: Vec<(Experiment, AnyRig, Vec<SeedOutcome>)>,
}

impl KnownRuns {
    /// The robustness runs (seeds 0..N) of a reproduction's scenarios.
    pub fn of(rep: &Reproduction) -> Self {
        let mut known = Self::default();
        for s in &rep.scenarios {
            known.insert(&s.experiment, &s.seeded.rig, s.robustness.clone());
        }
        known
    }

    fn key(exp: &Experiment) -> Experiment {
        Experiment {
            rig_set: Vec::new(),
            ..exp.clone()
        }
    }

    /// Seeds 0..n of `exp` on `rig`, if known.
    fn get(&self, exp: &Experiment, rig: &AnyRig, n: usize) -> Option<Vec<SeedOutcome>> {
        let key = Self::key(exp);
        self.entries
            .iter()
            .find(|(e, r, runs)| *e == key && r == rig && runs.len() >= n)
            .filter(|(_, _, runs)| {
                runs.iter()
                    .take(n)
                    .enumerate()
                    .all(|(i, o)| o.seed == i as u64)
            })
            .map(|(_, _, runs)| runs[..n].to_vec())
    }

    fn insert(&mut self, exp: &Experiment, rig: &AnyRig, runs: Vec<SeedOutcome>) {
        self.entries.push((Self::key(exp), rig.clone(), runs));
    }
}

/// Seeds 0..N of every paper scenario under one variant, as the claims read them; runs
/// found in `known` are taken from there (and new ones added to it). Returns the runs
/// and whether every scenario's runs were already known.
fn run_variant(
    files: &[PathBuf],
    variant: &RigVariant,
    budget: &VariantBudget,
    known: &mut KnownRuns,
) -> Result<(Vec<ScenarioRuns>, bool), ExperimentError> {
    let loaded = scenarios_under(files, variant, budget)?;
    let n = budget.seeds as usize;
    let found: Vec<Option<Vec<SeedOutcome>>> = loaded
        .iter()
        .map(|(exp, rig, _)| known.get(&exp.experiment, rig, n))
        .collect();
    let todo: Vec<&Loaded> = loaded
        .iter()
        .zip(&found)
        .filter_map(|(l, f)| f.is_none().then_some(l))
        .collect();
    let all_known = todo.is_empty();
    let mut fresh = runs::robustness(&todo, budget.seeds, &study::Silent)?.into_iter();
    let mut out = Vec::new();
    for ((exp, rig, _), f) in loaded.iter().zip(found) {
        let runs = match f {
            Some(runs) => runs,
            None => {
                let runs = fresh.next().map(|r| r.0).unwrap_or_default();
                known.insert(&exp.experiment, rig, runs.clone());
                runs
            }
        };
        let e = &exp.experiment;
        if e.meta.is_some() {
            out.extend(ScenarioRuns::new(e, study::success_mm([e])?, runs));
        }
    }
    Ok((out, all_known))
}

/// The paper scenario files (kind = paper) of `experiments_dir`, in report order.
fn paper_files(experiments_dir: &Path) -> Result<Vec<PathBuf>, ExperimentError> {
    let mut out = Vec::new();
    for f in study::scenario_files(experiments_dir)? {
        let exp = LoadedExperiment::load(&f, &[])?.experiment;
        if exp.meta.as_ref().is_some_and(|m| m.kind == Kind::Paper) {
            out.push(f);
        }
    }
    Ok(out)
}

/// Run the study: every variant of `variants_dir` on the paper scenarios of
/// `experiments_dir`. Variants run one after another (each parallel over scenarios and
/// seeds), so that the per-variant wall times are meaningful.
pub fn run(
    experiments_dir: &Path,
    variants_dir: &Path,
    budget: &VariantBudget,
    known: &mut KnownRuns,
) -> Result<(VariantStudy, VariantTimes), ExperimentError> {
    run_with(experiments_dir, variants_dir, budget, known, &study::Silent)
}

/// [`run`], each variant reported to `progress` as a stage (`variant <name>`) when it
/// starts and ends.
pub(crate) fn run_with(
    experiments_dir: &Path,
    variants_dir: &Path,
    budget: &VariantBudget,
    known: &mut KnownRuns,
    progress: &dyn study::StudyProgress,
) -> Result<(VariantStudy, VariantTimes), ExperimentError> {
    if budget.seeds == 0 {
        return Err(invalid("variant_seeds", 0, "must be at least 1"));
    }
    let variants = load_variants(variants_dir)?;
    let files = paper_files(experiments_dir)?;
    let mut results = Vec::new();
    let mut times = Vec::new();
    let mut shared = Vec::new();
    for v in &variants {
        let start = Instant::now();
        let stage = format!("variant {}", v.name);
        progress.stage(&stage);
        let (runs, all_known) = run_variant(&files, v, budget, known)?;
        let wall = start.elapsed().as_secs_f64();
        progress.stage_done(&stage, wall);
        times.push((v.name.clone(), wall));
        if all_known {
            shared.push(v.name.clone());
        }
        results.push(claims::evaluate(&runs, &budget.claims));
    }
    let scenarios = files
        .iter()
        .map(|f| {
            f.file_stem()
                .unwrap_or_default()
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    let rows = matrix(&variants, &results);
    Ok((
        VariantStudy {
            seeds: budget.seeds,
            max_generations: budget.max_generations,
            claims: budget.claims,
            scenarios,
            variants,
            rows,
            shared,
        },
        times,
    ))
}

/// Rows of the matrix: claim k of every variant's evaluation (the same claims and
/// families in every column, since every variant runs the same scenarios).
fn matrix(variants: &[RigVariant], results: &[Vec<claims::ClaimResult>]) -> Vec<VariantRow> {
    let Some(first) = results.first() else {
        return Vec::new();
    };
    first
        .iter()
        .enumerate()
        .map(|(k, c0)| {
            let cell = |r: &Vec<claims::ClaimResult>| VariantCell {
                verdict: r[k].verdict,
                statistic: r[k].key_statistic(),
            };
            let cells: Vec<VariantCell> = results.iter().map(cell).collect();
            VariantRow {
                id: c0.id.clone(),
                claim: c0.claim.clone(),
                family: c0.family.clone(),
                sentence: sentence(&c0.id, variants, &cells),
                cells,
            }
        })
        .collect()
}

/// "C1 holds under every variant: ..." or "C1 holds under preset; stiffening = linear,
/// Omega = 150 rad/s flip it to "does not hold"." Column 0 is the reference.
pub fn sentence(id: &str, variants: &[RigVariant], cells: &[VariantCell]) -> String {
    let Some(base) = cells.first().map(|c| c.verdict) else {
        return format!("{id}: no variants.");
    };
    if cells.iter().all(|c| c.verdict == base) {
        return format!(
            "{id} {} under every variant: robust to these assumptions.",
            base.label()
        );
    }
    let mut parts = vec![format!("{id} {} under {}", base.label(), variants[0].name)];
    let mut seen: Vec<Verdict> = vec![base];
    for c in cells {
        if seen.contains(&c.verdict) {
            continue;
        }
        seen.push(c.verdict);
        let names: Vec<&str> = variants
            .iter()
            .zip(cells)
            .filter(|(_, x)| x.verdict == c.verdict)
            .map(|(v, _)| v.name.as_str())
            .collect();
        let verb = if names.len() == 1 { "flips" } else { "flip" };
        parts.push(format!(
            "{} {verb} it to \"{}\"",
            names.join(", "),
            c.verdict.label()
        ));
    }
    format!("{}.", parts.join("; "))
}

/// The verdicts as categories of the matrix figure: a fixed value, name and colour per
/// verdict, so that a colour means the same verdict in every run. Colours from the
/// Okabe-Ito colour-blind-safe palette (Okabe and Ito 2008): bluish green, orange,
/// vermillion; light grey for "not tested".
const VERDICT_CATEGORIES: [(Verdict, (u8, u8, u8)); 4] = [
    (Verdict::NotTested, (210, 210, 210)),
    (Verdict::DoesNotHold, (213, 94, 0)),
    (Verdict::Partially, (230, 159, 0)),
    (Verdict::Holds, (0, 158, 115)),
];

/// Colour value of a verdict on the matrix figure (its index in [`VERDICT_CATEGORIES`]).
fn verdict_value(v: Verdict) -> f64 {
    VERDICT_CATEGORIES
        .iter()
        .position(|(c, _)| *c == v)
        .unwrap_or(0) as f64
}

/// Pixel size of the verdict-matrix figure.
pub(crate) const MATRIX_FIGURE_SIZE: (u32, u32) = (1100, 700);

/// The verdict matrix as a categorical grid: claims (x, the table's rows) against rig
/// variants (y, the table's columns, the first at the top), one colour per verdict.
pub(crate) fn figure(study: &VariantStudy) -> FigureSpec {
    let nx = study.rows.len();
    let ny = study.variants.len();
    let values = (0..ny)
        .rev()
        .flat_map(|v| study.rows.iter().map(move |r| (r, v)))
        .map(|(r, v)| r.cells.get(v).map_or(0.0, |c| verdict_value(c.verdict)))
        .collect();
    let categories = VERDICT_CATEGORIES
        .iter()
        .enumerate()
        .map(|(i, (v, color))| Category {
            value: i as f64,
            label: v.label().into(),
            color: *color,
        })
        .collect();
    FigureSpec {
        name: "fig_variants_verdicts.png".into(),
        caption: format!(
            "Verdicts of the claims (columns, as in the table \"Verdicts across rig assumptions\") under each rig variant (rows; the preset at the top), {} seeds per scenario; one colour per verdict, named in the legend.",
            study.seeds
        ),
        drawing: Drawing::Map(Heatmap {
            title: "Claim verdicts across rig assumptions".into(),
            x_label: "claim".into(),
            y_label: "rig variant".into(),
            x: (1..=nx).map(|i| i as f64).collect(),
            y: (1..=ny).map(|i| i as f64).collect(),
            values,
            x_names: study
                .rows
                .iter()
                .map(|r| r.id.clone())
                .collect(),
            y_names: study.variants.iter().rev().map(|v| v.name.clone()).collect(),
            categories,
            width: MATRIX_FIGURE_SIZE.0,
            height: MATRIX_FIGURE_SIZE.1,
            ..Heatmap::default()
        }),
    }
}
