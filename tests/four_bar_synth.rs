//! Synthesis of the flexible four-bar through the one pipeline (`experiments/four-bar/`):
//! least squares recovers every length of a noise-free simulated target to 1e-6
//! relative, at a verified optimum whose intervals contain the truth; the paper's GA
//! and every registry method run on it; results are the same bytes for 1, 2 and 8
//! threads and for merged shards; bad input is one line naming the field, exit 2.

use flexcrank::experiment::compare::{self, Comparison, Plan};
use flexcrank::experiment::studies::synth;
use flexcrank::experiment::LoadedExperiment;
use flexcrank::solve::ga::NoopObserver;
use std::path::PathBuf;

mod common;
use common::assert_rejected;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn file(name: &str) -> PathBuf {
    root().join("experiments/four-bar").join(name)
}

/// A cheaper rig for the byte-identity runs: a quarter revolution, 301 samples, the
/// experiments' model (the validated coupler without its axial field, on the reduced
/// equations).
const SHORT: &str = r#"rig_set=["simulation.t_end=0.03", "simulation.samples=301", "coupler.axial=false", "simulation.formulation=reduced", "simulation.integrator=numerov", "simulation.substeps=1"]"#;

fn load(name: &str, set: &[&str]) -> LoadedExperiment {
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    LoadedExperiment::load(&file(name), &set).unwrap()
}

#[test]
fn every_four_bar_file_recovers_its_lengths_at_a_verified_optimum() {
    let mut names: Vec<String> = std::fs::read_dir(root().join("experiments/four-bar"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".toml"))
        .collect();
    names.sort();
    assert!(names.len() >= 5, "{names:?}");
    for name in &names {
        let exp = load(name, &[]);
        assert_eq!(
            exp.experiment
                .target
                .as_ref()
                .unwrap()
                .columns
                .as_ref()
                .map(Vec::len),
            Some(2)
        );
        let (rig, problem) = synth::problem_for(&exp).unwrap();
        assert_eq!(rig.mechanism(), "four-bar", "{name}");
        let r =
            synth::run_with(&exp, &rig, &problem, exp.experiment.seed, &mut NoopObserver).unwrap();
        let d =
            flexcrank::experiment::studies::describe::describe(&problem, r.best(), r.solution.cost);
        let summary = flexcrank::experiment::results::output::Summary::new(&exp.experiment, &r, d);
        let json = serde_json::to_value(&summary).unwrap();
        assert_eq!(json["at_optimum"], true, "{name}: {json}");
        assert_eq!(json["warnings"].as_array().unwrap().len(), 0, "{name}");
        for (p, d) in json["parameters"]
            .as_array()
            .unwrap()
            .iter()
            .zip(&exp.experiment.design)
        {
            let truth = d.reference.unwrap();
            let value = p["value"].as_f64().unwrap();
            assert!(
                ((value - truth) / truth).abs() < 1e-6,
                "{name}: {} = {value}, truth {truth}",
                d.key
            );
            let ci = p["ci95"].as_array().unwrap();
            let (lo, hi) = (ci[0].as_f64().unwrap(), ci[1].as_f64().unwrap());
            assert!(
                lo <= truth && truth <= hi,
                "{name}: {} ci95 [{lo}, {hi}] excludes {truth}",
                d.key
            );
        }
    }
}

/// The paper's GA on the four-bar: a short run, the same bytes on 1, 2 and 8 threads.
#[test]
fn paper_ga_on_the_four_bar_is_the_same_for_any_thread_count() {
    let exp = load(
        "lengths-reduced.toml",
        &[SHORT, "optimizer.method=\"ga-paper\"", "ga.generations=4"],
    );
    let run = |threads| {
        common::on_threads(threads, || {
            let (rig, problem) = synth::problem_for(&exp).unwrap();
            let r = synth::run_with(&exp, &rig, &problem, 5, &mut NoopObserver).unwrap();
            assert!(r.solution.ga.is_some());
            (
                r.solution.x.clone(),
                r.solution.cost.to_bits(),
                r.solution.evaluations,
            )
        })
    };
    let one = run(1);
    assert!(one.1 != 0 && f64::from_bits(one.1).is_finite());
    assert_eq!(run(2), one);
    assert_eq!(run(8), one);
}

fn compared(threads: usize, exp: &LoadedExperiment, shard: Option<&str>) -> Comparison {
    let plan = Plan::new(None, 16, 2, shard).unwrap();
    common::on_threads(threads, || compare::run(exp, &plan).unwrap().0)
}

