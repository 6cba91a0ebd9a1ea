//! Is the best design a method found a least-squares optimum? [`assess`] checks it
//! before any interval is reported, because the Gauss-Newton intervals of
//! [`super::uncertainty`] are a statement about the optimum (Seber and Wild, *Nonlinear
//! Regression*, sec. 2.1) and say nothing true at a point where a method merely stopped.
//!
//! Steps, all at fixed cost and deterministic (the simulations go through
//! [`super::lsq::residuals_all`], whose results do not depend on the thread count):
//!
//! 1. re-simulate the design x (its cost c; a warning if it differs from the cost the
//!    method reported by more than 1e-9 relative);
//! 2. **polish**: the bounded Levenberg-Marquardt fit ([`super::lsq::levenberg_marquardt`])
//!    from x with a small budget ([`AssessOptions::polish_budget`]); its end is x* with
//!    cost c*; residuals r and the central-difference Jacobian J are taken at x*;
//! 3. **bounds**: a parameter within [`AssessOptions::bound_fraction`] of its width of a
//!    bound is *on* it and listed in [`Assessment::active_bounds`]; it is *held* there
//!    when its gradient component points out of the box (the KKT sign: g_j > 0 on the
//!    lower bound, g_j < 0 on the upper). The linear interval theory does not hold on a
//!    bound (the estimator's distribution is cut there), so a parameter on a bound gets
//!    no standard error and no interval, and a warning; the intervals of the others are
//!    those of the problem with it held (C = s^2 (J_F^T J_F)^-1 over the free set F);
//! 4. **projected gradient** g = J^T r with the components of held parameters set to 0
//!    (the projection onto the feasible directions), and its scale-free test through
//!    the Gauss-Newton step it implies over the variables H' not held:
//!    d = -(J_H'^T J_H')^-1 g_H', the point x* + d
//!    clamped into the box; x* is *stationary* when every |d_j| <= `step_tolerance`
//!    (hi_j - lo_j) (default 1e-6 of the search width). The step is in the units of x
//!    and invariant to the scale of r (and of the weights), unlike |J^T r| itself; at a
//!    least-squares optimum it is zero up to rounding, whatever the noise. A singular
//!    J_F^T J_F fails the test (the parameters cannot be separated there);
//! 5. **did the polish move?** It did *materially* when some parameter moved by more
//!    than max(`move_relative` max(|x_j|, hi_j - lo_j), `move_se_fraction` se_j) (defaults
//!    1e-9 and 0.1: a shift of 0.1 standard errors changes a 95 % interval's coverage by
//!    less than 0.3 %), or when the cost dropped by more than max(`cost_drop_relative`
//!    c, `super::levels::NOISE_FREE_STOP_FRACTION` times the signal RMS) (default 1e-6
//!    relative; the absolute floor keeps rounding-level costs of exact fits from
//!    counting);
//! 6. `at_optimum` = not moved materially, stationary and J_F^T J_F regular. When
//!    false, no parameter gets a standard error or an interval, and a warning says why;
//! 7. **residual rule** (a warning; it does not change `at_optimum`): with a known
//!    weighted noise level s ([`Levels`]) the cost c* should be about s, and a cost above
//!    `noise_factor` s (default 2: four times the noise power) means the model does not
//!    explain the data at x*. Without a noise level the cost is compared with the
//!    target's own RMS: above `signal_fraction` of it (default 0.05, that is 0.25 % of
//!    the signal's power left unexplained) the fit is poor. 5 % lies above every
//!    model-form gap measured for this engine's rig presets against the ANCF peer
//!    (0.05 % with the nonlinear 3-mode rod, 0.38 % with 2 modes, 3.55 % with the
//!    "rigid" stiffening: golden/peer/README.md, tests/peer.rs) and far below the 57 %
//!    of the local minimum of finding 2 (cost 1.5e-3 m against a 2.6e-3 m signal). A
//!    Gaussian interval assumes the residual is noise; when this rule fires it is not,
//!    and with `withhold_on_residual` (default true) the intervals are withheld too;
//! 8. **whiteness rule** (a warning, same withholding): the intervals assume independent
//!    errors, so a systematic residual (model-form error: smooth in time) makes them
//!    too narrow, however small the cost. The lag-1 autocorrelation
//!    rho_1 = sum r_i r_(i+1) / sum r_i^2 over the residual vector (Box and Jenkins,
//!    *Time Series Analysis*, sec. 2.1.6; the few pairs across columns are included) is
//!    about N(0, 1/n) for independent errors; the rule fires when
//!    rho_1 > `whiteness_sigmas` / sqrt(n) (default 4: a false alarm rate of 3e-5) and
//!    the cost is above the rounding level (`super::levels::NOISE_FREE_STOP_FRACTION`
//!    of the signal RMS; below it an engine-made target is fitted exactly and the
//!    residual is rounding). Measured: rho_1 = 0.99+ for the ANCF peer targets, whose
//!    fitted designs lie several standard errors from the peer's design.
//!
//! The [`Uncertainty`] returned is that of x* (the values are x*'s), with its
//! correlation matrix empty when a parameter is on a bound. Its 95 % half-widths are
//! floored at the numerical resolution of x*: max(t se_j, |d_j|, `resolution`
//! max(|x_j|, hi_j - lo_j)) with d the Gauss-Newton step above and `resolution` 1e-12
//! by default (the LM step tolerance in the unit box, [`LmOptions::step_tolerance`]).
//! Without it a noise-free target made by the engine itself gets an interval narrower
//! than one ulp of x (the residual at the optimum is rounding, 2e-17 m for a 2.6e-3 m
//! signal) that excludes the truth by one ulp (measured: l2 = 0.35000000000000003 m,
//! interval [x, x]); the floor adds 3.5e-13 m there and nothing measurable elsewhere.

