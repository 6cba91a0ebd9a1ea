//! `flexcrank compare` and `flexcrank merge`: every method of [`crate::solve::METHODS`]
//! on one experiment's identification at an equal budget of simulations, over problem
//! instances, with COCO-style statistics ([`crate::solve::stats`]).
//!
//! Instances, as COCO has them: seed s is an instance, the reference design drawn
//! uniformly inside the bounds and the target simulated there (with the experiment's
//! noise model, its seed offset by s), and the initial population drawn uniformly in the
//! bounds, all from s and the same for every method; a measured (CSV) target stays as it
//! is and only the population varies. The experiment's own instance (its reference and
//! its initial population, e.g. the paper's Table I/II) is one more row per method,
//! labelled `paper`; the statistics are over the seeded instances only.
//!
//! Files: `runs.csv` (one row per method and instance: each design variable by its key,
//! SI, plus `best_l1_mm,best_l2_mm` where the design is the paper's), `instances.csv`
//! (each seeded instance's reference, SI, so that a run's success can be checked
//! without simulating), `trace.csv`
//! (best-so-far at every improvement), `summary.json` ([`Summary`]), `manifest.json`
//! (what was run, for `merge`), `ecdf.png` and `error_vs_budget.png` with their data
//! (`ecdf.csv`, `error_vs_budget.csv`), and `timing.json`
//! (wall time and the comparison's own overhead; the only file that is not a pure
//! function of the input). A shard `K/N` runs the seeds s with s mod N = K - 1 (the
//! `paper` rows with shard 1); `merge` checks every field of every shard against the
//! rules a single run obeys and joins them into the bytes a single run writes. Floats
//! are written in Rust's shortest round-trip form, so a merge reads back exactly what the
//! shards computed.

pub(crate) mod figures;
pub(crate) mod section;

use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::experiment::file::spec::{self, within_tolerances};
use crate::experiment::results::table::Table;
use crate::experiment::results::{file_error, read_json};
use crate::experiment::{invalid, studies::synth, ExperimentError, LoadedExperiment};
use crate::identify::Identification;
use crate::io::{atomic_write, csv_bytes};
use crate::mechanism::health::{self, Estimate};
use crate::mechanism::AnyRig;
use crate::problem::{Bound, CostError, Evaluation, Problem, Want};
use crate::rig::fmt_num;
use crate::rng::Streams;
use crate::solve::ga::population::random_population;
use crate::solve::stats::{self, BudgetStat, RunRecord, TargetStat};
use crate::solve::{self, method, method_names, Method, Setup, TracePoint, METHODS};

/// Largest simulation budget per run (the resource estimate refuses far less on a
/// real rig; this bounds the grid of fixed budgets).
pub(crate) const MAX_BUDGET: u64 = 1_000_000_000;
/// Largest number of instances.
pub(crate) const MAX_SEEDS: u64 = 100_000;

/// Which part of the seeds a process runs: shard `index` of `count` (1-based).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub index: u64,
    pub count: u64,
}

impl Shard {
    /// The whole study.
    pub(crate) const ALL: Shard = Shard { index: 1, count: 1 };

    /// Parse `K/N` with 1 <= K <= N.
    pub(crate) fn parse(text: &str) -> Result<Self, ExperimentError> {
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
    /// The names the user gave the budget and the seeds (messages name them).
    pub flags: Flags,
}

/// The option names of a comparison's budget and instance count, as the command that
/// runs it spells them (`compare`: `--budget`, `--seeds`; `reproduce`:
/// `--compare-budget`, `--compare-seeds`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Flags {
    pub budget: &'static str,
    pub seeds: &'static str,
}

impl Flags {
    /// `flexcrank compare`.
    pub(crate) const COMPARE: Flags = Flags {
        budget: "--budget",
        seeds: "--seeds",
    };
    /// `flexcrank reproduce`.
    pub(crate) const REPRODUCE: Flags = Flags {
        budget: "--compare-budget",
        seeds: "--compare-seeds",
    };
}

impl Plan {
    /// Validate the command-line values of `compare` (nothing is run or written on error).
    pub fn new(
        methods: Option<&str>,
        budget: u64,
        seeds: u64,
        shard: Option<&str>,
    ) -> Result<Self, ExperimentError> {
        Self::named(methods, budget, seeds, shard, Flags::COMPARE)
    }

    /// [`Plan::new`] for a command whose budget and seeds options are named `flags`.
    pub(crate) fn named(
        methods: Option<&str>,
        budget: u64,
        seeds: u64,
        shard: Option<&str>,
        flags: Flags,
    ) -> Result<Self, ExperimentError> {
        let methods = match methods {
            None => METHODS.iter().collect(),
            Some(list) => parse_methods(list)?,
        };
        if !(1..=MAX_BUDGET).contains(&budget) {
            return Err(invalid(
                flags.budget,
                budget,
                &format!("must lie in 1..={MAX_BUDGET} simulations per run"),
            ));
        }
        if !(1..=MAX_SEEDS).contains(&seeds) {
            return Err(invalid(
                flags.seeds,
                seeds,
                &format!("must lie in 1..={MAX_SEEDS} instances"),
            ));
        }
        let shard = shard.map(Shard::parse).transpose()?.unwrap_or(Shard::ALL);
        if shard.count > seeds {
            return Err(invalid(
                "--shard",
                format!("{}/{}", shard.index, shard.count),
                &format!(
                    "N must not exceed {} = {seeds} (a shard with no instance)",
                    flags.seeds
                ),
            ));
        }
        Ok(Self {
            methods,
            budget,
            seeds,
            shard,
            flags,
        })
    }