/// Every registry method on four-bar instances: the same bytes for 1, 2 and 8 threads,
/// and merged shards give the bytes of one run.
#[test]
fn four_bar_comparison_is_deterministic_and_shards_merge_to_the_same_bytes() {
    let exp = load("lengths-reduced.toml", &[SHORT]);
    let one = compared(1, &exp, None);
    let methods: std::collections::BTreeSet<&str> =
        one.runs.iter().map(|r| r.method.as_str()).collect();
    assert_eq!(
        methods.len(),
        flexcrank::solve::METHODS.len(),
        "{methods:?}"
    );
    let bytes = |c: &Comparison| [c.runs_csv(), c.trace_csv(), c.summary_json()];
    let reference = bytes(&one);
    assert!(
        bytes(&compared(2, &exp, None)) == reference,
        "2 threads differ"
    );
    assert!(
        bytes(&compared(8, &exp, None)) == reference,
        "8 threads differ"
    );
    let dir = tempfile::tempdir().unwrap();
    let [a, b, single, merged] = ["a", "b", "single", "merged"].map(|n| dir.path().join(n));
    compared(2, &exp, Some("1/2")).write(&a, None).unwrap();
    compared(1, &exp, Some("2/2")).write(&b, None).unwrap();
    one.write(&single, None).unwrap();
    compare::merge(&[b.as_path(), a.as_path()])
        .unwrap()
        .write(&merged, None)
        .unwrap();
    for f in ["runs.csv", "trace.csv", "summary.json", "manifest.json"] {
        let s = std::fs::read(single.join(f)).unwrap();
        let m = std::fs::read(merged.join(f)).unwrap();
        assert!(s == m, "{f}: merged shards differ from one run");
    }
    let header = String::from_utf8(one.runs_csv()).unwrap();
    let header = header.lines().next().unwrap().to_string();
    for key in ["crank.length", "coupler.length", "rocker.length"] {
        assert!(header.contains(key), "{header}");
    }
    assert!(!header.contains("best_l1_mm"), "{header}");
}

/// The reduced four-bar file with `from` replaced by `to`, written beside `dir` (its rig
/// path made absolute).
fn edited(dir: &std::path::Path, from: &str, to: &str) -> PathBuf {
    let text = std::fs::read_to_string(file("lengths-reduced.toml")).unwrap();
    assert!(text.contains(from), "{from}");
    let rig = root().join("experiments/rigs/four-bar.toml");
    let text = text.replace(from, to).replace(
        "\"../rigs/four-bar.toml\"",
        &format!("{:?}", rig.display().to_string()),
    );
    let path = dir.join(format!("edited-{}.toml", from.len()));
    std::fs::write(&path, text).unwrap();
    path
}

/// One line naming the field and the rule, exit 2, nothing written.
#[test]
fn bad_four_bar_synthesis_input_is_one_line_with_exit_2() {
    let out = tempfile::tempdir().unwrap();
    let dir = out.path().join("r");
    let reduced = file("lengths-reduced.toml");
    // the coupler too short for the pivot gap at the reference
    let short = edited(
        out.path(),
        "key = \"coupler.length\"\nbounds = [0.2998, 0.3098]\nreference = 0.3048",
        "key = \"coupler.length\"\nbounds = [0.10, 0.11]\nreference = 0.1048",
    );
    // a design key the four-bar does not have
    let rod = edited(
        out.path(),
        "key = \"coupler.length\"",
        "key = \"rod.length\"",
    );
    let cases: [(&PathBuf, &[&str], &[&str]); 4] = [
        // a reference that cannot turn its crank (l0 + l1 > l2 + l3)
        (
            &reduced,
            &["rig_set=[\"ground.length=0.6\"]"],
            &["crank.length", "cannot turn fully"],
        ),
        // no pivot gap
        (
            &reduced,
            &["rig_set=[\"ground.length=0\"]"],
            &["ground.length = 0", "must be positive"],
        ),
        (&short, &[], &["coupler.length", "must be larger than"]),
        (&rod, &[], &["design[1].key = rod.length"]),
    ];
    for (path, set, words) in cases {
        let mut args = vec!["synth".to_string(), path.display().to_string()];
        for s in set {
            args.push("--set".into());
            args.push(s.to_string());
        }
        args.extend(["--out-dir".into(), dir.display().to_string()]);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        assert_rejected(&args, words);
        assert!(!dir.exists(), "{set:?} wrote {}", dir.display());
    }
}
