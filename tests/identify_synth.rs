//! Issue 12 phase 2: `flexcrank synth` on experiments with `[[design]]` / `[target]` /
//! `[optimizer]`: the GA on the identification path matches the paper path bit for bit,
//! least squares recovers the reference, summary.json holds the uncertainty, bad input
//! exits 2 with one line and writes nothing.
mod common;
use flexcrank::app;
use flexcrank::experiment::LoadedExperiment;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The `[[design]]` rewrite of the paper-form scenario `paper` (its text `text`): SI
/// lengths, the Table I chromosomes as initial values, the paper GA named in
/// `[optimizer]`, the success tolerance `tolerance` (m, as written in the file).
fn design_rewrite(paper: &Path, text: &str, tolerance: &str) -> String {
    let loaded = LoadedExperiment::load(paper, &[]).unwrap();
    let e = &loaded.experiment;
    let mm = |v: f64| v * 1e-3;
    let table1: Vec<[f64; 2]> = e.chromosomes_mm().unwrap();
    let b = e.bounds_mm();
    let r = e.reference_mm();
    let mut design = String::new();
    for (j, key) in ["crank.length", "rod.length"].iter().enumerate() {
        let initial: Vec<String> = table1.iter().map(|c| format!("{:?}", mm(c[j]))).collect();
        design += &format!(
            "[[design]]\nkey = \"{key}\"\nbounds = [{:?}, {:?}]\nreference = {:?}\ndisplay_unit = \"mm\"\ndisplay_scale = 1000.0\ntolerance = {tolerance}\ninitial = [{}]\n\n",
            mm(b[j][0]),
            mm(b[j][1]),
            mm(r[j]),
            initial.join(", ")
        );
    }
    // Drop the paper's three fields (the reference line, the [bounds_mm] and
    // [population] tables) and keep everything else, notes included.
    let reference_line = text
        .lines()
        .find(|l| l.starts_with("reference_mm"))
        .unwrap();
    let kept = text.replacen(&format!("{reference_line}\n"), "", 1);
    let start = kept.find("[bounds_mm]").unwrap();
    let end = kept.find("[ga]").unwrap();
    format!(
        "{}{design}[optimizer]\nmethod = \"ga-paper\"\n\n{}",
        &kept[..start],
        &kept[end..]
    )
}

/// A paper scenario in the paper's form and the same scenario written with `[[design]]`
/// tables (SI lengths, the Table I chromosomes as initial values, the paper GA named in
/// `[optimizer]`): every result file has the same bytes.
#[test]
fn the_paper_form_and_its_design_rewrite_give_the_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(root().join("experiments/paper/reduced-10x50.toml"))
        .unwrap()
        .replace(
            "rig = \"../rigs/paper-rig.toml\"",
            &format!(
                "rig = {:?}",
                common::rig_path("paper-rig.toml").display().to_string()
            ),
        );
    let paper = dir.path().join("paper.toml");
    std::fs::write(&paper, &text).unwrap();
    let rewrite_text = design_rewrite(&paper, &text, "0.001");
    let rewrite = dir.path().join("rewrite.toml");
    std::fs::write(&rewrite, &rewrite_text).unwrap();
    let set = vec!["ga.generations=6".to_string()];
    let out = [dir.path().join("a"), dir.path().join("b")];
    for (f, o) in [&paper, &rewrite].iter().zip(&out) {
        app::synth(f, Some(3), &set, Some(o), false).unwrap();
    }
    for name in ["summary.json", "history.csv", "response.csv"] {
        let read = |o: &PathBuf| std::fs::read(o.join(name)).unwrap();
        assert_eq!(read(&out[0]), read(&out[1]), "{name} differs");
    }
    let s = summary(&out[0]);
    assert_eq!(s["method"], "ga-paper");
    assert!(s["best_l1_mm"].as_f64().is_some());
}

