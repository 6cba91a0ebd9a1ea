//! The `[optimizer]` table of an experiment and the one seam to the methods:
//! [`solve()`] runs `ga-paper` through [`Ga`] (with its generation history; the default
//! of a file in the paper's form), `least-squares` (the default of a `[[design]]`
//! experiment: bounded Levenberg-Marquardt with restarts, see [`solve()`]) and
//! every method of the optimiser registry ([`crate::solve::METHODS`]) through
//! [`crate::solve::run_method`] at the experiment's budget.
//!
//! ```toml
//! [optimizer]
//! method = "least-squares"   # default; "ga-paper" or any compare method
//! budget = 1000              # simulations (methods that are not generation-based)
//! ```

use crate::experiment::{Experiment, ExperimentError};
use crate::identify::{invalid, Identification, IdentifyError, Levels};
use crate::problem::Problem;
use crate::rng::Streams;
use crate::solve::ga::population::random_population;
use crate::solve::ga::{Ga, GaResult, Initial, Observer};
use crate::solve::{self, Ending, Setup, Silent};
use serde::{Deserialize, Serialize};

/// The default method of a `[[design]]` experiment.
pub(crate) const LEAST_SQUARES: &str = "least-squares";

/// Default simulation budget of the methods that are not generation-based.
pub(crate) const DEFAULT_BUDGET: u64 = 1000;

fn default_method() -> String {
    LEAST_SQUARES.into()
}

/// `[optimizer]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OptimizerSpec {
    #[serde(default = "default_method")]
    pub method: String,
    /// Number of simulations for methods that are not generation-based (default:
    /// [`DEFAULT_BUDGET`]; the GA's budget is its population x `ga.generations`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub budget: Option<u64>,
}

/// The method of an experiment (`least-squares` without `[optimizer]`).
pub(crate) fn method(spec: Option<&OptimizerSpec>) -> &str {
    spec.map_or(LEAST_SQUARES, |s| s.method.as_str())
}

/// The simulation budget of a method that is not generation-based.
pub(crate) fn budget(e: &Experiment) -> u64 {
    e.optimizer
        .as_ref()
        .and_then(|o| o.budget)
        .unwrap_or(DEFAULT_BUDGET)
}

/// The method names `[optimizer] method` accepts.
pub(crate) fn method_names() -> String {
    format!("{LEAST_SQUARES}, {}", solve::method_names())
}

/// Check the `[optimizer]` table: a known method, and a budget only (at least 1) for a
/// method that is not generation-based.
pub(crate) fn validate(spec: Option<&OptimizerSpec>) -> Result<(), IdentifyError> {
    let Some(s) = spec else { return Ok(()) };
    let m = s.method.as_str();
    if m != LEAST_SQUARES && solve::method(m).is_none() {
        return Err(invalid(
            "optimizer.method",
            format!("{m:?}"),
            &format!("must be one of {}", method_names()),
        ));
    }
    match (m, s.budget) {
        ("ga-paper", Some(b)) => Err(invalid(
            "optimizer.budget",
            b,
            "is for methods that are not generation-based; ga-paper runs ga.generations",
        )),
        (_, Some(0)) => Err(invalid("optimizer.budget", 0, "must be at least 1")),
        _ => Ok(()),
    }
}

/// What a method returns.
#[derive(Debug, Clone)]
pub struct Solution {
    pub method: String,
    pub x: Vec<f64>,
    pub cost: f64,
    /// Simulations the method ran (cache hits excluded).
    pub evaluations: u64,
    pub cache_hits: u64,
    /// Simulations that failed (penalised designs).
    pub penalised: u64,
    /// The method ended on its own rule (GA: its generations; least squares: the noise
    /// level reached), not on its budget.
    pub converged: bool,
    /// The GA's record (ga-paper only).
    pub ga: Option<GaResult>,
}

/// The initial designs of the experiment: its explicit ones, else `size` drawn
/// uniformly within the bounds from `seed` (the paper GA's draw).
pub(crate) fn initial_designs(
    e: &Experiment,
    bounds: &[crate::problem::Bound],
    seed: u64,
) -> Vec<Vec<f64>> {
    e.initial_chromosomes()
        .unwrap_or_else(|| random_population(e.ga.population_size, bounds, &Streams::new(seed)))
}

/// Run the experiment's method on `problem`.
pub(crate) fn solve(
    e: &Experiment,
    problem: &Identification,
    seed: u64,
    observer: &mut dyn Observer,
) -> Result<Solution, ExperimentError> {
    let m = e.method();
    if m == "ga-paper" {
        let initial = (e.initial_chromosomes()).map_or(Initial::Random, Initial::Explicit);
        let ga = Ga::new(e.ga.clone()).run(problem, initial, seed, observer)?;
        return Ok(Solution {
            method: m.into(),
            x: ga.best_chromosome.clone(),
            cost: ga.best_cost,
            evaluations: ga.totals.evaluations,
            cache_hits: ga.totals.cache_hits,
            penalised: ga.totals.penalised,
            converged: true,
            ga: Some(ga),
        });
    }
    let initial = initial_designs(e, problem.bounds(), seed);
    Ok(registry(e, problem, m, initial, seed))
}

/// A registry method (or `least-squares`: the registry's `levenberg-marquardt`, its
/// restarts from every initial design in order of their cost and then from uniform
/// points; once a local run has ended with the best cost at the target's level,
/// [`Levels::stop_cost`], it stops) at the experiment's budget.
fn registry(
    e: &Experiment,
    problem: &Identification,
    name: &str,
    initial: Vec<Vec<f64>>,
    seed: u64,
) -> Solution {
    let (m, stop_cost) = if name == LEAST_SQUARES {
        (
            solve::method("levenberg-marquardt"),
            Some(Levels::of(problem).stop_cost()),
        )
    } else {
        (solve::method(name), None)
    };
    let m = m.expect("validated at load");
    let setup = Setup {
        stop_cost,
        ..Setup::new(problem.bounds(), initial, seed, e.ga.clone())
    };
    let out = solve::run_method(m, problem, &setup, budget(e), &mut Silent);
    let (x, cost) = out
        .best
        .unwrap_or_else(|| (vec![f64::NAN; problem.dim()], f64::NAN));
    Solution {
        method: name.into(),
        x,
        cost,
        evaluations: out.totals.evaluations,
        cache_hits: out.totals.cache_hits,
        penalised: out.totals.penalised,
        converged: matches!(out.ending, Ending::SolverDone),
        ga: None,
    }
}
