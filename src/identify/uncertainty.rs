//! Uncertainty at an optimum by the Gauss-Newton (linearised least-squares) theory
//! (e.g. Seber and Wild, *Nonlinear Regression*, sec. 2.1):
//!
//! - Jacobian J = dr/dx by central differences ([`super::lsq::jacobian`], step
//!   h_j = eps^(1/3) max(|x_j|, 1e-3 (hi_j - lo_j)));
//! - s^2 = RSS / (n - p), covariance C = s^2 (J^T J)^-1, standard errors sqrt(C_jj);
//! - 95 % intervals x_j +- t_{0.975, n-p} se_j with Student's t ([`super::stats`]): the
//!   exact small-sample interval for a linear model with Gaussian errors, and the
//!   normal one for large n - p;
//! - correlations C_ij / (se_i se_j) and the condition number of J_s^T J_s with
//!   J_s = J diag(hi - lo) (the bound-scaled problem, so that units do not enter);
//! - cost slices ([`Profile`]) along each parameter with the others at the optimum.

use super::lsq::{jacobian, residuals_all, LeastSquares};
use super::stats::t_quantile_two_sided;
use super::Design;
use crate::problem::{rms, CostError};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

/// One identified parameter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParameterEstimate {
    pub key: String,
    /// Identified value (SI).
    pub value: f64,
    /// True value where known.
    pub reference: Option<f64>,
    /// None when J^T J is singular.
    pub std_error: Option<f64>,
    pub ci95: Option<[f64; 2]>,
}

/// Uncertainty of an identification at its optimum.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Uncertainty {
    pub parameters: Vec<ParameterEstimate>,
    /// Correlation matrix (row-major, p x p); empty when J^T J is singular.
    pub correlation: Vec<Vec<f64>>,
    /// Condition number of the bound-scaled J^T J (infinite shown as null).
    pub condition_number: Option<f64>,
    /// Residual count n and degrees of freedom n - p.
    pub residuals: usize,
    pub dof: usize,
    /// RSS / (n - p).
    pub residual_variance: f64,
    /// sqrt(RSS / n), the cost at the optimum.
    pub cost: f64,
    /// t_{0.975, n - p}.
    pub t_quantile: f64,
}

/// Cost along one parameter, the others held at the optimum.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Profile {
    pub key: String,
    pub values: Vec<f64>,
    /// None where the design cannot be simulated.
    pub cost: Vec<Option<f64>>,
}

/// Gauss-Newton uncertainty of `problem` at `x` (an optimum); `designs` give keys and
/// references.
pub fn at_optimum<P: LeastSquares + ?Sized>(
    problem: &P,
    designs: &[Design],
    x: &[f64],
) -> Result<Uncertainty, CostError> {
    let r = problem.residuals(x)?;
    let j = jacobian(problem, x)?;
    from_jacobian(designs, x, &r, &j)
}

/// The same from residuals r (n) and Jacobian j (n x p) already at hand.
pub(crate) fn from_jacobian(
    designs: &[Design],
    x: &[f64],
    r: &[f64],
    j: &DMatrix<f64>,
) -> Result<Uncertainty, CostError> {
    let (n, p) = (r.len(), x.len());
    if n <= p {
        return Err(CostError::Failed(format!(
            "{n} residuals for {p} parameters: no degrees of freedom"
        )));
    }
    let dof = n - p;
    let rss: f64 = r.iter().map(|v| v * v).sum();
    let s2 = rss / dof as f64;
    let t = t_quantile_two_sided(0.95, dof);
    let jtj = j.transpose() * j;
    let inverse = jtj.clone().cholesky().map(|c| c.inverse());
    let se: Vec<Option<f64>> = (0..p)
        .map(|k| inverse.as_ref().map(|inv| (s2 * inv[(k, k)]).sqrt()))
        .collect();
    let correlation = match &inverse {
        Some(inv) => (0..p)
            .map(|a| {
                (0..p)
                    .map(|b| inv[(a, b)] / (inv[(a, a)] * inv[(b, b)]).sqrt())
                    .collect()
            })
            .collect(),
        None => Vec::new(),
    };
    let parameters = designs
        .iter()
        .zip(x)
        .zip(&se)
        .map(|((d, &v), s)| ParameterEstimate {
            key: d.key.clone(),
            value: v,
            reference: d.reference,
            std_error: *s,
            ci95: s.map(|s| [v - t * s, v + t * s]),
        })
        .collect();
    Ok(Uncertainty {
        parameters,
        correlation,
        condition_number: scaled_condition(designs, j),
        residuals: n,
        dof,
        residual_variance: s2,
        cost: rms(r),
        t_quantile: t,
    })
}

/// Condition number of (J D)^T (J D), D = diag(hi - lo); None if singular or without
/// parameters (every one on a bound: nothing is free to be conditioned).
fn scaled_condition(designs: &[Design], j: &DMatrix<f64>) -> Option<f64> {
    if designs.is_empty() {
        return None;
    }
    let d = DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(
        designs.len(),
        designs.iter().map(|d| d.bound.width()),
    ));
    let js = j * d;
    let eig = (js.transpose() * &js).symmetric_eigen().eigenvalues;
    let (lo, hi) = eig.iter().fold((f64::INFINITY, 0.0_f64), |(a, b), &e| {
        (a.min(e), b.max(e.abs()))
    });
    (lo > 0.0 && hi.is_finite()).then(|| hi / lo)
}

/// Cost slices along each parameter: `points` equally spaced values across its bounds
/// (plus the optimum itself), the others at `x`. Evaluated in batches, in parallel,
/// order kept ([`residuals_all`]).
pub(crate) fn profiles<P: LeastSquares + ?Sized>(
    problem: &P,
    designs: &[Design],
    x: &[f64],
    points: usize,
) -> Vec<Profile> {
    designs
        .iter()
        .enumerate()
        .map(|(k, d)| {
            let b = d.bound;
            let mut values: Vec<f64> = (0..points)
                .map(|i| b.lower + b.width() * i as f64 / (points.max(2) - 1) as f64)
                .collect();
            values.push(x[k]);
            values.sort_by(f64::total_cmp);
            values.dedup();
            let points: Vec<Vec<f64>> = values
                .iter()
                .map(|&v| {
                    let mut y = x.to_vec();
                    y[k] = v;
                    y
                })
                .collect();
            let xs: Vec<&[f64]> = points.iter().map(Vec::as_slice).collect();
            let cost = residuals_all(problem, &xs)
                .into_iter()
                .map(|r| r.ok().map(|r| rms(&r)))
                .collect();
            Profile {
                key: d.key.clone(),
                values,
                cost,
            }
        })
        .collect()
}
