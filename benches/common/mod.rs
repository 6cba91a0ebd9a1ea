//! Fixtures shared by the criterion benches (`integrator`, `ga`) and the gungraun
//! instruction-count benches (`instructions`), so that both measure the same kernels.
//!
//! Every fixture is built from the committed presets and experiment files, the same the
//! tests use. Kernels:
//!
//! - `rhs_*`: [`RHS_BATCH`] right-hand-side evaluations `OdeSystem::rhs(t, y)` at states
//!   taken from the model's own trajectory (cycled), so the inputs are realistic;
//! - `paper_rig_response`: `Simulator::response()` of the paper rig (the GA's fast path);
//! - `simeon_run`: `Simulator::run()` of the Simeon preset to t = 0.1 (DOPRI5, rtol 1e-11);
//! - `ga_generation`: one GA generation of reduced-20x250: `Evaluator::evaluate` of the 20
//!   Table I chromosomes with a fresh cache (20 cost evaluations = 20 paper-rig responses
//!   plus rig clone, validation and RMS error each), on rayon's pool, as `Ga::run` does
//!   for every generation (breeding, a few microseconds, is not included); the problem
//!   (its target response) is built beforehand;
//! - `scenario_*`: a whole experiment as `flexcrank synth` runs it minus the file output:
//!   `synth::run` = rig load, target response, GA, best response.
//!
//! The deliberate slow-down switch ([`SLOWDOWN_ENV`]) lives here, in the harness, not in
//! src/: with `FLEXCRANK_PERF_SLOWDOWN=1` every kernel repeats 1/20 of its own
//! right-hand-side work (see [`SLOWDOWN_PARTS`]), so the regression gate can be shown to
//! fail.
#![allow(dead_code)] // each bench target uses a different subset

use flexcrank::experiment::LoadedExperiment;
use flexcrank::identify::Identification;
use flexcrank::integrate::OdeSystem;
use flexcrank::mechanism::augmented::Augmented;
use flexcrank::mechanism::reduced::{Reduced, Tabulated};
use flexcrank::mechanism::{responses_of, Mechanism, Simulator};
use flexcrank::problem::{Bound, CostError, Evaluation, Problem, Want};
use flexcrank::rig::Rig;
use flexcrank::solve::ga::evaluate::Evaluator;
use flexcrank::solve::ga::{Chromosome, NoopObserver};
use nalgebra::SVector;
use std::hint::black_box;
use std::path::PathBuf;

/// Right-hand-side evaluations per `rhs_*` kernel call.
pub const RHS_BATCH: usize = 1000;

/// Environment variable of the deliberate slow-down (any value but "" or "0" enables it).
pub const SLOWDOWN_ENV: &str = "FLEXCRANK_PERF_SLOWDOWN";

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn preset(name: &str, overrides: &[&str]) -> Rig {
    let path = root().join("experiments/rigs").join(name);
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    Rig::load(&path, &overrides).expect("preset loads")
}

pub fn experiment(name: &str, overrides: &[&str]) -> LoadedExperiment {
    let path = root().join("experiments/paper").join(name);
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    LoadedExperiment::load(&path, &overrides).expect("experiment loads")
}

// ---------------------------------------------------------------------------------------
// Slow-down switch

/// Whether the deliberate slow-down is on (read once per fixture, outside the kernels).
pub fn slowdown_enabled() -> bool {
    std::env::var(SLOWDOWN_ENV).is_ok_and(|v| !v.is_empty() && v != "0")
}

/// Every kernel repeats 1/SLOWDOWN_PARTS of its own right-hand-side work when slowed:
/// the first 1/20 of an RHS batch again, or a simulation of the same rig over 1/20 of
/// the interval (same step, so about 1/20 of the right-hand sides and coefficient
/// table) after each simulation. About +5 % instructions (measured changes in
/// scripts/perf/README.md).
pub const SLOWDOWN_PARTS: usize = 20;

