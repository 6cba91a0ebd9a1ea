//! Per-generation history (the error-evolution curves of paper Figs. 5,
//! 7 and 9-13) and the observer hook.

use serde::{Deserialize, Serialize};

use super::evaluate::Totals;
use super::population::Chromosome;

/// Statistics of one evaluated generation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GenerationRecord {
    /// 0 is the initial population.
    pub generation: usize,
    /// Lowest cost in the generation (penalties included).
    pub best: f64,
    /// Mean cost (penalties included), summed in chromosome order.
    pub mean: f64,
    /// Highest cost (penalties included).
    pub worst: f64,
    /// The first chromosome (lowest index) with cost `best`.
    pub best_chromosome: Chromosome,
    /// Real cost evaluations since the start of the run.
    pub evaluations: u64,
    /// Cache hits since the start of the run.
    pub cache_hits: u64,
    /// Penalised evaluations since the start of the run.
    pub penalised: u64,
}

impl GenerationRecord {
    /// Record of `generation` with chromosomes `population` and their
    /// `costs` (non-empty, same length), counters `totals`.
    pub fn new(
        generation: usize,
        population: &[Chromosome],
        costs: &[f64],
        totals: Totals,
    ) -> Self {
        let best_index = argmin(costs);
        let worst = costs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Self {
            generation,
            best: costs[best_index],
            mean: costs.iter().sum::<f64>() / costs.len() as f64,
            worst,
            best_chromosome: population[best_index].clone(),
            evaluations: totals.evaluations,
            cache_hits: totals.cache_hits,
            penalised: totals.penalised,
        }
    }
}

/// Index of the lowest cost; the first one on ties.
pub(crate) fn argmin(costs: &[f64]) -> usize {
    let mut best = 0;
    for (i, &c) in costs.iter().enumerate() {
        if c < costs[best] {
            best = i;
        }
    }
    best
}

/// The history of a run: one record per evaluated generation, in order.
pub type History = Vec<GenerationRecord>;

/// The first generation whose best cost is within 1 % of `final_best`:
/// `best_g - final_best <= 0.01 * |final_best|` (for non-negative costs
/// this is `best_g <= 1.01 * final_best`). `None` only for an empty
/// history.
pub fn convergence_generation(history: &[GenerationRecord], final_best: f64) -> Option<usize> {
    let tolerance = 0.01 * final_best.abs();
    history
        .iter()
        .find(|r| r.best - final_best <= tolerance)
        .map(|r| r.generation)
}

/// Receives each generation record as soon as it is known (for progress
/// bars, live writers, ...). Called on the runner's thread, in order.
pub trait Observer {
    fn on_generation(&mut self, record: &GenerationRecord);
}

/// An observer that does nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoopObserver;

impl Observer for NoopObserver {
    fn on_generation(&mut self, _record: &GenerationRecord) {}
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(generation: usize, best: f64) -> GenerationRecord {
        GenerationRecord {
            generation,
            best,
            mean: best,
            worst: best,
            best_chromosome: vec![],
            evaluations: 0,
            cache_hits: 0,
            penalised: 0,
        }
    }

    #[test]
    fn convergence_is_first_within_one_percent() {
        let h: Vec<_> = [2.0, 1.02, 1.009, 1.0]
            .iter()
            .enumerate()
            .map(|(g, &b)| rec(g, b))
            .collect();
        assert_eq!(convergence_generation(&h, 1.0), Some(2));
        assert_eq!(convergence_generation(&h[..1], 2.0), Some(0));
    }

    #[test]
    fn argmin_takes_first_tie() {
        assert_eq!(argmin(&[3.0, 1.0, 1.0]), 1);
    }
}
