//! Mutation operators (paper III.E, Fig. 4).
//!
//! The runner decides with probability `mutation_probability` whether a
//! child is mutated; a [`Mutation`] only says how. New operators (Gaussian,
//! ...) are one more implementation of the trait; they must keep every
//! allele within its bound.

use crate::problem::Bound;

use super::options::MutationKind;
use crate::rng::GaRng;

/// A mutation operator changing a chromosome in place.
pub trait Mutation: Sync {
    /// Mutate `x` (same length as `bounds`), keeping it within `bounds`.
    fn mutate(&self, x: &mut [f64], bounds: &[Bound], rng: &mut GaRng);
}

/// The mutation operator configured by `kind`.
pub(crate) fn build(kind: MutationKind) -> Box<dyn Mutation> {
    match kind {
        MutationKind::UniformReset => Box::new(UniformReset),
    }
}

/// Uniform reset: one allele, chosen uniformly, is replaced by a uniform
/// draw within its bound ("a randomly chosen allele of the chromosome is
/// substituted with another allele", Fig. 4).
#[derive(Debug, Clone, Copy, Default)]
pub struct UniformReset;

impl Mutation for UniformReset {
    fn mutate(&self, x: &mut [f64], bounds: &[Bound], rng: &mut GaRng) {
        let j = rng.index(0..x.len());
        x[j] = rng.within(bounds[j].lower, bounds[j].upper);
    }
}
