//! Optimisers behind one seam, compared at equal budgets.
//!
//! In the style of argmin: a [`Solver`] owns its state and proposes designs in batches
//! (ask/tell; a GA generation is one batch and is still simulated in parallel), the
//! [`Runner`] owns the loop, the budget (simulations actually run), the evaluation
//! cache and the observers, and every method shares one evaluation record
//! ([`EvaluationRecord`]). Every method gets the same [`Setup`]: the problem's bounds,
//! the experiment's initial population and a seed for its ChaCha streams
//! ([`crate::rng`]). A new method is one file plus one line in [`METHODS`].
//!
//! Why no crate: argmin 0.11 counts iterations, not cost evaluations, and cannot stop
//! inside an iteration at an exact budget; its Nelder-Mead has no bounds and its PSO
//! draws from rand 0.9 generators; cmaes 0.2 brings nalgebra 0.33 and rand 0.8 streams,
//! has no bound handling and owns the loop; levenberg-marquardt 0.15 has no bounds and
//! limits evaluations only in multiples of n + 1. An exact simulation budget, our
//! seeded streams and thread-independent results need the ask/tell seam below.

pub mod cmaes;
pub mod de;
pub mod ga;
pub mod ga_modern;
pub mod ga_paper;
pub mod lm;
pub mod nelder_mead;
pub mod population;
pub mod pso;
pub mod random;
pub mod restart;
pub mod runner;
pub mod starts;
pub mod stats;
pub mod unit;

pub use runner::{
    run_together, watched, BatchRecord, Ending, Evaluated, EvaluationRecord, RunObserver,
    RunOutcome, Runner, Silent, TracePoint, Watch,
};

use crate::problem::Bound;
use ga::{GaOptions, Totals};

/// What the runner tells a solver after a batch.
#[derive(Debug, Clone, Copy)]
pub struct Told<'a> {
    /// One outcome per design of the last `ask`, in order.
    pub results: &'a [Evaluated],
    /// Counters after the batch.
    pub totals: Totals,
}

/// An optimiser that owns its state: it proposes designs and learns their costs.
pub trait Solver {
    /// The next batch of designs (each inside the bounds, non-empty), or `None` when the
    /// method stops on its own rule (budget-driven methods never do).
    fn ask(&mut self) -> Option<Vec<Vec<f64>>>;
    /// Outcomes of the last batch, in order.
    fn tell(&mut self, told: &Told<'_>);
    /// Whether the solver reads residual vectors (least-squares methods).
    fn wants_residuals(&self) -> bool {
        false
    }
}

/// The information every method gets (fair budgets).
#[derive(Debug, Clone, PartialEq)]
pub struct Setup {
    /// Box bounds (SI units).
    pub bounds: Vec<Bound>,
    /// The experiment's initial population, in its order (inside the bounds).
    pub initial: Vec<Vec<f64>>,
    /// Seed of the method's random streams.
    pub seed: u64,
    /// The experiment's GA settings (used by `ga-paper`).
    pub ga: GaOptions,
    /// A cost at which the restarting local methods stop once a local run has ended
    /// (the target's noise level: nothing is left to find); `None` in equal-budget
    /// comparisons, where every method spends its budget. (default: None)
    pub stop_cost: Option<f64>,
}

impl Setup {
    /// A method from `initial` inside `bounds` at `seed` (`ga`: the GA's settings) that
    /// spends its whole budget (no `stop_cost`).
    pub fn new(bounds: &[Bound], initial: Vec<Vec<f64>>, seed: u64, ga: GaOptions) -> Self {
        Self {
            bounds: bounds.to_vec(),
            initial,
            seed,
            ga,
            stop_cost: None,
        }
    }
}

/// A registered method: its contract name and how to build it.
pub struct Method {
    pub name: &'static str,
    pub build: fn(&Setup) -> Box<dyn Solver>,
}

impl std::fmt::Debug for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name)
    }
}

impl PartialEq for Method {
    fn eq(&self, other: &Self) -> bool {
        self.name == other.name
    }
}

/// The registry: contract names and builders, in report order.
pub const METHODS: &[Method] = &[
    Method {
        name: "ga-paper",
        build: ga_paper::build,
    },
    Method {
        name: "ga-modern",
        build: ga_modern::build,
    },
    Method {
        name: "de",
        build: de::build,
    },
    Method {
        name: "pso",
        build: pso::build,
    },
    Method {
        name: "cma-es",
        build: cmaes::build,
    },
    Method {
        name: "nelder-mead",
        build: nelder_mead::build,
    },
    Method {
        name: "levenberg-marquardt",
        build: lm::build,
    },
    Method {
        name: "random",
        build: random::build,
    },
];

/// The method called `name`.
pub fn method(name: &str) -> Option<&'static Method> {
    METHODS.iter().find(|m| m.name == name)
}

/// Names of every registered method, comma separated (for error messages).
pub fn method_names() -> String {
    METHODS
        .iter()
        .map(|m| m.name)
        .collect::<Vec<_>>()
        .join(", ")
}

/// Run `method` on `problem` with `budget` simulations.
pub fn run_method<P: crate::problem::Problem + ?Sized>(
    method: &Method,
    problem: &P,
    setup: &Setup,
    budget: u64,
    observer: &mut dyn RunObserver,
) -> RunOutcome {
    let mut solver = (method.build)(setup);
    Runner::new(problem, budget, setup.ga.penalty_cost).run(solver.as_mut(), observer)
}
