//! Issue 12: `[[design]]` and `[target]` in experiment files; CSV targets; bad input
//! (one line naming the field, the value and the rule).
mod common;
use flexcrank::experiment::file::spec;
use flexcrank::experiment::{Experiment, LoadedExperiment};
use flexcrank::identify::lsq::{levenberg_marquardt, LmOptions};
use std::path::Path;

/// The paper-only fields, given only without `[[design]]` tables (refused with them).
const PAPER_FIELDS: &str = r#"reference_mm = [50.0, 350.0]
[bounds_mm]
l1 = [45.0, 55.0]
l2 = [345.0, 355.0]
[population]
kind = "random"
"#;

/// An experiment file with the given `[[design]]` / `[target]` text (rig: paper-rig).
fn experiment_text(extra: &str) -> String {
    format!(
        r#"name = "identify-test"
rig = "{rig}"
seed = 1
{paper}
{extra}
"#,
        rig = common::rig_path("paper-rig.toml").display(),
        paper = if extra.contains("[[design]]") {
            ""
        } else {
            PAPER_FIELDS
        }
    )
}

use common::LENGTHS_DESIGN as LENGTHS;

fn write_experiment(dir: &Path, extra: &str) -> LoadedExperiment {
    let path = dir.join("exp.toml");
    std::fs::write(&path, experiment_text(extra)).unwrap();
    LoadedExperiment::load(&path, &[]).unwrap()
}

/// The engine's own w_mid at the reference as `t,w_mid` (shortest round-trip decimals).
fn write_engine_csv(
    path: &Path,
    rows: std::ops::Range<usize>,
    time_shift: f64,
    nan_at: Option<usize>,
) {
    let rig = common::rig("paper-rig.toml", &[]);
    let sim = flexcrank::mechanism::Simulator::new(&rig);
    let w = sim.response().unwrap().w_mid;
    let mut text = String::from("t,w_mid\n");
    for i in rows {
        let v = if nan_at == Some(i) { f64::NAN } else { w[i] };
        text.push_str(&format!("{},{}\n", sim.times[i] + time_shift, v));
    }
    std::fs::write(path, text).unwrap();
}

#[test]
fn the_paper_form_becomes_two_design_tables_on_read() {
    let exp = Experiment::from_toml_str(&experiment_text(""), &[]).unwrap();
    assert!(exp.target.is_none());
    assert_eq!(
        exp.design.len(),
        2,
        "the paper's l1 and l2 as [[design]] tables"
    );
    let d = spec::designs(&exp);
    assert_eq!(d.len(), 2);
    assert_eq!(
        (d[0].key.as_str(), d[1].key.as_str()),
        ("crank.length", "rod.length")
    );
    assert_eq!(d[0].reference, Some(0.050));
    assert!(exp.is_paper_design());
}

#[test]
fn csv_target_equal_to_the_engine_output_gives_the_simulated_result_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    write_engine_csv(&dir.path().join("engine.csv"), 0..1001, 0.0, None);
    let sim = write_experiment(
        dir.path(),
        &format!("{LENGTHS}\n[target]\nkind = \"simulated\"\n"),
    );
    let csv = write_experiment(
        dir.path(),
        &format!("{LENGTHS}\n[target]\nkind = \"csv\"\npath = \"engine.csv\"\n"),
    );
    let (_, ps) = spec::build(&sim).unwrap();
    let (_, pc) = spec::build(&csv).unwrap();
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&ps.target().values[0]), bits(&pc.target().values[0]));
    let start = [0.0458, 0.3544];
    let a = levenberg_marquardt(&ps, &start, &LmOptions::default()).unwrap();
    let b = levenberg_marquardt(&pc, &start, &LmOptions::default()).unwrap();
    assert_eq!(bits(&a.x), bits(&b.x));
    assert_eq!(a.cost.to_bits(), b.cost.to_bits());
}

#[test]
fn csv_times_within_the_tolerance_are_accepted() {
    let dir = tempfile::tempdir().unwrap();
    write_engine_csv(&dir.path().join("engine.csv"), 0..1001, 5e-10, None);
    let exp = write_experiment(
        dir.path(),
        &format!("{LENGTHS}\n[target]\nkind = \"csv\"\npath = \"engine.csv\"\n"),
    );
    assert!(spec::build(&exp).is_ok());
}

#[test]
fn several_columns_are_scaled_by_their_rms() {
    let dir = tempfile::tempdir().unwrap();
    let exp = write_experiment(
        dir.path(),
        &format!("{LENGTHS}\n[target]\ncolumns = [\"w_mid\", \"dx\"]\n"),
    );
    let (_, p) = spec::build(&exp).unwrap();
    let t = p.target();
    for (w, v) in p.weights().iter().zip(&t.values) {
        let rms = flexcrank::identify::target::rms(v);
        assert_eq!(w.to_bits(), (1.0 / rms).to_bits());
    }
    let fit = levenberg_marquardt(&p, &[0.0541, 0.3456], &LmOptions::default()).unwrap();
    assert!(
        (fit.x[0] / 0.050 - 1.0).abs() < 1e-6 && (fit.x[1] / 0.350 - 1.0).abs() < 1e-6,
        "{fit:?}"
    );
    let given = write_experiment(
        dir.path(),
        &format!("{LENGTHS}\n[target]\ncolumns = [\"w_mid\", \"dx\"]\nweights = [1.0, 2.0]\n"),
    );
    assert_eq!(spec::build(&given).unwrap().1.weights(), &[1.0, 2.0]);
}