/// The same rig over the first 1/SLOWDOWN_PARTS of its interval, at the same sample
/// spacing (so RK4 takes the same steps and DOPRI5 faces the same dynamics).
pub fn shortened(rig: &Rig) -> Rig {
    let mut r = rig.clone();
    let intervals = (rig.simulation.samples - 1).div_ceil(SLOWDOWN_PARTS);
    r.simulation.t_end =
        rig.simulation.t_end * intervals as f64 / (rig.simulation.samples - 1) as f64;
    r.simulation.samples = intervals + 1;
    r
}

// ---------------------------------------------------------------------------------------
// Right-hand-side fixtures

/// A model with [`RHS_BATCH`] states (t, y) from its own trajectory.
pub struct RhsFixture<M, const S: usize> {
    pub model: M,
    pub states: Vec<(f64, SVector<f64, S>)>,
    /// States evaluated a second time (the slow-down): none, or the first 1/20.
    pub extra: usize,
}

fn extra_states() -> usize {
    if slowdown_enabled() {
        RHS_BATCH / SLOWDOWN_PARTS
    } else {
        0
    }
}

impl<M: OdeSystem<S>, const S: usize> RhsFixture<M, S> {
    /// The kernel: sum of all right-hand sides (so nothing is optimised away).
    #[inline(never)]
    pub fn run(&self) -> SVector<f64, S> {
        let mut acc = SVector::<f64, S>::zeros();
        for (t, y) in self.states.iter().chain(&self.states[..self.extra]) {
            acc += self.model.rhs(*t, black_box(y));
        }
        acc
    }
}

/// Cycle the trajectory's samples up to [`RHS_BATCH`] states.
fn batch<const S: usize>(samples: Vec<(f64, SVector<f64, S>)>) -> Vec<(f64, SVector<f64, S>)> {
    samples.iter().cycle().take(RHS_BATCH).copied().collect()
}

fn augmented_fixture<const D: usize, const S: usize>(rig: &Rig) -> RhsFixture<Augmented<D, S>, S> {
    let traj = Simulator::new(rig).run().expect("simulates");
    let samples = traj
        .samples
        .iter()
        .map(|s| {
            let p = SVector::<f64, D>::from_column_slice(&s.p);
            let v = SVector::<f64, D>::from_column_slice(&s.v);
            (s.t, flexcrank::integrate::join(&p, &v))
        })
        .collect();
    RhsFixture {
        model: Augmented::<D, S>::new(&Mechanism::from_rig(rig)),
        states: batch(samples),
        extra: extra_states(),
    }
}

/// The paper rig's model before issue 10 (rigid-body stiffening, 2 modes, Numerov with
/// 2 steps per sample), pinned so that the RHS kernels keep their meaning whatever the
/// preset.
pub const RIGID_2: [&str; 3] = [
    "rod.stiffening=\"rigid\"",
    "rod.lateral_modes=2",
    "simulation.substeps=2",
];

/// The paper rig with the nonlinear stiffening model, `modes` modes, on its fast path
/// (fitted IMEX Numerov, one step per sample).
pub fn nonlinear_set(modes: usize) -> Vec<String> {
    vec![
        "rod.geometric_stiffening=true".into(),
        "rod.stiffening=\"nonlinear\"".into(),
        format!("rod.lateral_modes={modes}"),
        "simulation.integrator=\"numerov\"".into(),
        "simulation.substeps=1".into(),
    ]
}

fn pinned(extra: &[&str]) -> Rig {
    let mut set: Vec<&str> = RIGID_2.to_vec();
    set.extend_from_slice(extra);
    preset("paper-rig.toml", &set)
}

/// Augmented model of the paper rig (`simulation.formulation = augmented`): D = 5.
pub fn rhs_augmented_paper() -> RhsFixture<Augmented<5, 10>, 10> {
    augmented_fixture::<5, 10>(&pinned(&["simulation.formulation=augmented"]))
}

