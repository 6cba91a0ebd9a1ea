//! The runner: owns the loop, the budget, the evaluation cache and the observers.
//!
//! A budget is the number of simulations actually run (designs sent to
//! `Problem::evaluate_batch`, each counted as one `Problem::cost` or, for solvers that
//! read residuals, one `Problem::evaluate`):
//! a design met again (exact bit pattern, earlier in the run or earlier in the same
//! batch) is a free cache hit; each finite-difference column a solver asks for is one
//! design and costs one. A batch that would overrun the budget is cut after the last
//! design that still fits, so no method ever runs one simulation over its budget.
//!
//! Determinism: keys, deduplication, truncation, counters, the best-so-far and the
//! trace are computed sequentially in batch order; only the simulations of a batch run
//! in parallel (the new designs cut into batches of `Problem::batch_width`, batches in
//! parallel, rayon, order preserving, [`crate::problem::evaluate_all`]), so results are
//! identical for any thread count and any batch width.

use std::cell::RefCell;
use std::collections::{HashMap, HashSet};
use std::rc::Rc;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::problem::{evaluate_all, Bound, CostError, Evaluation, Problem, Want};

use super::ga::evaluate::key;
use super::ga::Totals;
use super::{Solver, Told};

/// Consecutive batches without a single new simulation after which a run is declared
/// stalled and ends (a safety net; every registered method restarts long before).
pub const STALL_BATCHES: usize = 1000;

/// One design's outcome as the solver sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluated {
    /// Cost, or the penalty cost if the design could not be evaluated.
    pub cost: f64,
    /// Residual vector (only kept for solvers that ask for it), `None` if penalised
    /// or the problem has none.
    pub residuals: Option<Arc<[f64]>>,
    /// The design could not be evaluated (error or non-finite cost).
    pub penalised: bool,
}

/// One real simulation, as the observers see it (the record shared by every method).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EvaluationRecord<'a> {
    /// 1-based count of simulations so far (this one included).
    pub evaluation: u64,
    pub x: &'a [f64],
    pub cost: f64,
    /// Best cost after this evaluation.
    pub best_so_far: f64,
    pub penalised: bool,
}

/// Receives every real simulation in order (on the runner's thread).
pub trait RunObserver {
    fn on_evaluation(&mut self, record: &EvaluationRecord<'_>);
}

/// An observer that does nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct Silent;

impl RunObserver for Silent {
    fn on_evaluation(&mut self, _record: &EvaluationRecord<'_>) {}
}

/// A best-so-far improvement: after `evaluations` simulations the best cost is `best`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TracePoint {
    pub evaluations: u64,
    pub best: f64,
}

/// Why a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Ending {
    /// Every simulation of the budget was run.
    BudgetSpent,
    /// The solver finished on its own rule (the paper GA's generation count).
    SolverDone,
    /// [`STALL_BATCHES`] batches in a row asked only for known designs.
    Stalled,
    /// The watch of the calling thread ([`watched`]) asked to stop.
    Stopped,
}

/// Where a run stands after one of its batches, as a watch ([`watched`]) sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BatchRecord<'a> {
    /// 1-based count of the batches evaluated so far in this run (a population
    /// method's generation `g` is batch `g + 1`, generation 0 the initial population).
    pub batch: u64,
    /// Simulations so far.
    pub evaluations: u64,
    /// The run's budget (`u64::MAX`: unlimited).
    pub budget: u64,
    /// Best design so far and its cost (`None` before the first simulation).
    pub best: Option<(&'a [f64], f64)>,
}

/// A watch: told about every batch, returns whether the run goes on.
pub type Watch = Rc<dyn Fn(&BatchRecord<'_>) -> bool>;

thread_local! {
    static WATCH: RefCell<Option<Watch>> = const { RefCell::new(None) };
}

/// Run `f` with `watch` watching every [`Runner::run`] that starts on this thread while
/// `f` runs (not runs on other threads): after each batch the runner calls it and, when
/// it returns false, ends the run ([`Ending::Stopped`]). For progress reports and for
/// stopping a run from outside (the Python bindings use it for their progress callback
/// and Ctrl-C); the command line never sets one, and a watch changes no result of a run
/// it lets finish. The previous watch is restored afterwards (also on a panic).
pub fn watched<T>(watch: Watch, f: impl FnOnce() -> T) -> T {
    struct Restore(Option<Watch>);
    impl Drop for Restore {
        fn drop(&mut self) {
            let previous = self.0.take();
            WATCH.with(|w| *w.borrow_mut() = previous);
        }
    }
    let _restore = Restore(WATCH.with(|w| w.borrow_mut().replace(watch)));
    f()
}

/// Everything a run produced.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOutcome {
    pub totals: Totals,
    /// Best design of the run (first met on ties) and its cost; `None` if nothing ran.
    pub best: Option<(Vec<f64>, f64)>,
    /// Every improvement of the best-so-far, in order.
    pub trace: Vec<TracePoint>,
    /// Designs the runner had to move into the box (a solver bug; always 0 for the
    /// registered methods, checked by the tests).
    pub projected: u64,
    pub ending: Ending,
}

