//! GA options (paper section III) with documented defaults and validation.
//!
//! The paper fixes the crossover probability (0.9, III.D) and the mutation
//! probability (0.3, III.E), uses 10 or 20 chromosomes and 50 or 250
//! generations (section IV). It is silent on elitism, on the fitness used by
//! the "casino wheel" (III.C), on the crossover cut and on the mutation
//! distribution; the defaults below are the simplest reading and are
//! documented as choices, not as the paper's.

use serde::{Deserialize, Serialize};

use super::error::GaError;
use crate::rng::{MAX_GENERATION, MAX_INDEX};

/// How costs (errors, lower is better) become roulette-wheel fitness values
/// (higher is better, non-negative). Paper III.C only says the best
/// individual gets the higher probability and weak ones stay selectable.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum FitnessTransform {
    /// `f = 1 / (error + epsilon)` (the default). Scale-free for RMS errors:
    /// halving the error doubles the chance. Costs are assumed non-negative
    /// (paper eq. 7); if a generation holds negative costs they are first
    /// shifted by the minimum so that the smallest becomes 0.
    Inverse {
        /// Guard against division by zero for an exact match
        /// (default: 1e-12, must be > 0).
        #[serde(default = "default_epsilon")]
        epsilon: f64,
    },
    /// "Max minus": `f = worst - error + tiny`, with
    /// `tiny = 1e-9 * (worst - best)` so the worst design keeps a non-zero
    /// (negligible) chance. If all costs are equal every fitness is 1.
    Linear,
    /// Linear ranking: the best of `n` chromosomes gets fitness `n`, the
    /// worst 1; tied costs share the average of their ranks. Insensitive to
    /// the cost scale (and to penalty values).
    Rank,
}

/// Default epsilon of [`FitnessTransform::Inverse`].
pub(crate) fn default_epsilon() -> f64 {
    1e-12
}

impl Default for FitnessTransform {
    fn default() -> Self {
        FitnessTransform::Inverse {
            epsilon: default_epsilon(),
        }
    }
}

/// Parent selection operator (paper III.C).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SelectionKind {
    /// Fitness-proportional "casino wheel" selection with replacement.
    #[default]
    Roulette,
}

/// Crossover operator (paper III.D, Fig. 3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CrossoverKind {
    /// A cut position uniform in `1..dim`; the children exchange the alleles
    /// after the cut. For two alleles `[l1 l2]` this swaps `l2` (Fig. 3).
    #[default]
    OnePoint,
}

/// Mutation operator (paper III.E, Fig. 4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MutationKind {
    /// One allele chosen uniformly is replaced by a uniform draw within its
    /// bound.
    #[default]
    UniformReset,
}

/// Options of one GA run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GaOptions {
    /// Number of chromosomes drawn uniformly within the bounds when no
    /// explicit initial population is given; ignored otherwise, where the
    /// population size is the explicit population's length (default: 10,
    /// paper section IV).
    pub population_size: usize,
    /// Number of generations produced and evaluated after the initial
    /// population (generation 0). The history therefore has
    /// `generations + 1` rows (default: 50, paper section IV).
    pub generations: usize,
    /// Probability that a selected pair is crossed; otherwise the children
    /// are copies of the parents (default: 0.9, paper III.D).
    pub crossover_probability: f64,
    /// Probability that each child is mutated (default: 0.3, paper III.E).
    pub mutation_probability: f64,
    /// Number of best chromosomes copied unchanged into the next generation
    /// (default: 1). The paper is silent on elitism; 1 makes the best error
    /// non-increasing, as in the paper's error curves (Figs. 5, 7, 9-13).
    pub elitism: usize,
    /// Cost-to-fitness transform used by the roulette wheel
    /// (default: `Inverse { epsilon: 1e-12 }`).
    pub fitness: FitnessTransform,
    /// Cost given to designs whose evaluation returned an error or a
    /// non-finite value (default: 1.0). It should exceed every real cost
    /// (the paper's errors are around 1e-3), else failed designs are
    /// favoured.
    pub penalty_cost: f64,
    /// Crossover operator (default: `one-point`).
    pub crossover: CrossoverKind,
    /// Mutation operator (default: `uniform-reset`).
    pub mutation: MutationKind,
    /// Selection operator (default: `roulette`).
    pub selection: SelectionKind,
}

impl Default for GaOptions {
    fn default() -> Self {
        Self {
            population_size: 10,
            generations: 50,
            crossover_probability: 0.9,
            mutation_probability: 0.3,
            elitism: 1,
            fitness: FitnessTransform::default(),
            penalty_cost: 1.0,
            crossover: CrossoverKind::default(),
            mutation: MutationKind::default(),
            selection: SelectionKind::default(),
        }
    }
}

impl GaOptions {
    /// Check the options for a problem with `dim` design variables.
    pub fn validate(&self, dim: usize) -> Result<(), GaError> {
        if dim == 0 {
            return Err(GaError::EmptyProblem);
        }
        check_probability("crossover_probability", self.crossover_probability)?;
        check_probability("mutation_probability", self.mutation_probability)?;
        self.check_counts()?;
        self.check_population_size(self.population_size, "population_size")?;
        self.check_fitness()?;
        if !self.penalty_cost.is_finite() {
            return Err(GaError::option(
                "penalty_cost",
                self.penalty_cost,
                "must be finite",
            ));
        }
        self.check_crossover_dim(dim)
    }

    /// Check a population size (`population_size`, or the length of an
    /// explicit initial population reported under `source`) against the
    /// size limits and elitism.
    pub fn check_population_size(&self, size: usize, source: &'static str) -> Result<(), GaError> {
        if size < 2 {
            return Err(GaError::option(source, size, "must be at least 2"));
        }
        if size as u64 > MAX_INDEX {
            return Err(GaError::option(
                source,
                size,
                format!("must be at most {MAX_INDEX} (width of the random-stream index)"),
            ));
        }
        if self.elitism >= size {
            return Err(GaError::option(
                "elitism",
                self.elitism,
                format!("must be smaller than the population size ({size})"),
            ));
        }
        Ok(())
    }

    fn check_counts(&self) -> Result<(), GaError> {
        if self.generations == 0 {
            return Err(GaError::option("generations", 0, "must be at least 1"));
        }
        if self.generations as u64 > MAX_GENERATION {
            return Err(GaError::option(
                "generations",
                self.generations,
                format!("must be at most {MAX_GENERATION} (width of the random-stream generation)"),
            ));
        }
        Ok(())
    }

    fn check_fitness(&self) -> Result<(), GaError> {
        if let FitnessTransform::Inverse { epsilon } = self.fitness {
            if !(epsilon > 0.0 && epsilon.is_finite()) {
                return Err(GaError::option(
                    "fitness.epsilon",
                    epsilon,
                    "must be finite and > 0",
                ));
            }
        }
        Ok(())
    }

    fn check_crossover_dim(&self, dim: usize) -> Result<(), GaError> {
        if self.crossover == CrossoverKind::OnePoint && dim < 2 && self.crossover_probability > 0.0
        {
            return Err(GaError::option(
                "crossover",
                "one-point",
                format!(
                    "needs at least 2 design variables (problem has {dim}); \
                     set crossover_probability = 0"
                ),
            ));
        }
        Ok(())
    }
}

fn check_probability(field: &'static str, p: f64) -> Result<(), GaError> {
    if (0.0..=1.0).contains(&p) {
        Ok(())
    } else {
        Err(GaError::option(field, p, "must lie in [0, 1]"))
    }
}