/// The success test is the design's tolerance (the paper's form sets 1 mm); the scenarios
/// of one reproduction share one tolerance, and a folder whose files differ is refused
/// before any run, naming the file's scenario, the variable and both values.
#[test]
fn success_follows_the_design_tolerance_and_the_scenarios_share_one() {
    let dir = tempfile::tempdir().unwrap();
    let fix = |t: String| {
        t.replace(
            "rig = \"../rigs/paper-rig.toml\"",
            &format!(
                "rig = {:?}",
                common::rig_path("paper-rig.toml").display().to_string()
            ),
        )
    };
    for f in std::fs::read_dir(root().join("experiments/paper")).unwrap() {
        let p = f.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            let text = fix(std::fs::read_to_string(&p).unwrap());
            std::fs::write(dir.path().join(p.file_name().unwrap()), text).unwrap();
        }
    }
    let paper = dir.path().join("reduced-10x50.toml");
    let text = std::fs::read_to_string(&paper).unwrap();
    let near = [0.0505, 0.3505]; // 0.5 mm from the reference (50, 350) mm
    let e = LoadedExperiment::load(&paper, &[]).unwrap().experiment;
    assert!(e.is_success(&near), "within the paper form's 1 mm");
    let tight = dir.path().join("tight.toml");
    std::fs::write(&tight, design_rewrite(&paper, &text, "0.0002")).unwrap();
    let t = LoadedExperiment::load(&tight, &[]).unwrap().experiment;
    assert_eq!(t.tolerances(), vec![0.0002, 0.0002]);
    assert!(!t.is_success(&near), "0.5 mm is outside a 0.2 mm tolerance");
    assert!(t.is_success(&[0.0501, 0.3499]));
    // the scenario folder with that file in place of the paper-form one
    std::fs::remove_file(&tight).unwrap();
    std::fs::write(&paper, design_rewrite(&paper, &text, "0.0002")).unwrap();
    let e = flexcrank::experiment::studies::study::scenario_files(dir.path())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("reduced-10x50")
            && e.contains("design tolerance (crank.length)")
            && e.contains("0.0002")
            && e.contains("one success tolerance")
            && e.contains("0.001"),
        "{e}"
    );
    assert_eq!(e.lines().count(), 1, "{e}");
}

use common::LENGTHS_DESIGN as LENGTHS;

