//! The `[optimizer]` table of an experiment (issue 12 item 3) and the seam to the methods
//! of the optimiser registry of issue 11 ([`crate::solve::METHODS`]): [`solve()`] runs
//! `ga-paper` through [`Ga`] (bit-identical to the paper path, with its generation
//! history), `levenberg-marquardt` through the bounded fit of [`crate::identify::lsq`] (the same
//! iteration as the registry's method, [`crate::solve::lm::Descent`], but with central
//! differences, no restarts and its own stopping rule),
//! and every other method through [`crate::solve::run_method`] with the experiment's
//! budget (default: the GA's, `ga.population_size` x `ga.generations`).
//!
//! ```toml
//! [optimizer]
//! method = "levenberg-marquardt"   # default "ga-paper"
//! budget = 200                     # simulations, for methods that are not generation-based
//! ```

use crate::experiment::{Experiment, ExperimentError};
use crate::identify::lsq::{levenberg_marquardt, LmOptions};
use crate::identify::{invalid, Identification, IdentifyError};
use crate::problem::Problem;
use crate::rng::Streams;
use crate::solve::ga::population::random_population;
use crate::solve::ga::{Ga, GaResult, Initial, Observer};
use crate::solve::{self, Ending, Setup, Silent};
use serde::{Deserialize, Serialize};

fn default_method() -> String {
    "ga-paper".into()
}

/// `[optimizer]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OptimizerSpec {
    #[serde(default = "default_method")]
    pub method: String,
    /// Number of simulations for methods that are not generation-based (the GA's
    /// budget is `ga.population_size` x `ga.generations`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub budget: Option<u64>,
}

/// The method of an experiment (`ga-paper` without `[optimizer]`).
pub fn method(spec: Option<&OptimizerSpec>) -> &str {
    spec.map_or("ga-paper", |s| s.method.as_str())
}

/// Check the `[optimizer]` table: a name of the registry, and a budget only (and at
/// least 1) for a method that is not generation-based.
pub fn validate(spec: Option<&OptimizerSpec>) -> Result<(), IdentifyError> {
    let Some(s) = spec else { return Ok(()) };
    let m = s.method.as_str();
    if solve::method(m).is_none() {
        return Err(invalid(
            "optimizer.method",
            format!("{m:?}"),
            &format!("must be one of {}", solve::method_names()),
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
    /// Simulations the method asked for (cache hits excluded for the GA).
    pub evaluations: u64,
    pub converged: bool,
    /// The GA's record (ga-paper only).
    pub ga: Option<GaResult>,
}

/// Run the experiment's method on `problem`.
pub fn solve(
    e: &Experiment,
    problem: &Identification,
    seed: u64,
    observer: &mut dyn Observer,
) -> Result<Solution, ExperimentError> {
    let m = method(e.optimizer.as_ref());
    match m {
        "ga-paper" => {
            let initial = match super::spec::initial_chromosomes(&e.design) {
                Some(c) => Initial::Explicit(c),
                None => Initial::Random,
            };
            let ga = Ga::new(e.ga.clone()).run(problem, initial, seed, observer)?;
            Ok(Solution {
                method: m.into(),
                x: ga.best_chromosome.clone(),
                cost: ga.best_cost,
                evaluations: ga.totals.evaluations,
                converged: true,
                ga: Some(ga),
            })
        }
        "levenberg-marquardt" => {
            let opts = LmOptions {
                max_evaluations: e
                    .optimizer
                    .as_ref()
                    .and_then(|o| o.budget)
                    .map_or(usize::MAX, |b| b as usize),
                ..LmOptions::default()
            };
            let start = super::spec::initial_chromosomes(&e.design)
                .and_then(|c| c.into_iter().next())
                .unwrap_or_else(|| crate::identify::run::default_start(problem));
            let lm = levenberg_marquardt(problem, &start, &opts)
                .map_err(|err| invalid("optimizer.method", m, &format!("the fit failed: {err}")))?;
            Ok(Solution {
                method: m.into(),
                x: lm.x,
                cost: lm.cost,
                evaluations: lm.evaluations as u64,
                converged: lm.converged,
                ga: None,
            })
        }
        other => Ok(registry(e, problem, other, seed)),
    }
}

/// A registry method other than the two above, at the experiment's budget (default the
/// GA's), from the explicit initial population or a seeded random one (as `compare`).
fn registry(e: &Experiment, problem: &Identification, name: &str, seed: u64) -> Solution {
    let m = solve::method(name).expect("validated at load");
    let bounds = problem.bounds().to_vec();
    let initial = super::spec::initial_chromosomes(&e.design)
        .unwrap_or_else(|| random_population(e.ga.population_size, &bounds, &Streams::new(seed)));
    let budget = e
        .optimizer
        .as_ref()
        .and_then(|o| o.budget)
        .unwrap_or((e.ga.population_size * e.ga.generations) as u64);
    let setup = Setup {
        bounds,
        initial,
        seed,
        ga: e.ga.clone(),
    };
    let out = solve::run_method(m, problem, &setup, budget, &mut Silent);
    let (x, cost) = out
        .best
        .unwrap_or_else(|| (vec![f64::NAN; problem.dim()], f64::NAN));
    Solution {
        method: name.into(),
        x,
        cost,
        evaluations: out.totals.evaluations,
        converged: out.ending == Ending::SolverDone,
        ga: None,
    }
}
