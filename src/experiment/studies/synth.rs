//! One synthesis run, the same for every experiment: experiment -> rig -> the
//! identification problem ([`Identification`], paper eqs. 6-8 generalised to any design
//! keys and responses) -> the experiment's method (`crate::experiment::file::optimizer`) ->
//! the best design and its response. A file in the paper's form is one whose two design
//! tables were made from `reference_mm`, `bounds_mm` and `population`
//! (`crate::experiment::file::paper_form`); it runs the paper's GA by default and gives the bytes the
//! paper path always gave.
//!
//! Before any simulation: the reference design and the corners of the bounds pass the
//! rig's stability and resource checks, and the whole method its time and memory budget
//! ([`check_budget`]). A run in which no design could be simulated is refused.

use crate::experiment::file::optimizer::{self, Solution};
use crate::experiment::file::{fmt_pair, spec};
use crate::experiment::{invalid, Experiment, ExperimentError, LoadedExperiment};
use crate::identify::design::RigTemplate;
use crate::identify::target::{key_parts, w_mid_only};
use crate::identify::Identification;
use crate::mechanism::health::{self, Estimate, Output};
use crate::mechanism::AnyRig;
use crate::rig::{fmt_num, RigError};
use crate::solve::ga::Observer;

/// Simulations the description of an optimum adds to a run at most (a polish, the
/// Jacobian and the profiles), for the time estimate.
const DESCRIBE_SIMULATIONS: f64 = 200.0;

/// The identification problem of an experiment, after the resource checks.
pub fn problem_for(exp: &LoadedExperiment) -> Result<(AnyRig, Identification), ExperimentError> {
    let (rig, problem, _) = checked_problem(exp)?;
    Ok((rig, problem))
}

/// [`problem_for`] with the largest per-simulation estimate of its designs.
pub(crate) fn checked_problem(
    exp: &LoadedExperiment,
) -> Result<(AnyRig, Identification, Estimate), ExperimentError> {
    let rig = AnyRig::load(&exp.rig_path(), &exp.experiment.rig_set)?;
    let per_eval = check_designs(exp, &rig)?;
    check_budget(&exp.experiment, &per_eval)?;
    let problem = spec::build_on(exp, &rig).map_err(|e| rename_reference(&exp.experiment, e))?;
    Ok((rig, problem, per_eval))
}

/// The rig checks of [`checked_problem`] without its simulations: the largest
/// per-simulation estimate over the reference and the corners of the bounds.
pub(crate) fn per_simulation(exp: &LoadedExperiment) -> Result<Estimate, ExperimentError> {
    let rig = AnyRig::load(&exp.rig_path(), &exp.experiment.rig_set)?;
    check_designs(exp, &rig)
}

/// The field that holds the reference design, as the file wrote it.
fn reference_field(e: &Experiment) -> (String, String) {
    match &e.paper_form {
        Some(f) => ("reference_mm".into(), fmt_pair(f.reference_mm)),
        None => (
            "design[].reference".into(),
            format!("{:?}", e.reference().unwrap_or_default()),
        ),
    }
}

/// A failed simulation of the reference (made by the target) named as the file wrote it.
fn rename_reference(e: &Experiment, err: crate::identify::IdentifyError) -> ExperimentError {
    match err {
        crate::identify::IdentifyError::Invalid { field, rule, .. }
            if field == "design.reference" =>
        {
            let (field, value) = reference_field(e);
            ExperimentError::Invalid { field, value, rule }
        }
        other => other.into(),
    }
}

