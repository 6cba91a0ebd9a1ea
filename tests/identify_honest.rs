//! Honest identification results: an interval only at a verified least-squares optimum
//! (`identify::assess`), restarts against local minima (the least squares with restarts
//! that `synth` runs: `solve::restart`, `solve::lm`), bounds flagged. Reviewer findings 1-3 (see the module docs of `identify::assess`).
mod common;
use flexcrank::experiment::file::spec;
use flexcrank::experiment::LoadedExperiment;
use flexcrank::identify::lsq::{levenberg_marquardt, LmOptions};
use flexcrank::identify::{
    assess_identification, AssessOptions, Assessment, Design, Identification, Levels, Side, Target,
};
use flexcrank::problem::{Bound, Problem};
use flexcrank::solve::ga::GaOptions;
use flexcrank::solve::lm::LmRun;
use flexcrank::solve::restart::{run_recorded, LocalRecord};
use flexcrank::solve::{Ending, RunOutcome, Setup, Silent};
use std::path::PathBuf;
use std::time::Instant;

fn example(name: &str) -> Identification {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("experiments/identify")
        .join(format!("{name}.toml"));
    spec::build(&LoadedExperiment::load(&path, &[]).unwrap())
        .unwrap()
        .1
}

fn paper_lengths() -> Identification {
    example("paper-lengths")
}

fn mm(x: &[f64]) -> String {
    let v: Vec<String> = x.iter().map(|v| format!("{:.6}", v * 1e3)).collect();
    format!("({}) mm", v.join(", "))
}

/// The least squares with restarts of `synth` (a `[[design]]` experiment's default):
/// the registry's Levenberg-Marquardt from `initial`, then from uniform points, until
/// `budget` simulations are spent or a descent ends with the best cost at `stop_cost`.
struct Fit {
    out: RunOutcome,
    runs: Vec<LocalRecord>,
    x: Vec<f64>,
    cost: f64,
}

fn least_squares(
    p: &Identification,
    initial: Vec<Vec<f64>>,
    stop_cost: Option<f64>,
    budget: u64,
) -> Fit {
    let setup = Setup {
        bounds: p.bounds().to_vec(),
        initial,
        seed: 1,
        ga: GaOptions::default(),
        stop_cost,
    };
    let (out, runs) = run_recorded::<LmRun, _>(p, &setup, budget, &mut Silent);
    let (x, cost) = out.best.clone().expect("a design was simulated");
    Fit { out, runs, x, cost }
}

/// Stopped at the target's level (not on the budget).
fn stopped(m: &Fit) -> bool {
    m.out.ending == Ending::SolverDone
}

fn report(name: &str, m: &Fit, a: &Assessment, secs: f64) {
    println!(
        "{name}: least squares {} descents, {} simulations, {secs:.1} s: best {} cost {:.4e}, stopped at the target's level {}",
        m.runs.len(),
        m.out.totals.evaluations,
        mm(&m.x),
        m.cost,
        stopped(m)
    );
    println!(
        "{name}: assess at_optimum {} polished {} cost {:.4e} ({} simulations), GN step {:?}, warnings {:?}",
        a.at_optimum,
        mm(&a.polished_x),
        a.polished_cost,
        a.polish_evaluations,
        a.gauss_newton_step,
        a.warnings
    );
    for e in &a.uncertainty.parameters {
        println!(
            "{name}:   {} = {:.9} mm, se {:?} mm, ci95 {:?} mm",
            e.key,
            e.value * 1e3,
            e.std_error.map(|v| v * 1e3),
            e.ci95.map(|c| [c[0] * 1e3, c[1] * 1e3])
        );
    }
}

#[test]
fn least_squares_recovers_the_paper_lengths_and_assess_confirms() {
    let p = paper_lengths();
    let levels = Levels::of(&p);
    assert!(levels.noise.is_none());
    let t0 = Instant::now();
    let start = flexcrank::identify::run::default_start(&p);
    let m = least_squares(&p, vec![start], Some(levels.stop_cost()), 1000);
    let secs = t0.elapsed().as_secs_f64();
    let a = assess_identification(&p, &m.x, m.cost, &AssessOptions::default()).unwrap();
    report("paper-lengths", &m, &a, secs);
    assert!(
        stopped(&m) && m.out.totals.evaluations <= 1000,
        "{:?}",
        m.out
    );
    for (d, v) in p.designs().iter().zip(&m.x) {
        let r = d.reference.unwrap();
        assert!((v / r - 1.0).abs() < 1e-6, "{}: {v} vs {r}", d.key);
    }
    assert!(a.at_optimum, "{a:?}");
    assert!(a.active_bounds.is_empty() && !a.residual_warning, "{a:?}");
    assert!(!a.systematic_residual && a.warnings.is_empty(), "{a:?}");
    for e in &a.uncertainty.parameters {
        let [lo, hi] = e.ci95.expect("an interval at a verified optimum");
        let r = e.reference.unwrap();
        assert!(lo <= r && r <= hi, "{}: [{lo}, {hi}] excludes {r}", e.key);
    }
}

