//! Evaluation of a generation (paper III.B) with a run-wide cache.
//!
//! Chromosomes are keyed on the exact bit patterns of their alleles, so a
//! chromosome met again (an elite, a copy made without crossover, a repeated
//! explicit chromosome) is evaluated only once per run. Deduplication is
//! done sequentially **before** the parallel evaluation, so the counts of
//! evaluations and cache hits do not depend on thread scheduling. The new
//! chromosomes are evaluated in batches of `Problem::batch_width`, batches in
//! parallel ([`crate::problem::evaluate_all`], order preserving), and the
//! cache is filled sequentially afterwards.
//!
//! [`crate::solve::ga::Ga::run`] now evaluates through the generic [`crate::solve::Runner`],
//! which applies exactly these rules (same counts, same penalties); `Evaluator` stays
//! as the one-generation kernel of the benchmarks (`benches/`).

use std::collections::HashMap;

use serde::{Deserialize, Serialize};

use crate::problem::{evaluate_all, CostError, Evaluation, Problem, Want};

use super::population::Chromosome;

/// Run-wide evaluation counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Totals {
    /// Designs actually simulated (`Problem::cost`, or one design of a
    /// `Problem::evaluate_batch`).
    pub evaluations: u64,
    /// Chromosomes whose cost came from the cache (or from an identical
    /// chromosome earlier in the same generation).
    pub cache_hits: u64,
    /// Real evaluations that returned an error or a non-finite cost and were
    /// given `penalty_cost` (each distinct design counted once).
    pub penalised: u64,
}

/// Exact-bits cache key of a chromosome (and of any design, [`crate::solve::Runner`]).
pub(crate) fn key(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

/// Evaluates chromosomes, caching costs for the whole run.
pub struct Evaluator<'p, P: Problem + ?Sized> {
    problem: &'p P,
    penalty_cost: f64,
    cache: HashMap<Vec<u64>, f64>,
    totals: Totals,
}

impl<'p, P: Problem + ?Sized> Evaluator<'p, P> {
    /// An evaluator with an empty cache.
    pub fn new(problem: &'p P, penalty_cost: f64) -> Self {
        Self {
            problem,
            penalty_cost,
            cache: HashMap::new(),
            totals: Totals::default(),
        }
    }

    /// Counters so far.
    pub fn totals(&self) -> Totals {
        self.totals
    }

    /// Cost of every chromosome of `population`, in order.
    pub fn evaluate(&mut self, population: &[Chromosome]) -> Vec<f64> {
        let keys: Vec<Vec<u64>> = population.iter().map(|x| key(x)).collect();
        let pending = self.pending(&keys);
        let xs: Vec<&[f64]> = pending.iter().map(|&i| population[i].as_slice()).collect();
        let outcomes = evaluate_all(self.problem, &xs, Want::Cost)
            .into_iter()
            .map(cost_or_none);
        for (&i, outcome) in pending.iter().zip(outcomes) {
            self.record(keys[i].clone(), outcome);
        }
        self.totals.cache_hits += (population.len() - pending.len()) as u64;
        keys.iter().map(|k| self.cache[k]).collect()
    }

    /// Indices of the first occurrence of each chromosome not yet cached.
    fn pending(&self, keys: &[Vec<u64>]) -> Vec<usize> {
        let mut seen = std::collections::HashSet::new();
        (0..keys.len())
            .filter(|&i| !self.cache.contains_key(&keys[i]) && seen.insert(&keys[i]))
            .collect()
    }

    fn record(&mut self, key: Vec<u64>, outcome: Option<f64>) {
        self.totals.evaluations += 1;
        let cost = outcome.unwrap_or_else(|| {
            self.totals.penalised += 1;
            self.penalty_cost
        });
        self.cache.insert(key, cost);
    }
}

/// The cost, or `None` if the evaluation failed or is not finite.
fn cost_or_none(outcome: Result<Evaluation, CostError>) -> Option<f64> {
    outcome.ok().map(|e| e.cost).filter(|c| c.is_finite())
}
