//! `flexcrank synth` on an experiment with `[[design]]`, `[target]` or `[optimizer]`
//! tables (issue 12): build the [`Identification`] ([`super::spec::build`]), run the
//! experiment's method ([`super::optimizer::solve`]), then the Gauss-Newton uncertainty at
//! the optimum ([`crate::identify::uncertainty::at_optimum`]). Experiments without those tables
//! take the paper path (`crate::experiment::synth`) unchanged.
//!
//! Files: `summary.json` ([`IdentifySynthSummary`]), `history.csv` (GA only: one row per
//! generation, the best design per key), `response.csv` (t, then target and best per
//! response column). The Jacobian's 2p simulations (central differences) are not counted
//! in `evaluations` (the method's count); they are `jacobian_evaluations`.

use super::optimizer::{self, Solution};
use super::spec;
use crate::experiment::{Experiment, ExperimentError, LoadedExperiment, PAPER_ONLY_FIELDS};
use crate::identify::uncertainty::{self, Uncertainty};
use crate::identify::Identification;
use crate::io::atomic_write;
use crate::problem::Problem;
use crate::rig::Rig;
use crate::solve::ga::Observer;
use serde::Serialize;
use std::path::Path;

/// Whether an experiment takes the identification path.
pub fn applies(e: &Experiment) -> bool {
    !e.design.is_empty() || e.target.is_some() || e.optimizer.is_some()
}

/// `summary.json` of an identification run.
#[derive(Debug, Clone, Serialize)]
pub struct IdentifySynthSummary {
    pub experiment: String,
    pub method: String,
    pub keys: Vec<String>,
    /// Best design (SI), in the order of `keys`.
    pub best: Vec<f64>,
    /// Cost at `best` (eq. 7 in m for one w_mid column; weighted RMS otherwise).
    pub best_error: f64,
    /// Present when `crank.length` / `rod.length` are design variables.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub best_l1_mm: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub best_l2_mm: Option<f64>,
    /// Simulations of the method (GA: cache hits excluded).
    pub evaluations: u64,
    /// Simulations of the finite-difference Jacobian at the optimum (2 per parameter),
    /// not counted in `evaluations`.
    pub jacobian_evaluations: u64,
    pub converged: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub convergence_generation: Option<usize>,
    pub seed: u64,
    /// `parameters` [{key, value, reference, std_error, ci95}], `correlation`,
    /// `condition_number` (bound-scaled J^T J), residual count, dof, s^2, cost, t.
    #[serde(flatten)]
    pub uncertainty: Uncertainty,
    pub flexcrank_version: String,
    /// The experiment as run, without the paper-only fields it does not use.
    pub settings: serde_json::Value,
    pub rig: Rig,
}

/// Everything an identification run produced.
#[derive(Debug, Clone)]
pub struct IdentifyRun {
    pub summary: IdentifySynthSummary,
    pub solution: Solution,
    pub times: Vec<f64>,
    pub columns: Vec<String>,
    pub target: Vec<Vec<f64>>,
    pub best_response: Vec<Vec<f64>>,
}

impl IdentifyRun {
    /// The line `flexcrank synth` prints.
    pub fn line(&self) -> String {
        let s = &self.summary;
        let values: Vec<String> = s
            .keys
            .iter()
            .zip(&s.best)
            .map(|(k, v)| format!("{k} = {v:.6e}"))
            .collect();
        format!(
            "{} ({}): {}, error {:.4e}, {} evaluations (+{} for the Jacobian), condition number {}",
            s.experiment,
            s.method,
            values.join(", "),
            s.best_error,
            s.evaluations,
            s.jacobian_evaluations,
            s.uncertainty
                .condition_number
                .map_or("inf".to_string(), |c| format!("{c:.3e}"))
        )
    }
}

fn settings_value(e: &Experiment) -> serde_json::Value {
    let mut v = serde_json::to_value(e).expect("experiment serialises");
    if !e.design.is_empty() {
        if let Some(m) = v.as_object_mut() {
            for f in PAPER_ONLY_FIELDS {
                m.remove(f);
            }
        }
    }
    v
}

fn length_mm(keys: &[String], x: &[f64], key: &str) -> Option<f64> {
    keys.iter().position(|k| k == key).map(|i| x[i] * 1e3)
}