    /// A comparison inside `reproduce` (the four-bar study's too): every method at
    /// `budget` simulations per run over seeds 0..`seeds`, named as `reproduce`'s options.
    pub(crate) fn reproduce(budget: u64, seeds: u64) -> Result<Self, ExperimentError> {
        Self::named(None, budget, seeds, None, Flags::REPRODUCE)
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

/// The experiment's own instance (its reference and initial population).
pub const PAPER_INSTANCE: &str = "paper";
/// An instance drawn from its seed.
pub const SEEDED_INSTANCE: &str = "seed";

/// What was run: `merge` accepts only shards whose manifests agree except for `shard`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    pub experiment: String,
    /// FNV-1a 64 of the experiment and rig as run (JSON), hex.
    pub experiment_digest: String,
    /// Design keys, in order.
    pub keys: Vec<String>,
    /// The experiment's own reference design (SI), where it has one.
    pub reference: Option<Vec<f64>>,
    /// Success tolerance per key (SI).
    pub tolerances: Vec<f64>,
    /// Bounds [lower, upper] per key (SI): every best design lies inside.
    pub bounds: Vec<[f64; 2]>,
    pub budget: u64,
    pub seeds: u64,
    pub methods: Vec<String>,
    pub shard: Shard,
}

/// One run (method, instance).
#[derive(Debug, Clone, PartialEq)]
pub struct RunRow {
    pub method: String,
    /// [`PAPER_INSTANCE`] or [`SEEDED_INSTANCE`].
    pub instance: String,
    pub seed: u64,
    pub evaluations: u64,
    pub cache_hits: u64,
    pub penalised: u64,
    pub best_error: f64,
    /// Best design (SI), one value per key.
    pub best: Vec<f64>,
    pub success: bool,
    pub trace: Vec<TracePoint>,
}

impl RunRow {
    /// Whether the row is a seeded instance (the statistics' runs).
    pub(crate) fn seeded(&self) -> bool {
        self.instance == SEEDED_INSTANCE
    }
}

/// A comparison's runs, in (method order, paper instance first, seed) order.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    pub manifest: Manifest,
    pub runs: Vec<RunRow>,
    /// The seeded instances of the comparison (or shard), by seed (`instances.csv`;
    /// `None` when read from a folder of an older version, which has no such file).
    pub instances: Option<Vec<InstanceRef>>,
}

/// A seeded instance as its runs were scored: the reference their success is decided
/// against (the experiment's own for a measured target, none without one).
#[derive(Debug, Clone, PartialEq)]
pub struct InstanceRef {
    pub seed: u64,
    pub reference: Option<Vec<f64>>,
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

/// Set to stop the running comparisons of [`run`] in this process early (a caller that
/// needs a flag of its own passes it to [`run_watched`]): from then on the runs not yet
/// started are skipped and every evaluation fails at once without simulating, so [`run`]
/// returns soon. A caller that sets it discards the result and clears it again; the
/// command line never sets it.
pub(crate) static STOP: AtomicBool = AtomicBool::new(false);

fn stopped() -> bool {
    STOP.load(Ordering::Relaxed)
}

fn stop_error() -> CostError {
    CostError::Failed("the comparison was interrupted".into())
}

/// The problem with its simulation time summed (for the overhead figure); batches are
/// passed through (and timed) whole; every evaluation fails at once once `stop` is true.
struct Timed<'p, P: Problem> {
    inner: &'p P,
    nanos: AtomicU64,
    stop: &'p (dyn Fn() -> bool + Sync),
}

