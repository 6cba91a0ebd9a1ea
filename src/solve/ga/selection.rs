//! Parent selection (paper III.C, the "casino wheel").
//!
//! A [`Selection`] turns the costs of one generation into a [`Selector`],
//! which then draws parent indices from a random stream. New operators
//! (tournament, ...) are one more implementation of these two traits.

use super::fitness::fitness;
use super::options::{FitnessTransform, SelectionKind};
use crate::rng::GaRng;

/// A selection operator.
pub trait Selection: Sync {
    /// Prepare the draws of one generation from its costs (all finite,
    /// lower is better, at least one chromosome).
    fn prepare(&self, costs: &[f64]) -> Box<dyn Selector>;
}

/// Draws parent indices for one generation.
pub trait Selector: Sync {
    /// Index of one selected parent.
    fn pick(&self, rng: &mut GaRng) -> usize;
}

/// The selection operator configured by `kind` and `transform`.
pub(crate) fn build(kind: SelectionKind, transform: FitnessTransform) -> Box<dyn Selection> {
    match kind {
        SelectionKind::Roulette => Box::new(Roulette { transform }),
    }
}

/// Fitness-proportional selection with replacement: chromosome `i` is drawn
/// with probability `f_i / sum f`, `f` given by the fitness transform.
#[derive(Debug, Clone, Copy)]
pub struct Roulette {
    pub transform: FitnessTransform,
}

impl Selection for Roulette {
    fn prepare(&self, costs: &[f64]) -> Box<dyn Selector> {
        Box::new(RouletteWheel::new(&fitness(self.transform, costs)))
    }
}

/// A roulette wheel over fixed fitness values: cumulative sums (computed
/// sequentially) searched by bisection.
#[derive(Debug, Clone)]
pub struct RouletteWheel {
    cumulative: Vec<f64>,
    last_positive: usize,
}

impl RouletteWheel {
    /// Wheel over `fitness` (finite, `>= 0`, not all zero).
    ///
    /// # Panics
    /// If the total fitness is not finite and positive.
    pub fn new(fitness: &[f64]) -> Self {
        let mut total = 0.0;
        let cumulative: Vec<f64> = fitness
            .iter()
            .map(|&f| {
                total += f;
                total
            })
            .collect();
        assert!(
            total > 0.0 && total.is_finite(),
            "roulette wheel needs a finite positive total fitness, got {total}"
        );
        let last_positive = fitness.iter().rposition(|&f| f > 0.0).unwrap_or(0);
        Self {
            cumulative,
            last_positive,
        }
    }

    /// Index whose slot contains `u * total`, `u` in `[0, 1)`.
    pub fn slot(&self, u: f64) -> usize {
        let total = self.cumulative[self.cumulative.len() - 1];
        let r = u * total;
        let i = self.cumulative.partition_point(|&c| c <= r);
        // Rounding can put r at the very end: give it to the last live slot.
        i.min(self.last_positive)
    }
}

impl Selector for RouletteWheel {
    fn pick(&self, rng: &mut GaRng) -> usize {
        self.slot(rng.unit())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slots_follow_cumulative_sums() {
        let w = RouletteWheel::new(&[1.0, 0.0, 3.0]);
        assert_eq!(w.slot(0.0), 0);
        assert_eq!(w.slot(0.2499), 0);
        assert_eq!(w.slot(0.25), 2);
        assert_eq!(w.slot(0.999_999), 2);
        assert_eq!(w.slot(1.0), 2);
    }

    #[test]
    fn zero_fitness_is_never_drawn_even_at_the_end() {
        let w = RouletteWheel::new(&[1.0, 2.0, 0.0]);
        assert_eq!(w.slot(1.0), 1);
    }
}