/// Augmented model of the Simeon preset (2 lateral + 2 axial coordinates): D = 7.
pub fn rhs_augmented_simeon() -> RhsFixture<Augmented<7, 14>, 14> {
    augmented_fixture::<7, 14>(&preset("simeon.toml", &[]))
}

fn reduced_states(rig: &Rig) -> Vec<(f64, SVector<f64, 4>)> {
    let traj = Simulator::new(rig).run().expect("simulates");
    batch(
        traj.samples
            .iter()
            .map(|s| (s.t, SVector::<f64, 4>::new(s.p[3], s.p[4], s.v[3], s.v[4])))
            .collect(),
    )
}

/// Reduced model of the paper rig (2 lateral modes, closed-form rigid motion per call).
pub fn rhs_reduced_paper() -> RhsFixture<Reduced<2, 4>, 4> {
    let rig = pinned(&[]);
    RhsFixture {
        model: Reduced::<2, 4>::new(&Mechanism::from_rig(&rig)),
        states: reduced_states(&rig),
        extra: extra_states(),
    }
}

/// The right-hand side RK4 calls on the reduced model (`integrator = "rk4"`: a table
/// look-up and 2 x 2 algebra), on the paper rig's coefficient table (built in the
/// fixture; the model is leaked so that the table can borrow it for the whole bench).
pub struct TabulatedFixture {
    pub table: Tabulated<'static, 2, 4>,
    pub states: Vec<(f64, SVector<f64, 4>)>,
    pub extra: usize,
}

pub fn rhs_tabulated_paper() -> TabulatedFixture {
    let rig = pinned(&[]);
    let s = &rig.simulation;
    let dt = 0.5 * s.t_end / (s.samples - 1) as f64 / s.substeps as f64;
    let model: &'static Reduced<2, 4> =
        Box::leak(Box::new(Reduced::<2, 4>::new(&Mechanism::from_rig(&rig))));
    TabulatedFixture {
        table: Tabulated::new(model, dt, s.t_end),
        states: reduced_states(&rig),
        extra: extra_states(),
    }
}

impl TabulatedFixture {
    #[inline(never)]
    pub fn run(&self) -> SVector<f64, 4> {
        let mut acc = SVector::<f64, 4>::zeros();
        for (t, y) in self.states.iter().chain(&self.states[..self.extra]) {
            acc += self.table.rhs(*t, black_box(y));
        }
        acc
    }
}

// ---------------------------------------------------------------------------------------
// Simulation fixtures

/// A simulator ready to run, with the slow-down's shortened twin.
pub struct SimFixture {
    pub sim: Simulator,
    pub extra: Option<Simulator>,
}

fn sim_fixture(rig: Rig) -> SimFixture {
    SimFixture {
        extra: slowdown_enabled().then(|| Simulator::new(&shortened(&rig))),
        sim: Simulator::new(&rig),
    }
}

pub fn paper_rig() -> SimFixture {
    sim_fixture(preset("paper-rig.toml", &[]))
}

/// The four-bar's coupler without stiffening or axial field, 3 lateral modes, on the
/// reduced equations (the synthesis experiments' model until they took
/// [`FOUR_BAR_STIFFENED_REDUCED`]; kept as the cheapest flexible four-bar).
pub const FOUR_BAR_UNSTIFFENED: [&str; 6] = [
    "coupler.geometric_stiffening=false",
    "coupler.axial=false",
    "coupler.lateral_modes=3",
    "simulation.formulation=reduced",
    "simulation.integrator=numerov",
    "simulation.substeps=4",
];

/// The preset's coupler without axial field on the reduced equations with the consistent
/// stiffening (`coupler.stiffening = "nonlinear"`, the preset's; 4 modes), under fitted
/// IMEX Numerov with one step per sample (h = 1e-4 s): the four-bar's vector-lane model
/// and the synthesis experiments' (experiments/four-bar/, over half a revolution there).
pub const FOUR_BAR_STIFFENED_REDUCED: [&str; 4] = [
    "coupler.axial=false",
    "simulation.formulation=reduced",
    "simulation.integrator=numerov",
    "simulation.substeps=1",
];

