//! The `[optimizer]` table of an experiment (issue 12 item 3) and the seam to the methods:
//! [`solve`] is one `match` on the method name. The names are those of the optimiser
//! registry of issue 11; this build runs `ga-paper` (the paper's GA, sec. III) and
//! `levenberg-marquardt` (the bounded fit of [`super::lsq`]) and refuses the others at
//! load with "not available in this build" (the registry is wired in at its merge).
//!
//! ```toml
//! [optimizer]
//! method = "levenberg-marquardt"   # default "ga-paper"
//! budget = 200                     # simulations, for methods that are not generation-based
//! ```

use super::lsq::{levenberg_marquardt, LmOptions};
use super::{invalid, Identification, IdentifyError};
use crate::experiment::{Experiment, ExperimentError};
use crate::ga::{Ga, GaResult, Initial, Observer};
use serde::{Deserialize, Serialize};

/// Every method name of the optimiser registry (issue 11).
pub const METHODS: [&str; 8] = [
    "ga-paper",
    "ga-modern",
    "de",
    "pso",
    "cma-es",
    "nelder-mead",
    "levenberg-marquardt",
    "random",
];

/// The methods this build runs.
pub const AVAILABLE: [&str; 2] = ["ga-paper", "levenberg-marquardt"];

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

/// Check the `[optimizer]` table: a known name, available in this build, and a budget
/// only (and at least 1) for a method that is not generation-based.
pub fn validate(spec: Option<&OptimizerSpec>) -> Result<(), IdentifyError> {
    let Some(s) = spec else { return Ok(()) };
    let m = s.method.as_str();
    if !METHODS.contains(&m) {
        return Err(invalid(
            "optimizer.method",
            format!("{m:?}"),
            &format!("must be one of {}", METHODS.join(", ")),
        ));
    }
    if !AVAILABLE.contains(&m) {
        return Err(invalid(
            "optimizer.method",
            format!("{m:?}"),
            &format!(
                "is not available in this build (available: {})",
                AVAILABLE.join(", ")
            ),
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

/// Run the experiment's method on `problem` (the one seam: wiring the registry of issue
/// 11 adds its arms here).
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
                .unwrap_or_else(|| super::run::default_start(problem));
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
        other => Err(invalid(
            "optimizer.method",
            format!("{other:?}"),
            "is not available in this build",
        )
        .into()),
    }
}
