//! The report section "Which optimiser?": the optimiser comparison of
//! [`crate::experiment::compare`] on each family's 10-chromosome 50-generation scenario, as data.
//! Runtimes are counted in simulations; ERT and its bootstrap interval are the COCO
//! statistics of [`crate::solve::stats`] (Hansen et al., Optim. Methods Softw. 36, 2021).
//!
//! "Cheapest method" is the method, among those whose runs succeed (end within the
//! tolerance of the reference: 1 mm per length in the paper's form) in at least
//! `min_success` of the instances, with the smallest ERT to the error `target_m`: the
//! comparison study's `[cheapest]` ([`CheapestRule`]). The trace records errors, not
//! lengths, so the evaluation count at which the tolerance is first reached is not
//! known; the error target is its proxy, and the report says so.

use crate::experiment::file::plan::CheapestRule;
use crate::experiment::results::{ComparedProblem, Results};
use serde::Serialize;

/// How each method of the registry uses the experiment's initial population (N
/// chromosomes), as its module documents it.
pub(crate) const INITIAL_USE: &[(&str, &str)] = &[
    ("ga-paper", "its first generation is the initial population (uniform points if the experiment has none)"),
    ("ga-modern", "its first generation is the initial population (at least 4 chromosomes, padded with uniform points)"),
    ("de", "the initial chromosomes are the first of its max(N, 10 n) vectors, the others uniform points"),
    ("pso", "the initial chromosomes are the first of its max(N, 10 + floor(2 sqrt n)) particles, the others uniform points"),
    ("cma-es", "evaluates the initial chromosomes first and centres its first search distribution on the best of them (step 0.3 of the box)"),
    ("nelder-mead", "evaluates the initial chromosomes first (one batch of N simulations), then runs a simplex from each in order of their error, then from uniform points"),
    ("levenberg-marquardt", "evaluates the initial chromosomes first (one batch of N simulations), then descends from the best, then from the next in order of their error, then from uniform points"),
    ("random", "ignores the initial population: uniform points in the bounds (a baseline)"),
];

/// The method the paper uses (sec. III: the GA of Table III's settings).
pub(crate) const PAPER_METHOD: &str = "ga-paper";

/// The whole section.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OptimiserSection {
    /// How a seed makes a problem instance (the comparison's own rule).
    pub instance_rule: String,
    pub seeds: u64,
    pub budget: u64,
    pub methods: usize,
    pub min_success: f64,
    pub cheapest_target_m: f64,
    /// The table columns: one target per decade, 1e-3 .. 1e-8 m, without the targets
    /// whose ERT is the same for every method on every problem (`dropped_targets_m`).
    pub targets_m: Vec<f64>,
    /// Decade targets left out of the table, with the ERT every method has there.
    pub dropped_targets_m: Vec<(f64, f64)>,
    /// How each method uses the experiment's initial population: (method, sentence).
    pub initial_use: Vec<(String, String)>,
    pub problems: Vec<ProblemComparison>,
}

/// One problem (scenario) of the comparison.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ProblemComparison {
    pub scenario: String,
    pub family: String,
    /// l1 and l2 intervals (mm).
    pub l1_mm: [f64; 2],
    pub l2_mm: [f64; 2],
    /// Folder of the raw files (runs.csv, trace.csv, summary.json) under results/.
    pub raw_dir: String,
    /// The ECDF figure's file under results/figures/ (the comparison's ecdf.png).
    pub ecdf_figure: String,
    /// The error-against-budget figure's file under results/figures/.
    pub error_figure: String,
    pub rows: Vec<MethodRow>,
    pub cheapest: Option<Cheapest>,
    /// The paper's GA in the same comparison (ERT to the cheapest target, success).
    pub paper_ga: Option<MethodRow>,
    /// Simulations of the paper scenario's own GA run (population x generations, cache
    /// hits not counted), what the paper spends.
    pub paper_run_evaluations: u64,
    /// Each method's one run on the experiment's own instance (the paper's reference
    /// and Table population), outside the statistics.
    pub paper_instance: Vec<crate::experiment::compare::PaperRun>,
}

/// One method on one problem.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MethodRow {
    pub method: String,
    pub success_fraction: f64,
    pub median_error_m: f64,
    pub cells: Vec<TargetCell>,
    /// ERT (simulations) to the `[cheapest]` error target; `None` if no run reached it.
    pub ert_cheapest_target: Option<f64>,
}

/// ERT to one target.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TargetCell {
    pub target_m: f64,
    pub ert: Option<f64>,
    pub ci95: [Option<f64>; 2],
    pub reached_fraction: f64,
}

/// The cheapest method that reaches the reference, against the paper's GA.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Cheapest {
    pub method: String,
    pub ert: f64,
    /// The paper GA's ERT to the same target over its ERT (`None` if it never got there).
    pub factor_vs_paper_ga: Option<f64>,
    /// The paper scenario's evaluations over the winner's ERT.
    pub factor_vs_paper_run: f64,
}

fn is_decade(t: f64) -> bool {
    (t.log10() - t.log10().round()).abs() < 1e-9
}

