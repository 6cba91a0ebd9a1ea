//! Determinism: the same seed gives byte-identical results for any rayon
//! thread count and across consecutive runs; another seed differs.

use flexcrank::problem::{Bound, CostError, Problem};
use flexcrank::solve::ga::{Ga, GaOptions, GaResult, Initial, NoopObserver};

/// A smooth cost with an infeasible region (l1 >= 0.9 * l2 is rejected,
/// like a crank longer than its rod), so penalties are exercised too.
struct Crankish([Bound; 2]);

impl Problem for Crankish {
    fn bounds(&self) -> &[Bound] {
        &self.0
    }
    fn cost(&self, x: &[f64]) -> Result<f64, CostError> {
        if x[0] >= 0.9 * x[1] {
            return Err(CostError::Infeasible(format!("l1 = {} >= 0.9 l2", x[0])));
        }
        Ok(((x[0] - 0.05).powi(2) + (x[1] - 0.35).powi(2)).sqrt() + 1e-3 * (40.0 * x[0]).sin())
    }
}

fn problem() -> Crankish {
    Crankish([Bound::new(0.02, 0.4), Bound::new(0.1, 0.4)])
}

fn options() -> GaOptions {
    GaOptions {
        population_size: 16,
        generations: 30,
        elitism: 2,
        ..GaOptions::default()
    }
}

fn run(seed: u64) -> GaResult {
    Ga::new(options())
        .run(&problem(), Initial::Random, seed, &mut NoopObserver)
        .unwrap()
}

fn bytes(result: &GaResult) -> Vec<u8> {
    serde_json::to_vec(result).unwrap()
}

fn run_in_pool(threads: usize, seed: u64) -> Vec<u8> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| bytes(&run(seed)))
}

#[test]
fn same_seed_same_bytes_for_1_2_and_8_threads() {
    let reference = run_in_pool(1, 99);
    for threads in [2, 8] {
        assert!(
            run_in_pool(threads, 99) == reference,
            "{threads} threads differ from 1 thread"
        );
    }
    // The run is not trivial: it penalises designs and uses the cache.
    let r: GaResult = serde_json::from_slice(&reference).unwrap();
    assert!(r.totals.penalised > 0 && r.totals.cache_hits > 0);
    assert_eq!(r.history.len(), 31);
}

#[test]
fn consecutive_runs_are_identical() {
    let first = bytes(&run(5));
    let second = bytes(&run(5));
    assert!(first == second);
}

#[test]
fn a_different_seed_gives_a_different_history() {
    let a = run(5);
    let b = run(6);
    assert_ne!(
        serde_json::to_vec(&a.history).unwrap(),
        serde_json::to_vec(&b.history).unwrap()
    );
    assert_ne!(a.history[0].best_chromosome, b.history[0].best_chromosome);
}

#[test]
fn explicit_population_runs_are_reproducible_too() {
    let initial = Initial::Explicit(vec![
        vec![0.0458, 0.3544],
        vec![0.0541, 0.3456],
        vec![0.0536, 0.3529],
        vec![0.0458, 0.3549],
    ]);
    let go = || {
        let mut options = options();
        options.elitism = 1;
        Ga::new(options)
            .run(&problem(), initial.clone(), 1, &mut NoopObserver)
            .unwrap()
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(8)
        .build()
        .unwrap();
    assert!(bytes(&go()) == bytes(&pool.install(go)));
}

/// A run of G generations cut to its first g is, to the bit, the run of g generations
/// (`GaResult::truncated`, which lets the studies run 10x50 as the start of 10x250).
#[test]
fn a_truncated_run_is_the_shorter_run() {
    let long = run(7);
    for g in [1, 2, 5, 12, 30] {
        let short = Ga::new(GaOptions {
            generations: g,
            ..options()
        })
        .run(&problem(), Initial::Random, 7, &mut NoopObserver)
        .unwrap();
        assert!(
            bytes(&long.truncated(g).unwrap()) == bytes(&short),
            "{g} generations"
        );
    }
    assert!(long.truncated(31).is_none());
    // not trivial: the cut moves the best design and the counters
    assert_ne!(long.truncated(5).unwrap().totals, long.totals);
}

/// Seeds in lockstep (`Ga::run_seeds`, what the robustness and variant studies run) give
/// each seed's own run to the bit, on the paper's problem in the vector lanes (where
/// the lockstep changes which designs share a lane run) and on any thread count.
#[test]
fn seeds_in_lockstep_are_the_runs_alone() {
    use flexcrank::experiment::studies::synth;
    use flexcrank::experiment::LoadedExperiment;
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("experiments/paper/enlarged-10x50.toml");
    let exp = LoadedExperiment::load(&path, &["ga.generations=12".to_string()]).unwrap();
    let (_, problem) = synth::problem_for(&exp).unwrap();
    let e = &exp.experiment;
    let initial = Initial::Explicit(e.initial_chromosomes().unwrap());
    let ga = Ga::new(e.ga.clone());
    let seeds = [0, 3, 4, 11, 12];
    let alone: Vec<Vec<u8>> = seeds
        .iter()
        .map(|&s| {
            bytes(
                &ga.run(&problem, initial.clone(), s, &mut NoopObserver)
                    .unwrap(),
            )
        })
        .collect();
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let together = pool.install(|| ga.run_seeds(&problem, &initial, &seeds).unwrap());
        assert_eq!(together.len(), seeds.len());
        for ((t, a), s) in together.iter().zip(&alone).zip(seeds) {
            assert!(&bytes(t) == a, "seed {s} on {threads} threads");
        }
    }
    // the runs differ from one another (the test compares distinct runs)
    assert_ne!(alone[0], alone[1]);
}