/// The error of a static (load-time) check.
fn load_error(extra: &str) -> String {
    Experiment::from_toml_str(&experiment_text(extra), &[])
        .unwrap_err()
        .to_string()
}

/// The error of loading the experiment, in a folder holding the engine CSV if asked:
/// the checks that need the rig (keys, columns, CSV) run at load time too.
fn build_error(extra: &str, csv: Option<(std::ops::Range<usize>, f64, Option<usize>)>) -> String {
    let dir = tempfile::tempdir().unwrap();
    if let Some((rows, shift, nan)) = csv {
        write_engine_csv(&dir.path().join("engine.csv"), rows, shift, nan);
    }
    let path = dir.path().join("exp.toml");
    std::fs::write(&path, experiment_text(extra)).unwrap();
    LoadedExperiment::load(&path, &[]).unwrap_err().to_string()
}

fn assert_one_line(msg: &str, parts: &[&str]) {
    assert!(!msg.contains('\n'), "{msg}");
    for p in parts {
        assert!(msg.contains(p), "`{msg}` lacks `{p}`");
    }
}

fn one_design(key: &str, bounds: &str, reference: &str) -> String {
    format!("[[design]]\nkey = \"{key}\"\nbounds = {bounds}\nreference = {reference}\n")
}

#[test]
fn bad_design_tables_are_rejected_with_field_value_and_rule() {
    let e = build_error(&one_design("rod.colour", "[0.1, 0.2]", "0.15"), None);
    assert_one_line(&e, &["design[0].key", "rod.colour", "is not a rig field"]);
    let e = build_error(&one_design("rod.lateral_modes", "[1.0, 4.0]", "2.0"), None);
    assert_one_line(&e, &["design[0].key", "rod.lateral_modes", "real-valued"]);
    let e = build_error(&one_design("rod.stiffening", "[1.0, 4.0]", "2.0"), None);
    assert_one_line(&e, &["design[0].key", "rod.stiffening", "real-valued"]);
    let e = build_error(&one_design("simulation.t_end", "[0.05, 0.2]", "0.1"), None);
    assert_one_line(
        &e,
        &[
            "design[0].key",
            "simulation.t_end",
            "cannot be design variables",
        ],
    );
    let e = load_error(&one_design("crank.length", "[0.045, 0.055]", "0.06"));
    assert_one_line(
        &e,
        &[
            "design[0].reference (crank.length)",
            "0.06",
            "must lie within bounds",
        ],
    );
    let e = load_error(&one_design("crank.length", "[0.055, 0.045]", "0.05"));
    assert_one_line(
        &e,
        &[
            "design[0].bounds (crank.length)",
            "[0.055, 0.045]",
            "lower bound",
        ],
    );
    let e = load_error(&one_design("crank.length", "[0.05, 0.05]", "0.05"));
    assert_one_line(
        &e,
        &["design[0].bounds", "[0.05, 0.05]", "smaller than the upper"],
    );
    let twice = format!(
        "{LENGTHS}{}",
        one_design("rod.length", "[0.3, 0.4]", "0.35")
    );
    assert_one_line(
        &load_error(&twice),
        &["design[2].key", "rod.length", "once"],
    );
    let no_ref = "[[design]]\nkey = \"crank.length\"\nbounds = [0.045, 0.055]\n";
    assert_one_line(
        &load_error(&format!("{no_ref}[target]\nkind = \"simulated\"\n")),
        &["design[0].reference", "simulated"],
    );
}

