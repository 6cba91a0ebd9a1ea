//! Convergence on smooth 2-D test functions with known minima.
//!
//! Precision budget. With one-point crossover (which for two alleles only
//! swaps the second allele) and uniform-reset mutation, the GA never creates
//! an allele value other than a uniform draw within the bound: the initial
//! draws plus, per generation, about `(N - elitism) * p_m / dim` fresh draws
//! per coordinate. For N = 30, 200 generations and p_m = 0.3 that is about
//! 30 + 200 * 29 * 0.3 / 2 = 900 draws per coordinate; the nearest of M
//! uniform draws on a width-W interval lies on average W / (2 (M + 1))
//! from the optimum, 10 / 1802 = 0.0055 here, and selection loses some good
//! values before crossover pairs them with a good other coordinate. A
//! 200-seed study (seeds 0..200) of the bowl below gave a per-coordinate
//! error of median 0.008, 99th percentile 0.031, maximum 0.038. The
//! tolerance is therefore 0.05 = 0.5 % of the bound width, for every seed
//! tested. It cannot be made much tighter without a local (e.g. Gaussian)
//! mutation.

use flexcrank::problem::{Bound, CostError, Problem};
use flexcrank::solve::ga::{Ga, GaOptions, Initial, NoopObserver};

/// Distance to `(1.3, -0.7)` on `[-5, 5]^2`: an RMS-like error (paper
/// eq. 7) with minimum 0 inside the bounds.
struct Bowl([Bound; 2]);

const MINIMUM: [f64; 2] = [1.3, -0.7];

impl Problem for Bowl {
    fn bounds(&self) -> &[Bound] {
        &self.0
    }
    fn cost(&self, x: &[f64]) -> Result<f64, CostError> {
        Ok(((x[0] - MINIMUM[0]).powi(2) + (x[1] - MINIMUM[1]).powi(2)).sqrt())
    }
}

/// Rosenbrock on `[-2, 2] x [-1, 3]`, minimum 0 at `(1, 1)`.
struct Rosenbrock([Bound; 2]);

impl Problem for Rosenbrock {
    fn bounds(&self) -> &[Bound] {
        &self.0
    }
    fn cost(&self, x: &[f64]) -> Result<f64, CostError> {
        Ok((1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2))
    }
}

fn options(population_size: usize, generations: usize) -> GaOptions {
    GaOptions {
        population_size,
        generations,
        ..GaOptions::default()
    }
}

#[test]
fn finds_the_bowl_minimum_within_half_a_percent_of_the_width() {
    let bowl = Bowl([Bound::new(-5.0, 5.0), Bound::new(-5.0, 5.0)]);
    for seed in [1, 2, 3, 4, 5] {
        let r = Ga::new(options(30, 200))
            .run(&bowl, Initial::Random, seed, &mut NoopObserver)
            .unwrap();
        for (j, (&x, &m)) in r.best_chromosome.iter().zip(&MINIMUM).enumerate() {
            assert!(
                (x - m).abs() < 0.05,
                "seed {seed}: x[{j}] = {x}, minimum {m}, cost {}",
                r.best_cost
            );
        }
        // Elitism 1: the best error never increases.
        assert!(r.history.windows(2).all(|w| w[1].best <= w[0].best));
        assert_eq!(r.best_cost, r.history.last().unwrap().best);
        assert!(r.history[0].best > 10.0 * r.best_cost);
        assert!(r.convergence_generation <= 200);
    }
}

#[test]
fn rosenbrock_reaches_the_valley() {
    // Reset-only mutation cannot creep along the curved valley, so only
    // reaching the valley floor is asserted: over seeds 0..200 the best
    // cost after 200 generations of 30 chromosomes had median 0.16 and
    // maximum 0.62, against a mean cost of about 290 for uniform random designs.
    let rosenbrock = Rosenbrock([Bound::new(-2.0, 2.0), Bound::new(-1.0, 3.0)]);
    for seed in [1, 2, 3] {
        let r = Ga::new(options(30, 200))
            .run(&rosenbrock, Initial::Random, seed, &mut NoopObserver)
            .unwrap();
        // cost < 1 implies |x1 - x0^2| < 0.1 and |1 - x0| < 1.
        assert!(r.best_cost < 1.0, "seed {seed}: best cost {}", r.best_cost);
    }
}