/// The four-bar preset (experiments/rigs/four-bar.toml) with `overrides`.
pub fn four_bar_preset(overrides: &[&str]) -> flexcrank::mechanism::four_bar::FourBarRig {
    let path = root().join("experiments/rigs/four-bar.toml");
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    flexcrank::mechanism::four_bar::FourBarRig::load(&path, &overrides).expect("preset loads")
}

/// The paper rig's model before issue 10 ([`RIGID_2`]).
pub fn paper_rig_rigid_2() -> SimFixture {
    sim_fixture(pinned(&[]))
}

/// The paper rig with the nonlinear model and `modes` modes ([`nonlinear_set`]). One
/// response is run while building the fixture, so that the kernel measures the steady
/// state (the unit-rod tensors are built once per process and mode count).
pub fn paper_rig_nonlinear(modes: usize) -> SimFixture {
    let set = nonlinear_set(modes);
    let set: Vec<&str> = set.iter().map(String::as_str).collect();
    let fixture = sim_fixture(preset("paper-rig.toml", &set));
    black_box(fixture.sim.response().expect("simulates"));
    fixture
}

pub fn simeon() -> SimFixture {
    sim_fixture(preset("simeon.toml", &[]))
}

/// The Simeon run at the loosest DOPRI5 tolerance that keeps mescd >= 10 (rtol 1e-8,
/// atol 1e-10: mescd 10.96, measured with `flexcrank simulate` and tests/common's mescd).
#[allow(dead_code)] // used by the criterion benches only
pub fn simeon_mescd10() -> SimFixture {
    sim_fixture(preset(
        "simeon.toml",
        &["simulation.rtol=1e-8", "simulation.atol=1e-10"],
    ))
}

/// Four designs of the paper rig (lengths about the reference) on the nonlinear model
/// with `modes` modes ([`nonlinear_set`]), simulated together in vector lanes
/// (`mechanism::responses_of`, what a GA generation does per batch), with the slow-down's
/// shortened twins.
pub struct LanesFixture {
    pub sims: Vec<Simulator>,
    pub extra: Option<Vec<Simulator>>,
}

pub fn paper_rig_lanes(modes: usize) -> LanesFixture {
    let set = nonlinear_set(modes);
    let rigs: Vec<Rig> = [(50.0, 350.0), (45.0, 345.0), (55.0, 355.0), (48.0, 352.0)]
        .iter()
        .map(|(l1, l2): &(f64, f64)| {
            let lengths = [
                format!("crank.length={}", l1 * 1e-3),
                format!("rod.length={}", l2 * 1e-3),
            ];
            let all: Vec<&str> = set.iter().chain(&lengths).map(String::as_str).collect();
            preset("paper-rig.toml", &all)
        })
        .collect();
    assert!(
        flexcrank::mechanism::in_lanes(&rigs),
        "the fixture runs in lanes"
    );
    let fixture = LanesFixture {
        sims: rigs.iter().map(Simulator::new).collect(),
        extra: slowdown_enabled()
            .then(|| rigs.iter().map(|r| Simulator::new(&shortened(r))).collect()),
    };
    black_box(fixture.responses());
    fixture
}

impl LanesFixture {
    /// `mechanism::responses_of` of the four designs.
    #[inline(never)]
    pub fn responses(&self) -> f64 {
        let r = responses_of(&self.sims);
        if let Some(extra) = &self.extra {
            black_box(responses_of(extra));
        }
        r.iter()
            .map(|r| {
                let w = &r.as_ref().expect("simulates").w_mid;
                w[w.len() / 2]
            })
            .sum()
    }
}

