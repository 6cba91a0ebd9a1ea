//! `levenberg-marquardt`: Levenberg (Q. Appl. Math. 2, 1944) and Marquardt (J. SIAM
//! 11, 1963) on the residual vector r = w(x) - w_target (cost = RMS of r, eq. 7), in
//! unit coordinates, with Marquardt's scaling (J^T J + lambda diag(J^T J)) delta =
//! -J^T r, the step projected onto the box (the projected LM of Kanzow, Yamashita and
//! Fukushima, J. Comput. Appl. Math. 172, 2004), lambda0 = 1e-3 divided by 10 on
//! success and multiplied by 10 on failure (Press et al., *Numerical Recipes*, 3rd ed.,
//! sec. 15.5.2).
//!
//! Jacobian: forward differences, one simulation per column (backward at the upper
//! bound), step [`FD_STEP`] in unit coordinates: sqrt(eta) for a cost computed to a
//! relative accuracy eta ~ 1e-14 (Dennis and Schnabel, *Numerical Methods for
//! Unconstrained Optimization*, 1983, sec. 5.4).
//!
//! Starts: the experiment's initial chromosomes in order of their error (evaluated
//! first, one batch), restarting from the next one when the current one stalls
//! (lambda above [`MAX_LAMBDA`], a step below [`MIN_STEP`], or a cost of 0), then
//! uniform points. A problem without residuals is treated as the one residual r = cost.

use nalgebra::{DMatrix, DVector};

use crate::ga::rng::Streams;
use crate::problem::Bound;

use super::starts::Starts;
use super::unit::from_unit;
use super::{Evaluated, Setup, Solver, Told};

/// Finite-difference step in unit coordinates (Dennis and Schnabel 1983, sec. 5.4).
pub const FD_STEP: f64 = 1e-7;
/// Initial damping (Numerical Recipes, sec. 15.5.2).
pub const LAMBDA0: f64 = 1e-3;
/// Damping factor on failure and its inverse on success (Numerical Recipes).
pub const FACTOR: f64 = 10.0;
/// A start has stalled when the damping exceeds this.
pub const MAX_LAMBDA: f64 = 1e10;
/// A start has stalled after an accepted step shorter than this (unit coordinates).
pub const MIN_STEP: f64 = 1e-12;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    Initial,
    Start,
    Jacobian,
    Trial,
}

/// Bounded Levenberg-Marquardt with restarts.
pub struct LevenbergMarquardt {
    bounds: Vec<Bound>,
    initial: Vec<Vec<f64>>,
    streams: Streams,
    starts: Option<Starts>,
    /// Current point (unit coordinates), its residuals and cost.
    u: Vec<f64>,
    r: DVector<f64>,
    cost: f64,
    jacobian: DMatrix<f64>,
    steps: Vec<f64>,
    lambda: f64,
    pending: Vec<Vec<f64>>,
    phase: Phase,
}

/// The registry builder.
pub fn build(setup: &Setup) -> Box<dyn Solver> {
    let mut lm = LevenbergMarquardt {
        bounds: setup.bounds.clone(),
        initial: setup.initial.clone(),
        streams: Streams::new(setup.seed),
        starts: None,
        u: Vec::new(),
        r: DVector::zeros(0),
        cost: f64::INFINITY,
        jacobian: DMatrix::zeros(0, 0),
        steps: Vec::new(),
        lambda: LAMBDA0,
        pending: Vec::new(),
        phase: Phase::Initial,
    };
    if lm.initial.is_empty() {
        lm.starts = Some(Starts::new(&[], &[], &lm.bounds, lm.streams.clone()));
        lm.restart();
    }
    Box::new(lm)
}

/// Residual vector of an outcome (or the one residual r = cost).
fn residuals(e: &Evaluated) -> DVector<f64> {
    match (&e.residuals, e.penalised) {
        (Some(r), false) => DVector::from_column_slice(r),
        _ => DVector::from_element(1, e.cost),
    }
}

impl Solver for LevenbergMarquardt {
    fn ask(&mut self) -> Option<Vec<Vec<f64>>> {
        if self.phase == Phase::Initial {
            return Some(self.initial.clone());
        }
        Some(
            self.pending
                .iter()
                .map(|u| from_unit(u, &self.bounds))
                .collect(),
        )
    }

