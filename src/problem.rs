//! Optimisation problems: a one-method cost trait in the style of argmin.
//!
//! The design vector `x` is in SI units. A problem owns its box bounds
//! (paper eq. 8) and evaluates a scalar cost (paper eq. 7 for the length
//! identification); least-squares problems also offer the residual vector
//! ([`Problem::evaluate`]: for eq. 7, w(x) - w_target, whose RMS is the cost). Solvers
//! (`solve`, the paper GA `solve::ga` among them) are generic over [`Problem`] and never
//! see the simulator.
//!
//! Batches: a problem whose model simulates several designs at once (in vector lanes,
//! [`crate::mechanism::responses`]) says how many with [`Problem::batch_width`] and
//! evaluates them with [`Problem::evaluate_batch`]; callers that have many designs go
//! through [`evaluate_all`], which cuts them into batches of that width, runs the
//! batches in parallel and returns the outcomes in order. Every outcome is, to the bit,
//! what the one-design methods return, so results do not depend on the batching or on
//! the thread count.

use rayon::prelude::*;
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

impl CostError {
    /// [`CostError::Infeasible`] with the message of `e` (a rig that does not validate).
    pub fn infeasible(e: impl std::fmt::Display) -> Self {
        CostError::Infeasible(e.to_string())
    }
    /// [`CostError::Failed`] for a design a batch returned no outcome for (a batch
    /// implementation that broke its one-outcome-per-design contract).
    pub fn no_outcome() -> Self {
        CostError::Failed("the batch returned no outcome for this design".into())
    }
}

/// What an evaluation must produce.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Want {
    /// The cost alone ([`Problem::cost`]; no residual vector is built).
    Cost,
    /// The cost and, where the problem has them, the residuals ([`Problem::evaluate`]).
    Residuals,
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
    /// How many designs [`Problem::evaluate_batch`] evaluates together at best (the
    /// model's vector lanes); callers send batches of at most this many. Default 1.
    fn batch_width(&self) -> usize {
        1
    }
    /// One outcome per design of `xs`, in order, each exactly (to the bit, and in its
    /// error) what [`Problem::cost`] (`Want::Cost`, with no residuals) or
    /// [`Problem::evaluate`] (`Want::Residuals`) returns for that design. The default
    /// evaluates the designs one after the other; problems with a batch model override
    /// it. Callers do not run it in parallel inside itself: see [`evaluate_all`].
    fn evaluate_batch(&self, xs: &[&[f64]], want: Want) -> Vec<Result<Evaluation, CostError>> {
        xs.iter().map(|x| evaluate_as(self, x, want)).collect()
    }
}

/// One design through the one-design methods: `cost` or `evaluate` as `want` says.
fn evaluate_as<P: Problem + ?Sized>(
    problem: &P,
    x: &[f64],
    want: Want,
) -> Result<Evaluation, CostError> {
    match want {
        Want::Cost => problem.cost(x).map(|cost| Evaluation {
            cost,
            residuals: None,
        }),
        Want::Residuals => problem.evaluate(x),
    }
}

/// `items` cut into chunks of `width` (at least 1), `f` applied to each chunk, chunks in
/// parallel (rayon, order preserving; a single chunk runs on the caller's thread, and no
/// items means no call of `f`), the outputs flattened in order. Each chunk gives exactly
/// one output per item: outputs `f` did not return are `missing()`, extra ones are
/// dropped.
pub fn par_batches<T, R, F, M>(items: &[T], width: usize, f: F, missing: M) -> Vec<R>
where
    T: Sync,
    R: Send,
    F: Fn(&[T]) -> Vec<R> + Sync,
    M: Fn() -> R + Sync,
{
    let exact = |chunk: &[T]| {
        let mut out = f(chunk);
        out.resize_with(chunk.len(), &missing);
        out
    };
    let width = width.max(1);
    if items.is_empty() {
        return Vec::new();
    }
    if items.len() <= width {
        return exact(items);
    }
    let chunks: Vec<Vec<R>> = items.par_chunks(width).map(exact).collect();
    chunks.into_iter().flatten().collect()
}

/// Every design of `xs` evaluated with [`Problem::evaluate_batch`] in batches of
/// [`Problem::batch_width`], batches in parallel: one outcome per design, in order, the
/// same for any thread count. Outcomes a batch did not return are
/// [`CostError::no_outcome`].
pub fn evaluate_all<P: Problem + ?Sized>(
    problem: &P,
    xs: &[&[f64]],
    want: Want,
) -> Vec<Result<Evaluation, CostError>> {
    par_batches(
        xs,
        problem.batch_width(),
        |chunk| problem.evaluate_batch(chunk, want),
        || Err(CostError::no_outcome()),
    )
}

