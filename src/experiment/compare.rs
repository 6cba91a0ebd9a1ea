//! `flexcrank compare` and `flexcrank merge` (issue 11): every method of
//! [`crate::solve::METHODS`] on one experiment's length identification (paper eq. 7,
//! bounds eq. 8, initial population Tables I/II) at an equal budget of simulations,
//! over seeds 0..N, with COCO-style statistics ([`crate::solve::stats`]).
//!
//! Files: `runs.csv` (one row per method and seed), `trace.csv` (best-so-far at every
//! improvement), `summary.json` ([`Summary`]), `manifest.json` (what was run, for
//! `merge`), `ecdf.png`, `error_vs_budget.png`, and `timing.json` (wall time and the
//! comparison's own overhead; the only file that is not a pure function of the input).
//! A shard `K/N` runs the seeds s with s mod N = K - 1; `merge` joins shards into the
//! bytes a single run writes. Floats are written in Rust's shortest round-trip form, so
//! a merge reads back exactly what the shards computed.

use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::{invalid, synth, ExperimentError, LoadedExperiment};
use crate::io::atomic_write;
use crate::problem::{Bound, CostError, Evaluation, Problem, Want};
use crate::rng::Streams;
use crate::solve::ga::population::random_population;
use crate::solve::plots::{self, Series};
use crate::solve::stats::{self, BudgetStat, RunRecord, TargetStat};
use crate::solve::{self, method, method_names, Method, Setup, Silent, TracePoint, METHODS};

/// Success: both lengths within this distance of the reference (issue 11), m.
pub const SUCCESS_TOLERANCE_M: f64 = 1e-3;

/// Which part of the seeds a process runs: shard `index` of `count` (1-based).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub index: u64,
    pub count: u64,
}

impl Shard {
    /// The whole study.
    pub const ALL: Shard = Shard { index: 1, count: 1 };

    /// Parse `K/N` with 1 <= K <= N.
    pub fn parse(text: &str) -> Result<Self, ExperimentError> {
        let rule = "must be K/N with integers 1 <= K <= N";
        let (k, n) = text
            .split_once('/')
            .and_then(|(k, n)| Some((k.trim().parse::<u64>().ok()?, n.trim().parse::<u64>().ok()?)))
            .ok_or_else(|| invalid("--shard", text, rule))?;
        if k == 0 || n == 0 || k > n {
            return Err(invalid("--shard", text, rule));
        }
        Ok(Self { index: k, count: n })
    }

    fn holds(&self, seed: u64) -> bool {
        seed % self.count == self.index - 1
    }
}

/// What a comparison runs.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    pub methods: Vec<&'static Method>,
    pub budget: u64,
    pub seeds: u64,
    pub shard: Shard,
}

impl Plan {
    /// Validate the command-line values (nothing is run or written on error).
    pub fn new(
        methods: Option<&str>,
        budget: u64,
        seeds: u64,
        shard: Option<&str>,
    ) -> Result<Self, ExperimentError> {
        let methods = match methods {
            None => METHODS.iter().collect(),
            Some(list) => parse_methods(list)?,
        };
        if budget == 0 {
            return Err(invalid("--budget", 0, "must be at least 1 simulation"));
        }
        if seeds == 0 {
            return Err(invalid("--seeds", 0, "must be at least 1"));
        }
        let shard = shard.map(Shard::parse).transpose()?.unwrap_or(Shard::ALL);
        Ok(Self {
            methods,
            budget,
            seeds,
            shard,
        })
    }
}

fn parse_methods(list: &str) -> Result<Vec<&'static Method>, ExperimentError> {
    let mut out: Vec<&'static Method> = Vec::new();
    for name in list.split(',').map(str::trim) {
        let m = method(name).ok_or_else(|| {
            invalid(
                "--methods",
                name,
                &format!("unknown method; known: {}", method_names()),
            )
        })?;
        if out.iter().any(|o| o.name == m.name) {
            return Err(invalid("--methods", name, "is listed twice"));
        }
        out.push(m);
    }
    Ok(out)
}