#[test]
fn a_noisy_target_keeps_its_intervals() {
    let p = example("lengths-30db");
    let levels = Levels::of(&p);
    let s = levels.noise.expect("30 dB noise");
    let t0 = Instant::now();
    let start = flexcrank::identify::run::default_start(&p);
    let m = least_squares(&p, vec![start], Some(levels.stop_cost()), 1000);
    let secs = t0.elapsed().as_secs_f64();
    let a = assess_identification(&p, &m.x, m.cost, &AssessOptions::default()).unwrap();
    report("lengths-30db", &m, &a, secs);
    println!(
        "lengths-30db: noise level {s:.4e}, cost / noise {:.4}, lag-1 autocorrelation {:.4}",
        m.cost / s,
        a.residual_autocorrelation
    );
    assert!(stopped(&m), "{:?}", m.out);
    assert!(
        a.at_optimum && !a.residual_warning && !a.systematic_residual,
        "{a:?}"
    );
    assert!(a.uncertainty.parameters.iter().all(|e| e.ci95.is_some()));
}

#[test]
fn a_ga_like_stop_gets_no_interval() {
    let p = paper_lengths();
    let x = [0.0501734, 0.349822];
    let cost = p.cost(&x).unwrap();
    let a = assess_identification(&p, &x, cost, &AssessOptions::default()).unwrap();
    println!(
        "GA-like point {}: cost {cost:.4e}; polished {} cost {:.4e}, {} simulations; warnings {:?}",
        mm(&x),
        mm(&a.polished_x),
        a.polished_cost,
        a.polish_evaluations,
        a.warnings
    );
    assert!(!a.at_optimum);
    assert!(!a.warnings.is_empty());
    assert!(a
        .uncertainty
        .parameters
        .iter()
        .all(|e| e.ci95.is_none() && e.std_error.is_none()));
    // The polish itself reaches the truth (it is what the warning reports).
    assert!(
        (a.polished_x[1] / 0.350 - 1.0).abs() < 1e-6,
        "{:?}",
        a.polished_x
    );
    assert!(AssessOptions::default().polish_budget + 10 >= a.polish_evaluations);
}

fn table_ii() -> Vec<Vec<f64>> {
    [
        [67.7, 349.4],
        [75.5, 384.9],
        [48.0, 367.8],
        [56.8, 344.6],
        [44.6, 315.6],
        [78.2, 349.7],
        [59.2, 369.8],
        [66.3, 320.5],
        [44.9, 367.7],
        [28.9, 312.5],
    ]
    .iter()
    .map(|c| c.iter().map(|v| v * 1e-3).collect())
    .collect()
}

/// The enlarged interval with the ANCF peer curve of (45, 366) mm as a CSV target, on
/// the rig settings of `experiments/identify/peer-omega300.toml`.
fn enlarged_peer() -> Identification {
    let rig = common::rig(
        "paper-rig.toml",
        &["rod.stiffening=\"nonlinear\"", "rod.lateral_modes=4"],
    );
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("golden/peer/w_mid_l45_l366_omega300.csv");
    let times = flexcrank::mechanism::Simulator::new(&rig).times;
    let target = Target::from_csv(&path, "t", &["w_mid".into()], &times).unwrap();
    let designs = Design::paper_lengths(
        [Bound::new(0.020, 0.080), Bound::new(0.300, 0.400)],
        [0.045, 0.366],
    );
    Identification::new(&rig, designs, target, None).unwrap()
}

fn near_45_366(x: &[f64]) -> bool {
    (x[0] - 0.045).abs() <= 0.05e-3 && (x[1] - 0.366).abs() <= 0.05e-3
}