/// Build the problem, solve it with the experiment's method and describe the optimum.
pub fn run(
    exp: &LoadedExperiment,
    seed: u64,
    observer: &mut dyn Observer,
) -> Result<IdentifyRun, ExperimentError> {
    let e = &exp.experiment;
    let (rig, problem) = spec::build(exp)?;
    let solution = optimizer::solve(e, &problem, seed, observer)?;
    let failed = |err: crate::problem::CostError| ExperimentError::Invalid {
        field: "optimizer.method".into(),
        value: solution.method.clone(),
        rule: format!("the optimum {:?} cannot be simulated: {err}", solution.x),
    };
    let u = uncertainty::at_optimum(&problem, problem.designs(), &solution.x).map_err(failed)?;
    let best_response = problem.response(&solution.x).map_err(failed)?;
    let keys: Vec<String> = problem.designs().iter().map(|d| d.key.clone()).collect();
    let summary = IdentifySynthSummary {
        experiment: e.name.clone(),
        method: solution.method.clone(),
        best_l1_mm: length_mm(&keys, &solution.x, "crank.length"),
        best_l2_mm: length_mm(&keys, &solution.x, "rod.length"),
        keys,
        best: solution.x.clone(),
        best_error: solution.cost,
        evaluations: solution.evaluations,
        jacobian_evaluations: 2 * problem.bounds().len() as u64,
        converged: solution.converged,
        convergence_generation: solution.ga.as_ref().map(|g| g.convergence_generation),
        seed,
        uncertainty: u,
        flexcrank_version: env!("CARGO_PKG_VERSION").to_string(),
        settings: settings_value(e),
        rig,
    };
    Ok(IdentifyRun {
        times: problem.times().to_vec(),
        columns: problem.target().columns.clone(),
        target: target_columns(&problem),
        best_response,
        summary,
        solution,
    })
}

fn target_columns(p: &Identification) -> Vec<Vec<f64>> {
    p.target().values.clone()
}

fn csv_bytes(header: &[String], rows: impl Iterator<Item = Vec<String>>) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header).expect("in-memory write");
    for row in rows {
        w.write_record(row).expect("in-memory write");
    }
    w.into_inner().expect("in-memory flush")
}

/// `response.csv`: t, then `target_<col>`, `best_<col>` per response column.
pub fn response_csv(r: &IdentifyRun) -> Vec<u8> {
    let mut header = vec!["t".to_string()];
    for c in &r.columns {
        header.push(format!("target_{c}"));
        header.push(format!("best_{c}"));
    }
    csv_bytes(
        &header,
        r.times.iter().enumerate().map(|(i, t)| {
            let mut row = vec![t.to_string()];
            for (a, b) in r.target.iter().zip(&r.best_response) {
                row.push(a[i].to_string());
                row.push(b[i].to_string());
            }
            row
        }),
    )
}

/// `history.csv` of a GA run: generation, best/mean/worst cost, best design per key.
pub fn history_csv(r: &IdentifyRun) -> Option<Vec<u8>> {
    let ga = r.solution.ga.as_ref()?;
    let mut header: Vec<String> = ["generation", "best_error", "mean_error", "worst_error"]
        .map(String::from)
        .to_vec();
    header.extend(r.summary.keys.iter().map(|k| format!("best_{k}")));
    header.extend(["evaluations", "cache_hits", "penalised"].map(String::from));
    Some(csv_bytes(
        &header,
        ga.history.iter().map(|g| {
            let mut row = vec![
                g.generation.to_string(),
                g.best.to_string(),
                g.mean.to_string(),
                g.worst.to_string(),
            ];
            row.extend(g.best_chromosome.iter().map(f64::to_string));
            row.extend([
                g.evaluations.to_string(),
                g.cache_hits.to_string(),
                g.penalised.to_string(),
            ]);
            row
        }),
    ))
}

/// Write `summary.json`, `response.csv`, `history.csv` (GA) and `timing.json` into `dir`.
pub fn write_all(
    dir: &Path,
    r: &IdentifyRun,
    timing: &crate::experiment::output::Timing,
) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    let summary = serde_json::to_vec_pretty(&r.summary).expect("summary serialises");
    if let Some(h) = history_csv(r) {
        atomic_write(&dir.join("history.csv"), &h)?;
    }
    atomic_write(&dir.join("response.csv"), &response_csv(r))?;
    atomic_write(&dir.join("summary.json"), &summary)?;
    let timing = serde_json::to_vec_pretty(timing).expect("timing serialises");
    atomic_write(&dir.join("timing.json"), &timing)
}
