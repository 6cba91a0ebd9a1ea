//! `levenberg-marquardt`, the one Levenberg-Marquardt iteration of the crate: Levenberg
//! (Q. Appl. Math. 2, 1944) and Marquardt (J. SIAM 11, 1963) on a residual vector r(x)
//! (for the paper problem r = w(x) - w_target, cost = RMS of r, eq. 7), bounded.
//!
//! [`Descent`] is one descent from a start as an ask/tell state machine, used by the
//! registry method (through [`super::restart::Restarting`], budget and cache by the
//! runner) and, driven by a plain loop, by the identification fit
//! `identify::lsq::levenberg_marquardt`:
//!
//! - variables scaled to the unit box u = (x - lo) / (hi - lo); the step solves
//!   (J^T J + mu diag(J^T J)) du = -J^T r (Marquardt's scaling) on the variables not held
//!   at a bound (a variable at a bound whose descent direction points out is fixed for
//!   the step: an active set) and is projected onto the box (the projected LM of Kanzow,
//!   Yamashita and Fukushima, J. Comput. Appl. Math. 172, 2004);
//! - mu0 = 1e-3 (Numerical Recipes, 3rd ed., sec. 15.5.2), divided by 3 on success and
//!   multiplied by nu = 2, 4, 8, ... on failure (Nielsen, IMM-REP-1999-05);
//! - a step is accepted when sum (r_i - r_i')(r_i + r_i') > 0 (`decrease_of`); when the
//!   decrease the linear model predicts is below `POLISH_EPS` eps |r|^2 the step is
//!   taken as a final Gauss-Newton polish and the descent ends (a plain |r'|^2 < |r|^2
//!   stalls at a relative x error of about sqrt(eps) when the residual at the minimum is
//!   not zero);
//! - it ends (converged) on a unit-box step below the step tolerance, the polish, a zero
//!   residual or a damping above `MAX_DAMPING` after a rejected step; it stalls (not
//!   converged) when J^T J cannot be factored up to that damping.
//!
//! Jacobian ([`Differences`]): forward differences for the registry method (one
//! simulation per column; step `FD_STEP` in unit coordinates, sqrt(eta) for a cost
//! computed to a relative accuracy eta ~ 1e-14, Dennis and Schnabel, *Numerical Methods
//! for Unconstrained Optimization*, 1983, sec. 5.4; backward at the upper bound) or
//! central differences for the identification fit (`central_plan`).
//!
//! Registry starts: the experiment's initial chromosomes in order of their error, then
//! uniform points, the next one whenever a descent ends. A problem without residuals is
//! treated as the one residual r = cost.

use nalgebra::{DMatrix, DVector};

use crate::problem::Bound;

use super::restart::{LocalRun, Restarting};
use super::unit::from_unit;
use super::{Evaluated, Setup, Solver};

/// Forward-difference step in unit coordinates (Dennis and Schnabel 1983, sec. 5.4).
pub(crate) const FD_STEP: f64 = 1e-7;
/// Initial damping (Numerical Recipes, sec. 15.5.2).
pub(crate) const MU0: f64 = 1e-3;
/// Damping beyond which no step can decrease the cost in floating point.
pub(crate) const MAX_DAMPING: f64 = 1e20;
/// Multiple of eps |r|^2 below which a predicted decrease is rounding.
pub(crate) const POLISH_EPS: f64 = 64.0;
/// Unit-box step below which the registry method's descent has converged.
pub(crate) const MIN_STEP: f64 = 1e-12;

/// How the Jacobian is differenced.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Differences {
    /// One point per column at `FD_STEP` (unit coordinates) from x.
    Forward,
    /// Two points per column (`central_plan`).
    Central,
}

/// The rules of a descent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rules {
    pub differences: Differences,
    /// End when every |du_j| (unit-box step) is below this.
    pub step_tolerance: f64,
    /// End when the relative decrease of |r|^2 in an accepted step is below this (0: off).
    pub cost_tolerance: f64,
}