/// What was run: `merge` accepts only shards whose manifests agree except for `shard`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    pub experiment: String,
    /// FNV-1a 64 of the experiment and rig as run (JSON), hex.
    pub experiment_digest: String,
    pub reference_mm: [f64; 2],
    pub budget: u64,
    pub seeds: u64,
    pub methods: Vec<String>,
    pub shard: Shard,
}

/// One run (method, seed).
#[derive(Debug, Clone, PartialEq)]
pub struct RunRow {
    pub method: String,
    pub seed: u64,
    pub evaluations: u64,
    pub cache_hits: u64,
    pub penalised: u64,
    pub best_error_m: f64,
    pub best_l1_mm: f64,
    pub best_l2_mm: f64,
    pub success: bool,
    pub trace: Vec<TracePoint>,
}

/// A comparison's runs, in (method order, seed) order.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    pub manifest: Manifest,
    pub runs: Vec<RunRow>,
}

/// Wall time and the comparison's own overhead (`timing.json`, not deterministic).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CompareTiming {
    pub wall_s: f64,
    pub simulation_s: f64,
    pub threads: usize,
    /// 1 - simulation time / (wall time x threads): everything but the simulations.
    pub overhead_fraction: f64,
}

/// The problem with its simulation time summed (for the overhead figure); batches are
/// passed through (and timed) whole.
struct Timed<'p, P: Problem> {
    inner: &'p P,
    nanos: AtomicU64,
}

impl<P: Problem> Problem for Timed<'_, P> {
    fn bounds(&self) -> &[Bound] {
        self.inner.bounds()
    }
    fn cost(&self, x: &[f64]) -> Result<f64, CostError> {
        self.timed(|| self.inner.cost(x))
    }
    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, CostError> {
        self.timed(|| self.inner.evaluate(x))
    }
    fn batch_width(&self) -> usize {
        self.inner.batch_width()
    }
    fn evaluate_batch(&self, xs: &[&[f64]], want: Want) -> Vec<Result<Evaluation, CostError>> {
        self.timed(|| self.inner.evaluate_batch(xs, want))
    }
}

impl<P: Problem> Timed<'_, P> {
    /// `f()`, its wall time added to the simulation time.
    fn timed<T>(&self, f: impl FnOnce() -> T) -> T {
        let start = Instant::now();
        let out = f();
        self.nanos
            .fetch_add(start.elapsed().as_nanos() as u64, Ordering::Relaxed);
        out
    }
}

fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x100_0000_01b3)
    })
}

/// Run the plan on the experiment (seeds of the plan's shard), in parallel over runs.
pub fn run(
    exp: &LoadedExperiment,
    plan: &Plan,
) -> Result<(Comparison, CompareTiming), ExperimentError> {
    let start = Instant::now();
    let (rig, problem) = synth::problem_for(exp)?;
    let e = &exp.experiment;
    let digest = fnv1a(
        format!(
            "{}\n{}",
            serde_json::to_string(e).expect("experiment serialises"),
            serde_json::to_string(&rig).expect("rig serialises")
        )
        .as_bytes(),
    );
    let manifest = Manifest {
        experiment: e.name.clone(),
        experiment_digest: format!("{digest:016x}"),
        reference_mm: e.reference_mm,
        budget: plan.budget,
        seeds: plan.seeds,
        methods: plan.methods.iter().map(|m| m.name.to_string()).collect(),
        shard: plan.shard,
    };
    let timed = Timed {
        inner: &problem,
        nanos: AtomicU64::new(0),
    };
    let tasks: Vec<(&Method, u64)> = plan
        .methods
        .iter()
        .flat_map(|&m| {
            (0..plan.seeds)
                .filter(|s| plan.shard.holds(*s))
                .map(move |s| (m, s))
        })
        .collect();
    let runs = tasks
        .par_iter()
        .map(|&(m, seed)| one_run(exp, &timed, m, seed, plan.budget))
        .collect();
    let wall_s = start.elapsed().as_secs_f64();
    let threads = rayon::current_num_threads();
    let simulation_s = timed.nanos.load(Ordering::Relaxed) as f64 * 1e-9;
    let timing = CompareTiming {
        wall_s,
        simulation_s,
        threads,
        overhead_fraction: 1.0 - simulation_s / (wall_s * threads as f64),
    };
    Ok((Comparison { manifest, runs }, timing))
}

