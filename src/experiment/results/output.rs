//! Result files of `flexcrank synth`, the same for every experiment: `summary.json`
//! ([`Summary`]), `response.csv` (t, then target and best per response column),
//! `history.csv` (GA only: one row per generation, the best design per key), all
//! deterministic (same experiment and seed, same bytes), and `timing.json` (wall-clock,
//! never compared).

use crate::experiment::studies::describe::Description;
use crate::experiment::studies::synth::SynthResult;
use crate::experiment::Experiment;
use crate::io::{atomic_write, csv_bytes};
use crate::mechanism::AnyRig;
use serde::Serialize;
use std::path::Path;

/// `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub experiment: String,
    pub method: String,
    pub keys: Vec<String>,
    /// Best design the method found (SI), in the order of `keys`.
    pub best: Vec<f64>,
    /// Cost at `best` (eq. 7 in m for one w_mid column; the weighted RMS otherwise).
    pub best_error: f64,
    /// The paper's l1, l2 in mm, where the design is the paper's.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub best_l1_mm: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub best_l2_mm: Option<f64>,
    /// Simulations of the method (cache hits excluded).
    pub evaluations: u64,
    pub cache_hits: u64,
    pub penalised: u64,
    /// The method ended on its own rule (GA: its generations; least squares: the noise
    /// level), not on its budget.
    pub converged: bool,
    /// GA runs: the generation of the last improvement, generations and population.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub convergence_generation: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub generations: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub population_size: Option<usize>,
    pub seed: u64,
    /// `at_optimum`, `warnings`, the check of the optimum and the uncertainty there.
    #[serde(flatten)]
    pub description: Description,
    pub flexcrank_version: String,
    /// The experiment as run (overrides applied, design tables in SI).
    pub settings: Experiment,
    /// The rig as run.
    pub rig: AnyRig,
}

impl Summary {
    pub fn new(exp: &Experiment, r: &SynthResult, description: Description) -> Self {
        let s = &r.solution;
        let paper = exp.is_paper_design();
        let ga = s.ga.as_ref();
        Self {
            experiment: exp.name.clone(),
            method: s.method.clone(),
            keys: exp.keys().iter().map(|k| k.to_string()).collect(),
            best: s.x.clone(),
            best_error: s.cost,
            best_l1_mm: paper.then(|| s.x[0] * 1e3),
            best_l2_mm: paper.then(|| s.x[1] * 1e3),
            evaluations: s.evaluations,
            cache_hits: s.cache_hits,
            penalised: s.penalised,
            converged: s.converged,
            convergence_generation: ga.map(|g| g.convergence_generation),
            generations: ga.map(|_| exp.ga.generations),
            population_size: ga.map(|_| exp.population_size()),
            seed: r.seed,
            description,
            flexcrank_version: env!("CARGO_PKG_VERSION").to_string(),
            settings: exp.clone(),
            rig: r.rig.clone(),
        }
    }

    /// The line `flexcrank synth` prints.
    pub(crate) fn line(&self) -> String {
        let values: Vec<String> = self
            .keys
            .iter()
            .zip(&self.best)
            .map(|(k, v)| format!("{k} = {v:.6e}"))
            .collect();
        let n = self.description.warnings.len();
        let warnings = format!("{n} warning{}", if n == 1 { "" } else { "s" });
        let verdict = if self.description.at_optimum {
            format!("at a verified optimum ({warnings})")
        } else {
            format!("not at a verified optimum ({warnings})")
        };
        format!(
            "{} ({}): {}, error {:.4e}, {} simulations, {verdict}",
            self.experiment,
            self.method,
            values.join(", "),
            self.best_error,
            self.evaluations,
        )
    }
}

fn strings(names: &[&str]) -> Vec<String> {
    names.iter().map(|s| s.to_string()).collect()
}

/// `history.csv` of a GA run: generation, best/mean/worst cost, best design per key,
/// running counts.
pub(crate) fn history_csv(keys: &[&str], r: &SynthResult) -> Option<Vec<u8>> {
    let ga = r.solution.ga.as_ref()?;
    let mut header = strings(&["generation", "best_error", "mean_error", "worst_error"]);
    header.extend(keys.iter().map(|k| format!("best_{k}")));
    header.extend(strings(&["evaluations", "cache_hits", "penalised"]));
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

/// `response.csv`: t, then `target_<col>`, `best_<col>` per response column.
pub(crate) fn response_csv(r: &SynthResult) -> Vec<u8> {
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

/// Wall-clock facts of a run (`timing.json`), kept apart from the deterministic files.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct Timing {
    pub wall_s: f64,
    pub threads: usize,
}

/// Write the result files into `dir` (each atomically).
pub(crate) fn write_all(
    dir: &Path,
    summary: &Summary,
    r: &SynthResult,
    timing: &Timing,
) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    let bytes = serde_json::to_vec_pretty(summary).expect("summary serialises");
    let keys: Vec<&str> = summary.keys.iter().map(String::as_str).collect();
    if let Some(h) = history_csv(&keys, r) {
        atomic_write(&dir.join("history.csv"), &h)?;
    }
    atomic_write(&dir.join("response.csv"), &response_csv(r))?;
    atomic_write(&dir.join("summary.json"), &bytes)?;
    let timing = serde_json::to_vec_pretty(timing).expect("timing serialises");
    atomic_write(&dir.join("timing.json"), &timing)
}

use crate::experiment::studies::study::{Reproduction, RobustnessSummary};

/// The columns of `robustness/<scenario>.csv`.
pub(crate) const ROBUSTNESS_HEADER: [&str; 7] = [
    "seed",
    "best_l1_mm",
    "best_l2_mm",
    "best_error_m",
    "convergence_generation",
    "evaluations",
    "success",
];

