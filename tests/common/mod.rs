//! Shared fixtures: rigs from `experiments/rigs/` and published reference data.
#![allow(dead_code)]

use flexcrank::rig::Rig;
use std::path::PathBuf;

pub fn rig_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("experiments/rigs")
        .join(name)
}

/// Load a preset with `--set`-style overrides.
pub fn rig(name: &str, overrides: &[&str]) -> Rig {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    Rig::load(&rig_path(name), &o).expect("preset loads")
}

/// The eight paper scenarios (`experiments/paper/`), in the paper's order. `reproduce`
/// finds its scenarios with `studies::study::scenario_files`.
pub const PAPER_SCENARIOS: [&str; 8] = [
    "reduced-10x50",
    "reduced-10x250",
    "reduced-20x50",
    "reduced-20x250",
    "enlarged-10x50",
    "enlarged-10x250",
    "enlarged-20x50",
    "enlarged-20x250",
];

/// The [30, 80] mm variants of the enlarged scenarios (`experiments/paper/variants/`).
pub const VARIANT_SCENARIOS: [&str; 4] = [
    "enlarged30-10x50",
    "enlarged30-10x250",
    "enlarged30-20x50",
    "enlarged30-20x250",
];

/// Reference solution of the IVP Test Set `crank` at t = 0.1 (MEBDFI, atol = rtol = 1e-14),
/// first seven components (phi1, phi2, x3, q1..q4), from shared/reference/simeon-crank.md.
/// Digits as published (more than an f64 holds, on purpose).
#[allow(clippy::excessive_precision)]
pub const SIMEON_REF: [f64; 7] = [
    0.1500000000000104e+02,
    -0.3311734988256260e+00,
    0.1697373328427860e+00,
    0.1893192899613509e-03,
    0.2375751249879174e-04,
    -0.5323896770569702e-05,
    -0.8363313279112129e-05,
];

/// Mixed error significant digits of the test set over the first seven components.
pub fn mescd(y: &[f64]) -> f64 {
    SIMEON_REF
        .iter()
        .zip(y)
        .map(|(r, v)| -((v - r).abs() / (1.0 + r.abs())).log10())
        .fold(f64::INFINITY, f64::min)
}

/// Round to `digits` significant digits (snapshot text).
pub fn sig(v: f64, digits: usize) -> String {
    format!("{v:.*e}", digits - 1)
}

/// Snapshot text of a synthesis run: lengths to 6 significant digits (0.1 um), error to 4.
pub fn summary_text(
    exp: &flexcrank::experiment::Experiment,
    r: &flexcrank::experiment::studies::synth::SynthResult,
) -> String {
    let ga = r.solution.ga.as_ref().expect("a GA run");
    format!(
        "scenario: {}\nseed: {}\ngenerations: {}\nbest_l1_mm: {}\nbest_l2_mm: {}\nbest_error_m: {}\nconvergence_generation: {}\nevaluations: {}\ncache_hits: {}\npenalised: {}\n",
        exp.name,
        r.seed,
        exp.ga.generations,
        sig(ga.best_chromosome[0] * 1e3, 6),
        sig(ga.best_chromosome[1] * 1e3, 6),
        sig(ga.best_cost, 4),
        ga.convergence_generation,
        ga.totals.evaluations,
        ga.totals.cache_hits,
        ga.totals.penalised,
    )
}

/// Assert a snapshot stored under `golden/snapshots/`.
#[macro_export]
macro_rules! golden {
    ($name:expr, $text:expr) => {
        insta::with_settings!({
            snapshot_path => "../golden/snapshots",
            prepend_module_to_snapshot => false,
            info => &"re-mint with `make golden`, review with `git diff golden/`",
        }, {
            insta::assert_snapshot!($name, $text);
        })
    };
}

/// Run the flexcrank binary from the repository root: (exit code, standard error).
pub fn flexcrank(args: &[&str]) -> (i32, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_flexcrank"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// `flexcrank args` exits 2 with one line on standard error that contains every
/// `expect` (the bad-input contract); the caller checks that nothing was written.
pub fn assert_rejected(args: &[&str], expect: &[&str]) {
    let (code, err) = flexcrank(args);
    assert_eq!(code, 2, "{args:?}: exit {code}, stderr {err}");
    assert_eq!(
        err.trim_end().lines().count(),
        1,
        "{args:?}: not one line: {err}"
    );
    for e in expect {
        assert!(err.contains(e), "{args:?}: {err:?} lacks {e:?}");
    }
}

/// The paper's (l1, l2) as `[[design]]` tables (issue 12), Table I's reduced interval.
pub const LENGTHS_DESIGN: &str = r#"
[[design]]
key = "crank.length"
bounds = [0.045, 0.055]
reference = 0.050
display_unit = "mm"
display_scale = 1000.0
[[design]]
key = "rod.length"
bounds = [0.345, 0.355]
reference = 0.350
"#;

/// The reproduction's budget as `experiments/studies/` declares it.
#[allow(dead_code)]
pub fn study_budget() -> flexcrank::experiment::studies::study::Budget {
    flexcrank::experiment::file::plan::StudyPlan::load(std::path::Path::new("experiments/studies"))
        .expect("the study files load")
        .budget()
}

/// [`study_budget`] cut down for tests: robustness seeds, a generation cap, a landscape
/// grid, and the comparison's instances and simulations per run.
#[allow(dead_code)]
pub fn small_budget(
    seeds: u64,
    generations: usize,
    landscape: (usize, usize),
    compare: (u64, u64),
) -> flexcrank::experiment::studies::study::Budget {
    let mut b = study_budget();
    b.seeds = seeds;
    b.max_generations = Some(generations);
    b.landscape = landscape;
    if let Some(c) = &mut b.compare {
        (c.seeds, c.budget) = compare;
    }
    b
}

/// `f` on a rayon pool of `threads` workers (the determinism tests compare thread counts).
#[allow(dead_code)]
pub fn on_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

/// The report model of `rep` (with a variant study) as `reproduce` makes it: from the
/// result files, written into a temporary folder and read back.
pub fn model_from_files(
    rep: &flexcrank::experiment::studies::study::Reproduction,
    variants: Option<&flexcrank::experiment::verdicts::variants::VariantStudy>,
) -> flexcrank::experiment::model::ReportModel {
    let tmp = tempfile::tempdir().unwrap();
    flexcrank::experiment::results::output::write_reproduction(tmp.path(), rep).unwrap();
    if let Some(v) = variants {
        flexcrank::experiment::results::write_variants(tmp.path(), v).unwrap();
    }
    let beside: &[&str] = if variants.is_some() {
        &["variants"]
    } else {
        &[]
    };
    flexcrank::experiment::results::write_index(tmp.path(), rep, beside).unwrap();
    flexcrank::experiment::model::ReportModel::load(tmp.path()).unwrap()
}

/// The lengths of the shipped identification study (`experiments/studies/identification.toml`,
/// `[lengths]`): the paper's reduced interval, its reference and the fits' start.
pub fn study_lengths() -> flexcrank::experiment::file::study_file::Lengths {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("experiments/studies/identification.toml");
    flexcrank::experiment::file::study_file::LoadedStudy::load(&path)
        .expect("the shipped identification study loads")
        .study
        .lengths
}
