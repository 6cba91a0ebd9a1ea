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
//! * a generation is one batch of [`GaSolver`] for the generic
//!   [`crate::solve::Runner`] (run-wide exact-bits cache, counters);
//! * evaluation is parallel (rayon, order preserving); every reduction and
//!   every random draw is sequential and tied to its own stream (see
//!   [`crate::rng`]), so results are identical for any thread count.

use serde::{Deserialize, Serialize};

use crate::problem::{Bound, Problem};

use crate::solve::{run_together, Runner, Silent, Solver, Told};

use super::crossover::{self, Crossover};
use super::error::GaError;
use super::evaluate::Totals;
use super::history::{convergence_generation, GenerationRecord, History, Observer};
use super::mutation::{self, Mutation};
use super::options::GaOptions;
use super::population::{check_bounds, check_explicit, random_population, Chromosome, Initial};
use super::selection::{self, Selection, Selector};
use crate::rng::{Purpose, Streams, MAX_GENERATION};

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

    /// [`Ga::run`] at each of `seeds` with no observer, the runs in lockstep
    /// ([`run_together`]: the new chromosomes of all of them simulated together, which
    /// fills the vector lanes that one run's few new chromosomes per generation leave
    /// empty). Each result is that of `run` at its seed, to the bit.
    pub fn run_seeds<P: Problem + ?Sized>(
        &self,
        problem: &P,
        initial: &Initial,
        seeds: &[u64],
    ) -> Result<Vec<GaResult>, GaError> {
        let bounds = problem.bounds();
        self.options.validate(bounds.len())?;
        check_bounds(bounds)?;
        let mut solvers = seeds
            .iter()
            .map(|&seed| {
                let streams = Streams::new(seed);
                let population = self.initial_population(initial.clone(), bounds, &streams)?;
                Ok(self.solver(bounds, population, streams))
            })
            .collect::<Result<Vec<_>, GaError>>()?;
        let runs = solvers
            .iter_mut()
            .map(|s| (self.runner(problem), s as &mut dyn Solver))
            .collect();
        let outcomes = run_together(problem, runs);
        Ok(solvers
            .into_iter()
            .zip(outcomes)
            .map(|(s, o)| summarise(s.into_history(), o.totals))
            .collect())
    }

    fn solver<'o>(
        &self,
        bounds: &[Bound],
        population: Vec<Chromosome>,
        streams: Streams,
    ) -> GaSolver<'o> {
        GaSolver::new(
            self.options.clone(),
            bounds.to_vec(),
            population,
            streams,
            Some(self.options.generations),
        )
    }

    fn runner<'p, P: Problem + ?Sized>(&self, problem: &'p P) -> Runner<'p, P> {
        Runner::new(problem, u64::MAX, self.options.penalty_cost)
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

    fn evolve<P: Problem + ?Sized>(
        &self,
        problem: &P,
        population: Vec<Chromosome>,
        streams: &Streams,
        observer: &mut dyn Observer,
    ) -> (History, Totals) {
        let mut solver = self
            .solver(problem.bounds(), population, streams.clone())
            .with_observer(observer);
        let outcome = self.runner(problem).run(&mut solver, &mut Silent);
        (solver.into_history(), outcome.totals)
    }
}

/// The paper's GA as an ask/tell solver: one batch per generation (evaluated in
/// parallel by the runner, with its run-wide cache), bred exactly as [`Ga::run`]
/// documents. With `generations = None` it breeds until the runner's budget is spent.
pub struct GaSolver<'o> {
    options: GaOptions,
    operators: Operators,
    bounds: Vec<Bound>,
    streams: Streams,
    generations: Option<usize>,
    generation: usize,
    population: Vec<Chromosome>,
    history: History,
    done: bool,
    observer: Option<&'o mut dyn Observer>,
}

impl<'o> GaSolver<'o> {
    /// A GA from `population` (validated by the caller) that stops after `generations`
    /// new generations (`None`: never on its own).
    pub fn new(
        options: GaOptions,
        bounds: Vec<Bound>,
        population: Vec<Chromosome>,
        streams: Streams,
        generations: Option<usize>,
    ) -> Self {
        let operators = Operators {
            selection: selection::build(options.selection, options.fitness),
            crossover: crossover::build(options.crossover),
            mutation: mutation::build(options.mutation),
        };
        Self {
            options,
            operators,
            bounds,
            streams,
            generations,
            generation: 0,
            population,
            history: History::new(),
            done: false,
            observer: None,
        }
    }

    /// Report each generation record to `observer`.
    pub fn with_observer(mut self, observer: &'o mut dyn Observer) -> Self {
        self.observer = Some(observer);
        self
    }

    /// One record per evaluated generation.
    pub fn into_history(self) -> History {
        self.history
    }
}

impl Solver for GaSolver<'_> {
    fn ask(&mut self) -> Option<Vec<Vec<f64>>> {
        (!self.done).then(|| self.population.clone())
    }

    fn tell(&mut self, told: &Told<'_>) {
        let costs: Vec<f64> = told.results.iter().map(|r| r.cost).collect();
        let record = GenerationRecord::new(self.generation, &self.population, &costs, told.totals);
        if let Some(observer) = self.observer.as_deref_mut() {
            observer.on_generation(&record);
        }
        self.history.push(record);
        let last = self.generations.unwrap_or(MAX_GENERATION as usize);
        if self.generation >= last {
            self.done = true;
            return;
        }
        let breeder = Breeder {
            options: &self.options,
            operators: &self.operators,
            bounds: &self.bounds,
            streams: &self.streams,
            generation: self.generation + 1,
        };
        self.population = breeder.next_generation(&self.population, &costs);
        self.generation += 1;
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

impl GaResult {
    /// The result the same run would have given with `generations` generations
    /// (`generations <= ` this run's): every random stream is keyed by (purpose,
    /// generation, index) and nothing depends on the generation count but the stop, so
    /// a run's first `generations + 1` records are those of the shorter run, its counters
    /// are the last kept record's. `None` if this run is shorter.
    pub fn truncated(&self, generations: usize) -> Option<GaResult> {
        let last = self.history.get(generations)?;
        let totals = Totals {
            evaluations: last.evaluations,
            cache_hits: last.cache_hits,
            penalised: last.penalised,
        };
        Some(summarise(self.history[..=generations].to_vec(), totals))
    }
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