fn one_run<P: Problem>(
    exp: &LoadedExperiment,
    problem: &P,
    m: &Method,
    seed: u64,
    budget: u64,
) -> RunRow {
    let e = &exp.experiment;
    let bounds = problem.bounds().to_vec();
    let initial = e
        .initial_chromosomes()
        .unwrap_or_else(|| random_population(e.ga.population_size, &bounds, &Streams::new(seed)));
    let setup = Setup {
        bounds,
        initial,
        seed,
        ga: e.ga.clone(),
    };
    let out = solve::run_method(m, problem, &setup, budget, &mut Silent);
    let (x, cost) = out.best.unwrap_or((vec![f64::NAN; 2], f64::NAN));
    let reference = e.reference();
    let success = (x[0] - reference[0]).abs() <= SUCCESS_TOLERANCE_M
        && (x[1] - reference[1]).abs() <= SUCCESS_TOLERANCE_M;
    RunRow {
        method: m.name.to_string(),
        seed,
        evaluations: out.totals.evaluations,
        cache_hits: out.totals.cache_hits,
        penalised: out.totals.penalised,
        best_error_m: cost,
        best_l1_mm: x[0] * 1e3,
        best_l2_mm: x[1] * 1e3,
        success,
        trace: out.trace,
    }
}

/// Per-method statistics (a report section can take it as is).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MethodSummary {
    pub method: String,
    pub runs: usize,
    pub success_fraction: f64,
    pub median_error_m: f64,
    pub q1_error_m: f64,
    pub q3_error_m: f64,
    /// ERT and fraction reached per target (1e-3 .. 1e-8 m, 5 per decade).
    pub targets: Vec<TargetStat>,
    /// Best-so-far error at 1, 2, 5, 10, ... simulations and at the budget.
    pub fixed_budget: Vec<BudgetStat>,
}

/// `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub experiment: String,
    pub budget: u64,
    pub seeds: u64,
    pub success_rule: String,
    pub reference_mm: [f64; 2],
    pub methods: Vec<MethodSummary>,
}

impl Comparison {
    fn records(&self, method: &str) -> Vec<RunRecord> {
        self.runs
            .iter()
            .filter(|r| r.method == method)
            .map(|r| RunRecord {
                evaluations: r.evaluations,
                best_error: r.best_error_m,
                success: r.success,
                trace: r.trace.clone(),
            })
            .collect()
    }

    /// The statistics of every method.
    pub fn summary(&self) -> Summary {
        let methods = self
            .manifest
            .methods
            .iter()
            .map(|name| {
                let runs = self.records(name);
                let errors: Vec<f64> = runs.iter().map(|r| r.best_error).collect();
                let stream = METHODS
                    .iter()
                    .position(|m| m.name == name)
                    .unwrap_or(METHODS.len());
                MethodSummary {
                    method: name.clone(),
                    runs: runs.len(),
                    success_fraction: runs.iter().filter(|r| r.success).count() as f64
                        / runs.len().max(1) as f64,
                    median_error_m: stats::quantile(&errors, 0.5),
                    q1_error_m: stats::quantile(&errors, 0.25),
                    q3_error_m: stats::quantile(&errors, 0.75),
                    targets: stats::target_stats(&runs, stream),
                    fixed_budget: stats::budget_stats(&runs, self.manifest.budget),
                }
            })
            .collect();
        Summary {
            experiment: self.manifest.experiment.clone(),
            budget: self.manifest.budget,
            seeds: self.manifest.seeds,
            success_rule: format!(
                "both lengths within {} mm of the reference",
                SUCCESS_TOLERANCE_M * 1e3
            ),
            reference_mm: self.manifest.reference_mm,
            methods,
        }
    }

    /// `runs.csv`.
    pub fn runs_csv(&self) -> Vec<u8> {
        let mut s = String::from("method,seed,evaluations,cache_hits,penalised,best_error_m,best_l1_mm,best_l2_mm,success\n");
        for r in &self.runs {
            s.push_str(&format!(
                "{},{},{},{},{},{},{},{},{}\n",
                r.method,
                r.seed,
                r.evaluations,
                r.cache_hits,
                r.penalised,
                r.best_error_m,
                r.best_l1_mm,
                r.best_l2_mm,
                r.success
            ));
        }
        s.into_bytes()
    }