impl SimFixture {
    /// `Simulator::response()`: only w_mid (the GA's fast path).
    #[inline(never)]
    pub fn response(&self) -> f64 {
        let r = self.sim.response().expect("simulates");
        if let Some(extra) = &self.extra {
            black_box(extra.response().expect("simulates"));
        }
        r.w_mid[r.w_mid.len() / 2]
    }

    /// `Simulator::run()`: the full trajectory with multipliers and residuals.
    #[inline(never)]
    pub fn run(&self) -> f64 {
        let t = self.sim.run().expect("simulates");
        if let Some(extra) = &self.extra {
            black_box(extra.run().expect("simulates"));
        }
        t.samples.last().expect("samples").w_mid
    }
}

// ---------------------------------------------------------------------------------------
// GA fixtures

/// The identification problem; when slowed, every cost evaluation also simulates the
/// design over the shortened interval (inside the GA's parallel evaluation).
pub struct Slowed {
    pub inner: Identification,
    pub slowed: bool,
}

impl Problem for Slowed {
    fn bounds(&self) -> &[Bound] {
        self.inner.bounds()
    }
    fn cost(&self, x: &[f64]) -> Result<f64, CostError> {
        let c = self.inner.cost(x);
        self.slow(&[x]);
        c
    }
    fn batch_width(&self) -> usize {
        self.inner.batch_width()
    }
    /// The inner problem's batch (designs in lanes), then the slow-down's shortened runs.
    fn evaluate_batch(&self, xs: &[&[f64]], want: Want) -> Vec<Result<Evaluation, CostError>> {
        let r = self.inner.evaluate_batch(xs, want);
        self.slow(xs);
        r
    }
}

impl Slowed {
    /// When slowed: the designs `xs` over the shortened interval, in one batch.
    fn slow(&self, xs: &[&[f64]]) {
        if self.slowed {
            let rigs: Vec<Rig> = xs
                .iter()
                .filter_map(|x| self.inner.rig_for(x).ok())
                .filter_map(|r| r.slider_crank().map(shortened))
                .collect();
            black_box(flexcrank::mechanism::responses(&rigs));
        }
    }
}

/// One GA generation: the evaluation of an experiment's initial population (Table I),
/// with the problem (its target response) prebuilt.
pub struct GenerationFixture {
    pub exp: LoadedExperiment,
    pub population: Vec<Chromosome>,
    pub problem: Slowed,
}

/// Experiment overrides that set the rig fields `set` (`rig.` prefix).
pub fn rig_keys(set: &[impl AsRef<str>]) -> Vec<String> {
    set.iter().map(|s| format!("rig.{}", s.as_ref())).collect()
}

/// `model`: rig overrides (e.g. [`RIGID_2`]), so that the kernel does not move with the
/// preset.
pub fn ga_generation(name: &str, model: &[impl AsRef<str>]) -> GenerationFixture {
    let keys = rig_keys(model);
    let keys: Vec<&str> = keys.iter().map(String::as_str).collect();
    let exp = experiment(name, &keys);
    let (_, problem) =
        flexcrank::experiment::studies::synth::problem_for(&exp).expect("problem builds");
    GenerationFixture {
        population: exp
            .experiment
            .initial_chromosomes()
            .expect("explicit population"),
        exp,
        problem: Slowed {
            inner: problem,
            slowed: slowdown_enabled(),
        },
    }
}

impl GenerationFixture {
    /// `Evaluator::evaluate` of the whole population with a fresh run-wide cache: every
    /// distinct chromosome is a real cost evaluation (20 for Table I C1-C20), on rayon's
    /// pool, as in every generation of `Ga::run`.
    #[inline(never)]
    pub fn run(&self) -> Vec<f64> {
        let mut evaluator = Evaluator::new(&self.problem, self.exp.experiment.ga.penalty_cost);
        evaluator.evaluate(&self.population)
    }
}

