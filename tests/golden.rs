//! Golden snapshots (issue 4) under `golden/snapshots/`, reviewed as diffs.
//!
//! If one of these fails after an intended change: run `make golden` to re-mint the
//! snapshots, then review every changed `.snap` file with `git diff golden/` (or
//! `cargo insta review` before blessing) and commit them with the change that moved them.
//! Rounding: lengths to 6 significant digits (0.1 um), errors to 4.
use flexcrank::experiment::studies::study::{self, RobustnessSummary};
use flexcrank::experiment::{studies::runs, studies::synth, LoadedExperiment};
use flexcrank::solve::ga::NoopObserver;
use std::path::PathBuf;

mod common;
use common::{sig, summary_text, PAPER_SCENARIOS, VARIANT_SCENARIOS};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn scenario_files() -> Vec<PathBuf> {
    let dir = root().join("experiments/paper");
    PAPER_SCENARIOS
        .iter()
        .map(|n| dir.join(format!("{n}.toml")))
        .chain(
            VARIANT_SCENARIOS
                .iter()
                .map(|n| dir.join("variants").join(format!("{n}.toml"))),
        )
        .collect()
}

#[test]
fn scenario_summaries() {
    for f in scenario_files() {
        let exp = LoadedExperiment::load(&f, &[]).unwrap();
        let r = synth::run(&exp, exp.experiment.seed, &mut NoopObserver).unwrap();
        let e = &exp.experiment;
        let text = summary_text(e, &r);
        golden!(format!("scenario_{}", e.name), text);
    }
}

#[test]
fn robustness_table_100_seeds() {
    let budget = common::study_budget();
    let mut text = String::from(
        "scenario | seeds | median error (m) | IQR (m) | within 1 mm | median conv. gen. | median evals\n",
    );
    // All 8 at once, as `reproduce` runs them: each x50 scenario's runs are cut from its
    // x250 twin's (experiment::studies::runs). The snapshot was minted with every scenario run on
    // its own (study::run_scenario), so this also checks that the cut runs are the same.
    let loaded: Vec<runs::Loaded> = scenario_files()
        .iter()
        .take(PAPER_SCENARIOS.len())
        .map(|f| {
            let exp = LoadedExperiment::load(f, &[]).unwrap();
            let (rig, problem) = synth::problem_for(&exp).unwrap();
            (exp, rig, problem)
        })
        .collect();
    let all = runs::robustness(
        &loaded.iter().collect::<Vec<_>>(),
        budget.seeds,
        &study::Silent,
    )
    .unwrap();
    for (l, (runs, _)) in loaded.iter().zip(&all) {
        let r = RobustnessSummary::new(runs);
        text.push_str(&format!(
            "{} | {} | {} | [{}, {}] | {:.2} | {} | {}\n",
            l.0.experiment.name,
            r.seeds,
            sig(r.median_error_m, 4),
            sig(r.q1_error_m, 4),
            sig(r.q3_error_m, 4),
            r.success_fraction,
            r.median_convergence_generation,
            r.median_evaluations
        ));
    }
    golden!("robustness_100_seeds", text);
}

#[test]
fn target_response_digest() {
    let exp =
        LoadedExperiment::load(&root().join("experiments/paper/reduced-20x250.toml"), &[]).unwrap();
    let (_, problem) = synth::problem_for(&exp).unwrap();
    let w = &problem.target().values[0];
    let rms = (w.iter().map(|x| x * x).sum::<f64>() / w.len() as f64).sqrt();
    let (imax, wmax) =
        w.iter().enumerate().fold(
            (0, 0.0f64),
            |a, (i, &v)| if v.abs() > a.1.abs() { (i, v) } else { a },
        );
    // FNV-1a over the values rounded to 9 significant digits
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for v in w {
        for b in sig(*v, 9).bytes() {
            hash = (hash ^ b as u64).wrapping_mul(0x100_0000_01b3);
        }
    }
    let times = problem.times();
    let text = format!(
        "samples: {}\nrms_m: {}\nmax_abs_m: {} at t = {} s\nw(0.025 s): {}\nw(0.05 s): {}\nw(0.1 s): {}\nfnv1a_9sig: {hash:016x}\n",
        w.len(),
        sig(rms, 6),
        sig(wmax, 6),
        times[imax],
        sig(w[250], 6),
        sig(w[500], 6),
        sig(w[1000], 6),
    );
    golden!("target_digest", text);
}
