//! A small bounded Levenberg-Marquardt least-squares fit (Levenberg 1944, Marquardt
//! 1963; the damping update of Nielsen 1999), for tests and first studies until the
//! optimiser registry of issue 11 provides its `levenberg-marquardt` method.
//!
//! Variables are scaled to the unit box u = (x - lo) / (hi - lo); the step solves
//! (J^T J + mu diag(J^T J)) du = -J^T r on the variables not held at a bound (a variable at
//! a bound whose descent direction points out is fixed for the step) and is projected
//! onto the box; it is accepted when
//! sum (r_i - r_i')(r_i + r_i') > 0. The Jacobian is
//! by central differences ([`jacobian`]), its 2 p evaluations in parallel (rayon, order
//! preserving, so the result does not depend on the thread count).

use crate::problem::{Bound, CostError, Problem};
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

/// A problem with a residual vector r(x); its cost is taken as sqrt(|r|^2 / n).
pub trait LeastSquares: Problem {
    fn residuals(&self, x: &[f64]) -> Result<Vec<f64>, CostError>;
}

/// Relative finite-difference step: the cube root of the machine epsilon, optimal for
/// central differences (truncation O(h^2) against rounding O(eps / h)).
pub fn fd_relative_step() -> f64 {
    f64::EPSILON.cbrt()
}

/// Step for variable j at x_j: h = eps^(1/3) max(|x_j|, 1e-3 (hi - lo)).
pub fn fd_step(x: f64, b: &Bound) -> f64 {
    fd_relative_step() * x.abs().max(1e-3 * b.width())
}

/// Jacobian dr/dx (n x p) at `x` by central differences with [`fd_step`]; where x +- h
/// leaves the box, the one-sided difference into the box is used.
pub fn jacobian<P: LeastSquares + ?Sized>(p: &P, x: &[f64]) -> Result<DMatrix<f64>, CostError> {
    let bounds = p.bounds();
    let plan: Vec<(usize, f64, f64)> = bounds
        .iter()
        .enumerate()
        .map(|(j, b)| {
            let h = fd_step(x[j], b);
            let (lo, hi) = match (x[j] - h >= b.lower, x[j] + h <= b.upper) {
                (true, true) | (false, false) => (x[j] - h, x[j] + h),
                (false, true) => (x[j], x[j] + h),
                (true, false) => (x[j] - h, x[j]),
            };
            (j, lo, hi)
        })
        .collect();
    let points: Vec<Vec<f64>> = plan
        .iter()
        .flat_map(|&(j, lo, hi)| {
            [lo, hi].map(|v| {
                let mut y = x.to_vec();
                y[j] = v;
                y
            })
        })
        .collect();
    let evals: Vec<Result<Vec<f64>, CostError>> =
        points.par_iter().map(|y| p.residuals(y)).collect();
    let mut cols = Vec::with_capacity(plan.len());
    for (k, &(_, lo, hi)) in plan.iter().enumerate() {
        let (a, b) = (evals[2 * k].clone()?, evals[2 * k + 1].clone()?);
        let step = hi - lo;
        cols.push(DVector::from_iterator(
            a.len(),
            a.iter().zip(&b).map(|(ra, rb)| (rb - ra) / step),
        ));
    }
    Ok(DMatrix::from_columns(&cols))
}

/// Stopping rules and limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LmOptions {
    pub max_iterations: usize,
    /// Stop when every |du_j| (unit-box step) is below this.
    pub step_tolerance: f64,
    /// Stop when the relative decrease of |r|^2 in an accepted step is below this
    /// (default 0: off, because near the minimum |r|^2 is flat and a cost test stops
    /// with x only sqrt(tolerance) accurate; the step test and the damping limit stop).
    pub cost_tolerance: f64,
    /// Stop (not converged) before an iteration whose Jacobian would take the count of
    /// simulations above this (`[optimizer] budget`; default: no limit).
    pub max_evaluations: usize,
}

impl Default for LmOptions {
    fn default() -> Self {
        Self {
            max_iterations: 100,
            step_tolerance: 1e-12,
            cost_tolerance: 0.0,
            max_evaluations: usize::MAX,
        }
    }
}

/// Outcome of a fit.
#[derive(Debug, Clone, PartialEq)]
pub struct LmResult {
    pub x: Vec<f64>,
    /// sqrt(|r|^2 / n) at x.
    pub cost: f64,
    pub iterations: usize,
    /// Residual evaluations (including the Jacobians').
    pub evaluations: usize,
    pub converged: bool,
}

/// Multiple of eps |r|^2 below which a predicted decrease is rounding (see
/// [`levenberg_marquardt`]).
pub const POLISH_EPS: f64 = 64.0;