/// A whole scenario: `synth::run(experiment, seed)`.
pub struct ScenarioFixture {
    pub exp: LoadedExperiment,
    /// Slow-down: the shortened reference rig, simulated once per response of the run.
    pub extra: Option<Simulator>,
}

pub fn scenario(name: &str, overrides: &[&str]) -> ScenarioFixture {
    let exp = experiment(name, overrides);
    let extra = slowdown_enabled().then(|| {
        let (_, problem) =
            flexcrank::experiment::studies::synth::problem_for(&exp).expect("problem builds");
        let rig = problem
            .rig_for(&exp.experiment.reference().expect("a reference"))
            .expect("reference rig");
        Simulator::new(&shortened(
            rig.slider_crank().expect("a slider-crank scenario"),
        ))
    });
    ScenarioFixture { exp, extra }
}

impl ScenarioFixture {
    #[inline(never)]
    pub fn run(&self) -> f64 {
        let r = flexcrank::experiment::studies::synth::run(
            &self.exp,
            self.exp.experiment.seed,
            &mut NoopObserver,
        )
        .expect("scenario runs");
        if let Some(extra) = &self.extra {
            // the run's responses: target, every evaluation, best response
            for _ in 0..r.solution.evaluations + 2 {
                black_box(extra.response().expect("simulates"));
            }
        }
        r.solution.cost
    }
}

/// Make the calling thread the only worker of rayon's global pool: parallel iterators
/// then run on this thread (needed under callgrind, which counts the benchmarked thread
/// only, and for deterministic counts). Idempotent.
pub fn single_thread_rayon() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .use_current_thread()
            .build_global()
            .expect("rayon global pool not yet built");
    });
}

// ---------------------------------------------------------------------------------------
// Many designs of one rig: the work of `flexcrank.responses` (benches/responses.rs)

/// Design `i` of the many-designs fixture, `[crank.length, rod.length]` (m): evenly
/// spread over the paper's reduced interval (l1 in [45, 55] mm, l2 in [345, 355] mm) by
/// the golden-ratio sequences, so that benches/python/overhead.py builds the very same
/// designs with the same floating-point operations (`(i * a) % 1.0` is exact in both).
pub fn design(i: usize) -> [f64; 2] {
    let frac = |a: f64| (i as f64 * a) % 1.0;
    [
        0.045 + 0.01 * frac(0.618_033_988_749_894_9),
        0.345 + 0.01 * frac(0.754_877_666_246_692_7),
    ]
}

/// What `flexcrank.responses(paper-rig.toml, {"crank.length": .., "rod.length": ..})`
/// hands to the core: the paper rig's design template, the two keys and `n` designs.
pub struct DesignsFixture {
    pub template: flexcrank::identify::design::RigTemplate,
    pub keys: Vec<Vec<String>>,
    pub xs: Vec<[f64; 2]>,
    pub samples: usize,
}

pub fn paper_rig_designs(n: usize) -> DesignsFixture {
    let rig = preset("paper-rig.toml", &[]);
    DesignsFixture {
        template: flexcrank::identify::design::RigTemplate::new(&rig).expect("tabulates"),
        keys: ["crank.length", "rod.length"]
            .iter()
            .map(|k| k.split('.').map(str::to_string).collect())
            .collect(),
        xs: (0..n).map(design).collect(),
        samples: Simulator::new(&rig).times.len(),
    }
}

impl DesignsFixture {
    /// `RigTemplate::responses_into` of every design into `out` (designs x samples), on
    /// rayon's current pool: each design built, health-checked and simulated, as
    /// `flexcrank.responses` does; panics if a design fails.
    pub fn run(&self, out: &mut [f64]) {
        let xs: Vec<&[f64]> = self.xs.iter().map(|x| x.as_slice()).collect();
        for r in self.template.responses_into(&self.keys, &xs, "w_mid", out) {
            r.expect("every design simulates");
        }
    }
}
