//! Result files of `flexcrank synth`: `history.csv`, `summary.json`, `response.csv`
//! (deterministic: same experiment and seed give the same bytes) and `timing.json`
//! (wall-clock, never compared).

use super::synth::SynthResult;
use super::Experiment;
use crate::io::atomic_write;
use crate::rig::Rig;
use serde::Serialize;
use std::path::Path;

/// `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub experiment: String,
    pub best_l1_m: f64,
    pub best_l2_m: f64,
    pub best_l1_mm: f64,
    pub best_l2_mm: f64,
    pub best_error_m: f64,
    pub convergence_generation: usize,
    pub evaluations: u64,
    pub cache_hits: u64,
    pub penalised: u64,
    pub seed: u64,
    pub generations: usize,
    pub population_size: usize,
    pub flexcrank_version: String,
    /// The experiment as run (overrides applied).
    pub settings: Experiment,
    /// The rig as run.
    pub rig: Rig,
}

impl Summary {
    pub fn new(exp: &Experiment, r: &SynthResult) -> Self {
        let best = &r.ga.best_chromosome;
        Self {
            experiment: exp.name.clone(),
            best_l1_m: best[0],
            best_l2_m: best[1],
            best_l1_mm: best[0] * 1e3,
            best_l2_mm: best[1] * 1e3,
            best_error_m: r.ga.best_cost,
            convergence_generation: r.ga.convergence_generation,
            evaluations: r.ga.totals.evaluations,
            cache_hits: r.ga.totals.cache_hits,
            penalised: r.ga.totals.penalised,
            seed: r.seed,
            generations: exp.ga.generations,
            population_size: r
                .ga
                .history
                .first()
                .map_or(0, |_| match exp.initial_chromosomes() {
                    Some(c) => c.len(),
                    None => exp.ga.population_size,
                }),
            flexcrank_version: env!("CARGO_PKG_VERSION").to_string(),
            settings: exp.clone(),
            rig: r.rig.clone(),
        }
    }
}

fn csv_bytes(header: &[&str], rows: impl Iterator<Item = Vec<String>>) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header).expect("in-memory write");
    for row in rows {
        w.write_record(row).expect("in-memory write");
    }
    w.into_inner().expect("in-memory flush")
}

/// `history.csv`: one row per generation.
pub fn history_csv(r: &SynthResult) -> Vec<u8> {
    let header = [
        "generation",
        "best_error_m",
        "mean_error_m",
        "worst_error_m",
        "best_l1_m",
        "best_l2_m",
        "evaluations",
        "cache_hits",
        "penalised",
    ];
    csv_bytes(
        &header,
        r.ga.history.iter().map(|g| {
            vec![
                g.generation.to_string(),
                g.best.to_string(),
                g.mean.to_string(),
                g.worst.to_string(),
                g.best_chromosome[0].to_string(),
                g.best_chromosome[1].to_string(),
                g.evaluations.to_string(),
                g.cache_hits.to_string(),
                g.penalised.to_string(),
            ]
        }),
    )
}

/// `response.csv`: t, target, best.
pub fn response_csv(r: &SynthResult) -> Vec<u8> {
    csv_bytes(
        &["t", "target", "best"],
        r.times
            .iter()
            .zip(&r.target)
            .zip(&r.best_response)
            .map(|((t, a), b)| vec![t.to_string(), a.to_string(), b.to_string()]),
    )
}

/// Wall-clock facts of a run (`timing.json`), kept apart from the deterministic files.
#[derive(Debug, Clone, Serialize)]
pub struct Timing {
    pub wall_s: f64,
    pub threads: usize,
}

/// Write the four result files into `dir` (each atomically).
pub fn write_all(
    dir: &Path,
    exp: &Experiment,
    r: &SynthResult,
    timing: &Timing,
) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    let summary = serde_json::to_vec_pretty(&Summary::new(exp, r)).expect("summary serialises");
    atomic_write(&dir.join("history.csv"), &history_csv(r))?;
    atomic_write(&dir.join("response.csv"), &response_csv(r))?;
    atomic_write(&dir.join("summary.json"), &summary)?;
    let timing = serde_json::to_vec_pretty(timing).expect("timing serialises");
    atomic_write(&dir.join("timing.json"), &timing)
}

use super::study::{Reproduction, RobustnessSummary};

/// `robustness/<scenario>.csv`: one row per seed.
pub fn robustness_csv(runs: &[super::study::SeedOutcome]) -> Vec<u8> {
    csv_bytes(
        &[
            "seed",
            "best_l1_mm",
            "best_l2_mm",
            "best_error_m",
            "convergence_generation",
            "evaluations",
            "within_1mm",
        ],
        runs.iter().map(|r| {
            vec![
                r.seed.to_string(),
                r.best_l1_mm.to_string(),
                r.best_l2_mm.to_string(),
                r.best_error_m.to_string(),
                r.convergence_generation.to_string(),
                r.evaluations.to_string(),
                r.within_1mm.to_string(),
            ]
        }),
    )
}

/// `landscape.csv`: l1_mm, l2_mm, error_m on the grid.
pub fn landscape_csv(rep: &Reproduction) -> Vec<u8> {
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
pub struct ReproductionTiming {
    pub total_s: f64,
    pub landscape_s: f64,
    /// Drawing the report's figures (s); None until the report is written.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub figures_s: Option<f64>,
    pub threads: usize,
    pub scenarios: Vec<ScenarioTiming>,
}

#[derive(Debug, Clone, Serialize)]
pub struct ScenarioTiming {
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
        write_all(
            &dir.join("scenarios").join(name),
            &s.experiment,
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
    write_comparisons(dir, rep)?;
    write_timing(dir, rep, None)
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

/// `timing.json` of a reproduction (wall times only; never compared), with the figures'
/// drawing time once the report is written.
pub fn write_timing(dir: &Path, rep: &Reproduction, figures_s: Option<f64>) -> std::io::Result<()> {
    let timing = ReproductionTiming {
        total_s: rep.wall_total_s,
        landscape_s: rep.landscape.wall_s,
        figures_s,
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
