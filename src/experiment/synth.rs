//! One synthesis run: experiment -> rig -> length identification -> GA -> results.

use super::{Experiment, ExperimentError, LoadedExperiment};
use crate::mechanism::health::{self, Estimate, Output};
use crate::problem::{LengthIdentification, Problem};
use crate::rig::{fmt_num, Rig, RigError};
use crate::solve::ga::{Ga, GaResult, Initial, Observer};

/// The identification problem of an experiment (rig loaded, target computed once).
/// Before any simulation: the reference design and the corners of the bounds must pass
/// the rig's stability and resource checks, and the whole GA its budget
/// ([`check_budget`]).
pub fn problem_for(exp: &LoadedExperiment) -> Result<(Rig, LengthIdentification), ExperimentError> {
    let rig = Rig::load(&exp.rig_path(), &exp.experiment.rig_set)?;
    let per_eval = check_designs(exp, &rig)?;
    check_budget(&exp.experiment, &per_eval)?;
    let problem = LengthIdentification::new(
        rig.clone(),
        exp.experiment.bounds(),
        exp.experiment.reference(),
    )?;
    Ok((rig, problem))
}

/// Check the reference design and the feasible shortest-rod corners of the bounds (the
/// highest modal frequencies); returns the largest per-evaluation estimate.
fn check_designs(exp: &LoadedExperiment, rig: &Rig) -> Result<Estimate, ExperimentError> {
    let e = &exp.experiment;
    let with = |l1: f64, l2: f64| {
        let mut r = rig.clone();
        r.crank.length = l1;
        r.rod.length = l2;
        r
    };
    let [r1, r2] = e.reference();
    let reference =
        health::check_run(&with(r1, r2), Output::Response).map_err(|err| match err {
            RigError::Invalid { field, value, rule }
                if field == "crank.length" || field == "rod.length" =>
            {
                ExperimentError::Invalid {
                    field: "reference_mm".into(),
                    value: format!("[{}, {}]", fmt_num(r1 * 1e3), fmt_num(r2 * 1e3)),
                    rule: format!(
                        "the reference design is not a valid rig: {field} = {value}: {rule}"
                    ),
                }
            }
            other => ExperimentError::Rig(other),
        })?;
    let mut worst = reference;
    let [b1, b2] = e.bounds();
    // omega_max falls with l2 (~1/l2^2) and the axial load grows with l1: the corners
    // with the shortest rod are the costliest and least stable.
    for l1 in [b1.lower, b1.upper] {
        for l2 in [b2.lower] {
            let design = with(l1, l2);
            if l1 >= l2 || design.validate().is_err() {
                continue; // an infeasible corner is a penalised design, not an error
            }
            let est = health::check_run(&design, Output::Response).map_err(|err| {
                let at = format!(
                    " (at the corner l1 = {} mm, l2 = {} mm of bounds_mm)",
                    fmt_num(l1 * 1e3),
                    fmt_num(l2 * 1e3)
                );
                match err {
                    RigError::Invalid { field, value, rule } => {
                        ExperimentError::Rig(RigError::Invalid {
                            field,
                            value,
                            rule: rule + &at,
                        })
                    }
                    other => ExperimentError::Rig(other),
                }
            })?;
            worst.seconds = worst.seconds.max(est.seconds);
            worst.memory_bytes = worst.memory_bytes.max(est.memory_bytes);
        }
    }
    Ok(worst)
}

/// The GA's memory and time estimate: at most population x (generations + 1)
/// evaluations of `per_eval` each (the cache only lowers it), one history row of about
/// 200 bytes per generation and a cache entry of about 100 bytes per evaluation.
pub fn check_budget(e: &Experiment, per_eval: &Estimate) -> Result<Estimate, ExperimentError> {
    let size = match &e.population {
        super::Population::Explicit { chromosomes_mm, .. } => chromosomes_mm.len(),
        super::Population::Random => e.ga.population_size,
    } as f64;
    let generations = e.ga.generations as f64 + 1.0;
    let evaluations = size * generations;
    let threads = rayon::current_num_threads() as f64;
    let est = Estimate {
        omega_max: per_eval.omega_max,
        steps: evaluations * per_eval.steps,
        memory_bytes: generations * 200.0 + evaluations * 100.0 + threads * per_eval.memory_bytes,
        seconds: evaluations * per_eval.seconds,
    };
    health::check_budget(&est, "ga.generations", &e.ga.generations.to_string()).map_err(|err| {
        match err {
            RigError::Invalid { field, value, rule } => ExperimentError::Invalid {
                field,
                value,
                rule: format!(
                    "{rule} (population {size} x {} generations = {} evaluations)",
                    generations,
                    fmt_num(evaluations)
                ),
            },
            other => ExperimentError::Rig(other),
        }
    })?;
    Ok(est)
}

/// Everything a synthesis run produced.
#[derive(Debug, Clone)]
pub struct SynthResult {
    pub seed: u64,
    pub rig: Rig,
    pub ga: GaResult,
    pub times: Vec<f64>,
    pub target: Vec<f64>,
    /// Response of the best design.
    pub best_response: Vec<f64>,
}

/// Run the GA of `exp` with `seed` on an already built `problem`.
pub fn run_with(
    exp: &LoadedExperiment,
    rig: &Rig,
    problem: &LengthIdentification,
    seed: u64,
    observer: &mut dyn Observer,
) -> Result<SynthResult, ExperimentError> {
    let e = &exp.experiment;
    let initial = match e.initial_chromosomes() {
        Some(c) => Initial::Explicit(c),
        None => Initial::Random,
    };
    let ga = Ga::new(e.ga.clone()).run(problem, initial, seed, observer)?;
    // The best design was simulated during the run unless every design was penalised.
    let best_response =
        problem
            .response(&ga.best_chromosome)
            .map_err(|err| ExperimentError::Invalid {
                field: "bounds_mm".into(),
                value: format!(
                    "l1 [{}, {}], l2 [{}, {}]",
                    fmt_num(e.bounds_mm.l1[0]),
                    fmt_num(e.bounds_mm.l1[1]),
                    fmt_num(e.bounds_mm.l2[0]),
                    fmt_num(e.bounds_mm.l2[1])
                ),
                rule: format!(
                    "no design the GA tried could be simulated ({} penalised): {err}",
                    ga.totals.penalised
                ),
            })?;
    debug_assert_eq!(problem.dim(), 2);
    Ok(SynthResult {
        seed,
        rig: rig.clone(),
        times: problem.times(),
        target: problem.target().to_vec(),
        best_response,
        ga,
    })
}

/// Load the rig, build the problem and run the GA.
pub fn run(
    exp: &LoadedExperiment,
    seed: u64,
    observer: &mut dyn Observer,
) -> Result<SynthResult, ExperimentError> {
    let (rig, problem) = problem_for(exp)?;
    run_with(exp, &rig, &problem, seed, observer)
}