/// The batch shape of a simulating problem: each design is built into a model input
/// by `build` (an error is that design's outcome, and it is not simulated), the inputs
/// are simulated together by `simulate` (one result per input, in order) and each
/// result is scored by `score`. Designs `simulate` gives no result for fail.
pub fn simulate_batch<I, S, O>(
    xs: &[&[f64]],
    build: impl Fn(&[f64]) -> Result<I, CostError>,
    simulate: impl FnOnce(&[I]) -> Vec<S>,
    score: impl Fn(S) -> Result<O, CostError>,
) -> Vec<Result<O, CostError>> {
    let mut out = Vec::with_capacity(xs.len());
    let (mut inputs, mut slots) = (Vec::new(), Vec::new());
    for x in xs {
        match build(x) {
            Ok(input) => {
                slots.push(out.len());
                inputs.push(input);
                out.push(Err(CostError::no_outcome()));
            }
            Err(e) => out.push(Err(e)),
        }
    }
    for (slot, result) in slots.into_iter().zip(simulate(&inputs)) {
        out[slot] = score(result);
    }
    out
}

/// Outcome of one evaluation: the cost and, where the problem offers them, the residuals.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    pub cost: f64,
    /// `r(x)`, with `cost = sqrt(mean(r_i^2))` (eq. 7 for the length identification).
    pub residuals: Option<Vec<f64>>,
}

use crate::mechanism::{self, SimError, Simulator};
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
    /// Designs per batch: `mechanism::lane_width` of the base rig.
    width: usize,
}

impl LengthIdentification {
    /// Target = response of `base` with lengths `reference` (m), computed once.
    pub fn new(base: Rig, bounds: [Bound; 2], reference: [f64; 2]) -> Result<Self, RigError> {
        let mut problem = Self {
            width: mechanism::lane_width(&base),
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
        Ok(self.misfit(&self.response(x)?))
    }

    /// w - w_target, sample by sample.
    fn misfit(&self, w: &[f64]) -> Vec<f64> {
        w.iter().zip(&self.target).map(|(a, b)| a - b).collect()
    }

    /// Response of design `x`.
    pub fn response(&self, x: &[f64]) -> Result<Vec<f64>, CostError> {
        sim_response(Simulator::new(&self.feasible_rig(x)?).response())
    }

    /// [`Self::rig_for`] with its error as the cost error of an infeasible design.
    fn feasible_rig(&self, x: &[f64]) -> Result<Rig, CostError> {
        self.rig_for(x).map_err(CostError::infeasible)
    }

    /// The evaluation of a response w(x): the cost as [`Problem::cost`] computes it,
    /// or the residuals and their RMS as [`Problem::evaluate`] does.
    fn score(&self, w: &[f64], want: Want) -> Evaluation {
        match want {
            Want::Cost => Evaluation {
                cost: rms_error(w, &self.target),
                residuals: None,
            },
            Want::Residuals => {
                let r = self.misfit(w);
                Evaluation {
                    cost: rms(&r),
                    residuals: Some(r),
                }
            }
        }
    }
}

/// A simulation's w_mid, or its error as the cost error of a failed design.
fn sim_response(r: Result<mechanism::Response, SimError>) -> Result<Vec<f64>, CostError> {
    r.map(|r| r.w_mid)
        .map_err(|e| CostError::Failed(e.to_string()))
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
        Ok(self.score(&self.response(x)?, Want::Cost).cost)
    }

    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, CostError> {
        Ok(self.score(&self.response(x)?, Want::Residuals))
    }

    /// [`mechanism::BATCH`]: the designs [`mechanism::responses`] simulates together.
    fn batch_width(&self) -> usize {
        self.width
    }

    /// The feasible designs' rigs simulated by one call of [`mechanism::responses`]
    /// (infeasible designs are not simulated), each response scored as `cost` /
    /// `evaluate` score it.
    fn evaluate_batch(&self, xs: &[&[f64]], want: Want) -> Vec<Result<Evaluation, CostError>> {
        simulate_batch(
            xs,
            |x| self.feasible_rig(x),
            mechanism::responses,
            |r| Ok(self.score(&sim_response(r)?, want)),
        )
    }
}
