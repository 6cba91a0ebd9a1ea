//! The generational loop (paper III, steps A to E repeated).
//!
//! Conventions:
//!
//! * generation 0 is the initial population; then `generations` new
//!   generations are produced and evaluated, so the history has
//!   `generations + 1` rows and the paper's "50 iterations" is
//!   `generations = 50`;
//! * each new generation starts with the `elitism` best chromosomes of the
//!   previous one (lowest cost first, ties by index), unchanged; the rest is
//!   filled pair by pair: two roulette draws (with replacement), crossover
//!   with probability `crossover_probability` (else copies), then each
//!   child mutated with probability `mutation_probability`. If one slot is
//!   left, the second child of the last pair is dropped;
//! * evaluation is parallel (rayon, order preserving); every reduction and
//!   every random draw is sequential and tied to its own stream (see
//!   [`super::rng`]), so results are identical for any thread count.

use serde::{Deserialize, Serialize};

use crate::problem::{Bound, Problem};

use super::crossover::{self, Crossover};
use super::error::GaError;
use super::evaluate::{Evaluator, Totals};
use super::history::{convergence_generation, GenerationRecord, History, Observer};
use super::mutation::{self, Mutation};
use super::options::GaOptions;
use super::population::{check_bounds, check_explicit, random_population, Chromosome, Initial};
use super::rng::{Purpose, Streams};
use super::selection::{self, Selection, Selector};

/// Outcome of a GA run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GaResult {
    /// Best chromosome of the whole run (first met on ties).
    pub best_chromosome: Chromosome,
    /// Its cost.
    pub best_cost: f64,
    /// One record per evaluated generation (`generations + 1` rows).
    pub history: History,
    /// Run-wide counters.
    pub totals: Totals,
    /// First generation whose best cost is within 1 % of `best_cost`
    /// (see [`convergence_generation`]).
    pub convergence_generation: usize,
}

/// A configured genetic algorithm.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Ga {
    options: GaOptions,
}

/// The operators of one run.
struct Operators {
    selection: Box<dyn Selection>,
    crossover: Box<dyn Crossover>,
    mutation: Box<dyn Mutation>,
}

impl Ga {
    /// A GA with these options (validated by [`Ga::run`]).
    pub fn new(options: GaOptions) -> Self {
        Self { options }
    }

    /// The options.
    pub fn options(&self) -> &GaOptions {
        &self.options
    }

    /// Minimise `problem` from `initial`, with random streams from `seed`,
    /// reporting each generation to `observer`.
    pub fn run<P: Problem + ?Sized>(
        &self,
        problem: &P,
        initial: Initial,
        seed: u64,
        observer: &mut dyn Observer,
    ) -> Result<GaResult, GaError> {
        let bounds = problem.bounds();
        self.options.validate(bounds.len())?;
        check_bounds(bounds)?;
        let streams = Streams::new(seed);
        let population = self.initial_population(initial, bounds, &streams)?;
        let (history, totals) = self.evolve(problem, population, &streams, observer);
        Ok(summarise(history, totals))
    }

    fn initial_population(
        &self,
        initial: Initial,
        bounds: &[Bound],
        streams: &Streams,
    ) -> Result<Vec<Chromosome>, GaError> {
        match initial {
            Initial::Random => Ok(random_population(
                self.options.population_size,
                bounds,
                streams,
            )),
            Initial::Explicit(population) => {
                check_explicit(&population, bounds)?;
                self.options
                    .check_population_size(population.len(), "initial_population.len()")?;
                Ok(population)
            }
        }
    }

    fn operators(&self) -> Operators {
        Operators {
            selection: selection::build(self.options.selection, self.options.fitness),
            crossover: crossover::build(self.options.crossover),
            mutation: mutation::build(self.options.mutation),
        }
    }

    fn evolve<P: Problem + ?Sized>(
        &self,
        problem: &P,
        mut population: Vec<Chromosome>,
        streams: &Streams,
        observer: &mut dyn Observer,
    ) -> (History, Totals) {
        let operators = self.operators();
        let mut evaluator = Evaluator::new(problem, self.options.penalty_cost);
        let mut history = History::with_capacity(self.options.generations + 1);
        for generation in 0..=self.options.generations {
            let costs = evaluator.evaluate(&population);
            let record = GenerationRecord::new(generation, &population, &costs, evaluator.totals());
            observer.on_generation(&record);
            history.push(record);
            if generation < self.options.generations {
                let breeder = Breeder {
                    options: &self.options,
                    operators: &operators,
                    bounds: problem.bounds(),
                    streams,
                    generation: generation + 1,
                };
                population = breeder.next_generation(&population, &costs);
            }
        }
        (history, evaluator.totals())
    }
}

/// Builds generation `generation` from the previous one.
struct Breeder<'a> {
    options: &'a GaOptions,
    operators: &'a Operators,
    bounds: &'a [Bound],
    streams: &'a Streams,
    generation: usize,
}

impl Breeder<'_> {
    fn next_generation(&self, parents: &[Chromosome], costs: &[f64]) -> Vec<Chromosome> {
        let size = parents.len();
        let mut next = elites(parents, costs, self.options.elitism);
        let selector = self.operators.selection.prepare(costs);
        let mut pair = 0;
        while next.len() < size {
            let (c1, c2) = self.offspring_pair(parents, selector.as_ref(), pair);
            for child in [c1, c2] {
                if next.len() < size {
                    let index = next.len();
                    next.push(self.maybe_mutate(child, index));
                }
            }
            pair += 1;
        }
        next
    }

    fn offspring_pair(
        &self,
        parents: &[Chromosome],
        selector: &dyn Selector,
        pair: usize,
    ) -> (Chromosome, Chromosome) {
        let mut select = self
            .streams
            .stream(Purpose::Selection, self.generation, pair);
        let a = &parents[selector.pick(&mut select)];
        let b = &parents[selector.pick(&mut select)];
        let mut cross = self
            .streams
            .stream(Purpose::Crossover, self.generation, pair);
        if cross.chance(self.options.crossover_probability) {
            self.operators
                .crossover
                .cross(a, b, self.bounds, &mut cross)
        } else {
            (a.clone(), b.clone())
        }
    }

    fn maybe_mutate(&self, mut child: Chromosome, index: usize) -> Chromosome {
        let mut rng = self
            .streams
            .stream(Purpose::Mutation, self.generation, index);
        if rng.chance(self.options.mutation_probability) {
            self.operators
                .mutation
                .mutate(&mut child, self.bounds, &mut rng);
        }
        debug_assert!(child.iter().zip(self.bounds).all(|(&v, b)| b.contains(v)));
        child
    }
}

/// Copies of the `count` lowest-cost chromosomes, best first (ties by index).
fn elites(parents: &[Chromosome], costs: &[f64], count: usize) -> Vec<Chromosome> {
    let mut order: Vec<usize> = (0..parents.len()).collect();
    order.sort_by(|&a, &b| costs[a].total_cmp(&costs[b]).then(a.cmp(&b)));
    order[..count].iter().map(|&i| parents[i].clone()).collect()
}

fn summarise(history: History, totals: Totals) -> GaResult {
    let mut best = &history[0];
    for record in &history[1..] {
        if record.best < best.best {
            best = record;
        }
    }
    let best_cost = best.best;
    let best_chromosome = best.best_chromosome.clone();
    let convergence_generation = convergence_generation(&history, best_cost).unwrap_or(0);
    GaResult {
        best_chromosome,
        best_cost,
        history,
        totals,
        convergence_generation,
    }
}
