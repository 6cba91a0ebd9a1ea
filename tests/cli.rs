//! Bad input to the command line: one-line error naming the field, exit code 2, nothing
//! written (issues 2 and 3).
use std::path::PathBuf;
use std::process::Command;

mod common;
use common::flexcrank as run;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn check_rejected(args: &[&str], out: &std::path::Path, expect: &str) {
    common::assert_rejected(args, &[expect]);
    assert!(!out.exists(), "{args:?}: output written");
}

#[test]
fn simulate_rejects_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.csv");
    let o = out.to_str().unwrap();
    let rig = "experiments/rigs/paper-rig.toml";
    for (set, expect) in [
        ("rod.lenght=0.3", "rod.lenght: unknown field"),
        (
            "crank.length=-0.05",
            "crank.length = -0.05: must be positive",
        ),
        ("rod.length=0", "rod.length = 0: must be positive"),
        (
            "crank.length=0.4",
            "crank.length = 0.4: must be smaller than rod.length",
        ),
        (
            "drive.omega=nan",
            "drive.omega = NaN: must be a finite number",
        ),
        ("rod.lateral_modes=0", "rod.lateral_modes = 0"),
        (
            "simulation.t_end=0",
            "simulation.t_end = 0: must be positive",
        ),
        (
            "simulation.samples=1",
            "simulation.samples = 1: must be at least 2",
        ),
        ("rod.axial=maybe", "rod.axial"),
        ("nodot", "expected KEY=VALUE"),
    ] {
        check_rejected(&["simulate", rig, "--set", set, "--out", o], &out, expect);
    }
    check_rejected(
        &["simulate", "no/such/rig.toml", "--out", o],
        &out,
        "no/such/rig.toml",
    );
}

#[test]
fn simulate_writes_the_contracted_columns() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("w.csv");
    let (code, err) = run(&[
        "simulate",
        "experiments/rigs/paper-rig.toml",
        "--set",
        "simulation.samples=11",
        "--set",
        // h = 2e-4 s: h x omega_max = 1.7 (3 modes, omega_max = 8520 rad/s), inside
        // 0.9 x Numerov's stability limit sqrt(6) (issue 9)
        "simulation.substeps=50",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&out).unwrap();
    let header = text.lines().next().unwrap();
    assert!(
        header.starts_with("t,theta1,theta2,x,w_mid,q1,q2,"),
        "{header}"
    );
    assert!(header.contains("lambda1") && header.contains("drive_torque"));
    assert_eq!(text.lines().count(), 12);
    // without --out the CSV goes to stdout
    let o = Command::new(env!("CARGO_BIN_EXE_flexcrank"))
        .args([
            "simulate",
            "experiments/rigs/paper-rig.toml",
            "--set",
            "simulation.samples=11",
            "--set",
            "simulation.substeps=50",
        ])
        .current_dir(root())
        .output()
        .unwrap();
    assert_eq!(String::from_utf8(o.stdout).unwrap(), text);
}

#[test]
fn synth_rejects_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("results");
    let o = out.to_str().unwrap();
    let exp = "experiments/paper/reduced-10x50.toml";
    for (set, expect) in [
        (
            "bounds_mm.l1=[55.0, 45.0]",
            "bounds_mm.l1 = [55, 45]: the lower bound must be smaller than the upper bound",
        ),
        (
            "population.chromosomes_mm=[[50.0, 350.0]]",
            "needs at least 2 chromosomes",
        ),
        (
            "bounds_mm.l2=[346.0, 355.0]",
            "C2) l2 = 345.6: lies outside bounds_mm.l2",
        ),
        (
            "ga.crossover_probability=1.5",
            "ga.crossover_probability = 1.5: must lie in [0, 1]",
        ),
        (
            "ga.mutation_probability=-0.1",
            "ga.mutation_probability = -0.1",
        ),
        ("ga.generations=0", "ga.generations = 0"),
        ("ga.mutation_rate=0.3", "ga.mutation_rate: unknown field"),
        ("seeed=3", "seeed"),
        ("rig.rod.width=0", "rig.rod.width = 0: must be positive"),
        (
            "rig.rod.length=0.3",
            "--set rig.rod.length = 0.3: sets rod.length, a design variable",
        ),
    ] {
        check_rejected(&["synth", exp, "--set", set, "--out-dir", o], &out, expect);
    }
}

