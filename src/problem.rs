//! Optimisation problems: a one-method cost trait in the style of argmin.
//!
//! The design vector `x` is in SI units. A problem owns its box bounds
//! (paper eq. 8) and evaluates a scalar cost (paper eq. 7 for the length
//! identification). Solvers (see `crate::ga`) are generic over [`Problem`] and
//! never see the simulator.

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
}
