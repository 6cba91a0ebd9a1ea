//! [`Identification`]: find the design vector x (any rig fields, SI) whose responses
//! match the target, the generalisation of the paper's eq. 7:
//!
//! cost(x) = sqrt(1/N sum_c sum_i (w_c (y_c(t_i; x) - y_c,target(t_i)))^2),
//!
//! N the number of residuals over all columns, w_c the column weight (1 for a single
//! response, so that one `w_mid` column is eq. 7 in metres, bit for bit the error of the
//! paper's problem; 1 / RMS(target_c) by default for several
//! responses in different units). Masses and inertias follow the lengths (paper sec.
//! III.A) through [`crate::mechanism::Mechanism::from_rig`].

use super::design::{Design, RigTemplate};
use super::target::{self, Target};
use super::{invalid, IdentifyError, LeastSquares};
use crate::mechanism::AnyRig;
use crate::problem::{rms, simulate_batch, Bound, CostError, Evaluation, Problem, Want};

/// A general identification problem over `designs`.
#[derive(Debug, Clone)]
pub struct Identification {
    template: RigTemplate,
    designs: Vec<Design>,
    keys: Vec<Vec<String>>,
    bounds: Vec<Bound>,
    target: Target,
    weights: Vec<f64>,
    times: Vec<f64>,
    /// Designs per batch (`batch_width`).
    width: usize,
}

impl Identification {
    /// `base` validated; `target` on `base`'s sample times; `weights` one per target
    /// column (default: 1 for one column, 1 / RMS of the target column for several).
    pub fn new(
        base: impl Into<AnyRig>,
        designs: Vec<Design>,
        target: Target,
        weights: Option<Vec<f64>>,
    ) -> Result<Self, IdentifyError> {
        let base: AnyRig = base.into();
        let template = RigTemplate::new(base.clone())?;
        for (i, d) in designs.iter().enumerate() {
            template.resolve(&format!("design[{i}].key"), &d.key)?;
        }
        target::check_columns(&base, &target.columns)?;
        let times = base.times();
        if target.values.iter().any(|v| v.len() != times.len()) {
            return Err(invalid(
                "target",
                format!("{} samples", target.len()),
                &format!("must have one value per rig sample time ({})", times.len()),
            ));
        }
        let weights = match weights {
            Some(w) => w,
            None if target.columns.len() == 1 => vec![1.0],
            None => target.values.iter().map(|v| 1.0 / target::rms(v)).collect(),
        };
        if let Some((c, w)) = target
            .columns
            .iter()
            .zip(&weights)
            .find(|(_, w)| !w.is_finite() || **w <= 0.0)
        {
            return Err(invalid(
                "target.weights",
                w,
                &format!("the weight of column {c} must be positive and finite (a column with zero RMS needs an explicit weight)"),
            ));
        }
        Ok(Self {
            width: base.lane_width(&target.columns),
            keys: target::key_parts(&designs),
            bounds: designs.iter().map(|d| d.bound).collect(),
            template,
            designs,
            target,
            weights,
            times,
        })
    }

    /// Target made by the engine at `reference` (one value per design), no noise.
    pub fn simulated(
        base: impl Into<AnyRig>,
        designs: Vec<Design>,
        reference: &[f64],
        columns: &[String],
    ) -> Result<Self, IdentifyError> {
        let base: AnyRig = base.into();
        let template = RigTemplate::new(base.clone())?;
        target::check_columns(&base, columns)?;
        let tgt = Target::simulated(&template, &designs, reference, columns)?;
        Self::new(base, designs, tgt, None)
    }

    pub fn designs(&self) -> &[Design] {
        &self.designs
    }
    pub fn target(&self) -> &Target {
        &self.target
    }
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }
    /// Sample times (s).
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// The base rig with the design values `x`, validated.
    pub fn rig_for(&self, x: &[f64]) -> Result<AnyRig, IdentifyError> {
        self.template.rig_with(&self.keys, x)
    }

    /// Responses of design `x`, one series per target column.
    pub fn response(&self, x: &[f64]) -> Result<Vec<Vec<f64>>, CostError> {
        (self.feasible_rig(x)?)
            .responses(&self.target.columns)
            .map_err(CostError::Failed)
    }

    /// Weighted residuals w_c (y_c(x) - target_c), column after column.
    pub fn residuals(&self, x: &[f64]) -> Result<Vec<f64>, CostError> {
        Ok(self.misfit(&self.response(x)?))
    }

    /// [`Self::residuals`] of every design of `xs`, in order, to the bit: the feasible
    /// designs' rigs are simulated together ([`AnyRig::responses_batch`]), infeasible
    /// ones are not simulated.
    pub fn residuals_batch(&self, xs: &[&[f64]]) -> Vec<Result<Vec<f64>, CostError>> {
        simulate_batch(
            xs,
            |x| self.feasible_rig(x),
            |rigs| AnyRig::responses_batch(rigs, &self.target.columns),
            |y| Ok(self.misfit(&y.map_err(CostError::Failed)?)),
        )
    }

    /// [`Self::rig_for`] with its error as the cost error of an infeasible design.
    fn feasible_rig(&self, x: &[f64]) -> Result<AnyRig, CostError> {
        self.rig_for(x).map_err(CostError::infeasible)
    }

    /// The weighted residuals of responses `y` (one series per target column).
    fn misfit(&self, y: &[Vec<f64>]) -> Vec<f64> {
        let mut r = Vec::with_capacity(self.target.len() * y.len());
        for ((yc, tc), &w) in y.iter().zip(&self.target.values).zip(&self.weights) {
            r.extend(yc.iter().zip(tc).map(|(a, b)| w * (a - b)));
        }
        r
    }
}

/// sqrt(sum r_i^2 / n): eq. 7 on the residuals.
pub use crate::problem::rms as rms_of;

/// The evaluation of weighted residuals `r`: their RMS, and `r` itself if wanted.
fn scored(r: Vec<f64>, want: Want) -> Evaluation {
    Evaluation {
        cost: rms(&r),
        residuals: (want == Want::Residuals).then_some(r),
    }
}

impl Problem for Identification {
    fn bounds(&self) -> &[Bound] {
        &self.bounds
    }

    fn cost(&self, x: &[f64]) -> Result<f64, CostError> {
        Ok(rms(&self.residuals(x)?))
    }

    /// One simulation: the weighted residuals and their RMS (the least-squares
    /// methods of the registry read them).
    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, CostError> {
        Ok(scored(self.residuals(x)?, Want::Residuals))
    }

    /// [`AnyRig::lane_width`] of the base rig for the target's columns (the slider
    /// crank's vector lanes for `w_mid` alone), else 1 (one by one).
    fn batch_width(&self) -> usize {
        self.width
    }

    /// [`Identification::residuals_batch`], each scored as `cost` / `evaluate` score it.
    fn evaluate_batch(&self, xs: &[&[f64]], want: Want) -> Vec<Result<Evaluation, CostError>> {
        self.residuals_batch(xs)
            .into_iter()
            .map(|r| Ok(scored(r?, want)))
            .collect()
    }
}

impl LeastSquares for Identification {
    fn residuals(&self, x: &[f64]) -> Result<Vec<f64>, CostError> {
        Identification::residuals(self, x)
    }
    fn residuals_batch(&self, xs: &[&[f64]]) -> Vec<Result<Vec<f64>, CostError>> {
        Identification::residuals_batch(self, xs)
    }
}