fn write(dir: &Path, name: &str, body: &str) -> PathBuf {
    let text = format!(
        "name = \"{name}\"\nrig = \"{}\"\nseed = 4\n{body}\n",
        common::rig_path("paper-rig.toml").display()
    );
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn least_squares_synth_recovers_the_reference_and_writes_the_uncertainty() {
    let dir = tempfile::tempdir().unwrap();
    let body = format!("{LENGTHS}\n[optimizer]\nmethod = \"levenberg-marquardt\"\n");
    let exp = write(dir.path(), "lm", &body);
    let out = [dir.path().join("a"), dir.path().join("b")];
    for o in &out {
        let line = app::synth(&exp, None, &[], Some(o), false).unwrap().line();
        assert!(line.contains("levenberg-marquardt"), "{line}");
    }
    let bytes = |o: &PathBuf| std::fs::read(o.join("summary.json")).unwrap();
    assert_eq!(bytes(&out[0]), bytes(&out[1]), "same input, same bytes");
    let s = summary(&out[0]);
    assert_eq!(s["method"], "levenberg-marquardt");
    let p = s["parameters"].as_array().unwrap();
    assert_eq!(p.len(), 2);
    for (q, truth) in p.iter().zip([0.050, 0.350]) {
        let v = q["value"].as_f64().unwrap();
        assert!(((v - truth) / truth).abs() < 1e-6, "{q}");
        assert_eq!(q["reference"].as_f64(), Some(truth));
        assert_eq!(q["ci95"].as_array().unwrap().len(), 2);
    }
    assert_eq!(s["correlation"].as_array().unwrap().len(), 2);
    assert!(s["condition_number"].as_f64().unwrap() >= 1.0);
    assert_eq!(s["at_optimum"], true, "{s}");
    assert!(s["warnings"].as_array().unwrap().is_empty(), "{s}");
    assert!(s["check_evaluations"].as_u64().unwrap() >= 4, "{s}");
    assert!(s["best_l1_mm"].as_f64().is_some() && s["best_l2_mm"].as_f64().is_some());
    let settings = s["settings"].as_object().unwrap();
    for f in ["reference_mm", "bounds_mm", "population"] {
        assert!(!settings.contains_key(f), "{f} not used with [[design]]");
    }
    assert!(!out[0].join("history.csv").exists(), "no generations");
    let response = std::fs::read_to_string(out[0].join("response.csv")).unwrap();
    assert!(response.starts_with("t,target_w_mid,best_w_mid\n"));
}

/// (l1, l2, slider.mass_ratio) with an explicit SI population of 4, 3 generations of the
/// paper's GA (named: the default method of `[[design]]` files is least squares).
const GA_MASS_RATIO: &str = r#"
[[design]]
key = "crank.length"
bounds = [0.045, 0.055]
reference = 0.050
initial = [0.046, 0.049, 0.052, 0.054]
[[design]]
key = "rod.length"
bounds = [0.345, 0.355]
reference = 0.350
initial = [0.346, 0.351, 0.354, 0.349]
[[design]]
key = "slider.mass_ratio"
bounds = [0.3, 0.7]
reference = 0.5
initial = [0.35, 0.45, 0.55, 0.65]
[optimizer]
method = "ga-paper"
[ga]
generations = 3
"#;

#[test]
fn ga_synth_takes_an_explicit_initial_population_in_si_and_three_variables() {
    let dir = tempfile::tempdir().unwrap();
    let body = GA_MASS_RATIO;
    let exp = write(dir.path(), "ga3", body);
    let out = dir.path().join("out");
    app::synth(&exp, Some(2), &[], Some(&out), false).unwrap();
    let s = summary(&out);
    assert_eq!(s["method"], "ga-paper");
    assert_eq!(s["parameters"].as_array().unwrap().len(), 3);
    // Three generations of a population of 4 do not reach the optimum: either the check
    // says so and no interval is written, or every interval contains the truth.
    for q in s["parameters"].as_array().unwrap() {
        if s["at_optimum"] == true {
            let ci = q["ci95"].as_array().unwrap();
            let r = q["reference"].as_f64().unwrap();
            assert!(
                ci[0].as_f64().unwrap() <= r && r <= ci[1].as_f64().unwrap(),
                "{q}"
            );
        } else {
            assert!(q["ci95"].is_null(), "{q}");
        }
    }
    if s["at_optimum"] == false {
        assert!(!s["warnings"].as_array().unwrap().is_empty(), "{s}");
    }
    assert!(s["evaluations"].as_u64().unwrap() <= 4 * 4);
    let history = std::fs::read_to_string(out.join("history.csv")).unwrap();
    assert_eq!(history.lines().count(), 1 + 4, "{history}");
    assert!(history
        .lines()
        .next()
        .unwrap()
        .contains("best_slider.mass_ratio"));
}

#[test]
fn least_squares_budget_caps_the_simulations() {
    let dir = tempfile::tempdir().unwrap();
    let body = format!("{LENGTHS}\n[optimizer]\nmethod = \"levenberg-marquardt\"\nbudget = 8\n");
    let exp = write(dir.path(), "lm-budget", &body);
    let out = dir.path().join("out");
    app::synth(&exp, None, &[], Some(&out), false).unwrap();
    let s = summary(&out);
    assert!(
        s["evaluations"].as_u64().unwrap() <= 8,
        "{}",
        s["evaluations"]
    );
    assert_eq!(s["converged"], false);
}

#[test]
fn bad_optimizer_and_schema_input_exits_2_with_one_line_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let paper = "reference_mm = [50.0, 350.0]\n[bounds_mm]\nl1 = [45.0, 55.0]\nl2 = [345.0, 355.0]\n[population]\nkind = \"random\"\n";
    let cases: Vec<(String, &str)> = vec![
        (
            format!("{LENGTHS}[optimizer]\nmethod = \"simplex\"\n"),
            "optimizer.method = \"simplex\": must be one of least-squares, ga-paper, ga-modern",
        ),
        (
            format!("{LENGTHS}[optimizer]\nmethod = \"ga-paper\"\nbudget = 100\n"),
            "optimizer.budget = 100: is for methods that are not generation-based",
        ),
        (
            format!("{LENGTHS}[optimizer]\nmethod = \"levenberg-marquardt\"\nbudget = 0\n"),
            "optimizer.budget = 0: must be at least 1",
        ),
        (
            format!("reference_mm = [50.0, 350.0]\n{LENGTHS}"),
            "reference_mm = given: is not used with [[design]] tables",
        ),
        (
            "[bounds_mm]\nl1 = [45.0, 55.0]\nl2 = [345.0, 355.0]\n[population]\nkind = \"random\"\n"
                .to_string(),
            "reference_mm = missing: is required when the experiment has no [[design]] tables",
        ),
        (
            format!("{paper}[optimizer]\nmethod = \"pso\"\nbudget = 0\n"),
            "optimizer.budget = 0: must be at least 1",
        ),
        (
            LENGTHS.replace(
                "reference = 0.050\n",
                "reference = 0.050\ninitial = [0.046, 0.05]\n",
            ),
            "design[1].initial = [0 values]: must have as many values as design[0].initial (2)",
        ),
        (
            LENGTHS
                .replace("reference = 0.050\n", "reference = 0.050\ninitial = [0.046, 0.06]\n")
                .replace("reference = 0.350\n", "reference = 0.350\ninitial = [0.35, 0.35]\n"),
            "design[0].initial[1] (crank.length) = 0.06: must be finite and lie in design[0].bounds",
        ),
    ];
    for (i, (body, expect)) in cases.iter().enumerate() {
        let exp = write(dir.path(), &format!("bad{i}"), body);
        let out = dir.path().join(format!("out{i}"));
        let args = [
            "synth",
            exp.to_str().unwrap(),
            "--out-dir",
            out.to_str().unwrap(),
        ];
        common::assert_rejected(&args, &[expect]);
        assert!(!out.exists(), "case {i}: output written");
    }
}

