//! Optimisation problems: a one-method cost trait in the style of argmin.
//!
//! The design vector `x` is in SI units. A problem owns its box bounds
//! (paper eq. 8) and evaluates a scalar cost (paper eq. 7 for the length
//! identification, `crate::identify::Identification`); least-squares problems also
//! offer the residual vector ([`Problem::evaluate`]: for eq. 7, w(x) - w_target, whose
//! RMS is the cost). Solvers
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
    /// `n` evenly spaced points from the lower to the upper bound (both included; one
    /// point: the lower bound).
    pub fn grid(&self, n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| self.lower + self.width() * i as f64 / (n.max(2) - 1) as f64)
            .collect()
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
pub(crate) fn simulate_batch<I, S, O>(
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
