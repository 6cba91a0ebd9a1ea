//! Snapshots of the report's content (issue 8): the [`ReportModel`] at a small budget
//! (2 seeds, 5 generations, a 9 x 7 landscape: seconds) as JSON, and the REPORT.md
//! rendered from it, both under `golden/snapshots/`. The JSON rounds every number to 6
//! significant digits and replaces the figures' data arrays by their lengths (the
//! figures are pinned by their captions and by `report_pipeline`). They pin, among
//! others, the rig table's integrator line (Numerov: steps per sample and step, no
//! tolerances).
//!
//! The model includes the rig-variant study (issue 10) at the same budget: its verdict
//! matrix is part of both snapshots.
//!
//! After an intended change: `make golden`, then review `git diff golden/`.

use flexcrank::experiment::model::ReportModel;
use flexcrank::experiment::studies::study::{reproduce, Silent};
use flexcrank::experiment::verdicts::variants::{self, KnownRuns, VariantBudget, VariantStudy};
use flexcrank::report::{markdown, write_model};
use serde_json::Value;
use std::path::Path;
use std::sync::OnceLock;

mod common;

fn model() -> &'static ReportModel {
    static MODEL: OnceLock<ReportModel> = OnceLock::new();
    MODEL.get_or_init(|| {
        let budget = common::small_budget(2, 5, (9, 7), (2, 60));
        let rep = reproduce(Path::new("experiments/paper"), &budget, &Silent).unwrap();
        let study = small_variant_study(&mut KnownRuns::of(&rep));
        common::model_from_files(&rep, Some(&study))
    })
}

/// The rig-variant study (issue 10) at the snapshot budget: 2 seeds, 5 generations.
fn small_variant_study(known: &mut KnownRuns) -> VariantStudy {
    let vb = VariantBudget {
        seeds: 2,
        max_generations: Some(5),
        claims: common::study_budget().rules.unwrap().claims,
    };
    variants::run(
        Path::new("experiments/paper"),
        Path::new("experiments/variants/rigs"),
        &vb,
        known,
    )
    .unwrap()
    .0
}

/// Numbers to 6 significant digits; long numeric arrays (figure data) to their length.
fn tidy(v: Value) -> Value {
    match v {
        Value::Number(n) if !n.is_i64() && !n.is_u64() => {
            let x = n.as_f64().unwrap_or(f64::NAN);
            Value::String(format!("{x:.5e}"))
        }
        Value::Array(a) if a.len() > 16 && a.iter().all(|x| x.is_number() || x.is_array()) => {
            Value::String(format!("[{} values]", a.len()))
        }
        Value::Array(a) => Value::Array(a.into_iter().map(tidy).collect()),
        Value::Object(o) => Value::Object(o.into_iter().map(|(k, v)| (k, tidy(v))).collect()),
        other => other,
    }
}

#[test]
fn report_model_snapshot() {
    let json = tidy(serde_json::to_value(model()).unwrap());
    golden!(
        "report_model_small",
        serde_json::to_string_pretty(&json).unwrap()
    );
}

#[test]
fn report_markdown_snapshot_and_integrator_line() {
    let tmp = tempfile::tempdir().unwrap();
    let files = write_model(tmp.path(), model()).unwrap();
    let text = std::fs::read_to_string(&files.report).unwrap();
    let sim = text
        .lines()
        .find(|l| l.starts_with("| Simulation |"))
        .expect("rig table has a Simulation row");
    assert!(
        sim.contains("integrator numerov (") && sim.contains("step per sample"),
        "{sim}"
    );
    assert!(!sim.contains("rtol"), "Numerov ignores tolerances: {sim}");
    // The claims part of the model is claims.json.
    assert_eq!(
        std::fs::read(&files.claims).unwrap(),
        serde_json::to_vec_pretty(&model().claims).unwrap()
    );
    // No word of the project's own bookkeeping, with the variants' texts in it too.
    for bad in ["issue ", "Issue ", ".rs", "::", "src/", "1 threads"] {
        assert!(!text.contains(bad), "REPORT.md contains {bad:?}");
    }
    golden!("report_markdown_small", text);
}

#[test]
fn the_template_renders_the_same_bytes_twice() {
    let a = markdown::render(model(), &[]).unwrap();
    let b = markdown::render(model(), &[]).unwrap();
    assert_eq!(a, b);
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let p = e.unwrap().path();
        let dest = to.join(p.file_name().unwrap());
        if p.is_dir() {
            copy_dir(&p, &dest);
        } else {
            std::fs::copy(&p, &dest).unwrap();
        }
    }
}