use super::count::Counted;
use super::levels::{Levels, NOISE_FREE_STOP_FRACTION};
use super::lsq::{jacobian, levenberg_marquardt, LeastSquares, LmOptions, LmResult};
use super::uncertainty::{from_jacobian, ParameterEstimate, Uncertainty};
use super::{invalid, Design, Identification, IdentifyError};
use crate::problem::{rms, Bound};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// Rules and limits of [`assess`] (see the module docs for the rules).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AssessOptions {
    /// Simulations the polish may use, its start and Jacobians included (default: 100,
    /// about 20 LM iterations for two parameters; from inside the basin LM needs about
    /// 5).
    pub polish_budget: usize,
    /// LM iterations of the polish (default: 50).
    pub polish_iterations: usize,
    /// A parameter within this fraction of its width of a bound is on it (default: 1e-8).
    pub bound_fraction: f64,
    /// Largest Gauss-Newton step, per parameter in units of its width, of a stationary
    /// point (default: 1e-6).
    pub step_tolerance: f64,
    /// Relative move below which the polish did not move a parameter (default: 1e-9).
    pub move_relative: f64,
    /// Move, in standard errors, below which the polish did not move a parameter
    /// (default: 0.1).
    pub move_se_fraction: f64,
    /// Relative cost drop below which the polish did not lower the cost (default: 1e-6).
    pub cost_drop_relative: f64,
    /// Residual rule with a known noise level s: warn when the cost exceeds this times s
    /// (default: 2).
    pub noise_factor: f64,
    /// Residual rule without a noise level: warn when the cost exceeds this fraction of
    /// the weighted target's RMS (default: 0.05).
    pub signal_fraction: f64,
    /// Withhold the intervals when the residual rule fires (default: true).
    pub withhold_on_residual: bool,
    /// Whiteness rule: warn when the lag-1 autocorrelation of the residual exceeds this
    /// many standard deviations 1 / sqrt(n) (default: 4).
    pub whiteness_sigmas: f64,
    /// Smallest 95 % half-width, relative to max(|x_j|, hi_j - lo_j) (default: 1e-12).
    pub resolution: f64,
}

impl Default for AssessOptions {
    fn default() -> Self {
        Self {
            polish_budget: 100,
            polish_iterations: 50,
            bound_fraction: 1e-8,
            step_tolerance: 1e-6,
            move_relative: 1e-9,
            move_se_fraction: 0.1,
            cost_drop_relative: 1e-6,
            noise_factor: 2.0,
            signal_fraction: 0.05,
            withhold_on_residual: true,
            resolution: 1e-12,
            whiteness_sigmas: 4.0,
        }
    }
}