/// Step for variable j at x_j for central differences: h = eps^(1/3) max(|x_j|,
/// 1e-3 (hi - lo)) (the cube root of eps balances truncation O(h^2) and rounding
/// O(eps / h)).
pub(crate) fn fd_step(x: f64, b: &Bound) -> f64 {
    f64::EPSILON.cbrt() * x.abs().max(1e-3 * b.width())
}

/// The two abscissae (lo, hi) of each central-difference column at `x`; where x +- h
/// leaves the box, the one-sided difference into the box.
pub(crate) fn central_plan(x: &[f64], bounds: &[Bound]) -> Vec<(f64, f64)> {
    bounds
        .iter()
        .enumerate()
        .map(|(j, b)| {
            let h = fd_step(x[j], b);
            match (x[j] - h >= b.lower, x[j] + h <= b.upper) {
                (true, true) | (false, false) => (x[j] - h, x[j] + h),
                (false, true) => (x[j], x[j] + h),
                (true, false) => (x[j] - h, x[j]),
            }
        })
        .collect()
}

/// The forward (backward at the upper bound) abscissae (lo, hi) of each column, one of
/// them x_j itself.
fn forward_plan(x: &[f64], bounds: &[Bound]) -> Vec<(f64, f64)> {
    x.iter()
        .zip(bounds)
        .map(|(&v, b)| {
            let h = FD_STEP * b.width();
            if v + h <= b.upper {
                (v, v + h)
            } else {
                (v - h, v)
            }
        })
        .collect()
}

/// Residuals at a column's two abscissae (lo, hi); `None` where the design failed.
pub type ColumnResiduals<'a> = (Option<&'a [f64]>, Option<&'a [f64]>);

/// Jacobian dr/dx (n x p, SI) from the residuals at the plan's abscissae, `at[j]` =
/// (r at lo_j, r at hi_j); a column with a failed point is zero.
pub(crate) fn jacobian_from(
    plan: &[(f64, f64)],
    at: &[ColumnResiduals<'_>],
    n: usize,
) -> DMatrix<f64> {
    let cols: Vec<DVector<f64>> = plan
        .iter()
        .zip(at)
        .map(|(&(lo, hi), pair)| match *pair {
            (Some(a), Some(b)) if a.len() == n && b.len() == n && hi > lo => {
                let step = hi - lo;
                DVector::from_iterator(n, a.iter().zip(b).map(|(ra, rb)| (rb - ra) / step))
            }
            _ => DVector::zeros(n),
        })
        .collect();
    DMatrix::from_columns(&cols)
}

/// |r|^2 - |rt|^2 as sum (r_i - rt_i)(r_i + rt_i): no cancellation of the large common
/// part near a minimum with non-zero residual.
pub(crate) fn decrease_of(r: &[f64], rt: &[f64]) -> f64 {
    r.iter().zip(rt).map(|(a, b)| (a - b) * (a + b)).sum()
}

fn sum_sq(r: &[f64]) -> f64 {
    r.iter().map(|v| v * v).sum()
}

/// How a descent stands after a `tell`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    Continue,
    Converged,
    /// J^T J could not be factored at any damping: not converged.
    Stalled,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    Jacobian,
    Trial,
}

/// One bounded LM descent (see the module docs), x in SI units.
#[derive(Debug, Clone)]
pub struct Descent {
    bounds: Vec<Bound>,
    width: DVector<f64>,
    rules: Rules,
    x: Vec<f64>,
    r: Vec<f64>,
    f: f64,
    mu: f64,
    nu: f64,
    jtj: DMatrix<f64>,
    g: DVector<f64>,
    active: Vec<bool>,
    plan: Vec<(f64, f64)>,
    trial: Vec<f64>,
    predicted: f64,
    phase: Phase,
}