/// Owns the cache, the budget, the counters and the trace of one run.
pub struct Runner<'p, P: Problem + ?Sized> {
    problem: &'p P,
    budget: u64,
    penalty_cost: f64,
    keep_residuals: bool,
    cache: HashMap<Vec<u64>, Evaluated>,
    totals: Totals,
    best: Option<(Vec<f64>, f64)>,
    /// Whether `best` is a penalised design (only while no design was simulated).
    best_penalised: bool,
    trace: Vec<TracePoint>,
    projected: u64,
}

impl<'p, P: Problem + ?Sized> Runner<'p, P> {
    /// A runner with `budget` simulations (`u64::MAX`: unlimited); failed designs cost
    /// `penalty_cost`.
    pub fn new(problem: &'p P, budget: u64, penalty_cost: f64) -> Self {
        Self {
            problem,
            budget,
            penalty_cost,
            keep_residuals: false,
            cache: HashMap::new(),
            totals: Totals::default(),
            best: None,
            best_penalised: false,
            trace: Vec::new(),
            projected: 0,
        }
    }

    /// Counters so far.
    pub fn totals(&self) -> Totals {
        self.totals
    }

    /// Simulations left.
    pub fn remaining(&self) -> u64 {
        self.budget - self.totals.evaluations
    }

    /// Drive `solver` until the budget is spent, the solver finishes or the run stalls.
    pub fn run(mut self, solver: &mut dyn Solver, observer: &mut dyn RunObserver) -> RunOutcome {
        let mut state = self.begin(&*solver);
        let ending = loop {
            let asked = match self.ask(solver) {
                Ok(asked) => asked,
                Err(ending) => break ending,
            };
            // Batches of the problem's width, in parallel; a single batch (the local
            // methods' usual single design) runs here without rayon's fork/join.
            let outcomes = evaluate_all(self.problem, &asked.designs(), self.want());
            if let Some(ending) = self.tell(asked, outcomes, solver, observer, &mut state) {
                break ending;
            }
        };
        self.outcome(ending)
    }

    /// Start a run of `solver`: whether it reads residuals, and the loop's counters with
    /// the watch of this thread.
    fn begin(&mut self, solver: &dyn Solver) -> Loop {
        self.keep_residuals = solver.wants_residuals();
        Loop {
            batches: 0,
            idle: 0,
            watch: WATCH.with(|w| w.borrow().clone()),
        }
    }

    /// What the problem is asked for: residuals for solvers that read them, else costs.
    fn want(&self) -> Want {
        if self.keep_residuals {
            Want::Residuals
        } else {
            Want::Cost
        }
    }

    /// The solver's next batch, projected and deduplicated, or why the run ends.
    fn ask(&mut self, solver: &mut dyn Solver) -> Result<Asked, Ending> {
        if self.remaining() == 0 {
            return Err(Ending::BudgetSpent);
        }
        let batch = solver.ask().ok_or(Ending::SolverDone)?;
        Ok(self.dedupe(batch))
    }

    /// `batch` projected into the box, keyed, and its designs still to simulate.
    fn dedupe(&mut self, mut batch: Vec<Vec<f64>>) -> Asked {
        let bounds = self.problem.bounds();
        for x in &mut batch {
            self.projected += project(x, bounds) as u64;
        }
        let keys: Vec<Vec<u64>> = batch.iter().map(|x| key(x)).collect();
        let (pending, complete) = self.pending(&keys);
        Asked {
            batch,
            keys,
            pending,
            complete,
            before: self.totals.evaluations,
        }
    }

