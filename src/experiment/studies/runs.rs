//! Robustness runs (seeds 0..N) of several scenarios, sharing what is shared.
//!
//! Scenarios that differ only in their generation count (reduced-10x50 and
//! reduced-10x250: same rig, interval, initial population of Table I, operators and
//! reference) share one GA run per seed: the longest, cut to each shorter count by
//! [`GaResult::truncated`]. Every random stream of the GA is keyed by (purpose,
//! generation, index) and nothing but the stop depends on the generation count, so the
//! cut run is the shorter run to the bit (`tests/ga_determinism.rs`); the 50-generation
//! scenarios cost nothing beyond their 250-generation twins.
//!
//! The seeds of a group run in lockstep, 8 at a time ([`Ga::run_seeds`]): the
//! new chromosomes of all of them are simulated together, filling the vector lanes.

use crate::experiment::studies::study::{seed_outcome, SeedOutcome, StudyProgress};
use crate::experiment::{invalid, studies::synth, Experiment, ExperimentError, LoadedExperiment};
use crate::identify::Identification;
use crate::mechanism::AnyRig;
use crate::solve::ga::{Ga, GaResult, Initial};
use rayon::prelude::*;
use std::time::Instant;

/// An experiment with its rig and its identification problem.
pub type Loaded = (LoadedExperiment, AnyRig, Identification);

/// `exp` with its rig and its problem ([`synth::problem_for`]: after the resource checks).
pub(crate) fn load(exp: LoadedExperiment) -> Result<Loaded, ExperimentError> {
    let (rig, problem) = synth::problem_for(&exp)?;
    Ok((exp, rig, problem))
}

/// The robustness runs of one scenario, and the wall time spent on them (s; 0 for a
/// scenario whose runs were cut from another's).
pub(crate) type ScenarioRobustness = (Vec<SeedOutcome>, f64);

/// What a robustness run is a function of, besides the seed, the generation count and
/// the rig (compared on its own): the file's own seed, names, notes, the paper's numbers
/// and the rig overrides (which act through the rig) do not enter.
fn prefix_key(exp: &Experiment) -> Experiment {
    let mut key = Experiment {
        name: String::new(),
        description: String::new(),
        rig_set: Vec::new(),
        seed: 0,
        paper: None,
        notes: Vec::new(),
        meta: None,
        ..exp.clone()
    };
    key.ga.generations = 0;
    key
}

/// For each scenario, the index of the scenario whose runs it takes: the one with the
/// most generations among those with its key and rig (the first on ties).
fn leaders(loaded: &[&Loaded]) -> Vec<usize> {
    let keys: Vec<Experiment> = loaded.iter().map(|l| prefix_key(&l.0.experiment)).collect();
    let gens = |j: usize| loaded[j].0.experiment.ga.generations;
    (0..loaded.len())
        .map(|i| {
            (0..loaded.len())
                .filter(|&j| keys[j] == keys[i] && loaded[j].1 == loaded[i].1)
                .fold(i, |best, j| if gens(j) > gens(best) { j } else { best })
        })
        .collect()
}

/// Seeds 0..seeds of every scenario of `loaded`, in order. Each group of scenarios that
/// share runs is run once (parallel over seeds); `progress` hears of every scenario's
/// seed.
pub fn robustness(
    loaded: &[&Loaded],
    seeds: u64,
    progress: &dyn StudyProgress,
) -> Result<Vec<ScenarioRobustness>, ExperimentError> {
    let leader = leaders(loaded);
    let mut out: Vec<Option<ScenarioRobustness>> = vec![None; loaded.len()];
    let groups: Vec<usize> = (0..loaded.len()).filter(|&g| leader[g] == g).collect();
    for (k, &g) in groups.iter().enumerate() {
        let members: Vec<usize> = (0..loaded.len()).filter(|&i| leader[i] == g).collect();
        let names: Vec<&str> = members
            .iter()
            .map(|&i| loaded[i].0.experiment.name.as_str())
            .collect();
        progress.scenario(&names.join(" + "), k, groups.len(), seeds);
        let start = Instant::now();
        let runs = ga_runs(&loaded[g].0, &loaded[g].2, seeds, || {
            members.iter().for_each(|_| progress.seed_done())
        })?;
        let wall = start.elapsed().as_secs_f64();
        for &i in &members {
            let outcomes = outcomes(loaded[i], &runs)?;
            out[i] = Some((outcomes, if i == g { wall } else { 0.0 }));
        }
    }
    Ok(out.into_iter().flatten().collect())
}

/// Seeds that run in lockstep ([`Ga::run_seeds`]): enough new chromosomes per
/// generation to fill the vector lanes, and enough groups to keep every thread busy.
const LOCKSTEP: usize = 8;

/// The paper GA of `exp` on `problem` at seeds 0..seeds, in order: groups of
/// [`LOCKSTEP`] seeds in lockstep, the groups in parallel; `done` is called once per
/// seed. Each result is the seed's own run to the bit ([`synth::run_with`]'s GA).
fn ga_runs(
    exp: &LoadedExperiment,
    problem: &Identification,
    seeds: u64,
    done: impl Fn() + Sync,
) -> Result<Vec<GaResult>, ExperimentError> {
    let e = &exp.experiment;
    if e.method() != "ga-paper" {
        return Err(invalid(
            "optimizer.method",
            e.method(),
            "the robustness study runs the paper's GA (ga-paper)",
        ));
    }
    let initial = e
        .initial_chromosomes()
        .map_or(Initial::Random, Initial::Explicit);
    let ga = Ga::new(e.ga.clone());
    let all: Vec<u64> = (0..seeds).collect();
    let groups = all
        .par_chunks(LOCKSTEP)
        .map(|group| {
            let runs = ga.run_seeds(problem, &initial, group)?;
            group.iter().for_each(|_| done());
            Ok(runs)
        })
        .collect::<Result<Vec<_>, ExperimentError>>()?;
    let runs: Vec<GaResult> = groups.into_iter().flatten().collect();
    for r in &runs {
        synth::check_simulated(e, r.best_cost, r.totals.penalised, r.totals.evaluations)?;
    }
    Ok(runs)
}

/// The outcomes of scenario `l` from the (at least as long) runs of its group.
fn outcomes(l: &Loaded, runs: &[GaResult]) -> Result<Vec<SeedOutcome>, ExperimentError> {
    let e = &l.0.experiment;
    if e.reference().is_none() {
        return Err(invalid(
            "design[].reference",
            "none",
            "the robustness study needs the reference design",
        ));
    }
    runs.iter()
        .enumerate()
        .map(|(seed, ga)| {
            let cut = ga.truncated(e.ga.generations).ok_or_else(|| {
                invalid(
                    "ga.generations",
                    e.ga.generations,
                    "longer than the run it is cut from (internal)",
                )
            })?;
            Ok(seed_outcome(seed as u64, e, &cut))
        })
        .collect()
}