impl Descent {
    /// A descent from `x` (inside the bounds) with residuals `r` there; it asks for the
    /// Jacobian first.
    pub fn new(bounds: &[Bound], x: Vec<f64>, r: Vec<f64>, rules: Rules) -> Self {
        let mut d = Self {
            bounds: bounds.to_vec(),
            width: DVector::from_iterator(bounds.len(), bounds.iter().map(Bound::width)),
            rules,
            f: sum_sq(&r),
            x,
            r,
            mu: MU0,
            nu: 2.0,
            jtj: DMatrix::zeros(0, 0),
            g: DVector::zeros(0),
            active: Vec::new(),
            plan: Vec::new(),
            trial: Vec::new(),
            predicted: 0.0,
            phase: Phase::Jacobian,
        };
        d.plan_jacobian();
        d
    }

    pub fn x(&self) -> &[f64] {
        &self.x
    }
    pub fn residuals(&self) -> &[f64] {
        &self.r
    }
    /// Whether the next `ask` is a Jacobian (one iteration each).
    pub fn asks_jacobian(&self) -> bool {
        self.phase == Phase::Jacobian
    }

    fn plan_jacobian(&mut self) {
        self.plan = match self.rules.differences {
            Differences::Forward => forward_plan(&self.x, &self.bounds),
            Differences::Central => central_plan(&self.x, &self.bounds),
        };
        self.phase = Phase::Jacobian;
    }

    /// The designs (SI) to evaluate next: the Jacobian's points column by column
    /// (central: lo then hi; forward: the abscissa that is not x) or the one trial point.
    pub fn ask(&self) -> Vec<Vec<f64>> {
        if self.phase == Phase::Trial {
            return vec![self.trial.clone()];
        }
        let at = |j: usize, v: f64| {
            let mut y = self.x.clone();
            y[j] = v;
            y
        };
        let mut out = Vec::new();
        for (j, &(lo, hi)) in self.plan.iter().enumerate() {
            match self.rules.differences {
                Differences::Central => out.extend([at(j, lo), at(j, hi)]),
                Differences::Forward if lo == self.x[j] => out.push(at(j, hi)),
                Differences::Forward => out.push(at(j, lo)),
            }
        }
        out
    }

    /// Residuals of the asked designs, in order (`None`: the design failed).
    pub fn tell(&mut self, results: &[Option<Vec<f64>>]) -> Status {
        match self.phase {
            Phase::Jacobian => {
                self.take_jacobian(results);
                self.propose()
            }
            Phase::Trial => self.judge(results.first().and_then(Option::as_deref)),
        }
    }

    fn take_jacobian(&mut self, results: &[Option<Vec<f64>>]) {
        let here = Some(self.r.as_slice());
        let mut it = results.iter().map(Option::as_deref);
        let at: Vec<_> = self
            .plan
            .iter()
            .enumerate()
            .map(|(j, &(lo, _))| match self.rules.differences {
                Differences::Central => (it.next().flatten(), it.next().flatten()),
                Differences::Forward if lo == self.x[j] => (here, it.next().flatten()),
                Differences::Forward => (it.next().flatten(), here),
            })
            .collect();
        let j = jacobian_from(&self.plan, &at, self.r.len()) * DMatrix::from_diagonal(&self.width);
        self.jtj = j.transpose() * &j;
        self.g = j.transpose() * DVector::from_column_slice(&self.r);
        let (x, g, b) = (&self.x, &self.g, &self.bounds);
        self.active = (0..x.len())
            .map(|k| (x[k] <= b[k].lower && g[k] > 0.0) || (x[k] >= b[k].upper && g[k] < 0.0))
            .collect();
    }

    fn raise_damping(&mut self) -> bool {
        self.mu *= self.nu;
        self.nu *= 2.0;
        self.mu <= MAX_DAMPING
    }

    /// The damped step from the current Jacobian, as the next trial point.
    fn propose(&mut self) -> Status {
        let du = loop {
            match damped_step(&self.jtj, &self.g, self.mu, &self.active) {
                Some(du) => break du,
                None if self.raise_damping() => {}
                None => return Status::Stalled,
            }
        };
        let (x, b, w) = (&self.x, &self.bounds, &self.width);
        self.trial = (0..x.len())
            .map(|k| (x[k] + du[k] * w[k]).clamp(b[k].lower, b[k].upper))
            .collect();
        let tol = self.rules.step_tolerance;
        if (0..x.len()).all(|k| ((self.trial[k] - x[k]) / w[k]).abs() < tol) {
            return Status::Converged;
        }
        // Predicted decrease of |r|^2 by the linear model: -(2 du.g + du.JtJ.du).
        self.predicted = -(2.0 * du.dot(&self.g) + (&self.jtj * &du).dot(&du));
        self.phase = Phase::Trial;
        Status::Continue
    }