/// (J^T J + mu diag(J^T J)) du = -g by Cholesky on the free variables; variables in
/// `active` (at a bound, the descent direction pointing out) keep du = 0. None when not
/// positive definite.
fn damped_step(
    jtj: &DMatrix<f64>,
    g: &DVector<f64>,
    mu: f64,
    active: &[bool],
) -> Option<DVector<f64>> {
    let free: Vec<usize> = (0..g.len()).filter(|&k| !active[k]).collect();
    let mut du = DVector::zeros(g.len());
    if free.is_empty() {
        return Some(du);
    }
    let a = DMatrix::from_fn(free.len(), free.len(), |i, j| {
        let v = jtj[(free[i], free[j])];
        if i == j {
            v + mu * v.max(1e-300)
        } else {
            v
        }
    });
    let rhs = DVector::from_iterator(free.len(), free.iter().map(|&k| -g[k]));
    let step = a.cholesky()?.solve(&rhs);
    for (i, &k) in free.iter().enumerate() {
        du[k] = step[i];
    }
    Some(du)
}

/// Variables at a bound whose steepest-descent direction -g points out of the box.
fn active_set(x: &[f64], g: &DVector<f64>, b: &[Bound]) -> Vec<bool> {
    (0..x.len())
        .map(|k| (x[k] <= b[k].lower && g[k] > 0.0) || (x[k] >= b[k].upper && g[k] < 0.0))
        .collect()
}

/// Damping beyond which no step can decrease the cost in floating point.
const MAX_DAMPING: f64 = 1e20;

/// |r|^2 - |rt|^2 as sum (r_i - rt_i)(r_i + rt_i): no cancellation of the large common
/// part near a minimum with non-zero residual, so steps keep being accepted down to the
/// least-squares solution (a plain |r|^2 comparison stalls at a relative x error of about
/// sqrt(eps)).
fn decrease_of(r: &[f64], rt: &[f64]) -> f64 {
    r.iter().zip(rt).map(|(a, b)| (a - b) * (a + b)).sum()
}

fn sum_sq(r: &[f64]) -> f64 {
    r.iter().map(|v| v * v).sum()
}

/// Minimise |r(x)|^2 over the box from `x0` (clamped into the box).
///
/// A step is accepted when it decreases |r|^2 ([`decrease_of`]). When the decrease the
/// linear model predicts is below the rounding level of |r|^2 ([`POLISH_EPS`] eps |r|^2),
/// no comparison of costs can judge the step any more: it is taken as the final
/// Gauss-Newton polish and the fit stops (without it, x stalls at a relative error of
/// about sqrt(eps) when the residual at the minimum is not zero).
pub fn levenberg_marquardt<P: LeastSquares + ?Sized>(
    p: &P,
    x0: &[f64],
    opts: &LmOptions,
) -> Result<LmResult, CostError> {
    let b = p.bounds().to_vec();
    let dim = b.len();
    let mut x: Vec<f64> = x0
        .iter()
        .zip(&b)
        .map(|(v, b)| v.clamp(b.lower, b.upper))
        .collect();
    let mut r = p.residuals(&x)?;
    let mut f = sum_sq(&r);
    let mut evaluations: usize = 1;
    let (mut mu, mut nu) = (1e-3, 2.0);
    let mut converged = false;
    let mut iterations = 0;
    let width = DVector::from_iterator(dim, b.iter().map(Bound::width));
    'outer: while iterations < opts.max_iterations {
        if evaluations.saturating_add(2 * dim + 1) > opts.max_evaluations {
            break; // budget spent: not converged
        }
        iterations += 1;
        let j = jacobian(p, &x)? * DMatrix::from_diagonal(&width);
        evaluations += 2 * dim;
        let jtj = j.transpose() * &j;
        let g = j.transpose() * DVector::from_column_slice(&r);
        let active = active_set(&x, &g, &b);
        loop {
            let Some(du) = damped_step(&jtj, &g, mu, &active) else {
                mu *= nu;
                nu *= 2.0;
                if mu > MAX_DAMPING {
                    break 'outer; // J^T J not usable (NaN or singular): not converged
                }
                continue;
            };
            let trial: Vec<f64> = (0..dim)
                .map(|k| (x[k] + du[k] * width[k]).clamp(b[k].lower, b[k].upper))
                .collect();
            if (0..dim).all(|k| ((trial[k] - x[k]) / width[k]).abs() < opts.step_tolerance) {
                converged = true;
                break 'outer;
            }
            // Predicted decrease of |r|^2 by the linear model: -(2 du.g + du.JtJ.du).
            let predicted = -(2.0 * du.dot(&g) + (&jtj * &du).dot(&du));
            evaluations += 1;
            match p.residuals(&trial) {
                Ok(rt)
                    if decrease_of(&r, &rt) > 0.0 || predicted <= POLISH_EPS * f64::EPSILON * f =>
                {
                    let polish = decrease_of(&r, &rt) <= 0.0;
                    let decrease = decrease_of(&r, &rt) / f;
                    x = trial;
                    f = sum_sq(&rt);
                    r = rt;
                    mu = (mu / 3.0).max(1e-12);
                    nu = 2.0;
                    if polish || decrease < opts.cost_tolerance || f == 0.0 {
                        converged = true;
                        break 'outer;
                    }
                    break;
                }
                _ => {
                    mu *= nu;
                    nu *= 2.0;
                    if mu > MAX_DAMPING {
                        converged = true; // no decrease possible at this resolution
                        break 'outer;
                    }
                }
            }
        }
    }
    Ok(LmResult {
        cost: (f / r.len() as f64).sqrt(),
        x,
        iterations,
        evaluations,
        converged,
    })
}