impl AssessOptions {
    /// Errors name the field, the value and the rule.
    pub fn validate(&self) -> Result<(), IdentifyError> {
        if self.polish_budget < 1 {
            return Err(invalid(
                "assess.polish_budget",
                self.polish_budget,
                "must be at least 1 simulation",
            ));
        }
        let fractions = [
            ("assess.bound_fraction", self.bound_fraction),
            ("assess.step_tolerance", self.step_tolerance),
            ("assess.move_relative", self.move_relative),
            ("assess.cost_drop_relative", self.cost_drop_relative),
            ("assess.signal_fraction", self.signal_fraction),
            ("assess.resolution", self.resolution),
        ];
        for (field, v) in fractions {
            if !(v.is_finite() && (0.0..1.0).contains(&v)) {
                return Err(invalid(field, v, "must be finite and in [0, 1)"));
            }
        }
        for (field, v) in [
            ("assess.move_se_fraction", self.move_se_fraction),
            ("assess.noise_factor", self.noise_factor),
            ("assess.whiteness_sigmas", self.whiteness_sigmas),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(invalid(field, v, "must be finite and non-negative"));
            }
        }
        Ok(())
    }
}

/// Which bound a parameter is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    Lower,
    Upper,
}

impl Side {
    fn word(self) -> &'static str {
        match self {
            Side::Lower => "lower",
            Side::Upper => "upper",
        }
    }
}

/// A parameter on a bound at the polished design.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ActiveBound {
    pub key: String,
    pub side: Side,
    /// The bound's value (SI).
    pub value: f64,
    /// Whether the cost's gradient points out of the box there (the bound holds the
    /// optimum back); false: the polish would rather move it inside.
    pub held: bool,
}

/// The verdict of [`assess`] on one design.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Assessment {
    /// x is a verified local optimum of the least-squares cost (module docs, step 6).
    pub at_optimum: bool,
    /// One sentence each, for the user.
    pub warnings: Vec<String>,
    /// The cost of x, re-simulated.
    pub cost: f64,
    pub polished_x: Vec<f64>,
    pub polished_cost: f64,
    /// Whether the polish met its own convergence rule within its budget.
    pub polish_converged: bool,
    /// Every simulation of the assessment: x, the polish, r and J at the polished x.
    pub polish_evaluations: usize,
    /// J^T r at the polished x, projected (held parameters 0), SI.
    pub projected_gradient: Vec<f64>,
    /// |d_j| / (hi_j - lo_j) of the projected Gauss-Newton step; None when its matrix
    /// is singular.
    pub gauss_newton_step: Option<Vec<f64>>,
    /// Whether every step component is within `step_tolerance`.
    pub stationary: bool,
    /// Parameters on a bound at the polished x.
    pub active_bounds: Vec<ActiveBound>,
    /// Whether the residual rule fired (module docs, step 7).
    pub residual_warning: bool,
    /// Lag-1 autocorrelation of the residual at the polished x (module docs, step 8).
    pub residual_autocorrelation: f64,
    /// Whether the whiteness rule fired.
    pub systematic_residual: bool,
    /// The levels the residual rule used.
    pub levels: Levels,
    /// At the polished x; std_error and ci95 None where withheld.
    pub uncertainty: Uncertainty,
}

/// The local picture at the polished design.
struct Local {
    r: Vec<f64>,
    j: DMatrix<f64>,
    on: Vec<Option<Side>>,
    held: Vec<bool>,
    gradient: Vec<f64>,
    step: Option<Vec<f64>>,
}

