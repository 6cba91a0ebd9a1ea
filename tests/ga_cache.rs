//! Evaluation cache and counters: duplicates are evaluated once, failed or
//! non-finite designs are penalised and counted, the observer sees every
//! generation.

use std::sync::atomic::{AtomicU64, Ordering};

use flexcrank::problem::{Bound, CostError, Problem};
use flexcrank::solve::ga::{Ga, GaOptions, GenerationRecord, Initial, NoopObserver, Observer};

/// Counts its real evaluations; fails for `x[0] > 0.5`, returns NaN for
/// `x[1] > 0.9`.
struct Counting {
    bounds: [Bound; 2],
    calls: AtomicU64,
}

impl Counting {
    fn new() -> Self {
        Self {
            bounds: [Bound::new(0.0, 1.0), Bound::new(0.0, 1.0)],
            calls: AtomicU64::new(0),
        }
    }
    fn calls(&self) -> u64 {
        self.calls.load(Ordering::SeqCst)
    }
}

impl Problem for Counting {
    fn bounds(&self) -> &[Bound] {
        &self.bounds
    }
    fn cost(&self, x: &[f64]) -> Result<f64, CostError> {
        self.calls.fetch_add(1, Ordering::SeqCst);
        if x[0] > 0.5 {
            return Err(CostError::Failed("integration diverged".into()));
        }
        if x[1] > 0.9 {
            return Ok(f64::NAN);
        }
        Ok(x[0] + x[1])
    }
}

fn options(generations: usize, crossover: f64, mutation: f64) -> GaOptions {
    GaOptions {
        generations,
        crossover_probability: crossover,
        mutation_probability: mutation,
        penalty_cost: 10.0,
        ..GaOptions::default()
    }
}

#[test]
fn duplicates_in_the_initial_population_are_evaluated_once() {
    let (a, b) = (vec![0.1, 0.2], vec![0.3, 0.4]);
    let initial = vec![a.clone(), a.clone(), b.clone(), a.clone(), b.clone()];
    let problem = Counting::new();
    let r = Ga::new(options(1, 0.9, 0.3))
        .run(&problem, Initial::Explicit(initial), 0, &mut NoopObserver)
        .unwrap();
    let g0 = &r.history[0];
    assert_eq!((g0.evaluations, g0.cache_hits, g0.penalised), (2, 3, 0));
    assert_eq!(problem.calls(), r.totals.evaluations);
    assert_eq!(r.totals.evaluations + r.totals.cache_hits, 10);
}

#[test]
fn negative_zero_is_a_different_key_but_equal_values_are_not() {
    // The cache is keyed on exact bits: 0.0 and -0.0 are two designs.
    let problem = Counting::new();
    let initial = vec![vec![0.0, 0.25], vec![-0.0, 0.25], vec![0.0, 0.25]];
    let r = Ga::new(options(1, 0.0, 0.0))
        .run(&problem, Initial::Explicit(initial), 0, &mut NoopObserver)
        .unwrap();
    assert_eq!(r.history[0].evaluations, 2);
}

#[test]
fn without_crossover_and_mutation_only_the_initial_designs_are_evaluated() {
    let initial: Vec<Vec<f64>> = (0..8).map(|i| vec![0.05 * i as f64, 0.1]).collect();
    let problem = Counting::new();
    let r = Ga::new(options(20, 0.0, 0.0))
        .run(&problem, Initial::Explicit(initial), 4, &mut NoopObserver)
        .unwrap();
    assert_eq!(r.totals.evaluations, 8);
    assert_eq!(r.totals.cache_hits, 8 * 20);
    assert_eq!(problem.calls(), 8);
    // Best design 0.0 + 0.1 at index 0, kept by elitism.
    assert_eq!(r.best_chromosome, vec![0.0, 0.1]);
    assert_eq!(r.convergence_generation, 0);
}

#[test]
fn failed_and_non_finite_designs_get_the_penalty_and_are_counted() {
    let initial = vec![
        vec![0.1, 0.1],  // ok: 0.2
        vec![0.6, 0.1],  // Err
        vec![0.6, 0.1],  // same Err design: cache hit, not counted twice
        vec![0.2, 0.95], // NaN
        vec![0.3, 0.3],  // ok: 0.6
    ];
    let problem = Counting::new();
    let r = Ga::new(options(1, 0.9, 0.3))
        .run(&problem, Initial::Explicit(initial), 0, &mut NoopObserver)
        .unwrap();
    let g0 = &r.history[0];
    assert_eq!((g0.evaluations, g0.cache_hits, g0.penalised), (4, 1, 2));
    assert_eq!(g0.worst, 10.0);
    assert_eq!(g0.best, 0.1 + 0.1);
    assert!((g0.mean - (0.2 + 10.0 + 10.0 + 10.0 + 0.6) / 5.0).abs() < 1e-12);
}

#[test]
fn penalties_accumulate_over_a_random_run() {
    let problem = Counting::new();
    let r = Ga::new(GaOptions {
        population_size: 20,
        ..options(30, 0.9, 0.3)
    })
    .run(&problem, Initial::Random, 8, &mut NoopObserver)
    .unwrap();
    // About half the box fails, so penalties occur, yet the best is feasible.
    assert!(r.totals.penalised > 5, "{:?}", r.totals);
    assert!(r.best_cost < 10.0 && r.best_chromosome[0] <= 0.5);
    assert_eq!(problem.calls(), r.totals.evaluations);
    assert_eq!(r.totals.evaluations + r.totals.cache_hits, 20 * 31);
    let counters: Vec<(u64, u64, u64)> = r
        .history
        .iter()
        .map(|g| (g.evaluations, g.cache_hits, g.penalised))
        .collect();
    assert!(counters
        .windows(2)
        .all(|w| w[0].0 <= w[1].0 && w[0].1 <= w[1].1 && w[0].2 <= w[1].2));
    // Elites are never re-evaluated: at least one cache hit per generation.
    assert!(r.totals.cache_hits >= 30);
}

#[derive(Default)]
struct Recorder(Vec<GenerationRecord>);

impl Observer for Recorder {
    fn on_generation(&mut self, record: &GenerationRecord) {
        self.0.push(record.clone());
    }
}

#[test]
fn observer_sees_every_generation_in_order() {
    let problem = Counting::new();
    let mut recorder = Recorder::default();
    let r = Ga::new(options(7, 0.9, 0.3))
        .run(&problem, Initial::Random, 1, &mut recorder)
        .unwrap();
    assert_eq!(recorder.0, r.history);
    let generations: Vec<usize> = recorder.0.iter().map(|g| g.generation).collect();
    assert_eq!(generations, (0..=7).collect::<Vec<_>>());
}