    fn judge(&mut self, rt: Option<&[f64]>) -> Status {
        let polish_level = POLISH_EPS * f64::EPSILON * self.f;
        match rt {
            Some(rt)
                if rt.len() == self.r.len()
                    && (decrease_of(&self.r, rt) > 0.0 || self.predicted <= polish_level) =>
            {
                let decrease = decrease_of(&self.r, rt);
                let relative = decrease / self.f;
                self.x = std::mem::take(&mut self.trial);
                self.f = sum_sq(rt);
                self.r = rt.to_vec();
                self.mu = (self.mu / 3.0).max(1e-12);
                self.nu = 2.0;
                if decrease <= 0.0 || relative < self.rules.cost_tolerance || self.f == 0.0 {
                    return Status::Converged;
                }
                self.plan_jacobian();
                Status::Continue
            }
            _ if self.raise_damping() => self.propose(),
            _ => Status::Converged, // no decrease possible at this resolution
        }
    }
}

/// (J^T J + mu diag(J^T J)) du = -g by Cholesky on the free variables; variables in
/// `active` keep du = 0. None when not positive definite.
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

/// Residual vector of an outcome (or the one residual r = cost); `None` if penalised.
fn residuals(e: &Evaluated) -> Option<Vec<f64>> {
    match (&e.residuals, e.penalised) {
        (_, true) => None,
        (Some(r), false) => Some(r.to_vec()),
        (None, false) => Some(vec![e.cost]),
    }
}

/// The registry's run from one start: the start's evaluation (if not known), then a
/// [`Descent`] with forward differences.
pub struct LmRun {
    bounds: Vec<Bound>,
    start: Vec<f64>,
    descent: Option<Descent>,
}

/// Rules of the registry method.
pub(crate) const REGISTRY_RULES: Rules = Rules {
    differences: Differences::Forward,
    step_tolerance: MIN_STEP,
    cost_tolerance: 0.0,
};

impl LmRun {
    /// Begin the descent from the evaluated start; false when there is nothing to descend
    /// (a penalised start or a zero cost).
    fn descend_from(&mut self, e: &Evaluated) -> bool {
        match residuals(e) {
            Some(r) if e.cost != 0.0 => {
                let x = std::mem::take(&mut self.start);
                self.descent = Some(Descent::new(&self.bounds, x, r, REGISTRY_RULES));
                true
            }
            _ => false,
        }
    }
}

impl LocalRun for LmRun {
    const WANTS_RESIDUALS: bool = true;

    fn begin(bounds: &[Bound], u: Vec<f64>, known: Option<Evaluated>) -> Option<Self> {
        let mut run = Self {
            bounds: bounds.to_vec(),
            start: from_unit(&u, bounds),
            descent: None,
        };
        match known {
            Some(e) => run.descend_from(&e).then_some(run),
            None => Some(run),
        }
    }

    fn ask(&self) -> Vec<Vec<f64>> {
        match &self.descent {
            Some(d) => d.ask(),
            None => vec![self.start.clone()],
        }
    }

    fn tell(&mut self, results: &[Evaluated]) -> bool {
        match self.descent.as_mut() {
            None => self.descend_from(&results[0]),
            Some(d) => {
                let r: Vec<Option<Vec<f64>>> = results.iter().map(residuals).collect();
                d.tell(&r) == Status::Continue
            }
        }
    }
}

/// Bounded Levenberg-Marquardt with restarts.
pub type LevenbergMarquardt = Restarting<LmRun>;

/// The registry builder.
pub(crate) fn build(setup: &Setup) -> Box<dyn Solver> {
    Box::new(LevenbergMarquardt::new(setup))
}