impl<P: Problem> Problem for Timed<'_, P> {
    fn bounds(&self) -> &[Bound] {
        self.inner.bounds()
    }
    fn cost(&self, x: &[f64]) -> Result<f64, CostError> {
        if (self.stop)() {
            return Err(stop_error());
        }
        self.timed(|| self.inner.cost(x))
    }
    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, CostError> {
        if (self.stop)() {
            return Err(stop_error());
        }
        self.timed(|| self.inner.evaluate(x))
    }
    fn batch_width(&self) -> usize {
        self.inner.batch_width()
    }
    fn evaluate_batch(&self, xs: &[&[f64]], want: Want) -> Vec<Result<Evaluation, CostError>> {
        if (self.stop)() {
            return xs.iter().map(|_| Err(stop_error())).collect();
        }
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

/// The whole comparison's time and memory (every run may spend its budget; a cache
/// entry of about 100 bytes per simulation for the runs in flight, a trace of up to
/// 16 bytes per simulation per run) against the limits every command shares.
fn check_resources(plan: &Plan, per_sim: &Estimate) -> Result<(), ExperimentError> {
    let runs = plan.methods.len() as f64 * (plan.seeds as f64 / plan.shard.count as f64 + 1.0);
    let sims = runs * plan.budget as f64;
    let threads = rayon::current_num_threads() as f64;
    let est = Estimate {
        omega_max: per_sim.omega_max,
        steps: sims * per_sim.steps,
        memory_bytes: threads * (per_sim.memory_bytes + 100.0 * plan.budget as f64)
            + runs * 16.0 * plan.budget as f64,
        seconds: sims * per_sim.seconds,
    };
    let f = plan.flags;
    health::check_budget(&est, f.budget, &plan.budget.to_string()).map_err(|e| match e {
        crate::rig::RigError::Invalid { field, value, rule } => invalid(
            &field,
            value,
            &format!(
                "{rule} ({} runs of up to {} simulations: lower {}, {} or the methods, or shard the study)",
                fmt_num(runs),
                plan.budget,
                f.budget,
                f.seeds,
            ),
        ),
        other => ExperimentError::Rig(other),
    })
}

/// The whole comparison's time and memory, estimated from the experiment's rig without
/// simulating (the same estimate [`run`] checks before its first simulation): what
/// `compare --check` and `reproduce` check before any work.
pub(crate) fn check_plan(exp: &LoadedExperiment, plan: &Plan) -> Result<(), ExperimentError> {
    check_resources(plan, &synth::per_simulation(exp)?)
}

/// One problem instance: its identification problem, initial population, reference.
struct Instance {
    label: &'static str,
    seed: u64,
    problem: Identification,
    initial: Vec<Vec<f64>>,
    reference: Option<Vec<f64>>,
}

/// Key of the stream that draws instance `seed`'s reference (apart from the streams of
/// the methods and of the initial population, which use the seed itself).
fn reference_key(seed: u64) -> u64 {
    seed ^ 0x494E_5354_414E_4345 // "INSTANCE"
}

/// Draws of a reference that must simulate before an instance is refused.
const REFERENCE_DRAWS: u64 = 16;

/// Instance `seed`: the reference drawn in the bounds (a simulated target), the target
/// simulated there with the noise seed offset by `seed`, the population drawn in the
/// bounds; a measured target keeps the experiment's problem and reference.
fn seeded_instance(
    exp: &LoadedExperiment,
    rig: &AnyRig,
    base: &Identification,
    seed: u64,
) -> Result<Instance, ExperimentError> {
    let e = &exp.experiment;
    let bounds = e.bounds();
    let initial = random_population(e.population_size(), &bounds, &Streams::new(seed));
    let simulated = e
        .target
        .as_ref()
        .is_none_or(|t| t.kind == crate::experiment::file::TargetKind::Simulated);
    if !simulated {
        return Ok(Instance {
            label: SEEDED_INSTANCE,
            seed,
            problem: base.clone(),
            initial,
            reference: e.reference(),
        });
    }
    let mut last = None;
    for draw in 0..REFERENCE_DRAWS {
        let streams = Streams::new(reference_key(seed).wrapping_add(draw << 32));
        let reference = random_population(1, &bounds, &streams).remove(0);
        match spec::build_instance(exp, rig, &reference, seed) {
            Ok(problem) => {
                return Ok(Instance {
                    label: SEEDED_INSTANCE,
                    seed,
                    problem,
                    initial,
                    reference: Some(reference),
                })
            }
            Err(err) => last = Some(err),
        }
    }
    Err(invalid(
        "design[].bounds",
        format!("{:?}", e.design.iter().map(|d| d.bounds).collect::<Vec<_>>()),
        &format!(
            "no reference drawn for instance {seed} in {REFERENCE_DRAWS} draws could be simulated ({}); narrow the bounds to designs that simulate",
            last.map_or_else(String::new, |e| e.to_string())
        ),
    ))
}

/// Run the plan on the experiment (the instances of the plan's shard), in parallel over
/// runs.
pub fn run(
    exp: &LoadedExperiment,
    plan: &Plan,
) -> Result<(Comparison, CompareTiming), ExperimentError> {
    run_watched(exp, plan, &|_| {}, &stopped)
}

/// A finished run, as the `on_run` hook of `run_watched` sees it.
#[derive(Debug, Clone, Copy)]
pub struct RunDone<'a> {
    /// Runs finished so far, this one included (1-based; in the order they finish,
    /// which depends on the threads).
    pub finished: usize,
    /// Runs of the comparison.
    pub total: usize,
    pub run: &'a RunRow,
}