    /// `trace.csv`.
    pub fn trace_csv(&self) -> Vec<u8> {
        let mut s = String::from("method,seed,evaluations,best_error_m\n");
        for r in &self.runs {
            for p in &r.trace {
                s.push_str(&format!(
                    "{},{},{},{}\n",
                    r.method, r.seed, p.evaluations, p.best
                ));
            }
        }
        s.into_bytes()
    }

    /// `summary.json`.
    pub fn summary_json(&self) -> Vec<u8> {
        let mut v = serde_json::to_vec_pretty(&self.summary()).expect("summary serialises");
        v.push(b'\n');
        v
    }

    /// Write every file into `dir` (each atomically).
    pub fn write(&self, dir: &Path, timing: Option<&CompareTiming>) -> Result<(), ExperimentError> {
        let io = |e: std::io::Error| ExperimentError::File {
            path: dir.display().to_string(),
            reason: e.to_string(),
        };
        let names: Vec<String> = self.manifest.methods.clone();
        let records: Vec<Vec<RunRecord>> = names.iter().map(|n| self.records(n)).collect();
        let series: Vec<Series<'_>> = names
            .iter()
            .zip(&records)
            .map(|(n, r)| Series { method: n, runs: r })
            .collect();
        let title = format!(
            "{}: {} seeds, budget {}",
            self.manifest.experiment, self.manifest.seeds, self.manifest.budget
        );
        let plot = |e: plots::PlotError| ExperimentError::File {
            path: dir.display().to_string(),
            reason: e.to_string(),
        };
        let ecdf = plots::ecdf_png(&series, self.manifest.budget, &title).map_err(plot)?;
        let error = plots::error_png(&series, self.manifest.budget, &title).map_err(plot)?;
        let mut manifest = serde_json::to_vec_pretty(&self.manifest).expect("manifest serialises");
        manifest.push(b'\n');
        for (name, bytes) in [
            ("manifest.json", manifest),
            ("runs.csv", self.runs_csv()),
            ("trace.csv", self.trace_csv()),
            ("summary.json", self.summary_json()),
            ("ecdf.png", ecdf),
            ("error_vs_budget.png", error),
        ] {
            atomic_write(&dir.join(name), &bytes).map_err(io)?;
        }
        if let Some(t) = timing {
            let bytes = serde_json::to_vec_pretty(t).expect("timing serialises");
            atomic_write(&dir.join("timing.json"), &bytes).map_err(io)?;
        }
        Ok(())
    }
}

fn read_text(dir: &Path, name: &str) -> Result<String, ExperimentError> {
    let path = dir.join(name);
    std::fs::read_to_string(&path).map_err(|e| ExperimentError::File {
        path: path.display().to_string(),
        reason: e.to_string(),
    })
}

fn parse<T: std::str::FromStr>(
    path: &str,
    line: usize,
    field: &str,
    v: &str,
) -> Result<T, ExperimentError> {
    v.parse().map_err(|_| {
        invalid(
            &format!("{path} line {line} {field}"),
            v,
            "is not a valid value",
        )
    })
}