    /// Record the simulations of `asked` (`outcomes`, one per pending design) and the
    /// cache hits; the batch's results if it fitted in the budget.
    fn record_all(
        &mut self,
        asked: Asked,
        outcomes: Vec<Result<Evaluation, CostError>>,
        observer: &mut dyn RunObserver,
    ) -> (Vec<Evaluated>, bool) {
        let Asked {
            batch,
            keys,
            pending,
            complete,
            ..
        } = asked;
        for (&i, outcome) in pending.iter().zip(outcomes) {
            self.record(&batch[i], evaluated(outcome), keys[i].clone(), observer);
        }
        if !complete {
            return (Vec::new(), false);
        }
        self.totals.cache_hits += (batch.len() - pending.len()) as u64;
        let results = keys.iter().map(|k| self.cache[k].clone()).collect();
        (results, true)
    }

    /// Record `asked`'s outcomes, tell the solver, show the watch; the ending if the run
    /// ends after this batch.
    fn tell(
        &mut self,
        asked: Asked,
        outcomes: Vec<Result<Evaluation, CostError>>,
        solver: &mut dyn Solver,
        observer: &mut dyn RunObserver,
        state: &mut Loop,
    ) -> Option<Ending> {
        let before = asked.before;
        let (results, complete) = self.record_all(asked, outcomes, observer);
        state.batches += 1;
        if complete {
            state.idle = if self.totals.evaluations == before {
                state.idle + 1
            } else {
                0
            };
            solver.tell(&Told {
                results: &results,
                totals: self.totals,
            });
        }
        // The watch sees every batch, after the solver has been told of it.
        let go_on = state.watch.as_ref().is_none_or(|watch| {
            watch(&BatchRecord {
                batch: state.batches,
                evaluations: self.totals.evaluations,
                budget: self.budget,
                best: self.best.as_ref().map(|(x, c)| (x.as_slice(), *c)),
            })
        });
        if !complete {
            Some(Ending::BudgetSpent)
        } else if !go_on {
            Some(Ending::Stopped)
        } else if state.idle >= STALL_BATCHES {
            Some(Ending::Stalled)
        } else {
            None
        }
    }

    fn outcome(self, ending: Ending) -> RunOutcome {
        RunOutcome {
            totals: self.totals,
            best: self.best,
            trace: self.trace,
            projected: self.projected,
            ending,
        }
    }

    /// First occurrences of designs not yet cached, cut at the budget.
    fn pending(&self, keys: &[Vec<u64>]) -> (Vec<usize>, bool) {
        let room = self.remaining();
        let mut seen = HashSet::new();
        let mut pending = Vec::new();
        for (i, k) in keys.iter().enumerate() {
            if !self.cache.contains_key(k) && seen.insert(k) {
                if pending.len() as u64 == room {
                    return (pending, false);
                }
                pending.push(i);
            }
        }
        (pending, true)
    }

    fn record(
        &mut self,
        x: &[f64],
        mut outcome: Evaluated,
        key: Vec<u64>,
        observer: &mut dyn RunObserver,
    ) {
        self.totals.evaluations += 1;
        if outcome.penalised {
            self.totals.penalised += 1;
            outcome.cost = self.penalty_cost;
        }
        // A design that could not be simulated is worse than any that could, whatever
        // the penalty's value: it is the best only while nothing was simulated (with a
        // penalty above every attainable error, as the paper's form requires, this is
        // the plain comparison of costs).
        let improved = match &self.best {
            None => true,
            Some(_) if self.best_penalised != outcome.penalised => self.best_penalised,
            Some((_, b)) => outcome.cost < *b,
        };
        if improved {
            // The trace is the best error so far: the penalised points that stood for it
            // while nothing was simulated go once a design is (the penalty is no error,
            // and the trace must keep improving: it may lie below the first error).
            if self.best_penalised && !outcome.penalised {
                self.trace.clear();
            }
            self.best_penalised = outcome.penalised;
            self.best = Some((x.to_vec(), outcome.cost));
            self.trace.push(TracePoint {
                evaluations: self.totals.evaluations,
                best: outcome.cost,
            });
        }
        observer.on_evaluation(&EvaluationRecord {
            evaluation: self.totals.evaluations,
            x,
            cost: outcome.cost,
            best_so_far: self.best.as_ref().map_or(outcome.cost, |b| b.1),
            penalised: outcome.penalised,
        });
        self.cache.insert(key, outcome);
    }
}

/// One batch of a run, asked and deduplicated, waiting for its simulations.
struct Asked {
    batch: Vec<Vec<f64>>,
    keys: Vec<Vec<u64>>,
    /// Indices into `batch` of the designs to simulate (first occurrences, not cached).
    pending: Vec<usize>,
    /// Whether the whole batch fits in the budget.
    complete: bool,
    /// Simulations before the batch.
    before: u64,
}