#[test]
fn enlarged_interval_peer_target_least_squares_or_warning() {
    let p = enlarged_peer();
    let levels = Levels::of(&p);
    for (name, initial) in [("C1", table_ii()[..1].to_vec()), ("C1-C10", table_ii())] {
        let t0 = Instant::now();
        let m = least_squares(&p, initial, Some(levels.stop_cost()), 1000);
        let secs = t0.elapsed().as_secs_f64();
        let a = assess_identification(&p, &m.x, m.cost, &AssessOptions::default()).unwrap();
        report(&format!("enlarged peer from {name}"), &m, &a, secs);
        for r in &m.runs {
            println!(
                "  start {} (given {}) -> {} cost {:?}",
                mm(&r.start),
                r.given,
                r.best.as_ref().map_or("-".into(), |(x, _)| mm(x)),
                r.best.as_ref().map(|(_, c)| *c),
            );
        }
        assert!(m.out.totals.evaluations <= 1000);
        assert!(
            near_45_366(&m.x) || !a.warnings.is_empty(),
            "{name}: {:?} {a:?}",
            m.out.best
        );
        if near_45_366(&m.x) {
            assert!(a.at_optimum && !a.residual_warning, "{name}: {a:?}");
            // The peer differs in form from the engine (ANCF against 4 modes): the
            // residual is systematic and the Gaussian intervals are withheld.
            assert!(a.systematic_residual, "{name}: {a:?}");
            assert!(a.uncertainty.parameters.iter().all(|e| e.ci95.is_none()));
        }
    }
}

#[test]
fn single_lm_in_a_local_minimum_gets_a_residual_warning() {
    let p = enlarged_peer();
    let t0 = Instant::now();
    let lm = levenberg_marquardt(&p, &table_ii()[0], &LmOptions::default()).unwrap();
    let secs = t0.elapsed().as_secs_f64();
    let a = assess_identification(&p, &lm.x, lm.cost, &AssessOptions::default()).unwrap();
    println!(
        "single LM from C1: {} cost {:.4e}, {} simulations, converged {}, {secs:.1} s; signal RMS {:.4e}; assess at_optimum {} warnings {:?}",
        mm(&lm.x),
        lm.cost,
        lm.evaluations,
        lm.converged,
        a.levels.signal_rms,
        a.at_optimum,
        a.warnings
    );
    // The premise (finding 2): LM from C1 stops far from the peer's design.
    assert!(!near_45_366(&lm.x), "{lm:?}");
    assert!(a.residual_warning, "{a:?}");
    assert!(a.uncertainty.parameters.iter().all(|e| e.ci95.is_none()));
}

#[test]
fn a_fit_on_a_bound_is_flagged_and_gets_no_interval_for_it() {
    let rig = common::rig("paper-rig.toml", &[]);
    // Truth l1 = 50 mm outside the searched [40, 48] mm: the fit ends on 48 mm.
    let designs = Design::paper_lengths(
        [Bound::new(0.040, 0.048), Bound::new(0.345, 0.355)],
        [0.050, 0.350],
    );
    let p = Identification::simulated(&rig, designs, &[0.050, 0.350], &["w_mid".into()]).unwrap();
    let lm = levenberg_marquardt(&p, &[0.044, 0.348], &LmOptions::default()).unwrap();
    let a = assess_identification(&p, &lm.x, lm.cost, &AssessOptions::default()).unwrap();
    println!(
        "bound fit: {} cost {:.4e}; assess at_optimum {} active {:?} warnings {:?}",
        mm(&lm.x),
        lm.cost,
        a.at_optimum,
        a.active_bounds,
        a.warnings
    );
    assert_eq!(a.active_bounds.len(), 1, "{a:?}");
    let b = &a.active_bounds[0];
    assert_eq!(
        (b.key.as_str(), b.side, b.held),
        ("crank.length", Side::Upper, true)
    );
    let l1 = &a.uncertainty.parameters[0];
    assert!(l1.ci95.is_none() && l1.std_error.is_none());
    assert!(a
        .warnings
        .iter()
        .any(|w| w.contains("crank.length ends on its upper bound")));
    assert!(a.uncertainty.correlation.is_empty());
}

#[test]
fn least_squares_with_restarts_is_bit_identical_for_one_and_two_threads() {
    let p = paper_lengths();
    // No given starts and no stop level: uniform starts until the budget is spent.
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| least_squares(&p, Vec::new(), None, 120))
    };
    let (one, two) = (run(1), run(2));
    assert!(one.runs.len() >= 2, "{:?}", one.runs);
    assert!(one.runs.iter().all(|r| !r.given));
    assert_eq!(format!("{:?}", one.out), format!("{:?}", two.out));
    assert_eq!(one.runs, two.runs);
    assert_eq!(
        one.x.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        two.x.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
    );
    assert_eq!(one.out.totals.evaluations, 120);
}

#[test]
fn bad_options_and_inputs_are_errors_naming_the_field() {
    let p = paper_lengths();
    let bad = AssessOptions {
        step_tolerance: f64::NAN,
        ..AssessOptions::default()
    };
    let e = assess_identification(&p, &[0.05, 0.35], 0.0, &bad).unwrap_err();
    assert!(e.to_string().contains("assess.step_tolerance"), "{e}");
    let e = assess_identification(&p, &[0.06, 0.35], 0.0, &AssessOptions::default()).unwrap_err();
    assert!(e.to_string().contains("x[0] (crank.length)"), "{e}");
}