/// Decide whether `x` (with the cost `cost` the method reported) is a verified local
/// optimum of `problem`'s least-squares cost, and give its uncertainty only if so
/// (module docs). `designs` name the parameters, one per dimension.
pub fn assess<P: LeastSquares + ?Sized>(
    problem: &P,
    designs: &[Design],
    x: &[f64],
    cost: f64,
    levels: &Levels,
    opts: &AssessOptions,
) -> Result<Assessment, IdentifyError> {
    opts.validate()?;
    levels.validate()?;
    check_input(problem.bounds(), designs, x, cost)?;
    let counted = Counted::new(problem);
    let c = rms(&counted.residuals(x).map_err(|e| failed("x", x, e))?);
    let lm = polish(&counted, x, opts)?;
    let local = local_at(&counted, designs, &lm.x, opts)?;
    let u = free_uncertainty(designs, &lm.x, &local)?;
    let mut a = Assessment {
        at_optimum: false,
        warnings: stale_cost(cost, c, levels),
        cost: c,
        polished_cost: lm.cost,
        polish_converged: lm.converged,
        polish_evaluations: counted.count(),
        projected_gradient: local.gradient.clone(),
        stationary: stationary(&local, opts),
        gauss_newton_step: local.step.clone(),
        active_bounds: active_bounds(designs, &local),
        residual_warning: false,
        residual_autocorrelation: lag1(&local.r),
        systematic_residual: false,
        levels: *levels,
        uncertainty: u,
        polished_x: lm.x,
    };
    judge(&mut a, designs, x, opts);
    Ok(a)
}

/// [`assess`] with the levels of an [`Identification`]'s target ([`Levels::of`]).
pub fn assess_identification(
    problem: &Identification,
    x: &[f64],
    cost: f64,
    opts: &AssessOptions,
) -> Result<Assessment, IdentifyError> {
    assess(
        problem,
        problem.designs(),
        x,
        cost,
        &Levels::of(problem),
        opts,
    )
}

fn check_input(
    bounds: &[Bound],
    designs: &[Design],
    x: &[f64],
    cost: f64,
) -> Result<(), IdentifyError> {
    if designs.len() != bounds.len() || x.len() != bounds.len() {
        return Err(invalid(
            "x",
            format!("{x:?}"),
            &format!(
                "must have one value per design variable ({} designs, {} bounds)",
                designs.len(),
                bounds.len()
            ),
        ));
    }
    if let Some((k, v)) = x
        .iter()
        .enumerate()
        .find(|(k, v)| !(v.is_finite() && bounds[*k].contains(**v)))
    {
        let b = bounds[k];
        return Err(invalid(
            &format!("x[{k}] ({})", designs[k].key),
            v,
            &format!("must lie within its bounds [{}, {}]", b.lower, b.upper),
        ));
    }
    if !(cost.is_finite() && cost >= 0.0) {
        return Err(invalid("cost", cost, "must be finite and non-negative"));
    }
    Ok(())
}

fn failed(field: &str, x: &[f64], e: crate::problem::CostError) -> IdentifyError {
    invalid(
        field,
        format!("{x:?}"),
        &format!("the design must be simulated for the assessment: {e}"),
    )
}

/// The bounded LM polish from `x` within the budget.
fn polish<P: LeastSquares + ?Sized>(
    p: &Counted<'_, P>,
    x: &[f64],
    opts: &AssessOptions,
) -> Result<LmResult, IdentifyError> {
    let lm = LmOptions {
        max_iterations: opts.polish_iterations,
        max_evaluations: opts.polish_budget,
        ..LmOptions::default()
    };
    levenberg_marquardt(p, x, &lm).map_err(|e| {
        invalid(
            "polish from x",
            format!("{x:?}"),
            &format!("a design the least-squares polish tried (a step or a finite-difference point of its Jacobian) could not be simulated: {e}"),
        )
    })
}

