//! Initial population (paper III.A).
//!
//! Either the caller's chromosomes (the paper starts from the listed
//! chromosomes C1..C10 or C1..C20 of Tables I and II) or a uniform draw
//! within the bounds from the experiment seed (stream `Init`, generation 0,
//! chromosome index).

use serde::{Deserialize, Serialize};

use crate::problem::Bound;

use super::error::GaError;
use crate::rng::{Purpose, Streams};

/// A chromosome: one allele per design variable, in SI units.
pub type Chromosome = Vec<f64>;

/// Where the initial population comes from.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Initial {
    /// `GaOptions::population_size` chromosomes drawn uniformly within the
    /// bounds.
    #[default]
    Random,
    /// These chromosomes, in this order (at least 2, each within bounds).
    Explicit(Vec<Chromosome>),
}

/// Check that every bound can be sampled from.
pub(crate) fn check_bounds(bounds: &[Bound]) -> Result<(), GaError> {
    for (index, b) in bounds.iter().enumerate() {
        if !(b.lower.is_finite() && b.upper.is_finite() && b.lower <= b.upper) {
            return Err(GaError::InvalidBound {
                index,
                lower: b.lower,
                upper: b.upper,
            });
        }
    }
    Ok(())
}

/// Check an explicit initial population against the bounds.
pub(crate) fn check_explicit(population: &[Chromosome], bounds: &[Bound]) -> Result<(), GaError> {
    if population.len() < 2 {
        return Err(GaError::InvalidPopulation(format!(
            "{} chromosome(s) given, at least 2 are required",
            population.len()
        )));
    }
    for (chromosome, x) in population.iter().enumerate() {
        check_chromosome(chromosome, x, bounds)?;
    }
    Ok(())
}

fn check_chromosome(chromosome: usize, x: &[f64], bounds: &[Bound]) -> Result<(), GaError> {
    if x.len() != bounds.len() {
        return Err(GaError::InvalidChromosome {
            chromosome,
            reason: format!("has {} alleles, the problem has {}", x.len(), bounds.len()),
        });
    }
    for (allele, (&v, b)) in x.iter().zip(bounds).enumerate() {
        if !b.contains(v) {
            return Err(GaError::InvalidChromosome {
                chromosome,
                reason: format!(
                    "allele {allele} = {v} lies outside its bound [{}, {}]",
                    b.lower, b.upper
                ),
            });
        }
    }
    Ok(())
}

/// `size` chromosomes drawn uniformly within `bounds`.
pub(crate) fn random_population(
    size: usize,
    bounds: &[Bound],
    streams: &Streams,
) -> Vec<Chromosome> {
    (0..size)
        .map(|i| {
            let mut rng = streams.stream(Purpose::Init, 0, i);
            bounds
                .iter()
                .map(|b| rng.within(b.lower, b.upper))
                .collect()
        })
        .collect()
}