/// Check the reference design and the corners of the bounds (the extreme modal
/// frequencies and loads); returns the largest per-simulation estimate. Corners that
/// are not valid rigs (l1 >= l2, say) are penalised designs, not errors.
fn check_designs(exp: &LoadedExperiment, rig: &AnyRig) -> Result<Estimate, ExperimentError> {
    let e = &exp.experiment;
    let output = match &e.target {
        Some(t) if !w_mid_only(&t.response_columns()) => Output::Trajectory,
        _ => Output::Response,
    };
    let template = RigTemplate::new(rig.clone())?;
    let designs = spec::designs(e);
    let keys = key_parts(&designs);
    let mut worst = match e.reference() {
        Some(reference) => {
            let at = template
                .rig_with(&keys, &reference)
                .map_err(|err| rename_reference(e, err))?;
            at.check_run(output)
                .map_err(|err| reference_error(e, err))?
        }
        None => rig.check_run(output)?,
    };
    for corner in corners(e) {
        // a corner that is no valid rig (l1 >= l2, a link lighter in inertia than its
        // mass and modes allow) is a penalised design
        let Ok(design) = template.rig_with(&keys, &corner) else {
            continue;
        };
        if design.check_inertia().is_err() {
            continue;
        }
        let est = design
            .check_run(output)
            .map_err(|err| corner_error(e, &corner, err))?;
        worst.seconds = worst.seconds.max(est.seconds);
        worst.memory_bytes = worst.memory_bytes.max(est.memory_bytes);
    }
    Ok(worst)
}

/// Every corner of the bounds for up to 4 design variables (16 rigs); beyond, each
/// variable at each of its bounds with the others at their lower bounds.
fn corners(e: &Experiment) -> Vec<Vec<f64>> {
    let b = e.bounds();
    // the corner with variable j at its upper bound where bit j of `mask` is set
    let at = |mask: usize| -> Vec<f64> {
        (b.iter().enumerate())
            .map(|(j, b)| [b.lower, b.upper][mask >> j & 1])
            .collect()
    };
    match b.len() {
        p @ 0..=4 => (0..1usize << p).map(at).collect(),
        p => (0..p).map(|j| at(1 << j)).chain([at(0)]).collect(),
    }
}

/// A rig check that fails at the reference: a design key is named as the file wrote the
/// reference; any other field (`simulation.substeps`, ...) as the rig's.
fn reference_error(e: &Experiment, err: RigError) -> ExperimentError {
    match err {
        RigError::Invalid { field, value, rule } | RigError::Range { field, value, rule }
            if e.keys().contains(&field.as_str()) =>
        {
            let (f, v) = reference_field(e);
            ExperimentError::Invalid {
                field: f,
                value: v,
                rule: format!("the reference design is not a valid rig: {field} = {value}: {rule}"),
            }
        }
        other => ExperimentError::Rig(other),
    }
}

fn corner_error(e: &Experiment, corner: &[f64], err: RigError) -> ExperimentError {
    let at = match &e.paper_form {
        Some(_) => format!(
            " (at the corner l1 = {} mm, l2 = {} mm of bounds_mm)",
            fmt_num(corner[0] * 1e3),
            fmt_num(corner[1] * 1e3)
        ),
        None => {
            let parts: Vec<String> = e
                .keys()
                .iter()
                .zip(corner)
                .map(|(k, v)| format!("{k} = {}", fmt_num(*v)))
                .collect();
            format!(" (at the corner {} of the design bounds)", parts.join(", "))
        }
    };
    match err {
        RigError::Invalid { field, value, rule } | RigError::Range { field, value, rule } => {
            ExperimentError::Rig(RigError::Invalid {
                field,
                value,
                rule: rule + &at,
            })
        }
        other => ExperimentError::Rig(other),
    }
}

/// The run's simulations at most and the field that sets them: the GA's population x
/// (generations + 1) (the cache only lowers it), or the method's budget.
fn planned(e: &Experiment) -> (f64, &'static str, String) {
    if e.method() == "ga-paper" {
        let size = e.population_size() as f64;
        let g = e.ga.generations;
        (size * (g as f64 + 1.0), "ga.generations", g.to_string())
    } else {
        let b = optimizer::budget(e);
        (b as f64, "optimizer.budget", b.to_string())
    }
}

/// The run's memory and time estimate, against the limits every command shares: its
/// simulations of `per_eval` each (plus the description of the optimum), one history row
/// of about 200 bytes per generation and a cache entry of about 100 bytes per simulation.
pub fn check_budget(e: &Experiment, per_eval: &Estimate) -> Result<Estimate, ExperimentError> {
    let (evaluations, field, value) = planned(e);
    let rows = e.ga.generations as f64 + 1.0;
    let threads = rayon::current_num_threads() as f64;
    let sims = evaluations + DESCRIBE_SIMULATIONS;
    let est = Estimate {
        omega_max: per_eval.omega_max,
        steps: sims * per_eval.steps,
        memory_bytes: rows * 200.0 + evaluations * 100.0 + threads * per_eval.memory_bytes,
        seconds: sims * per_eval.seconds,
    };
    health::check_budget(&est, field, &value).map_err(|err| match err {
        RigError::Invalid { field, value, rule } => ExperimentError::Invalid {
            field,
            value,
            rule: format!("{rule} ({} simulations)", fmt_num(evaluations)),
        },
        other => ExperimentError::Rig(other),
    })?;
    Ok(est)
}

