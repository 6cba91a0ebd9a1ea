//! Errors reported by the genetic algorithm before or during a run.
//!
//! Every message names the offending field (prefixed `ga.` as it appears in
//! an experiment configuration), the value and the rule that was broken, so a
//! user can fix the configuration without reading the source.

use thiserror::Error;

/// Why a GA run could not start.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum GaError {
    /// An option in [`crate::solve::ga::GaOptions`] breaks a rule.
    #[error("ga.{field} = {value}: {rule}")]
    InvalidOption {
        /// Field name, e.g. `crossover_probability`.
        field: &'static str,
        /// The offending value, formatted for display.
        value: String,
        /// The rule that was broken, e.g. `must lie in [0, 1]`.
        rule: String,
    },
    /// The problem has no design variables.
    #[error("problem dimension = 0: the GA needs at least one design variable")]
    EmptyProblem,
    /// A problem bound cannot be sampled from.
    #[error(
        "problem bound {index} = [{lower}, {upper}]: bounds must be finite with lower <= upper"
    )]
    InvalidBound {
        /// Index of the design variable.
        index: usize,
        lower: f64,
        upper: f64,
    },
    /// The explicit initial population is unusable as a whole.
    #[error("initial population: {0}")]
    InvalidPopulation(String),
    /// One chromosome of the explicit initial population is unusable.
    #[error("initial population chromosome {chromosome}: {reason}")]
    InvalidChromosome {
        /// Index of the chromosome in the initial population (0-based).
        chromosome: usize,
        /// What is wrong with it (names the allele where relevant).
        reason: String,
    },
}

impl GaError {
    /// Shorthand for [`GaError::InvalidOption`].
    pub(crate) fn option(field: &'static str, value: impl ToString, rule: impl ToString) -> Self {
        GaError::InvalidOption {
            field,
            value: value.to_string(),
            rule: rule.to_string(),
        }
    }
}
