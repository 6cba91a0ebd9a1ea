//! One synthesis run: experiment -> rig -> length identification -> GA -> results.

use super::{ExperimentError, LoadedExperiment};
use crate::ga::{Ga, GaResult, Initial, Observer};
use crate::problem::{LengthIdentification, Problem};
use crate::rig::Rig;

/// The identification problem of an experiment (rig loaded, target computed once).
pub fn problem_for(exp: &LoadedExperiment) -> Result<(Rig, LengthIdentification), ExperimentError> {
    let rig = Rig::load(&exp.rig_path(), &exp.experiment.rig_set)?;
    let problem = LengthIdentification::new(
        rig.clone(),
        exp.experiment.bounds(),
        exp.experiment.reference(),
    )?;
    Ok((rig, problem))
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
    let best_response = problem
        .response(&ga.best_chromosome)
        .unwrap_or_else(|_| vec![f64::NAN; problem.target().len()]);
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