/// The studies as library code: the 30 dB noise row over 20 seeds is the same with 1 and
/// 2 threads, and agrees with the notes' first look (within 1 mm everywhere, spread of
/// l1 tens of um); a peer row at 300 rad/s, nonlinear, 4 modes has |bias| < 0.1 mm.
#[test]
fn studies_are_thread_independent_and_match_the_notes() {
    use flexcrank::experiment::studies::identification;
    let rig = common::rig("paper-rig.toml", &[]);
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                identification::noise_row(&rig, &common::study_lengths(), 30.0, 0, 20).unwrap()
            })
    };
    let (one, two) = (run(1), run(2));
    assert_eq!(one, two);
    assert_eq!(one.within, 20);
    assert!(one.spread[0] > 1e-5 && one.spread[0] < 1e-4, "{one:?}");
    assert!(one.coverage[0] >= 16 && one.coverage[1] >= 16, "{one:?}");
    let peer = common::rig(
        "paper-rig.toml",
        &[
            "drive.omega=300",
            "rod.stiffening=\"nonlinear\"",
            "rod.lateral_modes=4",
        ],
    );
    let row = identification::model_form_row(
        &peer,
        &common::study_lengths(),
        [0.050, 0.350],
        &root().join("golden/peer/w_mid_omega300.csv"),
    )
    .unwrap();
    assert!(row.bias.iter().all(|b| b.abs() < 1e-4), "{row:?}");
    assert_eq!(row.stiffening, "nonlinear");
}

/// Every method of the registry (issue 11) runs from an experiment's `[optimizer]` through
/// `flexcrank synth` on the 2-parameter identification at a small budget: exit 0, the
/// method named in summary.json, at most the budget of simulations, the best design
/// inside the bounds with a finite cost.
#[test]
fn every_registry_method_runs_through_synth_at_a_small_budget() {
    let dir = tempfile::tempdir().unwrap();
    let ga = "[ga]\npopulation_size = 6\ngenerations = 3\n";
    for m in flexcrank::solve::METHODS {
        let budget = if m.name == "ga-paper" {
            String::new()
        } else {
            "budget = 18\n".into()
        };
        let body = format!(
            "{LENGTHS}{ga}[optimizer]\nmethod = \"{}\"\n{budget}",
            m.name
        );
        let exp = write(dir.path(), m.name, &body);
        let out = dir.path().join(format!("out-{}", m.name));
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_flexcrank"))
            .args(["synth", exp.to_str().unwrap(), "--out-dir"])
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(0), "{}: {err}", m.name);
        let s = summary(&out);
        assert_eq!(s["method"], m.name);
        assert!(
            s["evaluations"].as_u64().unwrap() <= 18,
            "{}: {}",
            m.name,
            s["evaluations"]
        );
        assert!(s["best_error"].as_f64().unwrap().is_finite(), "{}", m.name);
        let best = s["best"].as_array().unwrap();
        for (v, (lo, hi)) in best.iter().zip([(0.045, 0.055), (0.345, 0.355)]) {
            let v = v.as_f64().unwrap();
            assert!(
                (lo..=hi).contains(&v),
                "{}: {v} outside [{lo}, {hi}]",
                m.name
            );
        }
    }
}