/// Everything a synthesis run produced.
#[derive(Debug, Clone)]
pub struct SynthResult {
    pub seed: u64,
    pub rig: AnyRig,
    pub solution: Solution,
    pub times: Vec<f64>,
    /// Response column names, and target and best response per column.
    pub columns: Vec<String>,
    pub target: Vec<Vec<f64>>,
    pub best_response: Vec<Vec<f64>>,
}

impl SynthResult {
    /// The best design (SI, in the order of the design keys).
    pub fn best(&self) -> &[f64] {
        &self.solution.x
    }
}

/// Run the experiment's method with `seed` on an already built `problem`.
pub fn run_with(
    exp: &LoadedExperiment,
    rig: &AnyRig,
    problem: &Identification,
    seed: u64,
    observer: &mut dyn Observer,
) -> Result<SynthResult, ExperimentError> {
    let e = &exp.experiment;
    let solution = optimizer::solve(e, problem, seed, observer)?;
    let none_simulated = || none_simulated(e, solution.penalised, solution.evaluations);
    check_simulated(e, solution.cost, solution.penalised, solution.evaluations)?;
    let best_response = problem.response(&solution.x).map_err(|_| {
        if solution.penalised < solution.evaluations {
            penalty_won(e, solution.penalised, solution.evaluations)
        } else {
            none_simulated()
        }
    })?;
    Ok(SynthResult {
        seed,
        rig: rig.clone(),
        times: problem.times().to_vec(),
        columns: problem.target().columns.clone(),
        target: problem.target().values.clone(),
        best_response,
        solution,
    })
}

/// An error unless the run found a design it could simulate: a finite best `cost` and
/// fewer `penalised` designs than `evaluations`.
pub(crate) fn check_simulated(
    e: &Experiment,
    cost: f64,
    penalised: u64,
    evaluations: u64,
) -> Result<(), ExperimentError> {
    if !cost.is_finite() || penalised >= evaluations.max(1) {
        return Err(none_simulated(e, penalised, evaluations));
    }
    Ok(())
}

fn none_simulated(e: &Experiment, penalised: u64, evaluations: u64) -> ExperimentError {
    let (field, value) = bounds_field(e);
    invalid(
        &field,
        value,
        &format!(
            "no design the method tried could be simulated ({penalised} of {evaluations} penalised)"
        ),
    )
}

/// The method's best design is one that could not be simulated although others could:
/// its penalty was not above their errors.
fn penalty_won(e: &Experiment, penalised: u64, evaluations: u64) -> ExperimentError {
    invalid(
        "ga.penalty_cost",
        fmt_num(e.ga.penalty_cost),
        &format!(
            "the method's best design could not be simulated, while {} of its {evaluations} designs could: the penalty of a design that cannot be simulated must exceed every error a simulated design can have",
            evaluations - penalised
        ),
    )
}

/// The field that holds the bounds, as the file wrote it.
pub(crate) fn bounds_field(e: &Experiment) -> (String, String) {
    match &e.paper_form {
        Some(f) => (
            "bounds_mm".into(),
            format!(
                "l1 {}, l2 {}",
                fmt_pair(f.bounds_mm.l1),
                fmt_pair(f.bounds_mm.l2)
            ),
        ),
        None => (
            "design[].bounds".into(),
            format!(
                "{:?}",
                e.design.iter().map(|d| d.bounds).collect::<Vec<_>>()
            ),
        ),
    }
}

/// Load the rig, build the problem and run the method.
pub fn run(
    exp: &LoadedExperiment,
    seed: u64,
    observer: &mut dyn Observer,
) -> Result<SynthResult, ExperimentError> {
    let (rig, problem) = problem_for(exp)?;
    run_with(exp, &rig, &problem, seed, observer)
}