fn row(m: &crate::experiment::compare::MethodSummary, rule: &CheapestRule) -> MethodRow {
    let cell = |t: &crate::solve::stats::TargetStat| TargetCell {
        target_m: t.target_m,
        ert: t.ert_evaluations,
        ci95: t.ert_ci95,
        reached_fraction: t.reached_fraction,
    };
    MethodRow {
        method: m.method.clone(),
        success_fraction: m.success_fraction,
        median_error_m: m.median_error_m,
        cells: m
            .targets
            .iter()
            .filter(|t| is_decade(t.target_m))
            .map(cell)
            .collect(),
        ert_cheapest_target: m
            .targets
            .iter()
            .find(|t| crate::solve::stats::same_target(t.target_m, rule.target_m))
            .and_then(|t| t.ert_evaluations),
    }
}

fn problem(rep: &Results, c: &ComparedProblem, rule: &CheapestRule) -> ProblemComparison {
    let s = &rep.scenarios[c.scenario];
    let name = c.comparison.manifest.experiment.clone();
    let summary = c.comparison.summary();
    let rows: Vec<MethodRow> = summary.methods.iter().map(|m| row(m, rule)).collect();
    let paper_ga = rows.iter().find(|r| r.method == PAPER_METHOD).cloned();
    let paper_run_evaluations = s.ga.totals.evaluations;
    let cheapest = rows
        .iter()
        .filter(|r| r.success_fraction >= rule.min_success)
        .filter_map(|r| r.ert_cheapest_target.map(|e| (r, e)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(r, ert)| Cheapest {
            method: r.method.clone(),
            ert,
            factor_vs_paper_ga: paper_ga
                .as_ref()
                .and_then(|p| p.ert_cheapest_target)
                .map(|p| p / ert),
            factor_vs_paper_run: paper_run_evaluations as f64 / ert,
        });
    let b = s.experiment.bounds();
    ProblemComparison {
        scenario: name.clone(),
        family: c.family.name().to_string(),
        l1_mm: [b[0].lower * 1e3, b[0].upper * 1e3],
        l2_mm: [b[1].lower * 1e3, b[1].upper * 1e3],
        raw_dir: format!("compare/{name}/"),
        ecdf_figure: ecdf_file(&name),
        error_figure: error_file(&name),
        rows,
        cheapest,
        paper_ga,
        paper_run_evaluations,
        paper_instance: summary.paper_instance,
    }
}

/// File name of a problem's ECDF figure under results/figures/.
pub(crate) fn ecdf_file(problem: &str) -> String {
    format!("ecdf_{problem}.png")
}

/// File name of a problem's error-against-budget figure under results/figures/.
pub(crate) fn error_file(problem: &str) -> String {
    format!("error_vs_budget_{problem}.png")
}

/// The section, or `None` when the reproduction ran no comparison (a results folder
/// with comparisons has the rule: [`Results::load`] checks it).
pub(crate) fn section(rep: &Results) -> Option<OptimiserSection> {
    let first = rep.comparisons.first()?;
    let rule = rep.rules.cheapest.as_ref()?;
    let decades: Vec<f64> = crate::solve::stats::targets()
        .into_iter()
        .filter(|t| is_decade(*t))
        .collect();
    let problems: Vec<ProblemComparison> = rep
        .comparisons
        .iter()
        .map(|c| problem(rep, c, rule))
        .collect();
    // A target column whose ERT is one value for every method on every problem says
    // nothing about the methods: left out, and named.
    let same = |k: usize| -> Option<f64> {
        let mut cells = problems
            .iter()
            .flat_map(|p| p.rows.iter().map(move |r| r.cells.get(k)));
        let first = cells.next()??.ert?;
        cells
            .all(|c| c.and_then(|c| c.ert) == Some(first))
            .then_some(first)
    };
    let keep: Vec<bool> = (0..decades.len()).map(|k| same(k).is_none()).collect();
    let dropped_targets_m = (0..decades.len())
        .filter_map(|k| same(k).map(|e| (decades[k], e)))
        .collect();
    let problems = problems
        .into_iter()
        .map(|mut p| {
            for r in &mut p.rows {
                let mut k = 0;
                r.cells.retain(|_| {
                    k += 1;
                    keep[k - 1]
                });
            }
            p
        })
        .collect();
    let methods = &first.comparison.manifest.methods;
    Some(OptimiserSection {
        instance_rule: crate::experiment::compare::INSTANCE_RULE.to_string(),
        seeds: first.comparison.manifest.seeds,
        budget: first.comparison.manifest.budget,
        methods: methods.len(),
        min_success: rule.min_success,
        cheapest_target_m: rule.target_m,
        targets_m: decades
            .iter()
            .zip(&keep)
            .filter(|(_, k)| **k)
            .map(|(t, _)| *t)
            .collect(),
        dropped_targets_m,
        initial_use: methods
            .iter()
            .map(|m| {
                let s = INITIAL_USE
                    .iter()
                    .find(|(n, _)| n == m)
                    .map_or("not documented", |(_, s)| s);
                (m.clone(), s.to_string())
            })
            .collect(),
        problems,
    })
}