/// Residuals, Jacobian, bounds, projected gradient and Gauss-Newton step at `x`.
fn local_at<P: LeastSquares + ?Sized>(
    p: &Counted<'_, P>,
    designs: &[Design],
    x: &[f64],
    opts: &AssessOptions,
) -> Result<Local, IdentifyError> {
    let r = p.residuals(x).map_err(|e| failed("polished x", x, e))?;
    let j = jacobian(p, x).map_err(|e| {
        invalid(
            "Jacobian at the polished x",
            format!("{x:?}"),
            &format!("a finite-difference point beside the design could not be simulated (the design itself was): {e}"),
        )
    })?;
    let g = j.transpose() * DVector::from_column_slice(&r);
    let on: Vec<Option<Side>> = designs
        .iter()
        .zip(x)
        .map(|(d, &v)| on_bound(&d.bound, v, opts.bound_fraction))
        .collect();
    let held: Vec<bool> = on
        .iter()
        .zip(g.iter())
        .map(|(s, &g)| {
            matches!(
                (s, g > 0.0),
                (Some(Side::Lower), true) | (Some(Side::Upper), false)
            )
        })
        .collect();
    let gradient: Vec<f64> = g
        .iter()
        .zip(&held)
        .map(|(&g, &h)| if h { 0.0 } else { g })
        .collect();
    let step = gauss_newton_step(designs, x, &j, &gradient, &held);
    Ok(Local {
        r,
        j,
        on,
        held,
        gradient,
        step,
    })
}

fn on_bound(b: &Bound, v: f64, fraction: f64) -> Option<Side> {
    let tol = fraction * b.width();
    if v - b.lower <= tol {
        Some(Side::Lower)
    } else if b.upper - v <= tol {
        Some(Side::Upper)
    } else {
        None
    }
}

/// The free variables' indices.
fn free_of(held: &[bool]) -> Vec<usize> {
    (0..held.len()).filter(|&k| !held[k]).collect()
}

/// |d_j| / width_j of d = -(J_F^T J_F)^-1 g_F over the variables F not held, x + d
/// clamped into the box; None if J_F^T J_F is not positive definite.
fn gauss_newton_step(
    designs: &[Design],
    x: &[f64],
    j: &DMatrix<f64>,
    g: &[f64],
    held: &[bool],
) -> Option<Vec<f64>> {
    let free = free_of(held);
    let jf = j.select_columns(&free);
    let rhs = DVector::from_iterator(free.len(), free.iter().map(|&k| -g[k]));
    let d = (jf.transpose() * &jf).cholesky()?.solve(&rhs);
    let mut step = vec![0.0; x.len()];
    for (i, &k) in free.iter().enumerate() {
        let b = designs[k].bound;
        let to = (x[k] + d[i]).clamp(b.lower, b.upper);
        step[k] = (to - x[k]).abs() / b.width();
    }
    step.iter().all(|s| s.is_finite()).then_some(step)
}

fn stationary(local: &Local, opts: &AssessOptions) -> bool {
    local
        .step
        .as_ref()
        .is_some_and(|s| s.iter().all(|&v| v <= opts.step_tolerance))
}

fn active_bounds(designs: &[Design], local: &Local) -> Vec<ActiveBound> {
    designs
        .iter()
        .zip(&local.on)
        .zip(&local.held)
        .filter_map(|((d, s), &held)| {
            s.map(|side| ActiveBound {
                key: d.key.clone(),
                side,
                value: match side {
                    Side::Lower => d.bound.lower,
                    Side::Upper => d.bound.upper,
                },
                held,
            })
        })
        .collect()
}

/// Gauss-Newton uncertainty over the parameters not on a bound (the others held),
/// expanded to all parameters (none for those on a bound).
fn free_uncertainty(
    designs: &[Design],
    x: &[f64],
    local: &Local,
) -> Result<Uncertainty, IdentifyError> {
    let on_any = local.on.iter().any(Option::is_some);
    let free: Vec<usize> = (0..x.len()).filter(|&k| local.on[k].is_none()).collect();
    let sub_designs: Vec<Design> = free.iter().map(|&k| designs[k].clone()).collect();
    let sub_x: Vec<f64> = free.iter().map(|&k| x[k]).collect();
    let sub_j = local.j.select_columns(&free);
    let mut u = from_jacobian(&sub_designs, &sub_x, &local.r, &sub_j)
        .map_err(|e| invalid("residuals", local.r.len(), &e.to_string()))?;
    let mut sub = u.parameters.into_iter();
    u.parameters = designs
        .iter()
        .zip(x)
        .zip(&local.on)
        .map(|((d, &v), s)| match s {
            None => sub.next().expect("one estimate per free parameter"),
            Some(_) => ParameterEstimate {
                key: d.key.clone(),
                value: v,
                reference: d.reference,
                std_error: None,
                ci95: None,
            },
        })
        .collect();
    if on_any {
        u.correlation = Vec::new();
    }
    if free.is_empty() {
        u.condition_number = None;
    }
    Ok(u)
}