/// The one LM iteration (solve::lm::Descent) driven two ways on the 30 dB paper problem
/// from the same start: the identification fit (central differences, own stopping rule)
/// and the registry method (forward differences, restarts, a budget) reach the same
/// optimum to 1e-9 m (the standard errors are ~5e-5 and 1e-5 m; measured: 1e-10 m).
#[test]
fn registry_and_identification_lm_reach_the_same_optimum() {
    use flexcrank::identify::lsq::{levenberg_marquardt, LmOptions};
    use flexcrank::solve::{self, Setup, Silent};
    let exp = LoadedExperiment::load(&root().join("experiments/identify/lengths-30db.toml"), &[])
        .unwrap();
    let (_, p) = flexcrank::experiment::file::spec::build(&exp).unwrap();
    let start = vec![0.0485, 0.3519];
    let a = levenberg_marquardt(&p, &start, &LmOptions::default()).unwrap();
    assert!(a.converged && a.evaluations < 40, "{a:?}");
    for budget in [20, 100] {
        let setup = Setup {
            bounds: flexcrank::problem::Problem::bounds(&p).to_vec(),
            initial: vec![start.clone()],
            seed: 1,
            ga: exp.experiment.ga.clone(),
            stop_cost: None,
        };
        let m = solve::method("levenberg-marquardt").unwrap();
        let out = solve::run_method(m, &p, &setup, budget, &mut Silent);
        assert_eq!(out.totals.evaluations, budget, "restarts spend the budget");
        let (x, c) = out.best.unwrap();
        for k in 0..2 {
            assert!(
                (x[k] - a.x[k]).abs() < 1e-9,
                "budget {budget}: {x:?} vs {:?}",
                a.x
            );
        }
        assert!((c / a.cost - 1.0).abs() < 1e-12, "{c:e} vs {:e}", a.cost);
    }
}

/// summary.json of `flexcrank synth` on the identification path, numbers to 6
/// significant digits, long arrays by their length, without `flexcrank_version`, `settings` and
/// `rig` (pinned elsewhere).
fn summary_snapshot_text(dir: &Path) -> String {
    fn tidy(v: serde_json::Value) -> serde_json::Value {
        use serde_json::Value;
        match v {
            Value::Number(n) if !n.is_i64() && !n.is_u64() => {
                Value::String(format!("{:.5e}", n.as_f64().unwrap_or(f64::NAN)))
            }
            Value::Array(a) if a.len() > 16 => Value::String(format!("[{} values]", a.len())),
            Value::Array(a) => Value::Array(a.into_iter().map(tidy).collect()),
            Value::Object(o) => Value::Object(o.into_iter().map(|(k, v)| (k, tidy(v))).collect()),
            other => other,
        }
    }
    let mut s = summary(dir);
    let o = s.as_object_mut().unwrap();
    for k in ["flexcrank_version", "settings", "rig"] {
        assert!(o.remove(k).is_some(), "summary.json has {k}");
    }
    serde_json::to_string_pretty(&tidy(s)).unwrap()
}

/// Snapshots of the new summaries at a small budget (issue 12, "Tests that can fail"):
/// least squares on the 30 dB paper problem, and the paper GA (4 chromosomes, 3
/// generations) on (l1, l2, slider.mass_ratio).
#[test]
fn synth_summary_snapshots_at_a_small_budget() {
    let dir = tempfile::tempdir().unwrap();
    let lm = format!(
        "{LENGTHS}\n[target]\nkind = \"simulated\"\n[target.noise]\nsnr_db = 30.0\nseed = 7\n[optimizer]\nmethod = \"levenberg-marquardt\"\nbudget = 60\n"
    );
    for (name, body) in [("lm-30db", lm.as_str()), ("ga-mass-ratio", GA_MASS_RATIO)] {
        let exp = write(dir.path(), name, body);
        let out = dir.path().join(name);
        app::synth(&exp, Some(2), &[], Some(&out), false).unwrap();
        let text = summary_snapshot_text(&out);
        golden!(format!("identify_synth_{name}_summary"), text);
    }
}