    fn tell(&mut self, told: &Told<'_>) {
        match self.phase {
            Phase::Initial => {
                let starts = Starts::new(
                    &self.initial,
                    told.results,
                    &self.bounds,
                    self.streams.clone(),
                );
                self.starts = Some(starts);
                self.restart();
            }
            Phase::Start => self.accept_start(&told.results[0]),
            Phase::Jacobian => {
                self.fill_jacobian(told.results);
                self.propose();
            }
            Phase::Trial => self.judge(&told.results[0]),
        }
    }

    fn wants_residuals(&self) -> bool {
        true
    }
}

impl LevenbergMarquardt {
    fn restart(&mut self) {
        let starts = self.starts.as_mut().expect("starts");
        let (u, known) = starts.next(&self.bounds);
        self.u = u;
        self.lambda = LAMBDA0;
        match known {
            Some(e) => self.accept_start(&e),
            None => {
                self.pending = vec![self.u.clone()];
                self.phase = Phase::Start;
            }
        }
    }

    fn accept_start(&mut self, e: &Evaluated) {
        self.r = residuals(e);
        self.cost = e.cost;
        if e.penalised || self.cost == 0.0 {
            self.restart();
        } else {
            self.ask_jacobian();
        }
    }

    /// One forward (or backward) difference column per variable.
    fn ask_jacobian(&mut self) {
        self.steps = self
            .u
            .iter()
            .map(|&v| {
                if v + FD_STEP <= 1.0 {
                    FD_STEP
                } else {
                    -FD_STEP
                }
            })
            .collect();
        self.pending = (0..self.u.len())
            .map(|j| {
                let mut p = self.u.clone();
                p[j] += self.steps[j];
                p
            })
            .collect();
        self.phase = Phase::Jacobian;
    }

    fn fill_jacobian(&mut self, results: &[Evaluated]) {
        let m = self.r.len();
        self.jacobian = DMatrix::zeros(m, self.u.len());
        for (j, e) in results.iter().enumerate() {
            let rj = residuals(e);
            if rj.len() != m {
                continue; // a failed column: zero derivative (the damping takes over)
            }
            let column = (rj - &self.r) / self.steps[j];
            self.jacobian.set_column(j, &column);
        }
    }

    /// Solve the damped normal equations and ask for the projected trial point.
    fn propose(&mut self) {
        // J^T J and J^T r by column dot products (n is small; no transposed copy).
        let n = self.jacobian.ncols();
        let col = |j: usize| self.jacobian.column(j);
        let jtj = DMatrix::from_fn(n, n, |i, k| col(i).dot(&col(k)));
        let g = DVector::from_fn(n, |i, _| col(i).dot(&self.r));
        let scale = jtj.diagonal().max().max(1e-300);
        let mut a = jtj.clone();
        for i in 0..a.nrows() {
            a[(i, i)] += self.lambda * jtj[(i, i)].max(1e-12 * scale);
        }
        let delta = a.cholesky().map(|c| c.solve(&(-g)));
        match delta {
            Some(d) if d.iter().all(|v| v.is_finite()) => {
                let trial: Vec<f64> = self
                    .u
                    .iter()
                    .zip(d.iter())
                    .map(|(u, d)| (u + d).clamp(0.0, 1.0))
                    .collect();
                self.pending = vec![trial];
                self.phase = Phase::Trial;
            }
            _ => self.reject(),
        }
    }

    fn judge(&mut self, e: &Evaluated) {
        if !e.penalised && e.cost < self.cost {
            let step = self.pending[0]
                .iter()
                .zip(&self.u)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            self.u = self.pending[0].clone();
            self.r = residuals(e);
            self.cost = e.cost;
            self.lambda = (self.lambda / FACTOR).max(1e-12);
            if step < MIN_STEP || self.cost == 0.0 {
                self.restart();
            } else {
                self.ask_jacobian();
            }
        } else {
            self.reject();
        }
    }

    fn reject(&mut self) {
        self.lambda *= FACTOR;
        if self.lambda > MAX_LAMBDA {
            self.restart();
        } else {
            self.propose();
        }
    }
}