/// A warning when the reported cost is not the re-simulated one.
fn stale_cost(reported: f64, c: f64, levels: &Levels) -> Vec<String> {
    let floor = NOISE_FREE_STOP_FRACTION * levels.signal_rms;
    if (reported - c).abs() <= 1e-9 * c.max(floor) {
        return Vec::new();
    }
    vec![format!(
        "the cost reported for the best design ({reported:.4e}) is not what a new simulation of it gives ({c:.4e}); the assessment uses the new value"
    )]
}

/// Decide `at_optimum`, withhold intervals and write the warnings.
fn judge(a: &mut Assessment, designs: &[Design], x: &[f64], opts: &AssessOptions) {
    let mut reasons = Vec::new();
    if let Some(m) = material_move(a, designs, x, opts) {
        reasons.push(m);
    }
    match &a.gauss_newton_step {
        None => reasons.push("the parameters cannot be told apart there (the Gauss-Newton matrix J^T J is singular), so no optimum can be verified".to_string()),
        Some(s) if !a.stationary => reasons.push(not_stationary(a, designs, s)),
        Some(_) => {}
    }
    a.at_optimum = reasons.is_empty();
    if !a.at_optimum {
        a.warnings.push(format!(
            "the best design found is not a verified least-squares optimum: {}; intervals withheld",
            reasons.join("; ")
        ));
    }
    for b in &a.active_bounds {
        a.warnings.push(bound_warning(b, designs));
    }
    if let Some(w) = residual_warning(a, opts) {
        a.residual_warning = true;
        a.warnings.push(w);
    }
    if let Some(w) = whiteness_warning(a, opts) {
        a.systematic_residual = true;
        a.warnings.push(w);
    }
    let poor = a.residual_warning || a.systematic_residual;
    if !a.at_optimum || (poor && opts.withhold_on_residual) {
        for p in &mut a.uncertainty.parameters {
            p.std_error = None;
            p.ci95 = None;
        }
    }
    floor_intervals(a, designs, opts);
}

/// Half-widths at least the numerical resolution of the optimum (module docs).
fn floor_intervals(a: &mut Assessment, designs: &[Design], opts: &AssessOptions) {
    let t = a.uncertainty.t_quantile;
    let step = a.gauss_newton_step.clone().unwrap_or_default();
    for (k, (p, d)) in a.uncertainty.parameters.iter_mut().zip(designs).enumerate() {
        let (Some(se), Some(_)) = (p.std_error, p.ci95) else {
            continue;
        };
        let w = d.bound.width();
        let gn = step.get(k).map_or(0.0, |s| s * w);
        let h = (t * se).max(gn).max(opts.resolution * p.value.abs().max(w));
        p.ci95 = Some([p.value - h, p.value + h]);
    }
}

/// The polish's material move or cost drop, as a clause; None when immaterial.
fn material_move(
    a: &Assessment,
    designs: &[Design],
    x: &[f64],
    opts: &AssessOptions,
) -> Option<String> {
    let moved = (0..x.len())
        .map(|k| {
            let d = (a.polished_x[k] - x[k]).abs();
            let w = designs[k].bound.width();
            let se = a.uncertainty.parameters[k].std_error.unwrap_or(0.0);
            let allowed = (opts.move_relative * x[k].abs().max(w)).max(opts.move_se_fraction * se);
            (k, d, d / w, d > allowed)
        })
        .filter(|m| m.3)
        .max_by(|p, q| p.2.total_cmp(&q.2));
    let floor = NOISE_FREE_STOP_FRACTION * a.levels.signal_rms;
    let dropped = a.cost - a.polished_cost > (opts.cost_drop_relative * a.cost).max(floor);
    if moved.is_none() && !dropped {
        return None;
    }
    let mut s = format!(
        "a polish from it lowers the cost from {:.3e} to {:.3e}",
        a.cost, a.polished_cost
    );
    if let Some((k, d, _, _)) = moved {
        s += &format!(" and moves {} by {}", designs[k].key, shown(&designs[k], d));
    }
    Some(s)
}