impl Asked {
    fn designs(&self) -> Vec<&[f64]> {
        self.pending
            .iter()
            .map(|&i| self.batch[i].as_slice())
            .collect()
    }
}

/// The loop's own counters: batches so far, batches in a row without a new simulation,
/// and the watch of the thread the run started on.
struct Loop {
    batches: u64,
    idle: usize,
    watch: Option<Watch>,
}

/// Several runs on one problem in lockstep: every round, each run still going asks for
/// its next batch, and the new designs of all of them are simulated together (in
/// batches of the problem's width, batches in parallel), so that a population method's
/// few new designs per generation still fill the vector lanes. Each run sees exactly
/// what [`Runner::run`] would show it (its own cache, budget, counters, trace and
/// watch), so every outcome is that of its run alone, to the bit.
pub fn run_together<P: Problem + ?Sized>(
    problem: &P,
    runs: Vec<(Runner<'_, P>, &mut dyn Solver)>,
) -> Vec<RunOutcome> {
    let mut runs: Vec<Together<'_, '_, P>> = runs
        .into_iter()
        .map(|(mut runner, solver)| {
            let state = runner.begin(solver);
            Together {
                runner,
                solver,
                state,
                ending: None,
            }
        })
        .collect();
    while runs.iter().any(|r| r.ending.is_none()) {
        let mut asked: Vec<Option<Asked>> = Vec::with_capacity(runs.len());
        for r in runs.iter_mut() {
            asked.push(match r.ending {
                Some(_) => None,
                None => match r.runner.ask(&mut *r.solver) {
                    Ok(a) => Some(a),
                    Err(e) => {
                        r.ending = Some(e);
                        None
                    }
                },
            });
        }
        let mut outcomes = simulate_together(problem, &runs, &asked);
        for (r, asked) in runs.iter_mut().zip(asked) {
            if let Some(asked) = asked {
                let own = outcomes.drain(..asked.pending.len()).collect();
                r.ending = r
                    .runner
                    .tell(asked, own, &mut *r.solver, &mut Silent, &mut r.state);
            }
        }
    }
    runs.into_iter()
        .map(|r| r.runner.outcome(r.ending.expect("every run ended")))
        .collect()
}

/// One run of [`run_together`]: its runner, solver, loop counters and, once it ended, why.
struct Together<'p, 's, P: Problem + ?Sized> {
    runner: Runner<'p, P>,
    solver: &'s mut dyn Solver,
    state: Loop,
    ending: Option<Ending>,
}

/// The pending designs of every asked batch simulated together, in order of the runs,
/// those wanting residuals apart from those wanting costs (each as its run alone would
/// ask for it).
fn simulate_together<P: Problem + ?Sized>(
    problem: &P,
    runs: &[Together<'_, '_, P>],
    asked: &[Option<Asked>],
) -> Vec<Result<Evaluation, CostError>> {
    let mut by_want: [Vec<&[f64]>; 2] = [Vec::new(), Vec::new()];
    let mut order = Vec::new();
    for (run, asked) in runs.iter().zip(asked) {
        if let Some(asked) = asked {
            let w = (run.runner.want() == Want::Residuals) as usize;
            for x in asked.designs() {
                by_want[w].push(x);
                order.push(w);
            }
        }
    }
    let mut results = [Want::Cost, Want::Residuals]
        .map(|want| evaluate_all(problem, &by_want[want as usize], want).into_iter());
    order
        .into_iter()
        .map(|w| results[w].next().expect("one outcome per design"))
        .collect()
}

/// Move `x` into the box; true if anything moved (NaN goes to the lower bound).
fn project(x: &mut [f64], bounds: &[Bound]) -> bool {
    let mut moved = false;
    for (v, b) in x.iter_mut().zip(bounds) {
        if !b.contains(*v) {
            *v = if v.is_nan() {
                b.lower
            } else {
                v.clamp(b.lower, b.upper)
            };
            moved = true;
        }
    }
    moved
}

/// One simulation's outcome as the solver sees it: the residuals are those of
/// `Problem::evaluate` for solvers that read them (`Want::Residuals`); on the GA's path
/// (`Want::Cost`, `Problem::cost`) no residual vector is built.
fn evaluated(outcome: Result<Evaluation, CostError>) -> Evaluated {
    match outcome {
        Ok(e) if e.cost.is_finite() => Evaluated {
            cost: e.cost,
            residuals: e.residuals.map(Arc::from),
            penalised: false,
        },
        _ => Evaluated {
            cost: f64::NAN,
            residuals: None,
            penalised: true,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solve::{method, run_method, Method, Setup};

    struct Bowl([Bound; 2]);
    impl Problem for Bowl {
        fn bounds(&self) -> &[Bound] {
            &self.0
        }
        fn cost(&self, x: &[f64]) -> Result<f64, CostError> {
            Ok((x[0] - 1.0).powi(2) + (x[1] + 2.0).powi(2))
        }
    }

    fn bowl() -> Bowl {
        Bowl([Bound::new(-5.0, 5.0), Bound::new(-5.0, 5.0)])
    }

    fn setup(bowl: &Bowl, seed: u64) -> Setup {
        Setup {
            bounds: bowl.bounds().to_vec(),
            initial: vec![
                vec![-4.0, 4.0],
                vec![3.0, -1.0],
                vec![0.5, 0.5],
                vec![2.0, 2.0],
            ],
            seed,
            ga: Default::default(),
            stop_cost: None,
        }
    }

    fn run(name: &str) -> RunOutcome {
        let bowl = bowl();
        run_method(
            method(name).unwrap(),
            &bowl,
            &setup(&bowl, 3),
            200,
            &mut Silent,
        )
    }

    #[test]
    fn a_watch_sees_every_batch_and_changes_nothing() {
        for name in ["de", "nelder-mead"] {
            let plain = run(name);
            let seen = Rc::new(RefCell::new(Vec::new()));
            let log = Rc::clone(&seen);
            let watched_run = watched(
                Rc::new(move |b: &BatchRecord<'_>| {
                    log.borrow_mut().push((
                        b.batch,
                        b.evaluations,
                        b.budget,
                        b.best.map(|(_, c)| c),
                    ));
                    true
                }),
                || run(name),
            );
            assert_eq!(watched_run, plain, "{name}");
            let seen = seen.borrow();
            assert!(!seen.is_empty());
            assert!(seen
                .iter()
                .enumerate()
                .all(|(i, s)| s.0 == i as u64 + 1 && s.2 == 200));
            let last = seen.last().unwrap();
            assert_eq!(last.1, plain.totals.evaluations, "{name}");
            assert_eq!(last.3, plain.best.as_ref().map(|b| b.1), "{name}");
            // The watch is gone afterwards.
            assert!(WATCH.with(|w| w.borrow().is_none()));
        }
    }

    /// Runs in lockstep give each run's own outcome, to the bit: every registry method
    /// (population, local, least-squares ones), different seeds and budgets (so that
    /// the runs end at different rounds), one problem.
    #[test]
    fn runs_together_equal_runs_alone() {
        let bowl = bowl();
        let cases: Vec<(&Method, Setup, u64)> = crate::solve::METHODS
            .iter()
            .flat_map(|m| [(m, setup(&bowl, 1), 40), (m, setup(&bowl, 7), 90)])
            .collect();
        let alone: Vec<RunOutcome> = cases
            .iter()
            .map(|(m, s, b)| run_method(m, &bowl, s, *b, &mut Silent))
            .collect();
        let mut solvers: Vec<Box<dyn Solver>> =
            cases.iter().map(|(m, s, _)| (m.build)(s)).collect();
        let mut runs: Vec<(Runner<'_, Bowl>, &mut dyn Solver)> = Vec::new();
        for (s, (_, setup, b)) in solvers.iter_mut().zip(&cases) {
            runs.push((Runner::new(&bowl, *b, setup.ga.penalty_cost), &mut **s));
        }
        let together = run_together(&bowl, runs);
        assert_eq!(together.len(), alone.len());
        for ((t, a), (m, _, b)) in together.iter().zip(&alone).zip(&cases) {
            assert_eq!(t, a, "{} at budget {b}", m.name);
        }
        assert!(alone.iter().any(|o| o.totals.evaluations == 90));
        assert!(alone.iter().any(|o| o.totals.evaluations < 90));
    }

    #[test]
    fn a_watch_stops_the_run() {
        let out = watched(Rc::new(|b: &BatchRecord<'_>| b.batch < 3), || run("de"));
        assert_eq!(out.ending, Ending::Stopped);
        assert!(out.totals.evaluations < 200);
    }
}
