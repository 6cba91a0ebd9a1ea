//! Real-coded genetic algorithm of paper section III (Ben Abdallah, Khemili
//! and Aifaoui): initial population (III.A), evaluation (III.B), roulette
//! "casino wheel" selection (III.C), crossover with probability 0.9 (III.D)
//! and mutation with probability 0.3 (III.E), repeated for a fixed number of
//! generations.
//!
//! The GA is one room of [`crate::solve`]: one solver of its ask/tell seam ([`GaSolver`],
//! one batch per generation); the loop, the cache and the counters are the generic
//! [`crate::solve::Runner`], and [`Ga::run`] is the thin wrapper that runs it for
//! `generations` generations (the registry's `ga-paper`, [`crate::solve::ga_paper`], runs
//! the same solver until a budget is spent).
//!
//! Below `solve`, the GA knows only the [`crate::problem::Problem`] trait and the seeded
//! streams of [`crate::rng`]. Runs are deterministic: for a given seed the history is
//! bit-identical whatever the rayon thread count (see [`crate::rng`] for the
//! random-stream scheme and [`runner`] for the generation conventions).
//!
//! ```
//! use flexcrank::solve::ga::{Ga, GaOptions, Initial, NoopObserver};
//! use flexcrank::problem::{Bound, CostError, Problem};
//!
//! struct Bowl([Bound; 2]);
//! impl Problem for Bowl {
//!     fn bounds(&self) -> &[Bound] { &self.0 }
//!     fn cost(&self, x: &[f64]) -> Result<f64, CostError> {
//!         Ok((x[0] - 1.0).powi(2) + (x[1] + 2.0).powi(2))
//!     }
//! }
//! let bowl = Bowl([Bound::new(-5.0, 5.0), Bound::new(-5.0, 5.0)]);
//! let result = Ga::new(GaOptions::default())
//!     .run(&bowl, Initial::Random, 7, &mut NoopObserver)
//!     .unwrap();
//! assert_eq!(result.history.len(), 51);
//! ```

pub mod crossover;
pub mod error;
pub mod evaluate;
pub mod fitness;
pub mod history;
pub mod mutation;
pub mod options;
pub mod population;
pub mod runner;
pub mod selection;

pub use error::GaError;
pub use evaluate::Totals;
pub use history::{convergence_generation, GenerationRecord, History, NoopObserver, Observer};
pub use options::{CrossoverKind, FitnessTransform, GaOptions, MutationKind, SelectionKind};
pub use population::{Chromosome, Initial};
pub use runner::{Ga, GaResult, GaSolver};