/// [`run`] with two hooks: `on_run` is called on the worker thread of each run as it
/// finishes; `stop` is polled before every run and every simulation and, once it
/// returns true, the runs not yet started are skipped and every evaluation of the runs
/// under way fails at once without simulating (they spend their budget in
/// microseconds), so this returns soon; the caller discards the result. With
/// hooks that do nothing and never stop, the comparison is [`run`]'s to the bit.
pub(crate) fn run_watched(
    exp: &LoadedExperiment,
    plan: &Plan,
    on_run: &(dyn Fn(RunDone<'_>) + Sync),
    stop: &(dyn Fn() -> bool + Sync),
) -> Result<(Comparison, CompareTiming), ExperimentError> {
    let start = Instant::now();
    let (rig, problem, per_sim) = synth::checked_problem(exp)?;
    let e = &exp.experiment;
    check_resources(plan, &per_sim)?;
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
        keys: e.keys().iter().map(|k| k.to_string()).collect(),
        reference: e.reference(),
        tolerances: e.tolerances(),
        bounds: e.bounds().iter().map(|b| [b.lower, b.upper]).collect(),
        budget: plan.budget,
        seeds: plan.seeds,
        methods: plan.methods.iter().map(|m| m.name.to_string()).collect(),
        shard: plan.shard,
    };
    let mut instances = Vec::new();
    if plan.shard.index == 1 {
        instances.push(Instance {
            label: PAPER_INSTANCE,
            seed: e.seed,
            initial: crate::experiment::file::optimizer::initial_designs(e, &e.bounds(), e.seed),
            reference: e.reference(),
            problem: problem.clone(),
        });
    }
    for seed in (0..plan.seeds).filter(|s| plan.shard.holds(*s)) {
        instances.push(seeded_instance(exp, &rig, &problem, seed)?);
    }
    let timed: Vec<Timed<'_, Identification>> = instances
        .iter()
        .map(|i| Timed {
            inner: &i.problem,
            nanos: AtomicU64::new(0),
            stop,
        })
        .collect();
    // Every method of one instance in lockstep (one problem: their new designs share the
    // vector lanes), the instances in parallel; rows in method-major order.
    let total = plan.methods.len() * instances.len();
    let finished = std::sync::atomic::AtomicUsize::new(0);
    let by_instance = (0..instances.len())
        .into_par_iter()
        .map(|i| {
            let rows = if stop() {
                // Stopped: the runs not yet started are not run at all.
                plan.methods
                    .iter()
                    .map(|m| skipped_run(&instances[i], m, e.design.len()))
                    .collect()
            } else {
                instance_runs(e, &instances[i], &timed[i], &plan.methods, plan.budget)
            };
            for row in &rows {
                on_run(RunDone {
                    finished: finished.fetch_add(1, Ordering::Relaxed) + 1,
                    total,
                    run: row,
                });
            }
            rows
        })
        .collect::<Vec<Vec<RunRow>>>();
    let mut columns: Vec<_> = by_instance.into_iter().map(Vec::into_iter).collect();
    let runs: Vec<RunRow> = (0..plan.methods.len())
        .flat_map(|_| {
            columns
                .iter_mut()
                .map(|c| c.next().expect("one row per method"))
                .collect::<Vec<_>>()
        })
        .collect();
    // An instance on which no method could score any design has no error to report
    // (every best would be the penalty): refused, as `synth` refuses such a run.
    let unscored = |r: &RunRow| r.penalised >= r.evaluations || !r.best_error.is_finite();
    if let Some(r) = runs.iter().find(|r| {
        runs.iter()
            .filter(|q| q.instance == r.instance && q.seed == r.seed)
            .all(unscored)
    }) {
        let (field, value) = synth::bounds_field(e);
        return Err(invalid(
            &field,
            value,
            &format!(
                "no design any method tried on instance {} {} could be simulated and scored ({} of {} penalised for {})",
                r.instance, r.seed, r.penalised, r.evaluations, r.method
            ),
        ));
    }
    let wall_s = start.elapsed().as_secs_f64();
    let threads = rayon::current_num_threads();
    let simulation_s = timed
        .iter()
        .map(|t| t.nanos.load(Ordering::Relaxed) as f64 * 1e-9)
        .sum::<f64>();
    let timing = CompareTiming {
        wall_s,
        simulation_s,
        threads,
        overhead_fraction: 1.0 - simulation_s / (wall_s * threads as f64),
    };
    let instances = instances
        .iter()
        .filter(|i| i.label == SEEDED_INSTANCE)
        .map(|i| InstanceRef {
            seed: i.seed,
            reference: i.reference.clone(),
        })
        .collect();
    let comparison = Comparison {
        manifest,
        runs,
        instances: Some(instances),
    };
    Ok((comparison, timing))
}

/// The row of a run [`run_watched`] did not start because it was stopped (no
/// evaluation, NaN best; the caller discards the comparison).
fn skipped_run(instance: &Instance, m: &Method, dim: usize) -> RunRow {
    RunRow {
        method: m.name.to_string(),
        instance: instance.label.to_string(),
        seed: instance.seed,
        evaluations: 0,
        cache_hits: 0,
        penalised: 0,
        best_error: f64::NAN,
        best: vec![f64::NAN; dim],
        success: false,
        trace: Vec::new(),
    }
}

/// The runs of every method of `methods` on `instance` at `budget` simulations each, in
/// lockstep ([`solve::run_together`]; each outcome is the method's run alone, to the bit).
fn instance_runs<P: Problem>(
    e: &crate::experiment::Experiment,
    instance: &Instance,
    problem: &P,
    methods: &[&Method],
    budget: u64,
) -> Vec<RunRow> {
    let setup = Setup::new(
        problem.bounds(),
        instance.initial.clone(),
        instance.seed,
        e.ga.clone(),
    );
    let mut solvers: Vec<Box<dyn solve::Solver>> =
        methods.iter().map(|m| (m.build)(&setup)).collect();
    let mut runs: Vec<(solve::Runner<'_, P>, &mut dyn solve::Solver)> = Vec::new();
    for s in solvers.iter_mut() {
        runs.push((
            solve::Runner::new(problem, budget, setup.ga.penalty_cost),
            &mut **s,
        ));
    }
    let outcomes = solve::run_together(problem, runs);
    methods
        .iter()
        .zip(outcomes)
        .map(|(m, out)| run_row(e, instance, m, out, problem.dim()))
        .collect()
}

/// The row of `m`'s run `out` on `instance`.
fn run_row(
    e: &crate::experiment::Experiment,
    instance: &Instance,
    m: &Method,
    out: solve::RunOutcome,
    dim: usize,
) -> RunRow {
    let (x, cost) = out.best.unwrap_or_else(|| (vec![f64::NAN; dim], f64::NAN));
    let success = instance
        .reference
        .as_ref()
        .is_some_and(|r| within_tolerances(&x, r, &e.tolerances()));
    RunRow {
        method: m.name.to_string(),
        instance: instance.label.to_string(),
        seed: instance.seed,
        evaluations: out.totals.evaluations,
        cache_hits: out.totals.cache_hits,
        penalised: out.totals.penalised,
        best_error: cost,
        best: x,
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

/// The experiment's own instance, per method.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PaperRun {
    pub method: String,
    pub best_error: f64,
    pub best: Vec<f64>,
    pub success: bool,
    pub evaluations: u64,
}

/// `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub experiment: String,
    pub budget: u64,
    pub seeds: u64,
    pub instance_rule: String,
    pub success_rule: String,
    pub keys: Vec<String>,
    /// The experiment's own reference (SI), where it has one.
    pub reference: Option<Vec<f64>>,
    /// Statistics over the seeded instances.
    pub methods: Vec<MethodSummary>,
    /// The experiment's own instance (the paper's reference and Table population).
    pub paper_instance: Vec<PaperRun>,
}

/// How instances are made (shown in `summary.json` and the report); 16 is
/// [`REFERENCE_DRAWS`].
pub(crate) const INSTANCE_RULE: &str = "seed s is a problem instance: the reference design drawn uniformly inside the bounds (the first of up to 16 draws whose target can be simulated) and the target simulated there (noise, if any, with its seed offset by s), the initial population drawn uniformly in the bounds, all from s and the same for every method (a measured target stays as it is; only the population varies); the experiment's own instance is reported apart as paper";

impl Comparison {
    /// The seeded runs of `method`.
    pub(crate) fn records(&self, method: &str) -> Vec<RunRecord> {
        self.runs
            .iter()
            .filter(|r| r.method == method && r.seeded())
            .map(|r| RunRecord {
                evaluations: r.evaluations,
                best_error: r.best_error,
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
        let m = &self.manifest;
        let tolerances: Vec<String> = m
            .keys
            .iter()
            .zip(&m.tolerances)
            .map(|(k, t)| format!("{k} {t}"))
            .collect();
        Summary {
            experiment: m.experiment.clone(),
            budget: m.budget,
            seeds: m.seeds,
            instance_rule: INSTANCE_RULE.into(),
            success_rule: format!(
                "every design variable within its tolerance (SI) of the instance's reference: {}",
                tolerances.join(", ")
            ),
            keys: m.keys.clone(),
            reference: m.reference.clone(),
            methods,
            paper_instance: self
                .runs
                .iter()
                .filter(|r| !r.seeded())
                .map(|r| PaperRun {
                    method: r.method.clone(),
                    best_error: r.best_error,
                    best: r.best.clone(),
                    success: r.success,
                    evaluations: r.evaluations,
                })
                .collect(),
        }
    }

    fn paper_design(&self) -> bool {
        self.manifest.keys == crate::experiment::PAPER_KEYS
    }

    /// `instances.csv`: `seed,reference_<key>...` (SI), one row per seeded instance;
    /// empty fields for an instance without a reference.
    pub(crate) fn instances_csv(&self) -> Vec<u8> {
        let rows = self.instances.iter().flatten().map(|i| {
            let mut f = vec![i.seed.to_string()];
            match &i.reference {
                Some(r) => f.extend(r.iter().map(|v| v.to_string())),
                None => f.extend(self.manifest.keys.iter().map(|_| String::new())),
            }
            f
        });
        csv_bytes(&self.instances_header(), rows)
    }

    fn instances_header(&self) -> Vec<String> {
        let mut h = vec!["seed".to_string()];
        h.extend(self.manifest.keys.iter().map(|k| format!("reference_{k}")));
        h
    }

    /// The header of `runs.csv`.
    pub(crate) fn runs_header(&self) -> Vec<String> {
        let mut h: Vec<String> = [
            "method",
            "instance",
            "seed",
            "evaluations",
            "cache_hits",
            "penalised",
            "best_error",
        ]
        .map(String::from)
        .to_vec();
        h.extend(self.manifest.keys.iter().map(|k| format!("best_{k}")));
        if self.paper_design() {
            h.extend(["best_l1_mm".to_string(), "best_l2_mm".to_string()]);
        }
        h.push("success".into());
        h
    }

    /// `runs.csv`.
    pub fn runs_csv(&self) -> Vec<u8> {
        let rows = self.runs.iter().map(|r| {
            let mut f = vec![
                r.method.clone(),
                r.instance.clone(),
                r.seed.to_string(),
                r.evaluations.to_string(),
                r.cache_hits.to_string(),
                r.penalised.to_string(),
                r.best_error.to_string(),
            ];
            f.extend(r.best.iter().map(f64::to_string));
            if self.paper_design() {
                f.extend(r.best.iter().map(|v| (v * 1e3).to_string()));
            }
            f.push(r.success.to_string());
            f
        });
        csv_bytes(&self.runs_header(), rows)
    }

    /// `trace.csv`.
    pub fn trace_csv(&self) -> Vec<u8> {
        let mut s = TRACE_HEADER.join(",") + "\n";
        for r in &self.runs {
            for p in &r.trace {
                s.push_str(&format!(
                    "{},{},{},{},{}\n",
                    r.method, r.instance, r.seed, p.evaluations, p.best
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
        let io = |e: std::io::Error| file_error(dir, e);
        std::fs::create_dir_all(dir).map_err(io)?;
        // The figures (drawn by the report layer, with their data as CSV beside them).
        for spec in [
            crate::experiment::compare::figures::ecdf_figure(self, "ecdf.png"),
            crate::experiment::compare::figures::error_figure(self, "error_vs_budget.png"),
        ] {
            crate::report::figures::write_figure(dir, &spec)
                .map_err(|e| file_error(e.path(), &e))?;
        }
        let mut manifest = serde_json::to_vec_pretty(&self.manifest).expect("manifest serialises");
        manifest.push(b'\n');
        for (name, bytes) in [
            ("manifest.json", manifest),
            ("runs.csv", self.runs_csv()),
            ("trace.csv", self.trace_csv()),
            ("instances.csv", self.instances_csv()),
            ("summary.json", self.summary_json()),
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

/// The columns of `trace.csv`.
const TRACE_HEADER: [&str; 5] = ["method", "instance", "seed", "evaluations", "best_error"];

/// Check a manifest against the rules a single run obeys.
fn check_manifest(dir: &Path, m: &Manifest) -> Result<(), ExperimentError> {
    let field = |name: &str| format!("{}/manifest.json {name}", dir.display());
    let bad = |name: &str, value: String, rule: &str| Err(invalid(&field(name), value, rule));
    if !(1..=MAX_BUDGET).contains(&m.budget) {
        return bad(
            "budget",
            m.budget.to_string(),
            &format!("must lie in 1..={MAX_BUDGET}"),
        );
    }
    if !(1..=MAX_SEEDS).contains(&m.seeds) {
        return bad(
            "seeds",
            m.seeds.to_string(),
            &format!("must lie in 1..={MAX_SEEDS}"),
        );
    }
    if m.methods.is_empty() {
        return bad("methods", "[]".into(), "must name at least one method");
    }
    parse_methods(&m.methods.join(","))
        .map_err(|e| invalid(&field("methods"), m.methods.join(","), &e.to_string()))?;
    if m.shard.index == 0 || m.shard.index > m.shard.count || m.shard.count > m.seeds {
        return bad(
            "shard",
            format!("{}/{}", m.shard.index, m.shard.count),
            "must be K/N with 1 <= K <= N <= seeds",
        );
    }
    if m.keys.is_empty() || m.tolerances.len() != m.keys.len() {
        return bad(
            "keys",
            m.keys.join(","),
            "must name every design variable, with one tolerance each",
        );
    }
    if m.reference
        .as_ref()
        .is_some_and(|r| r.len() != m.keys.len() || r.iter().any(|v| !v.is_finite()))
    {
        return bad(
            "reference",
            m.reference
                .as_ref()
                .map_or("none".into(), |r| format!("{r:?}")),
            "must have one finite value per key",
        );
    }
    if m.bounds.len() != m.keys.len()
        || m.bounds
            .iter()
            .any(|[lo, hi]| !(lo.is_finite() && hi.is_finite() && lo < hi))
    {
        return bad(
            "bounds",
            format!("{:?}", m.bounds),
            "must have one [lower, upper] per key, finite, lower < upper",
        );
    }
    if m.tolerances.iter().any(|t| !(t.is_finite() && *t > 0.0)) {
        return bad(
            "tolerances",
            format!("{:?}", m.tolerances),
            "must be positive and finite",
        );
    }
    Ok(())
}

/// Read a comparison (one shard) back from `dir`, checking every row against the rules
/// a single run obeys (a run per method and instance of the shard, counts within the
/// budget, finite non-negative errors, traces that improve).
pub fn read(dir: &Path) -> Result<Comparison, ExperimentError> {
    let manifest: Manifest = read_json(&dir.join("manifest.json"))?;
    check_manifest(dir, &manifest)?;
    let mut c = Comparison {
        manifest,
        runs: Vec::new(),
        instances: None,
    };
    read_runs(dir, &mut c)?;
    read_trace(dir, &mut c)?;
    read_instances(dir, &mut c)?;
    check_runs(dir, &c)?;
    Ok(c)
}

fn read_runs(dir: &Path, c: &mut Comparison) -> Result<(), ExperimentError> {
    let header = c.runs_header();
    let t = Table::with_header(&dir.join("runs.csv"), &header)?;
    let k = c.manifest.keys.len();
    let budget = c.manifest.budget;
    for r in t.rows() {
        let instance = r.f[1].to_string();
        if instance != PAPER_INSTANCE && instance != SEEDED_INSTANCE {
            return Err(r.bad(1, &r.f[1], "must be paper or seed"));
        }
        let evaluations: u64 = r.get(3)?;
        let penalised: u64 = r.get(5)?;
        if evaluations > budget || penalised > evaluations {
            return Err(r.bad(
                3,
                format!("{evaluations} ({penalised} penalised)"),
                &format!("must not exceed the budget {budget}, nor penalised the evaluations"),
            ));
        }
        let best = (7..7 + k)
            .map(|j| {
                let v: f64 = r.get(j)?;
                if v.is_finite() {
                    Ok(v)
                } else {
                    Err(r.bad(j, &r.f[j], "must be finite"))
                }
            })
            .collect::<Result<Vec<f64>, _>>()?;
        if c.paper_design() {
            for j in 0..2 {
                let at = 7 + k + j;
                let mm: f64 = r.get(at)?;
                if mm.to_bits() != (best[j] * 1e3).to_bits() {
                    return Err(r.bad(
                        at,
                        &r.f[at],
                        &format!("must equal {} x 1000 = {}", header[7 + j], best[j] * 1e3),
                    ));
                }
            }
        }
        c.runs.push(RunRow {
            method: r.f[0].to_string(),
            instance,
            seed: r.get(2)?,
            evaluations,
            cache_hits: r.get(4)?,
            penalised,
            best_error: r.finite(6)?,
            best,
            success: r.get(header.len() - 1)?,
            trace: Vec::new(),
        });
    }
    Ok(())
}

/// `instances.csv`, where the folder has one (folders of older versions have none):
/// one row per seeded instance of the shard, in seed order, each reference inside the
/// bounds and one the instance could have drawn ([`drawn_reference`]).
fn read_instances(dir: &Path, c: &mut Comparison) -> Result<(), ExperimentError> {
    if !dir.join("instances.csv").exists() {
        return Ok(());
    }
    let t = Table::with_header(&dir.join("instances.csv"), &c.instances_header())?;
    let m = &c.manifest;
    let seeds: Vec<u64> = (0..m.seeds).filter(|s| m.shard.holds(*s)).collect();
    let mut out = Vec::with_capacity(seeds.len());
    for (i, r) in t.rows().enumerate() {
        let seed: u64 = r.get(0)?;
        if seeds.get(i) != Some(&seed) {
            return Err(r.bad(
                0,
                seed,
                &format!(
                    "the shard {}/{} must list its seeded instances {seeds:?} once each, in order",
                    m.shard.index, m.shard.count
                ),
            ));
        }
        let reference = if r.f[1..].iter().all(|v| v.is_empty()) {
            None
        } else {
            let v = (1..=m.keys.len())
                .map(|j| r.get::<f64>(j))
                .collect::<Result<Vec<f64>, _>>()?;
            if !drawn_reference(m, seed, &v) {
                return Err(r.bad_line(&format!(
                    "must be the experiment's reference {} or one that instance {seed} draws in the bounds {:?}",
                    m.reference.as_ref().map_or("(none)".into(), |r| format!("{r:?}")),
                    m.bounds
                )));
            }
            Some(v)
        };
        out.push(InstanceRef { seed, reference });
    }
    if out.len() != seeds.len() {
        return Err(invalid(
            t.path(),
            format!("{} rows", out.len()),
            &format!("must list the shard's {} seeded instances", seeds.len()),
        ));
    }
    c.instances = Some(out);
    Ok(())
}
/// Whether `reference` is one instance `seed` can have: the experiment's own (a
/// measured target keeps it) or one of the [`REFERENCE_DRAWS`] draws of
/// [`seeded_instance`] in the manifest's bounds (bit for bit; which draw simulated is
/// not known without simulating).
fn drawn_reference(m: &Manifest, seed: u64, reference: &[f64]) -> bool {
    let same = |a: &[f64]| {
        a.len() == reference.len()
            && a.iter()
                .zip(reference)
                .all(|(x, y)| x.to_bits() == y.to_bits())
    };
    if m.reference.as_deref().is_some_and(same) {
        return true;
    }
    let bounds: Vec<crate::problem::Bound> = m
        .bounds
        .iter()
        .map(|&[lower, upper]| crate::problem::Bound { lower, upper })
        .collect();
    (0..REFERENCE_DRAWS).any(|draw| {
        let streams = Streams::new(reference_key(seed).wrapping_add(draw << 32));
        same(&random_population(1, &bounds, &streams)[0])
    })
}

fn read_trace(dir: &Path, c: &mut Comparison) -> Result<(), ExperimentError> {
    let t = Table::with_header(&dir.join("trace.csv"), &TRACE_HEADER)?;
    let index: std::collections::HashMap<(String, String, u64), usize> = c
        .runs
        .iter()
        .enumerate()
        .map(|(i, r)| ((r.method.clone(), r.instance.clone(), r.seed), i))
        .collect();
    for r in t.rows() {
        let seed: u64 = r.get(2)?;
        let at = *index
            .get(&(r.f[0].to_string(), r.f[1].to_string(), seed))
            .ok_or_else(|| r.bad_line("must name a run of runs.csv"))?;
        let run = &mut c.runs[at];
        let point = TracePoint {
            evaluations: r.get(3)?,
            best: r.finite(4)?,
        };
        let ordered = run
            .trace
            .last()
            .is_none_or(|q| point.evaluations > q.evaluations && point.best < q.best);
        if !ordered || point.evaluations > run.evaluations || point.evaluations == 0 {
            return Err(r.bad_line(
                "must improve on the run's previous trace point, within its evaluations",
            ));
        }
        run.trace.push(point);
    }
    Ok(())
}
/// Each method has exactly one run per instance of the shard, and no other.
fn check_runs(dir: &Path, c: &Comparison) -> Result<(), ExperimentError> {
    let m = &c.manifest;
    let mut expected: Vec<(String, String, Option<u64>)> = Vec::new();
    for method in &m.methods {
        if m.shard.index == 1 {
            expected.push((method.clone(), PAPER_INSTANCE.into(), None));
        }
        for s in (0..m.seeds).filter(|s| m.shard.holds(*s)) {
            expected.push((method.clone(), SEEDED_INSTANCE.into(), Some(s)));
        }
    }
    let got: Vec<(String, String, Option<u64>)> = c
        .runs
        .iter()
        .map(|r| {
            (
                r.method.clone(),
                r.instance.clone(),
                r.seeded().then_some(r.seed),
            )
        })
        .collect();
    if got != expected {
        let first = got
            .iter()
            .zip(&expected)
            .position(|(a, b)| a != b)
            .unwrap_or(got.len().min(expected.len()));
        return Err(invalid(
            &format!("{}/runs.csv line {}", dir.display(), first + 2),
            got.get(first).map_or("(end of file)".to_string(), |g| {
                let seed = g.2.map_or(String::new(), |s| format!(" seed {s}"));
                format!("{} {}{seed}", g.0, g.1)
            }),
            &format!(
                "the shard {}/{} must hold exactly one run per method and instance, in order ({} rows)",
                m.shard.index,
                m.shard.count,
                expected.len()
            ),
        ));
    }
    for (i, r) in c.runs.iter().enumerate() {
        let field = |name: &str| format!("{}/runs.csv line {} {name}", dir.display(), i + 2);
        for ((k, x), [lo, hi]) in m.keys.iter().zip(&r.best).zip(&m.bounds) {
            if !(lo <= x && x <= hi) {
                return Err(invalid(
                    &field(&format!("best_{k}")),
                    x,
                    &format!("must lie within the bounds [{lo}, {hi}] of the manifest"),
                ));
            }
        }
        // A run's best is the last point of its trace (the trace records every
        // improvement, the first simulation included).
        let last = r.trace.last().map(|p| p.best);
        if last.map(f64::to_bits) != Some(r.best_error.to_bits()) {
            return Err(invalid(
                &field("best_error"),
                r.best_error,
                &format!(
                    "must equal the last best_error of the run in trace.csv ({})",
                    last.map_or("none: the run has no trace point".into(), |v| v.to_string())
                ),
            ));
        }
        // Success is decided by the instance's reference and the manifest's tolerances:
        // the experiment's own for its instance, the recorded one for a seeded instance
        // (a folder of an older version records none: its seeded runs are not checked).
        let reference = if r.seeded() {
            match &c.instances {
                Some(list) => list
                    .iter()
                    .find(|i| i.seed == r.seed)
                    .map(|i| i.reference.as_ref()),
                None => None,
            }
        } else {
            Some(m.reference.as_ref())
        };
        if let Some(reference) = reference {
            let success = reference
                .is_some_and(|reference| within_tolerances(&r.best, reference, &m.tolerances));
            if success != r.success {
                return Err(invalid(
                    &field("success"),
                    r.success,
                    &format!(
                        "must be {success}: every design variable within its tolerance {:?} of the instance's reference {}",
                        m.tolerances,
                        reference.map_or("(none)".into(), |r| format!("{r:?}"))
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// Join shards: the same manifest but for the shard index (experiment, design keys,
/// reference, tolerances, bounds, budget, seeds, methods, shard count); every shard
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
        // the rule names both shards: which one was changed cannot be told
        let other = format!("{}/manifest.json", dirs[0].display());
        let checks = [
            (
                "experiment_digest",
                m.experiment_digest != m0.experiment_digest || m.experiment != m0.experiment,
                format!("{} ({})", m.experiment, m.experiment_digest),
                "every shard must come from the same experiment and rig",
            ),
            (
                "keys",
                m.keys != m0.keys,
                m.keys.join(","),
                "every shard must identify the same design variables",
            ),
            (
                "reference",
                m.reference != m0.reference,
                m.reference
                    .as_ref()
                    .map_or("none".into(), |r| format!("{r:?}")),
                "every shard must have the same reference design",
            ),
            (
                "tolerances",
                m.tolerances != m0.tolerances,
                format!("{:?}", m.tolerances),
                "every shard must have the same success tolerances",
            ),
            (
                "bounds",
                m.bounds != m0.bounds,
                format!("{:?}", m.bounds),
                "every shard must have the same bounds",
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
                let rule = format!("differs from {other} ({rule})");
                return Err(invalid(&field(name), value, &rule));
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
            r.seeded(),
            r.seed,
        )
    };
    // every shard records its instances (a single run's folder does), so the merged
    // runs' success is checked against the references they were scored on
    if let Some((dir, _)) = dirs.iter().zip(&parts).find(|(_, p)| p.instances.is_none()) {
        return Err(invalid(
            &format!("{}/instances.csv", dir.display()),
            "(missing)",
            "every shard must record its seeded instances' references (a folder written by this version has the file)",
        ));
    }
    let mut instances: Vec<InstanceRef> = Vec::new();
    let mut runs: Vec<RunRow> = Vec::new();
    for p in parts {
        instances.extend(p.instances.into_iter().flatten());
        runs.extend(p.runs);
    }
    instances.sort_by_key(|i| i.seed);
    runs.sort_by_key(|r| order(r));
    Ok(Comparison {
        manifest,
        runs,
        instances: Some(instances),
    })
}