fn not_stationary(a: &Assessment, designs: &[Design], step: &[f64]) -> String {
    let (k, s) = step
        .iter()
        .copied()
        .enumerate()
        .max_by(|p, q| p.1.total_cmp(&q.1))
        .unwrap_or((0, 0.0));
    let budget = if a.polish_converged {
        ""
    } else {
        " (the polish ran out of its budget)"
    };
    format!(
        "the cost still slopes there: the Gauss-Newton step would move {} by {}, {s:.1e} of its search interval{budget}",
        designs[k].key,
        shown(&designs[k], s * designs[k].bound.width())
    )
}

fn bound_warning(b: &ActiveBound, designs: &[Design]) -> String {
    let d = designs
        .iter()
        .find(|d| d.key == b.key)
        .expect("active bounds name designs");
    let pull = if b.held {
        "the cost would fall beyond it, so the optimum may lie outside the interval searched"
    } else {
        "the cost rises beyond it"
    };
    format!(
        "{} ends on its {} bound ({}): {pull}; the linear interval theory does not hold on a bound, so it gets no interval",
        b.key,
        b.side.word(),
        shown(d, b.value)
    )
}

/// The residual rule (module docs, step 7) as a warning.
fn residual_warning(a: &Assessment, opts: &AssessOptions) -> Option<String> {
    let c = a.polished_cost;
    let tail = if opts.withhold_on_residual {
        "intervals withheld"
    } else {
        "the intervals describe this local fit only"
    };
    match a.levels.noise {
        Some(s) if c > opts.noise_factor * s => Some(format!(
            "the fit leaves a cost of {c:.3e}, {:.1} times the target's noise level {s:.3e} (at most {} expected): the model does not explain the data at this design (another local minimum, or a model-form error); {tail}",
            c / s,
            opts.noise_factor
        )),
        None if c > opts.signal_fraction * a.levels.signal_rms => Some(format!(
            "the fit leaves a cost of {c:.3e}, {:.1} % of the target's RMS {:.3e} (at most {} % expected from model-form error): the design is probably in a local minimum of the cost, or the model does not fit the target; {tail}",
            100.0 * c / a.levels.signal_rms,
            a.levels.signal_rms,
            100.0 * opts.signal_fraction
        )),
        _ => None,
    }
}

/// sum r_i r_(i+1) / sum r_i^2 (0 for a zero residual).
fn lag1(r: &[f64]) -> f64 {
    let ss: f64 = r.iter().map(|v| v * v).sum();
    let lagged: f64 = r.windows(2).map(|w| w[0] * w[1]).sum();
    if ss > 0.0 {
        lagged / ss
    } else {
        0.0
    }
}

/// The whiteness rule (module docs, step 8) as a warning.
fn whiteness_warning(a: &Assessment, opts: &AssessOptions) -> Option<String> {
    let n = a.uncertainty.residuals.max(1) as f64;
    let limit = opts.whiteness_sigmas / n.sqrt();
    let rounding = a.polished_cost <= NOISE_FREE_STOP_FRACTION * a.levels.signal_rms;
    let rho = a.residual_autocorrelation;
    if rounding || rho <= limit {
        return None;
    }
    let tail = if opts.withhold_on_residual {
        "intervals withheld"
    } else {
        "the intervals are too narrow"
    };
    Some(format!(
        "the residual left by the fit is systematic, not noise (lag-1 autocorrelation {rho:.3}, above {limit:.3} for independent errors): the model differs in form from the target, and the bias this causes is not in the Gaussian intervals; {tail}"
    ))
}

/// A value of design `d` in its display unit, 4 significant digits.
fn shown(d: &Design, v: f64) -> String {
    let v = v * d.display_scale;
    let unit = d.display_unit.as_deref().unwrap_or("(SI)");
    let digits = if v == 0.0 {
        0
    } else {
        (3 - v.abs().log10().floor() as i32).clamp(0, 12) as usize
    };
    format!("{v:.digits$} {unit}")
}