/// Read a comparison (one shard) back from `dir`.
pub fn read(dir: &Path) -> Result<Comparison, ExperimentError> {
    let manifest: Manifest =
        serde_json::from_str(&read_text(dir, "manifest.json")?).map_err(|e| {
            ExperimentError::File {
                path: dir.join("manifest.json").display().to_string(),
                reason: e.to_string(),
            }
        })?;
    let runs_path = dir.join("runs.csv").display().to_string();
    let mut runs = Vec::new();
    for (i, line) in read_text(dir, "runs.csv")?.lines().enumerate().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 9 {
            return Err(invalid(
                &format!("{runs_path} line {}", i + 1),
                line,
                "must have 9 fields",
            ));
        }
        let p = &runs_path;
        runs.push(RunRow {
            method: f[0].to_string(),
            seed: parse(p, i + 1, "seed", f[1])?,
            evaluations: parse(p, i + 1, "evaluations", f[2])?,
            cache_hits: parse(p, i + 1, "cache_hits", f[3])?,
            penalised: parse(p, i + 1, "penalised", f[4])?,
            best_error_m: parse(p, i + 1, "best_error_m", f[5])?,
            best_l1_mm: parse(p, i + 1, "best_l1_mm", f[6])?,
            best_l2_mm: parse(p, i + 1, "best_l2_mm", f[7])?,
            success: parse(p, i + 1, "success", f[8])?,
            trace: Vec::new(),
        });
    }
    let trace_path = dir.join("trace.csv").display().to_string();
    let index: std::collections::HashMap<(String, u64), usize> = runs
        .iter()
        .enumerate()
        .map(|(i, r)| ((r.method.clone(), r.seed), i))
        .collect();
    for (i, line) in read_text(dir, "trace.csv")?.lines().enumerate().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let bad = || {
            invalid(
                &format!("{trace_path} line {}", i + 1),
                line,
                "must name a run of runs.csv",
            )
        };
        if f.len() != 4 {
            return Err(bad());
        }
        let seed: u64 = parse(&trace_path, i + 1, "seed", f[1])?;
        let run = &mut runs[*index.get(&(f[0].to_string(), seed)).ok_or_else(bad)?];
        run.trace.push(TracePoint {
            evaluations: parse(&trace_path, i + 1, "evaluations", f[2])?,
            best: parse(&trace_path, i + 1, "best_error_m", f[3])?,
        });
    }
    Ok(Comparison { manifest, runs })
}

/// Join shards: same experiment, budget, seeds, methods and shard count; every shard
/// exactly once. Runs are put back in (method order, seed) order.
pub fn merge(dirs: &[&Path]) -> Result<Comparison, ExperimentError> {
    let parts: Vec<Comparison> = dirs.iter().map(|d| read(d)).collect::<Result<_, _>>()?;
    let first = parts
        .first()
        .ok_or_else(|| invalid("merge", "no folders", "needs at least one shard folder"))?;
    let m0 = &first.manifest;
    let mut seen = vec![false; m0.shard.count as usize];
    for (dir, part) in dirs.iter().zip(&parts) {
        let m = &part.manifest;
        let field = |name: &str| format!("{}/manifest.json {name}", dir.display());
        let checks = [
            (
                "experiment_digest",
                m.experiment_digest != m0.experiment_digest || m.experiment != m0.experiment,
                format!("{} ({})", m.experiment, m.experiment_digest),
                "every shard must come from the same experiment and rig",
            ),
            (
                "budget",
                m.budget != m0.budget,
                m.budget.to_string(),
                "every shard must have the same budget",
            ),
            (
                "seeds",
                m.seeds != m0.seeds,
                m.seeds.to_string(),
                "every shard must have the same number of seeds",
            ),
            (
                "methods",
                m.methods != m0.methods,
                m.methods.join(","),
                "every shard must run the same methods",
            ),
            (
                "shard",
                m.shard.count != m0.shard.count,
                format!("{}/{}", m.shard.index, m.shard.count),
                "every shard must have the same shard count",
            ),
        ];
        for (name, bad, value, rule) in checks {
            if bad {
                return Err(invalid(&field(name), value, rule));
            }
        }
        let slot = &mut seen[(m.shard.index - 1) as usize];
        if *slot {
            return Err(invalid(
                &field("shard"),
                format!("{}/{}", m.shard.index, m.shard.count),
                "is given twice",
            ));
        }
        *slot = true;
    }
    if let Some(missing) = seen.iter().position(|s| !s) {
        return Err(invalid(
            "merge",
            format!("shard {}/{}", missing + 1, m0.shard.count),
            "is missing",
        ));
    }
    let mut manifest = m0.clone();
    manifest.shard = Shard::ALL;
    let order = |r: &RunRow| {
        (
            manifest
                .methods
                .iter()
                .position(|m| *m == r.method)
                .unwrap_or(usize::MAX),
            r.seed,
        )
    };
    let mut runs: Vec<RunRow> = parts.into_iter().flat_map(|p| p.runs).collect();
    runs.sort_by_key(|r| order(r));
    Ok(Comparison { manifest, runs })
}