/// A new scenario is a new file: it appears in the report with no code change; its
/// `[meta]` is checked against the file.
#[test]
fn a_new_scenario_file_appears_in_the_report_and_bad_meta_is_an_error() {
    let tmp = tempfile::tempdir().unwrap();
    copy_dir(Path::new("experiments"), &tmp.path().join("experiments"));
    let variants = tmp.path().join("experiments/paper/variants");
    let text = std::fs::read_to_string(variants.join("enlarged30-10x50.toml")).unwrap();
    let new = text.replace(
        "name = \"enlarged30-10x50\"",
        "name = \"enlarged30-10x50-seed99\"",
    );
    let new = new.replace("seed = 5", "seed = 99");
    std::fs::write(variants.join("enlarged30-10x50-seed99.toml"), &new).unwrap();
    let budget = flexcrank::experiment::studies::study::Budget {
        identification: None,
        ..common::small_budget(1, 2, (3, 3), (2, 60))
    };
    let dir = tmp.path().join("experiments/paper");
    let rep = reproduce(&dir, &budget, &Silent).unwrap();
    assert_eq!(rep.scenarios.len(), 13);
    let report = markdown::render(&common::model_from_files(&rep, None), &[]).unwrap();
    assert!(report
        .contains("| enlarged30-10x50-seed99 | [30, 80] x [300, 400] | 10 (Table II) | 2 | 99 |"));

    // A field [meta] does not know, and a population size that is not the file's.
    let bad = new.replace("[meta]", "[meta]\ncolour = \"red\"");
    std::fs::write(variants.join("enlarged30-10x50-seed99.toml"), &bad).unwrap();
    let err = reproduce(&dir, &budget, &Silent).unwrap_err().to_string();
    assert!(err.contains("colour"), "{err}");
    let bad = new.replace("population_size = 10", "population_size = 20");
    std::fs::write(variants.join("enlarged30-10x50-seed99.toml"), &bad).unwrap();
    let err = reproduce(&dir, &budget, &Silent).unwrap_err().to_string();
    assert!(err.contains("meta.population_size = 20"), "{err}");
}

/// The verdict matrix is the same for 1 and 2 worker threads, and the same whether the
/// preset's runs are shared with the main study or run again; it covers every claim row
/// of sec. 5 on the paper families and every variant file, and its figure is in the model.
#[test]
fn verdict_matrix_is_thread_independent_and_complete() {
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| small_variant_study(&mut KnownRuns::default()));
    let m = model();
    let vs = m.variants.as_ref().expect("the study is in the model");
    assert_eq!(vs.shared.first().map(String::as_str), Some("preset"));
    assert!(
        !one.shared.contains(&"preset".to_string()),
        "{:?}",
        one.shared
    );
    let unshared = |s: &VariantStudy| VariantStudy {
        shared: Vec::new(),
        ..s.clone()
    };
    assert_eq!(unshared(&one), unshared(vs));
    let files = std::fs::read_dir("experiments/variants/rigs")
        .unwrap()
        .count();
    assert_eq!(vs.variants.len(), files);
    assert_eq!(vs.variants[0].name, "preset");
    assert!(vs.variants[0].set.is_empty());
    assert_eq!(vs.scenarios.len(), 8, "{:?}", vs.scenarios);
    let ids: Vec<&str> = vs.rows.iter().map(|r| r.id.as_str()).collect();
    assert_eq!(ids, ["C1", "C2", "C3", "C4", "C5"]);
    assert!(vs.rows.iter().all(|r| r.cells.len() == files));
    // Column 0 re-runs the preset at the same seeds and budget as sec. 5: same verdicts.
    for r in &vs.rows {
        let c = m
            .claims
            .claims
            .iter()
            .find(|c| c.id == r.id && c.family == r.family);
        assert_eq!(Some(r.cells[0].verdict), c.map(|c| c.verdict), "{}", r.id);
    }
    assert!(m
        .figures
        .iter()
        .any(|f| f.name == "fig_variants_verdicts.png"));
}

/// The sentence names exactly the variants whose verdict differs from the preset's.
#[test]
fn sentence_names_the_assumptions_that_flip_a_claim() {
    use flexcrank::experiment::verdicts::claims::Verdict;
    use flexcrank::experiment::verdicts::variants::{sentence, RigVariant, VariantCell};
    let v = |n: &str| RigVariant {
        name: n.into(),
        changes: String::new(),
        why: String::new(),
        set: vec![],
    };
    let c = |verdict| VariantCell {
        verdict,
        statistic: String::new(),
    };
    let vs = [v("preset"), v("a"), v("b"), v("c")];
    let same = [
        c(Verdict::Holds),
        c(Verdict::Holds),
        c(Verdict::Holds),
        c(Verdict::Holds),
    ];
    assert!(sentence("C1", &vs, &same).contains("under every variant"));
    let mixed = [
        c(Verdict::Holds),
        c(Verdict::DoesNotHold),
        c(Verdict::Holds),
        c(Verdict::DoesNotHold),
    ];
    assert_eq!(
        sentence("C1", &vs, &mixed),
        "C1 holds under preset; a, c flip it to \"does not hold\"."
    );
}

/// A variant that sets an unknown rig key is an error naming the variant and the key.
#[test]
fn a_bad_variant_is_an_error_naming_it() {
    let tmp = tempfile::tempdir().unwrap();
    copy_dir(Path::new("experiments/variants/rigs"), tmp.path());
    std::fs::write(
        tmp.path().join("99-bad.toml"),
        "name = \"bad\"\nchanges = \"x\"\nwhy = \"y\"\nset = [\"rod.colour=3\"]\n",
    )
    .unwrap();
    let vb = VariantBudget {
        seeds: 1,
        max_generations: Some(1),
        claims: common::study_budget().rules.unwrap().claims,
    };
    let err = variants::run(
        Path::new("experiments/paper"),
        tmp.path(),
        &vb,
        &mut KnownRuns::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("bad") && err.contains("colour"), "{err}");
}