#[test]
fn bad_targets_are_rejected_with_field_value_and_rule() {
    let csv = |extra: &str| {
        format!("{LENGTHS}\n[target]\nkind = \"csv\"\npath = \"engine.csv\"\n{extra}")
    };
    let e = build_error(&csv(""), None);
    assert_one_line(&e, &["target.path", "engine.csv", "cannot be read"]);
    let e = build_error(&csv(""), Some((0..1000, 0.0, None)));
    assert_one_line(&e, &["target.path", "1000 data rows", "1001 sample times"]);
    let e = build_error(&csv(""), Some((0..1001, 2e-9, None)));
    assert_one_line(
        &e,
        &[
            "line 2, column t",
            "0.000000002",
            "must equal the rig's sample time 0 s within 1e-9 s",
        ],
    );
    let e = build_error(&csv(""), Some((0..1001, 0.0, Some(500))));
    assert_one_line(&e, &["line 502, column w_mid", "NaN", "finite"]);
    let e = build_error(&csv("column = \"x_mid\"\n"), Some((0..1001, 0.0, None)));
    assert_one_line(&e, &["target.column", "x_mid", "output column"]);
    let e = build_error(&csv("column = \"dx\"\n"), Some((0..1001, 0.0, None)));
    assert_one_line(&e, &["target.column", "dx", "is not a column of"]);
    let e = build_error(&csv("time_column = \"time\"\n"), Some((0..1001, 0.0, None)));
    assert_one_line(&e, &["target.time_column", "time", "is not a column of"]);
    let noise = |n: &str| format!("{LENGTHS}\n[target]\n[target.noise]\n{n}\n");
    assert_one_line(
        &load_error(&noise("sigma_m = -1e-5\nseed = 1")),
        &["target.noise.sigma_m", "-0.00001", "zero or positive"],
    );
    assert_one_line(
        &load_error(&noise("sigma_m = 1e-5\nsnr_db = 30.0\nseed = 1")),
        &["target.noise", "exactly one"],
    );
    assert_one_line(
        &load_error(&format!("{LENGTHS}\n[target]\nkind = \"csv\"\n")),
        &["target.path", "none", "csv"],
    );
    assert_one_line(
        &load_error(&format!("{LENGTHS}\n[target]\nweights = [1.0, 2.0]\n")),
        &["target.weights", "one weight per response column (1)"],
    );
    assert_one_line(
        &load_error(&format!(
            "{LENGTHS}\n[target]\ncolumns = [\"w_mid\"]\nweights = [-1.0]\n"
        )),
        &["target.weights", "-1", "positive"],
    );
    // a population given beside kind = "random" (which draws its own) was ignored
    assert_one_line(
        &load_error("chromosomes_mm = [[50.0, 350.0], [51.0, 351.0]]"),
        &["population", "chromosomes_mm", "takes no other field"],
    );
    // a column listed twice would count twice, silently
    assert_one_line(
        &load_error(&format!(
            "{LENGTHS}\n[target]\ncolumns = [\"w_mid\", \"dx\", \"w_mid\"]\n"
        )),
        &["target.columns", "\"w_mid\" twice", "entries 1 and 3"],
    );
}

/// `flexcrank synth` stops on every bad input of issue 12 item 6: exit 2, one line
/// naming the field, the value and the rule, nothing written.
#[test]
fn synth_rejects_bad_identification_input_with_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let csv_target =
        |name: &str| format!("{LENGTHS}\n[target]\nkind = \"csv\"\npath = \"{name}\"\n");
    write_engine_csv(&dir.path().join("short.csv"), 0..1000, 0.0, None);
    write_engine_csv(&dir.path().join("shifted.csv"), 0..1001, 2e-9, None);
    write_engine_csv(&dir.path().join("nan.csv"), 0..1001, 0.0, Some(500));
    for (i, (extra, expect)) in [
        (
            one_design("rod.colour", "[0.1, 0.2]", "0.15"),
            &["design[0].key = rod.colour", "is not a rig field"][..],
        ),
        (
            one_design("rod.lateral_modes", "[1.0, 4.0]", "2.0"),
            &["design[0].key = rod.lateral_modes", "real-valued"],
        ),
        (
            one_design("crank.length", "[0.045, 0.055]", "0.06"),
            &["design[0].reference (crank.length) = 0.06", "within bounds"],
        ),
        (
            csv_target("missing.csv"),
            &["target.path", "missing.csv", "cannot be read"],
        ),
        (
            csv_target("short.csv"),
            &["target.path", "1000 data rows", "1001 sample times"],
        ),
        (
            csv_target("shifted.csv"),
            &["line 2, column t", "0.000000002", "within 1e-9 s"],
        ),
        (
            csv_target("nan.csv"),
            &["line 502, column w_mid", "NaN", "finite"],
        ),
        (
            format!("{LENGTHS}\n[target]\n[target.noise]\nsigma_m = -1.0\nseed = 1\n"),
            &["target.noise.sigma_m = -1", "zero or positive"],
        ),
        (
            format!("{LENGTHS}\n[target]\n[target.noise]\nsnr_db = -1000.0\nseed = 1\n"),
            &["target.noise.snr_db = -1000", "[-20, 120] dB"],
        ),
        (
            format!("{LENGTHS}\n[target]\n[target.noise]\nsnr_db = 121.0\nseed = 1\n"),
            &["target.noise.snr_db = 121", "[-20, 120] dB"],
        ),
        (
            format!("[ga]\npenalty_cost = -5.0\n{LENGTHS}"),
            &["ga.penalty_cost = -5", "finite and positive"],
        ),
        (
            format!("[ga]\npenalty_cost = 0.0\n{LENGTHS}"),
            &["ga.penalty_cost = 0", "finite and positive"],
        ),
    ]
    .iter()
    .enumerate()
    {
        let path = dir.path().join(format!("bad{i}.toml"));
        std::fs::write(&path, experiment_text(extra)).unwrap();
        let out = dir.path().join(format!("out{i}"));
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_flexcrank"))
            .args([
                "synth",
                path.to_str().unwrap(),
                "--out-dir",
                out.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert_one_line(err.trim_end(), expect);
        assert!(!out.exists());
        assert!(
            o.stdout.is_empty(),
            "{}",
            String::from_utf8_lossy(&o.stdout)
        );
    }
}
