//! One identification run with the test fit ([`super::lsq`]): fit a built problem from a
//! start point, uncertainty and cost profiles at the optimum (an experiment file's problem
//! is built, and fitted from [`default_start`], by `experiment::file::spec`). The
//! serde [`IdentifySummary`] holds what `summary.json` gains for identification (`parameters`,
//! `correlation`, `condition_number`).

use super::lsq::{levenberg_marquardt, LmOptions};
use super::uncertainty::{self, Profile, Uncertainty};
use super::{Identification, IdentifyError};
use serde::{Deserialize, Serialize};

/// Fraction of each bound's width at which the default start lies (lo + 0.3 (hi - lo)):
/// off the centre, so that a reference in the middle of the bounds is not the start.
pub(crate) const DEFAULT_START_FRACTION: f64 = 0.3;

/// Result of one fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IdentifySummary {
    /// The fit used (`lm-test`: [`super::lsq::levenberg_marquardt`]).
    pub method: String,
    pub start: Vec<f64>,
    pub iterations: usize,
    pub evaluations: usize,
    pub converged: bool,
    pub columns: Vec<String>,
    pub weights: Vec<f64>,
    /// Noise standard deviation added per column (0: none).
    pub noise_sigma: Vec<f64>,
    /// `parameters`, `correlation`, `condition_number`, `cost` (sqrt(|r|^2 / n) at the
    /// optimum, eq. 7 in m for one w_mid column), ...
    #[serde(flatten)]
    pub uncertainty: Uncertainty,
    pub profiles: Vec<Profile>,
}

/// The default start point of a problem (see `DEFAULT_START_FRACTION`).
pub fn default_start(problem: &Identification) -> Vec<f64> {
    problem
        .designs()
        .iter()
        .map(|d| d.bound.lower + DEFAULT_START_FRACTION * d.bound.width())
        .collect()
}

/// Fit an already built problem from `start` and describe the optimum.
pub fn fit(
    problem: &Identification,
    start: &[f64],
    opts: &LmOptions,
    profile_points: usize,
) -> Result<IdentifySummary, IdentifyError> {
    let failed = |e: crate::problem::CostError| {
        super::invalid(
            "start",
            format!("{start:?}"),
            &format!("the fit failed: {e}"),
        )
    };
    let lm = levenberg_marquardt(problem, start, opts).map_err(failed)?;
    let u = uncertainty::at_optimum(problem, problem.designs(), &lm.x).map_err(failed)?;
    let profiles = uncertainty::profiles(problem, problem.designs(), &lm.x, profile_points);
    let target = problem.target();
    Ok(IdentifySummary {
        method: "lm-test".into(),
        start: start.to_vec(),
        iterations: lm.iterations,
        evaluations: lm.evaluations,
        converged: lm.converged,
        columns: target.columns.clone(),
        weights: problem.weights().to_vec(),
        noise_sigma: target.noise_sigma.clone(),
        uncertainty: u,
        profiles,
    })
}
