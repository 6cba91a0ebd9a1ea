//! The restart loop shared by the local methods (`nelder-mead`, `levenberg-marquardt`):
//! the experiment's initial chromosomes are evaluated first (one batch), then a local
//! run ([`LocalRun`]) starts from each of them in order of their error, and after them
//! from uniform points ([`super::starts::Starts`]); whenever a run ends on its own rule
//! the next start is taken, so that the method spends any budget, unless the setup
//! names a stop cost ([`Setup::stop_cost`]) and a local run has ended with the best cost
//! at or below it. Each local run is recorded ([`LocalRecord`]: where it began and the
//! best design it was told of), for the statistics of multi-start fits ("how many
//! starts reached the best design"; [`run_recorded`]).

use crate::problem::{Bound, Problem};
use crate::rng::Streams;

use super::starts::Starts;
use super::unit::from_unit;
use super::{Evaluated, RunObserver, RunOutcome, Runner, Setup, Solver, Told};

/// One local run of a [`Restarting`] method: its start (SI) and the best design it was
/// told of with its cost (`None` while every design it asked for was penalised).
#[derive(Debug, Clone, PartialEq)]
pub struct LocalRecord {
    pub start: Vec<f64>,
    /// Whether the start was one of the initial designs (false: a uniform point).
    pub given: bool,
    pub best: Option<(Vec<f64>, f64)>,
}

impl LocalRecord {
    fn tell(&mut self, x: &[f64], e: &Evaluated) {
        if e.penalised || !e.cost.is_finite() {
            return;
        }
        if self.best.as_ref().is_none_or(|(_, c)| e.cost < *c) {
            self.best = Some((x.to_vec(), e.cost));
        }
    }
}

/// One local run from a start point.
pub trait LocalRun: Sized {
    /// Whether the run reads residual vectors ([`Solver::wants_residuals`]).
    const WANTS_RESIDUALS: bool = false;
    /// A run from `u` (unit coordinates) with its outcome if known; `None` when there is
    /// nothing to do from there (the next start is taken).
    fn begin(bounds: &[Bound], u: Vec<f64>, known: Option<Evaluated>) -> Option<Self>;
    /// The designs (SI units, inside the bounds) the run needs next.
    fn ask(&self) -> Vec<Vec<f64>>;
    /// Their outcomes, in order; false when the run has ended.
    fn tell(&mut self, results: &[Evaluated]) -> bool;
}

/// A local method with restarts: a [`Solver`] over any [`LocalRun`].
pub struct Restarting<L: LocalRun> {
    bounds: Vec<Bound>,
    initial: Vec<Vec<f64>>,
    streams: Streams,
    /// `None` until the initial population has been evaluated.
    starts: Option<Starts>,
    run: Option<L>,
    stop_cost: Option<f64>,
    /// Best cost told so far.
    best: f64,
    done: bool,
    /// The designs of the last `ask`.
    asked: Vec<Vec<f64>>,
    runs: Vec<LocalRecord>,
}

impl<L: LocalRun> Restarting<L> {
    /// The solver of `setup` (its initial population evaluated first, if any).
    pub fn new(setup: &Setup) -> Self {
        let mut s = Self {
            bounds: setup.bounds.clone(),
            initial: setup.initial.clone(),
            streams: Streams::new(setup.seed),
            starts: None,
            run: None,
            stop_cost: setup.stop_cost,
            best: f64::INFINITY,
            done: false,
            asked: Vec::new(),
            runs: Vec::new(),
        };
        if s.initial.is_empty() {
            s.starts = Some(Starts::new(&[], &[], &s.bounds, s.streams.clone()));
            s.restart();
        }
        s
    }

    /// Begin runs from the next starts until one has something to ask.
    fn restart(&mut self) {
        let starts = self.starts.as_mut().expect("starts");
        loop {
            let (u, known) = starts.next(&self.bounds);
            let start = from_unit(&u, &self.bounds);
            let mut record = LocalRecord {
                given: known.is_some(),
                start,
                best: None,
            };
            if let Some(e) = &known {
                record.tell(&record.start.clone(), e);
            }
            if let Some(run) = L::begin(&self.bounds, u, known) {
                self.run = Some(run);
                self.runs.push(record);
                return;
            }
        }
    }

    /// The local runs begun so far, in order (the last one possibly cut by the budget).
    pub fn runs(&self) -> &[LocalRecord] {
        &self.runs
    }
}

/// Run a restarting method on `problem` with `budget` simulations (as
/// [`super::run_method`] does) and return its outcome with the record of its local runs.
pub fn run_recorded<L: LocalRun, P: Problem + ?Sized>(
    problem: &P,
    setup: &Setup,
    budget: u64,
    observer: &mut dyn RunObserver,
) -> (RunOutcome, Vec<LocalRecord>) {
    let mut solver = Restarting::<L>::new(setup);
    let out = Runner::new(problem, budget, setup.ga.penalty_cost).run(&mut solver, observer);
    (out, solver.runs)
}

impl<L: LocalRun> Solver for Restarting<L> {
    fn ask(&mut self) -> Option<Vec<Vec<f64>>> {
        if self.done {
            return None;
        }
        self.asked = match &self.run {
            None => self.initial.clone(),
            Some(run) => run.ask(),
        };
        Some(self.asked.clone())
    }

    fn tell(&mut self, told: &Told<'_>) {
        for r in told.results {
            if !r.penalised && r.cost < self.best {
                self.best = r.cost;
            }
        }
        match self.run.as_mut() {
            None => {
                let starts = Starts::new(
                    &self.initial,
                    told.results,
                    &self.bounds,
                    self.streams.clone(),
                );
                self.starts = Some(starts);
                self.restart();
            }
            Some(run) => {
                if let Some(record) = self.runs.last_mut() {
                    for (x, e) in self.asked.iter().zip(told.results) {
                        record.tell(x, e);
                    }
                }
                if !run.tell(told.results) {
                    if self.stop_cost.is_some_and(|s| self.best <= s) {
                        self.done = true;
                    } else {
                        self.restart();
                    }
                }
            }
        }
    }

    fn wants_residuals(&self) -> bool {
        L::WANTS_RESIDUALS
    }
}
