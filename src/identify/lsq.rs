//! The bounded Levenberg-Marquardt least-squares fit of identification: a plain loop
//! over the crate's one LM iteration, [`crate::solve::lm::Descent`] (Marquardt 1963,
//! Nielsen's damping update, acceptance by sum (r - r')(r + r'), a final Gauss-Newton
//! polish, an active set at the bounds; see that module), with central differences
//! ([`jacobian`], its 2 p evaluations in batches of [`Problem::batch_width`], batches in
//! parallel with rayon, order preserving, so that the result does not depend on the
//! thread count) and no restarts: it stops on its own rule, an iteration limit or a
//! budget of simulations. It is the polish of [`super::assess()`], which decides whether
//! an end point is an optimum; restarts are the registry method's
//! ([`crate::solve::restart`]).

use crate::problem::{par_batches, CostError, Problem};
use crate::solve::lm::{central_plan, jacobian_from, Descent, Differences, Rules, Status};
use nalgebra::DMatrix;

/// A problem with a residual vector r(x); its cost is taken as sqrt(|r|^2 / n).
pub trait LeastSquares: Problem {
    fn residuals(&self, x: &[f64]) -> Result<Vec<f64>, CostError>;
    /// [`LeastSquares::residuals`] of every design of `xs`, in order and to the bit; at
    /// most [`Problem::batch_width`] designs per call (see [`residuals_all`]). The
    /// default evaluates them one after the other.
    fn residuals_batch(&self, xs: &[&[f64]]) -> Vec<Result<Vec<f64>, CostError>> {
        xs.iter().map(|x| self.residuals(x)).collect()
    }
}

/// Residuals of every design of `xs`, in order: batches of [`Problem::batch_width`]
/// through [`LeastSquares::residuals_batch`], batches in parallel (the same for any
/// thread count). A batch's missing outcomes are reported as [`CostError::Failed`].
pub fn residuals_all<P: LeastSquares + ?Sized>(
    p: &P,
    xs: &[&[f64]],
) -> Vec<Result<Vec<f64>, CostError>> {
    par_batches(
        xs,
        p.batch_width(),
        |chunk| p.residuals_batch(chunk),
        || Err(CostError::no_outcome()),
    )
}

/// Residuals of `points` ([`residuals_all`]); the first error in order.
fn residuals_of<P: LeastSquares + ?Sized>(
    p: &P,
    points: &[Vec<f64>],
) -> Result<Vec<Vec<f64>>, CostError> {
    let xs: Vec<&[f64]> = points.iter().map(Vec::as_slice).collect();
    residuals_all(p, &xs).into_iter().collect()
}

/// Jacobian dr/dx (n x p) at `x` by central differences
/// (`crate::solve::lm::central_plan`).
pub fn jacobian<P: LeastSquares + ?Sized>(p: &P, x: &[f64]) -> Result<DMatrix<f64>, CostError> {
    let plan = central_plan(x, p.bounds());
    let points: Vec<Vec<f64>> = plan
        .iter()
        .enumerate()
        .flat_map(|(j, &(lo, hi))| {
            [lo, hi].map(|v| {
                let mut y = x.to_vec();
                y[j] = v;
                y
            })
        })
        .collect();
    let r = residuals_of(p, &points)?;
    let n = r.first().map_or(0, Vec::len);
    let at: Vec<_> = r
        .chunks(2)
        .map(|c| (Some(c[0].as_slice()), Some(c[1].as_slice())))
        .collect();
    Ok(jacobian_from(&plan, &at, n))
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
    /// simulations above this, or before a trial step that would (`[optimizer] budget`;
    /// default: no limit). The count never exceeds it, except for the one evaluation of
    /// the start when the budget is 0.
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

/// Minimise |r(x)|^2 over the box from `x0` (clamped into the box) with
/// [`crate::solve::lm::Descent`] and central differences.
pub fn levenberg_marquardt<P: LeastSquares + ?Sized>(
    p: &P,
    x0: &[f64],
    opts: &LmOptions,
) -> Result<LmResult, CostError> {
    let b = p.bounds();
    let x: Vec<f64> = x0
        .iter()
        .zip(b)
        .map(|(v, b)| v.clamp(b.lower, b.upper))
        .collect();
    let r = p.residuals(&x)?;
    let rules = Rules {
        differences: Differences::Central,
        step_tolerance: opts.step_tolerance,
        cost_tolerance: opts.cost_tolerance,
    };
    let mut d = Descent::new(b, x, r, rules);
    let (mut evaluations, mut iterations) = (1_usize, 0_usize);
    let status = loop {
        let points = d.ask();
        let status = if d.asks_jacobian() {
            let over = evaluations.saturating_add(points.len() + 1) > opts.max_evaluations;
            if iterations >= opts.max_iterations || over {
                break Status::Stalled; // limit reached: not converged
            }
            iterations += 1;
            evaluations += points.len();
            let r: Vec<Option<Vec<f64>>> =
                residuals_of(p, &points)?.into_iter().map(Some).collect();
            d.tell(&r)
        } else {
            if evaluations >= opts.max_evaluations {
                break Status::Stalled; // a trial would exceed the budget: not converged
            }
            evaluations += 1;
            d.tell(&[p.residuals(&points[0]).ok()])
        };
        if status != Status::Continue {
            break status;
        }
    };
    let r = d.residuals();
    Ok(LmResult {
        cost: (r.iter().map(|v| v * v).sum::<f64>() / r.len() as f64).sqrt(),
        x: d.x().to_vec(),
        iterations,
        evaluations,
        converged: status == Status::Converged,
    })
}
