//! Snapshots of the report's content (issue 8): the [`ReportModel`] at a small budget
//! (2 seeds, 5 generations, a 9 x 7 landscape: seconds) as JSON, and the REPORT.md
//! rendered from it, both under `golden/snapshots/`. The JSON rounds every number to 6
//! significant digits and replaces the figures' data arrays by their lengths (the
//! figures are pinned by their captions and by `report_pipeline`). They pin, among
//! others, the rig table's integrator line (Numerov: steps per sample and step, no
//! tolerances).
//!
//! After an intended change: `make golden`, then review `git diff golden/`.

use flexcrank::experiment::model::ReportModel;
use flexcrank::experiment::study::{reproduce, Budget, CompareBudget, Silent};
use flexcrank::report::{markdown, write_model};
use serde_json::Value;
use std::path::Path;
use std::sync::OnceLock;

mod common;

fn model() -> &'static ReportModel {
    static MODEL: OnceLock<ReportModel> = OnceLock::new();
    MODEL.get_or_init(|| {
        let budget = Budget {
            seeds: 2,
            max_generations: Some(5),
            landscape: (9, 7),
            compare: CompareBudget {
                seeds: 2,
                budget: 60,
            },
        };
        let rep = reproduce(Path::new("experiments/paper"), &budget, &Silent).unwrap();
        ReportModel::new(&rep)
    })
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
    let files = write_model(tmp.path(), model(), None).unwrap();
    let text = std::fs::read_to_string(&files.report).unwrap();
    let sim = text
        .lines()
        .find(|l| l.starts_with("| Simulation |"))
        .expect("rig table has a Simulation row");
    assert!(
        sim.contains("integrator numerov (") && sim.contains("steps per sample"),
        "{sim}"
    );
    assert!(!sim.contains("rtol"), "Numerov ignores tolerances: {sim}");
    // The claims part of the model is claims.json.
    assert_eq!(
        std::fs::read(&files.claims).unwrap(),
        serde_json::to_vec_pretty(&model().claims).unwrap()
    );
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
    let budget = Budget {
        seeds: 1,
        max_generations: Some(2),
        landscape: (3, 3),
        compare: CompareBudget {
            seeds: 2,
            budget: 60,
        },
    };
    let dir = tmp.path().join("experiments/paper");
    let rep = reproduce(&dir, &budget, &Silent).unwrap();
    assert_eq!(rep.scenarios.len(), 13);
    let report = markdown::render(&ReportModel::new(&rep), &[]).unwrap();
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