#[test]
fn report_needs_a_results_folder_and_names_what_is_missing() {
    let tmp = tempfile::tempdir().unwrap();
    let missing = tmp.path().join("none");
    common::assert_rejected(
        &["report", missing.to_str().unwrap()],
        &["must be a results folder"],
    );
    let file = tmp.path().join("a-file");
    std::fs::write(&file, "x").unwrap();
    common::assert_rejected(
        &["report", file.to_str().unwrap()],
        &["must be a results folder"],
    );
    // an empty folder: the index is missing, and nothing is written
    let empty = tmp.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    common::assert_rejected(
        &["report", empty.to_str().unwrap()],
        &["reproduction.json", "cannot be read"],
    );
    assert_eq!(std::fs::read_dir(&empty).unwrap().count(), 0);
    // an index that is not JSON
    std::fs::write(empty.join("reproduction.json"), "{ not json").unwrap();
    common::assert_rejected(&["report", empty.to_str().unwrap()], &["reproduction.json"]);
    assert_eq!(std::fs::read_dir(&empty).unwrap().count(), 1);
}

/// `synth`'s summary line states the number of warnings of the best design's
/// description, at a verified optimum too, with the right singular or plural; it is
/// the length of summary.json's `warnings`.
#[test]
fn synth_line_states_the_warnings_at_a_verified_optimum_too() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("res");
    let (code, err) = run(&[
        "synth",
        "experiments/identify/peer-omega300.toml",
        "--out-dir",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let n = summary["description"]["warnings"]
        .as_array()
        .or_else(|| summary["warnings"].as_array())
        .expect("warnings in summary.json")
        .len();
    let line = err.trim_end().lines().last().unwrap();
    let words = format!("({n} warning{})", if n == 1 { "" } else { "s" });
    assert!(line.contains(&words), "{line:?} lacks {words:?}");
    assert!(n >= 1, "the peer target's fit has a warning: {summary}");
}

/// `[meta]` of a paper scenario is checked wherever its file is read: `synth` with an
/// override that breaks it is refused, as `reproduce` refuses the file; an override of
/// what it describes (a shorter run) drops it from the settings written.
#[test]
fn synth_checks_the_scenario_meta() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("res");
    let o = out.to_str().unwrap();
    for (set, expect) in [
        ("meta.generations=49", "meta.generations = 49"),
        ("meta.population_size=11", "meta.population_size = 11"),
    ] {
        check_rejected(
            &[
                "synth",
                "experiments/paper/reduced-10x50.toml",
                "--set",
                set,
                "--out-dir",
                o,
            ],
            &out,
            expect,
        );
    }
    let (code, err) = run(&[
        "synth",
        "experiments/paper/reduced-10x50.toml",
        "--set",
        "ga.generations=2",
        "--out-dir",
        o,
    ]);
    assert_eq!(code, 0, "{err}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert!(
        summary["settings"]["meta"].is_null(),
        "{}",
        summary["settings"]["meta"]
    );
    assert_eq!(summary["settings"]["ga"]["generations"], 2);
}

/// An argument clap refuses is one line with exit 2, like every other bad input (it
/// was clap's several lines of tip, usage and hint); help and version are unchanged.
#[test]
fn argument_errors_are_one_line_with_exit_2() {
    for args in [
        &[
            "compare",
            "experiments/paper/reduced-10x50.toml",
            "--seeds",
            "-1",
        ][..],
        &[
            "compare",
            "experiments/paper/reduced-10x50.toml",
            "--budget",
            "1e3",
        ],
        &["merge", "--out-dir", "x"],
        &["simulate"],
        &["no-such-command"],
    ] {
        let (code, err) = common::flexcrank(args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(err.starts_with("error: "), "{args:?}: {err}");
    }
    let (code, err) = common::flexcrank(&["merge", "--out-dir", "x"]);
    assert!(
        code == 2 && err.contains("<DIRS>") && err.contains("Usage: flexcrank merge"),
        "{err}"
    );
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_flexcrank"))
        .arg("--help")
        .output()
        .unwrap();
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).lines().count() > 5);
}