/// `robustness/<scenario>.csv`: one row per seed.
pub(crate) fn robustness_csv(runs: &[crate::experiment::studies::study::SeedOutcome]) -> Vec<u8> {
    csv_bytes(
        &ROBUSTNESS_HEADER,
        runs.iter().map(|r| {
            vec![
                r.seed.to_string(),
                r.best_l1_mm.to_string(),
                r.best_l2_mm.to_string(),
                r.best_error_m.to_string(),
                r.convergence_generation.to_string(),
                r.evaluations.to_string(),
                r.success.to_string(),
            ]
        }),
    )
}

/// `landscape.csv`: l1_mm, l2_mm, error_m on the grid.
pub(crate) fn landscape_csv(rep: &Reproduction) -> Vec<u8> {
    let l = &rep.landscape;
    let n1 = l.l1_mm.len();
    csv_bytes(
        &["l1_mm", "l2_mm", "error_m"],
        l.error_m.iter().enumerate().map(|(k, e)| {
            vec![
                l.l1_mm[k % n1].to_string(),
                l.l2_mm[k / n1].to_string(),
                e.to_string(),
            ]
        }),
    )
}

/// Wall times of a reproduction (`timing.json`; never compared).
#[derive(Debug, Clone, Serialize)]
pub(crate) struct ReproductionTiming {
    /// The whole command's wall time (s): the sum of `stages` plus the loading of the
    /// files between them.
    pub total_s: f64,
    /// Every stage in the order it ran, with its wall time.
    pub stages: Vec<StageTiming>,
    pub landscape_s: f64,
    pub threads: usize,
    pub scenarios: Vec<ScenarioTiming>,
}

/// One stage of a reproduction.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct StageTiming {
    pub name: String,
    pub wall_s: f64,
}

#[derive(Debug, Clone, Serialize)]
pub(crate) struct ScenarioTiming {
    pub name: String,
    pub seeded_s: f64,
    pub robustness_s: f64,
}

/// Write every deterministic data file of a reproduction under `dir` plus `timing.json`.
pub fn write_reproduction(dir: &Path, rep: &Reproduction) -> std::io::Result<()> {
    for s in &rep.scenarios {
        let name = &s.experiment.name;
        let timing = Timing {
            wall_s: s.wall_seeded_s,
            threads: rayon::current_num_threads(),
        };
        let summary = Summary::new(&s.experiment, &s.seeded, s.description.clone());
        write_all(
            &dir.join("scenarios").join(name),
            &summary,
            &s.seeded,
            &timing,
        )?;
        atomic_write(
            &dir.join("robustness").join(format!("{name}.csv")),
            &robustness_csv(&s.robustness),
        )?;
    }
    let summaries: Vec<(String, RobustnessSummary)> = rep
        .scenarios
        .iter()
        .map(|s| {
            (
                s.experiment.name.clone(),
                RobustnessSummary::new(&s.robustness),
            )
        })
        .collect();
    atomic_write(
        &dir.join("robustness").join("summary.json"),
        &serde_json::to_vec_pretty(&summaries).expect("serialises"),
    )?;
    atomic_write(&dir.join("landscape.csv"), &landscape_csv(rep))?;
    if let Some(study) = &rep.identification {
        // The identification studies (a) model form, (b) noise, (c) more parameters,
        // with the profile and valley grids of their figures.
        std::fs::create_dir_all(dir.join("identification"))?;
        atomic_write(
            &dir.join("identification").join("summary.json"),
            &serde_json::to_vec_pretty(study).expect("serialises"),
        )?;
    }
    write_comparisons(dir, rep)?;
    // the figures' drawing time is added once the report is written
    write_stage_timing(dir, rep, &[], rep.wall_total_s)
}

/// `compare/<problem>/` (the comparison's own files) for each compared scenario, and its
/// `ecdf.png` copied to `figures/ecdf_<problem>.png` (the report links that copy).
fn write_comparisons(dir: &Path, rep: &Reproduction) -> std::io::Result<()> {
    for c in &rep.comparisons {
        let name = &c.comparison.manifest.experiment;
        let sub = dir.join("compare").join(name);
        std::fs::create_dir_all(&sub)?;
        c.comparison
            .write(&sub, None)
            .map_err(|e| std::io::Error::other(e.to_string()))?;
        let ecdf = std::fs::read(sub.join("ecdf.png"))?;
        atomic_write(&dir.join("figures").join(format!("ecdf_{name}.png")), &ecdf)?;
    }
    Ok(())
}

/// `timing.json` of a whole `reproduce`: the study's stages, then `later` (the stages
/// the command ran after the study: the variants, the figures and report, writing), and
/// the command's wall time `total_s`.
pub(crate) fn write_stage_timing(
    dir: &Path,
    rep: &Reproduction,
    later: &[(String, f64)],
    total_s: f64,
) -> std::io::Result<()> {
    let timing = ReproductionTiming {
        total_s,
        stages: rep
            .stage_s
            .iter()
            .chain(later)
            .map(|(name, wall_s)| StageTiming {
                name: name.clone(),
                wall_s: *wall_s,
            })
            .collect(),
        landscape_s: rep.landscape_s,
        threads: rayon::current_num_threads(),
        scenarios: rep
            .scenarios
            .iter()
            .map(|s| ScenarioTiming {
                name: s.experiment.name.clone(),
                seeded_s: s.wall_seeded_s,
                robustness_s: s.wall_robustness_s,
            })
            .collect(),
    };
    atomic_write(
        &dir.join("timing.json"),
        &serde_json::to_vec_pretty(&timing).expect("serialises"),
    )
}
