//! Optimisation problems: a one-method cost trait in the style of argmin.
//!
//! The design vector `x` is in SI units. A problem owns its box bounds
//! (paper eq. 8) and evaluates a scalar cost (paper eq. 7 for the length
//! identification); least-squares problems also offer the residual vector
//! ([`Problem::evaluate`]: for eq. 7, w(x) - w_target, whose RMS is the cost). Solvers
//! (see `crate::ga`, `crate::solve`) are generic over [`Problem`] and never see the
//! simulator.

use thiserror::Error;

/// Closed interval `[lower, upper]` for one design variable (paper eq. 8).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Bound {
    pub lower: f64,
    pub upper: f64,
}

impl Bound {
    pub fn new(lower: f64, upper: f64) -> Self {
        Self { lower, upper }
    }
    pub fn contains(&self, v: f64) -> bool {
        v >= self.lower && v <= self.upper
    }
    pub fn width(&self) -> f64 {
        self.upper - self.lower
    }
}

/// Why a design could not be evaluated. Solvers treat it as a penalised design.
#[derive(Debug, Clone, Error, PartialEq)]
pub enum CostError {
    /// The design is geometrically impossible (for example l1 >= l2).
    #[error("infeasible design: {0}")]
    Infeasible(String),
    /// The model failed while evaluating the design (integration failure).
    #[error("evaluation failed: {0}")]
    Failed(String),
}

/// A box-constrained minimisation problem.
pub trait Problem: Sync {
    /// Box bounds, one per design variable; `bounds().len()` is the dimension.
    fn bounds(&self) -> &[Bound];
    /// Cost of the design `x` (lower is better).
    fn cost(&self, x: &[f64]) -> Result<f64, CostError>;
    /// Number of design variables.
    fn dim(&self) -> usize {
        self.bounds().len()
    }
    /// Cost and, for least-squares problems, the residual vector `r(x)` with
    /// `cost = sqrt(mean(r_i^2))` (one simulation). The default has no residuals.
    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, CostError> {
        Ok(Evaluation {
            cost: self.cost(x)?,
            residuals: None,
        })
    }
}

/// Outcome of one evaluation: the cost and, where the problem offers them, the residuals.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    pub cost: f64,
    /// `r(x)`, with `cost = sqrt(mean(r_i^2))` (eq. 7 for the length identification).
    pub residuals: Option<Vec<f64>>,
}

use crate::mechanism::Simulator;
use crate::rig::{Rig, RigError};

/// The paper's synthesis problem (sec. III-IV, eqs. 6-8): find X = [l1, l2] (m) whose
/// response w_mid(t_i) matches a target response, minimising eq. 7,
/// error = sqrt(1/n sum_i (w_i(X) - w_i,target)^2).
///
/// Masses and inertias follow the lengths (paper sec. III.A): the rig's crank mass per
/// length, rod density and section, and slider mass ratio are kept, so m1 = mu l1,
/// J1 = m1 l1^2 / 3, m2 = rho A l2, J2 = m2 l2^2 / 3, m3 = ratio m2 (unless the rig fixes
/// an inertia explicitly).
#[derive(Debug, Clone)]
pub struct LengthIdentification {
    base: Rig,
    bounds: [Bound; 2],
    target: Vec<f64>,
}

impl LengthIdentification {
    /// Target = response of `base` with lengths `reference` (m), computed once.
    pub fn new(base: Rig, bounds: [Bound; 2], reference: [f64; 2]) -> Result<Self, RigError> {
        let mut problem = Self {
            base,
            bounds,
            target: Vec::new(),
        };
        let rig = problem.rig_for(&reference)?;
        problem.target = Simulator::new(&rig)
            .response()
            .map_err(|e| RigError::Invalid {
                field: "reference".into(),
                value: format!("[{}, {}]", reference[0], reference[1]),
                rule: format!("the reference design must simulate: {e}"),
            })?
            .w_mid;
        Ok(problem)
    }

    /// The target response w_mid(t_i) (m).
    pub fn target(&self) -> &[f64] {
        &self.target
    }

    /// Sample times (s).
    pub fn times(&self) -> Vec<f64> {
        Simulator::new(&self.base).times
    }

    /// The base rig with the design's lengths (validated).
    pub fn rig_for(&self, x: &[f64]) -> Result<Rig, RigError> {
        let mut rig = self.base.clone();
        rig.crank.length = x[0];
        rig.rod.length = x[1];
        rig.validate()?;
        Ok(rig)
    }

    /// Residual vector w(x) - w_target (m) at the sample times; its RMS is the cost (eq. 7).
    pub fn residuals(&self, x: &[f64]) -> Result<Vec<f64>, CostError> {
        let w = self.response(x)?;
        Ok(w.iter().zip(&self.target).map(|(a, b)| a - b).collect())
    }

    /// Response of design `x`.
    pub fn response(&self, x: &[f64]) -> Result<Vec<f64>, CostError> {
        let rig = self
            .rig_for(x)
            .map_err(|e| CostError::Infeasible(e.to_string()))?;
        Simulator::new(&rig)
            .response()
            .map(|r| r.w_mid)
            .map_err(|e| CostError::Failed(e.to_string()))
    }
}

/// RMS of a residual vector, summed in order exactly as [`rms_error`] does (same bits).
pub fn rms(r: &[f64]) -> f64 {
    let sum: f64 = r.iter().map(|d| d * d).sum();
    (sum / r.len() as f64).sqrt()
}

/// RMS of the difference of two equally long series (paper eq. 7).
pub fn rms_error(a: &[f64], b: &[f64]) -> f64 {
    let sum: f64 = a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum();
    (sum / a.len() as f64).sqrt()
}

impl Problem for LengthIdentification {
    fn bounds(&self) -> &[Bound] {
        &self.bounds
    }

    fn cost(&self, x: &[f64]) -> Result<f64, CostError> {
        Ok(rms_error(&self.response(x)?, &self.target))
    }

    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, CostError> {
        let r = self.residuals(x)?;
        Ok(Evaluation {
            cost: rms(&r),
            residuals: Some(r),
        })
    }
}
