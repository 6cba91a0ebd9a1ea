//! `ga-paper`: the paper's GA (sec. III) exactly as the experiment file sets it
//! ([`super::ga::GaSolver`]), breeding until the budget is spent instead of stopping
//! after `ga.generations`.

use crate::rng::Streams;

use super::ga::population::random_population;
use super::ga::GaSolver;
use super::{Setup, Solver};

/// The registry builder.
pub(crate) fn build(setup: &Setup) -> Box<dyn Solver> {
    let streams = Streams::new(setup.seed);
    let population = if setup.initial.len() >= 2 {
        setup.initial.clone()
    } else {
        random_population(setup.ga.population_size, &setup.bounds, &streams)
    };
    Box::new(GaSolver::new(
        setup.ga.clone(),
        setup.bounds.clone(),
        population,
        streams,
        None,
    ))
}
