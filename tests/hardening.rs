//! Issue 9: every reproducer of the hardening issue as a named regression test, run on
//! the real binary where the exit code matters. Bad input: exit 2, one line naming the
//! field (as the user wrote it), the value in short form and the rule, nothing written.
use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::flexcrank as run;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

const RIG: &str = "experiments/rigs/paper-rig.toml";
const SIMEON: &str = "experiments/rigs/simeon.toml";
const EXP: &str = "experiments/paper/enlarged-10x50.toml";

/// Exit 2, one line containing every `expect`, nothing in `dir`.
fn rejected(args: &[&str], dir: &Path, expect: &[&str]) {
    common::assert_rejected(args, expect);
    let left: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .collect();
    assert!(left.is_empty(), "{args:?}: left {left:?}");
}

fn simulate_rejected(set: &str, expect: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.csv");
    rejected(
        &[
            "simulate",
            RIG,
            "--set",
            set,
            "--out",
            out.to_str().unwrap(),
        ],
        dir.path(),
        expect,
    );
}

fn synth_rejected(exp: &str, set: &str, expect: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("res");
    rejected(
        &[
            "synth",
            exp,
            "--set",
            set,
            "--out-dir",
            out.to_str().unwrap(),
        ],
        dir.path(),
        expect,
    );
}

// 1. panics
/// A value of the wrong type is named in plain words, not by the Rust type the file
/// reader expects ("f64", "usize").
#[test]
fn wrong_types_are_named_in_plain_words() {
    for (set, expect) in [
        ("rod.length=abc", "expected a number"),
        (
            "rod.lateral_modes=1.5",
            "expected a whole number (0 or more)",
        ),
        (
            "rod.lateral_modes=-1",
            "expected a whole number (0 or more)",
        ),
    ] {
        simulate_rejected(set, &[set.split('=').next().unwrap(), expect]);
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out.csv");
        let (_, err) = run(&[
            "simulate",
            RIG,
            "--set",
            set,
            "--out",
            out.to_str().unwrap(),
        ]);
        for rust in ["f64", "usize", "u64", "floating point"] {
            assert!(!err.contains(rust), "{set}: {err}");
        }
    }
}

#[test]
fn tiny_section_is_rejected_not_a_panic() {
    for f in ["rod.height", "rod.width", "rod.density"] {
        simulate_rejected(
            &format!("{f}=1e-300"),
            &[&format!("{f} = 1e-300: must lie in")],
        );
    }
    synth_rejected(
        EXP,
        "rig.rod.height=1e-300",
        &["rig.rod.height = 1e-300: must lie in"],
    );
}

#[test]
fn capacity_overflow_values_are_rejected() {
    simulate_rejected(
        "simulation.substeps=9223372036854775807",
        &["the run would need about", "the limits are 4 GiB and 6 h"],
    );
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s.csv");
    for samples in ["9223372036854775807", "4294967295"] {
        rejected(
            &[
                "simulate",
                SIMEON,
                "--set",
                &format!("simulation.samples={samples}"),
                "--out",
                out.to_str().unwrap(),
            ],
            dir.path(),
            &["simulation.samples", "would need about"],
        );
    }
}

// 2. aborts and unannounced long runs
#[test]
fn huge_generations_and_substeps_are_rejected_before_allocating() {
    synth_rejected(
        EXP,
        "ga.generations=1000000000",
        &["ga.generations = 1000000000", "would need about"],
    );
    synth_rejected(
        EXP,
        "ga.generations=10000000",
        &["ga.generations = 10000000", "GiB"],
    );
    simulate_rejected("simulation.substeps=1000000000", &["would need about"]);
}

// 3. exit 0 with blown-up or NaN output
#[test]
fn unstable_fixed_step_names_the_substeps_that_work() {
    simulate_rejected(
        "simulation.samples=51",
        &[
            // the preset: 1 step per sample, 3 modes (omega_max = 8520 rad/s)
            "simulation.substeps = 1",
            "Numerov stability limit",
            "simulation.substeps >= 8 would work",
        ],
    );
    synth_rejected(
        EXP,
        "rig.simulation.samples=51",
        &[
            "rig.simulation.substeps = 1",
            "rig.simulation.substeps >= 8 would work",
        ],
    );
}

#[test]
fn massless_slider_is_rejected_with_a_reason() {
    simulate_rejected(
        "slider.mass_ratio=0",
        &["slider.mass_ratio = 0", "mass matrix singular"],
    );
}

/// Contradictions in an experiment refused before any work: a rig override of a design
/// variable (the search sets it at every simulation, so it was ignored), in the file's
/// rig_set, as `--set rig.*` or inside a table, and an empty list of target columns
/// (it was taken as "w_mid alone"). A table override of another field of the same
/// section is no contradiction.
#[test]
fn contradictory_identification_settings_are_refused() {
    let four = "experiments/four-bar/lengths-reduced.toml";
    synth_rejected(
        four,
        "rig.crank.length=0.2",
        &[
            "--set rig.crank.length = 0.2",
            "design variable of design[0]",
        ],
    );
    synth_rejected(
        four,
        "rig.crank={length=0.2}",
        &["--set rig.crank = {length=0.2}", "sets crank.length"],
    );
    synth_rejected(
        four,
        r#"rig_set=["coupler.length=0.31"]"#,
        &["rig_set = coupler.length=0.31", "design[1]"],
    );
    synth_rejected(
        EXP,
        "rig.rod.length=0.3",
        &["sets rod.length", "reference_mm"],
    );
    synth_rejected(
        four,
        "target.columns=[]",
        &["target.columns = []", "at least one response column"],
    );
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("res");
    let (code, err) = run(&[
        "synth",
        four,
        "--set",
        "rig.crank={mass_per_length=0.2}",
        "--set",
        "optimizer.budget=40",
        "--out-dir",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
}

/// Every design variable ending on a bound leaves no free parameter for the interval
/// theory: a warning and no interval, not a panic in the eigen decomposition of an
/// empty matrix (exit 101 before).
#[test]
fn every_variable_on_a_bound_gives_no_interval_and_no_panic() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("res");
    let (code, err) = run(&[
        "synth",
        "experiments/identify/paper-lengths.toml",
        "--set",
        r#"design=[{key="crank.length",bounds=[0.045,0.05],reference=0.05}]"#,
        "--out-dir",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let p = &s["parameters"][0];
    assert_eq!(p["key"], "crank.length");
    assert!(p["ci95"].is_null() && p["std_error"].is_null(), "{p}");
    assert!(s["condition_number"].is_null(), "{s}");
    let warnings = s["warnings"].as_array().unwrap();
    assert!(
        warnings
            .iter()
            .any(|w| w.as_str().unwrap().contains("bound")),
        "{warnings:?}"
    );
}

/// A link inertia below what its mass and modes allow (the mass matrix would not be
/// positive definite; the run failed at t = 0 with a non-finite pin force) names the
/// field and the bound; just above the bound the rig runs.
#[test]
fn link_inertia_below_its_mass_and_modes_is_rejected_with_the_bound() {
    // the paper rod: m l^2 / 4 = 0.00540 kg m^2, with its 3 modes 0.006493
    for v in ["0.005", "0.00649"] {
        simulate_rejected(
            &format!("rod.inertia={v}"),
            &[
                &format!("rod.inertia = {v}"),
                "must exceed 0.006493 kg m^2",
                "3 lateral modes",
            ],
        );
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ok.csv");
    let (code, err) = run(&[
        "simulate",
        RIG,
        "--set",
        "rod.inertia=0.006493",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.csv");
    rejected(
        &[
            "simulate",
            "experiments/rigs/four-bar.toml",
            "--set",
            "coupler.inertia=0.0009",
            "--out",
            out.to_str().unwrap(),
        ],
        dir.path(),
        &[
            "coupler.inertia = 0.0009",
            "must exceed 0.0009979 kg m^2",
            "4 lateral modes",
        ],
    );
}

#[test]
fn soft_rod_and_huge_angle_are_rejected() {
    simulate_rejected(
        "rod.youngs_modulus=1e3",
        &["rod.youngs_modulus = 1000: must lie in"],
    );
    simulate_rejected("drive.theta0=1e308", &["drive.theta0 = 1e308: must lie in"]);
}

// 6. extreme but finite values: named field, no repeated text
#[test]
fn extreme_values_name_their_field_once() {
    for (set, field) in [
        ("rod.length=1e308", "rod.length = 1e308"),
        ("rod.youngs_modulus=1e20", "rod.youngs_modulus = 1e20"),
        ("drive.omega=1e6", "drive.omega = 1e6"),
        ("gravity=1e308", "gravity = 1e308"),
        ("simulation.t_end=1e6", "simulation.t_end = 1e6"),
        ("simulation.rtol=1e-300", "simulation.rtol = 1e-300"),
    ] {
        simulate_rejected(set, &[field]);
    }
}

#[test]
fn integration_failure_is_exit_2_without_repetition() {
    // DOPRI5 over 10 s of the Simeon rig exceeds its step budget during the run
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s.csv");
    let (code, err) = run(&[
        "simulate",
        SIMEON,
        "--set",
        "simulation.t_end=10",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("steps"), "{err}");
    let body = err.trim_start_matches("error: ");
    let halves = body.split(": ").collect::<Vec<_>>();
    let mut seen = std::collections::HashSet::new();
    assert!(
        halves.iter().all(|h| seen.insert(*h)),
        "repeated text: {err}"
    );
    assert!(!out.exists());
}

// 7. accepted although meaningless
#[test]
fn negative_penalty_is_rejected() {
    synth_rejected(
        EXP,
        "ga.penalty_cost=-1",
        &["ga.penalty_cost = -1", "exceed every attainable error"],
    );
}

#[test]
fn set_table_merges_instead_of_resetting() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.csv"), dir.path().join("b.csv"));
    let (c1, e1) = run(&[
        "simulate",
        RIG,
        "--set",
        "rod={length=0.3}",
        "--out",
        a.to_str().unwrap(),
    ]);
    let (c2, e2) = run(&[
        "simulate",
        RIG,
        "--set",
        "rod.length=0.3",
        "--out",
        b.to_str().unwrap(),
    ]);
    assert_eq!((c1, c2), (0, 0), "{e1} {e2}");
    assert_eq!(std::fs::read(a).unwrap(), std::fs::read(b).unwrap());
    simulate_rejected("rod=3", &["`rod` is a section"]);
}

// 8. messages
#[test]
fn toml_syntax_errors_give_line_column_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(root().join(RIG)).unwrap();
    let bad = text.replacen("length = 0.350", "length = 0.350\nlength = 0.3", 1);
    let line = bad
        .lines()
        .position(|l| l.starts_with("length = 0.3 "))
        .unwrap()
        + 1;
    let rig = dir.path().join("dup.toml");
    std::fs::write(&rig, bad).unwrap();
    let (code, err) = run(&["simulate", rig.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains(&format!("line {line}, column 1, key `rod.length`")),
        "{err}"
    );
    assert!(err.contains("duplicate key"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
}

#[test]
fn swapped_reference_blames_reference_not_the_rig() {
    synth_rejected(
        EXP,
        "reference_mm=[350.0, 50.0]",
        &["reference_mm = [350, 50]"],
    );
    let (_, err) = run(&[
        "synth",
        EXP,
        "--set",
        "reference_mm=[350.0, 50.0]",
        "--out-dir",
        "/nonexistent/x",
    ]);
    assert!(!err.contains("crank.length"), "{err}");
}

#[test]
fn tiny_values_print_in_short_form() {
    simulate_rejected("rod.length=1e-299", &["rod.length = 1e-299: must lie in"]);
}

#[test]
fn unusable_outputs_are_found_before_the_work() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("file");
    std::fs::write(&file, "keep").unwrap();
    let t = std::time::Instant::now();
    let (code, err) = run(&["synth", EXP, "--out-dir", file.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("is a file, not a folder"), "{err}");
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "keep");
    let (code, err) = run(&["simulate", RIG, "--out", dir.path().to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("is a folder"), "{err}");
    let (code, err) = run(&[
        "simulate",
        RIG,
        "--out",
        file.join("x.csv").to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(t.elapsed().as_secs_f64() < 5.0);
}

// 5. paths from data
#[test]
fn experiment_name_cannot_leave_the_output_folder() {
    for name in ["../../x", "/tmp/x", ".hidden", "a/b", ""] {
        synth_rejected(
            EXP,
            &format!("name={name:?}"),
            &["name = ", "names the output folder"],
        );
    }
}

// 4. interrupted runs
#[test]
fn stale_temp_files_are_swept_and_results_replaced_whole() {
    let dir = tempfile::tempdir().unwrap();
    let res = dir.path().join("res");
    let o = res.to_str().unwrap();
    let (code, err) = run(&["synth", EXP, "--set", "ga.generations=3", "--out-dir", o]);
    assert_eq!(code, 0, "{err}");
    let manifest = std::fs::read_to_string(res.join("manifest.txt")).unwrap();
    for f in ["history.csv", "response.csv", "summary.json", "timing.json"] {
        assert!(manifest.lines().any(|l| l == f), "{manifest}");
    }
    // leftovers of a killed run (pid 999999999 cannot exist), a foreign file
    std::fs::write(res.join("history.csv.999999999-0.tmp"), "partial").unwrap();
    std::fs::create_dir(dir.path().join(".res.staging-999999999")).unwrap();
    std::fs::write(res.join("mine.txt"), "user").unwrap();
    let (code, err) = run(&["synth", EXP, "--set", "ga.generations=4", "--out-dir", o]);
    assert_eq!(code, 0, "{err}");
    let mut names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into())
        .collect();
    names.sort();
    assert_eq!(names, ["res"]);
    assert_eq!(
        std::fs::read_to_string(res.join("mine.txt")).unwrap(),
        "user"
    );
    assert!(!res.join("history.csv.999999999-0.tmp").exists());
    let history = std::fs::read_to_string(res.join("history.csv")).unwrap();
    assert_eq!(history.lines().count(), 6, "4 generations + 0 + header");
}

#[test]
fn interrupted_simulate_leaves_the_old_file_and_no_temporary() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("big.csv");
    std::fs::write(&out, "old").unwrap();
    let child = Command::new(env!("CARGO_BIN_EXE_flexcrank"))
        .args([
            "simulate",
            RIG,
            "--set",
            "simulation.samples=400001",
            "--set",
            "rod.lateral_modes=4",
        ])
        .args(["--out", out.to_str().unwrap()])
        .current_dir(root())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(700));
    let _ = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status();
    let status = child.wait_with_output().unwrap().status;
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into())
        .collect();
    assert_eq!(names, ["big.csv"], "leftovers after {status:?}");
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(
        text == "old" || text.lines().count() == 400002,
        "a mix: {} bytes",
        text.len()
    );
}

#[test]
fn argument_syntax_errors_exit_2() {
    let (code, _) = run(&["simulate"]);
    assert_eq!(code, 2);
    let (code, _) = run(&["synth", EXP, "--seed", "minus-one"]);
    assert_eq!(code, 2);
}

/// Every file under `dir` with its bytes.
fn snapshot(dir: &Path) -> std::collections::BTreeMap<PathBuf, Vec<u8>> {
    fn walk(root: &Path, d: &Path, out: &mut std::collections::BTreeMap<PathBuf, Vec<u8>>) {
        for e in std::fs::read_dir(d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                out.insert(
                    p.strip_prefix(root).unwrap().to_path_buf(),
                    std::fs::read(&p).unwrap(),
                );
            }
        }
    }
    let mut out = std::collections::BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

/// The folder is one complete run: its manifest lists exactly its files (besides the
/// foreign ones given).
fn complete(dir: &Path, foreign: &[&str]) -> bool {
    let Ok(m) = std::fs::read_to_string(dir.join("manifest.txt")) else {
        return false;
    };
    let listed: std::collections::BTreeSet<PathBuf> = m
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(PathBuf::from)
        .collect();
    let mut present: std::collections::BTreeSet<PathBuf> = snapshot(dir).into_keys().collect();
    present.remove(Path::new("manifest.txt"));
    for f in foreign {
        present.remove(Path::new(f));
    }
    listed == present
}

fn reproduce_args(out: &str, seeds: &str) -> Vec<String> {
    [
        "reproduce",
        "--out-dir",
        out,
        "--seeds",
        seeds,
        "--max-generations",
        "2",
        "--landscape",
        "4",
        "4",
        "--no-variants",
        "--no-four-bar",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

#[test]
fn interrupted_reproduce_leaves_old_or_new_results_never_a_mix() {
    let dir = tempfile::tempdir().unwrap();
    let res = dir.path().join("results");
    std::fs::create_dir_all(res.join("rigs")).unwrap();
    std::fs::write(res.join("rigs/paper-rig.csv"), "kept").unwrap();
    let o = res.to_str().unwrap();
    let (code, err) = {
        let a = reproduce_args(o, "1");
        run(&a.iter().map(String::as_str).collect::<Vec<_>>())
    };
    assert_eq!(code, 0, "{err}");
    assert!(complete(&res, &["rigs/paper-rig.csv"]));
    let old = snapshot(&res);
    for (signal, delay_ms) in [("-INT", 300), ("-INT", 900), ("-KILL", 500), ("-INT", 1500)] {
        let child = Command::new(env!("CARGO_BIN_EXE_flexcrank"))
            .args(reproduce_args(o, "3"))
            .current_dir(root())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(delay_ms));
        let _ = Command::new("kill")
            .args([signal, &child.id().to_string()])
            .status();
        let status = child.wait_with_output().unwrap().status;
        if signal == "-KILL" {
            // the next start finishes or undoes what the kill cut short
            flexcrank::io::recover(&res).unwrap();
        }
        let now = snapshot(&res);
        assert!(
            now == old || complete(&res, &["rigs/paper-rig.csv"]),
            "{signal} after {delay_ms} ms ({status:?}): a mix"
        );
        assert_eq!(
            std::fs::read_to_string(res.join("rigs/paper-rig.csv")).unwrap(),
            "kept"
        );
        let side: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .flatten()
            .map(|e| e.file_name())
            .filter(|n| n != "results")
            .collect();
        assert!(side.is_empty(), "{signal}: left {side:?}");
    }
}

#[test]
fn recover_finishes_a_swap_that_a_kill_cut_short() {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("out");
    let staging = dir.path().join(".out.staging-999999999");
    let old = dir.path().join(".out.old-999999999");
    // killed between the two renames: the target is gone, the new run is complete
    std::fs::create_dir(&staging).unwrap();
    std::fs::write(staging.join("a.csv"), "new").unwrap();
    std::fs::write(staging.join("manifest.txt"), "a.csv\n").unwrap();
    std::fs::create_dir(&old).unwrap();
    std::fs::write(old.join("a.csv"), "old").unwrap();
    flexcrank::io::recover(&target).unwrap();
    assert_eq!(
        std::fs::read_to_string(target.join("a.csv")).unwrap(),
        "new"
    );
    assert!(!staging.exists() && !old.exists());
    // killed while staging (no manifest yet): the old results come back
    std::fs::remove_dir_all(&target).unwrap();
    std::fs::create_dir(&staging).unwrap();
    std::fs::write(staging.join("a.csv"), "half").unwrap();
    std::fs::create_dir(&old).unwrap();
    std::fs::write(old.join("a.csv"), "old").unwrap();
    flexcrank::io::recover(&target).unwrap();
    assert_eq!(
        std::fs::read_to_string(target.join("a.csv")).unwrap(),
        "old"
    );
    assert!(!staging.exists() && !old.exists());
}

const LENGTHS: &str = "experiments/identify/paper-lengths.toml";

/// A design variable's bounds lie in its rig field's own range (a corner breaking a
/// rule between fields stays a penalised design): synth and compare refuse them before
/// any work, naming the design, the bound and the field's rule.
#[test]
fn design_bounds_outside_the_fields_range_are_refused() {
    let expect = [
        "design[0].bounds (crank.length) = [-0.1, 0.157]",
        "the lower bound -0.1 is not an admissible crank.length, which must be positive",
    ];
    synth_rejected(LENGTHS, "design.0.bounds=[-0.1,0.157]", &expect);
    // compare has no --set: the same bounds written in a copy of the file
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(root().join(LENGTHS)).unwrap();
    let rig = root().join("experiments/rigs/paper-rig.toml");
    let text = text
        .replace(
            "\"../rigs/paper-rig.toml\"",
            &format!("{:?}", rig.to_str().unwrap()),
        )
        .replace("bounds = [0.045, 0.055]", "bounds = [-0.1, 0.157]");
    let exp = dir.path().join("e.toml");
    std::fs::write(&exp, text).unwrap();
    let out = dir.path().join("res");
    common::assert_rejected(
        &[
            "compare",
            exp.to_str().unwrap(),
            "--out-dir",
            out.to_str().unwrap(),
        ],
        &expect,
    );
    assert!(!out.exists());
    // the upper bound, on a field whose range is not about its sign
    synth_rejected(
        LENGTHS,
        "design.1.bounds=[0.345,1000]",
        &["the upper bound 1000 is not an admissible rod.length, which must lie in"],
    );
}

/// An experiment's own `--set` addresses a `[[design]]` table by its index, and its
/// errors name the `--set` as written (not the file, not a rig field).
#[test]
fn experiment_overrides_address_design_tables_and_are_named_as_written() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("res");
    let (code, err) = run(&[
        "synth",
        LENGTHS,
        "--set",
        "design.0.bounds=[0.046,0.054]",
        "--out-dir",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(
        summary.contains("0.046") && summary.contains("0.054"),
        "{summary}"
    );
    for (set, expect) in [
        (
            "design.2.bounds=[0.046,0.054]",
            vec![
                "--set design.2.bounds = [0.046,0.054]",
                "a list of 2 tables",
            ],
        ),
        (
            "design.0.bounds=abc",
            vec!["--set design.0.bounds = abc", "expected an array"],
        ),
        (
            "ga.generations=abc",
            vec!["--set ga.generations = abc", "expected a whole number"],
        ),
    ] {
        synth_rejected(LENGTHS, set, &expect);
        let (_, err) = run(&["synth", LENGTHS, "--set", set]);
        assert!(
            !err.contains("rig.design") && !err.contains(".toml"),
            "{set}: {err}"
        );
    }
    // canonical indices only; a whole table by its index merges into it
    synth_rejected(
        LENGTHS,
        "design.01.reference=abc",
        &["--set design.01.reference", "a list of 2 tables"],
    );
    synth_rejected(
        LENGTHS,
        "design.0={bounds=[0.046,0.054],reference=1}",
        &[
            "design[0].reference (crank.length) = 1",
            "must lie within bounds = [0.046, 0.054]",
        ],
    );
    // the paper form's fields and new tables written by --set are the --set's fault
    synth_rejected(
        EXP,
        r#"reference_mm=[50,"x"]"#,
        &[r#"--set reference_mm = [50,"x"]"#],
    );
    synth_rejected(
        LENGTHS,
        "optimizer.foo.bar=1",
        &["--set optimizer.foo.bar = 1", "unknown field"],
    );
    simulate_rejected("foo.bar=1", &["--set foo.bar=1: foo: unknown field"]);
    // a budget does not turn the paper's GA into another method
    synth_rejected(
        EXP,
        "optimizer.budget=20",
        &["optimizer.budget", "ga-paper"],
    );
    // a simulated target has the rig's sample times
    synth_rejected(
        LENGTHS,
        "target.time_column=tt",
        &["target.time_column = tt", "only read for kind = \"csv\""],
    );
    // a rig override that does not read is the override's fault, not the rig file's
    simulate_rejected(
        "rod.width=[",
        &["--set rod.width=[: rod.width", "expected a number"],
    );
    simulate_rejected(
        r#"rod={width="a"}"#,
        &["--set rod={width=\"a\"}: rod.width"],
    );
    let (_, err) = run(&["simulate", RIG, "--set", "rod.width=["]);
    assert!(!err.contains("paper-rig.toml"), "{err}");
}

/// A noise-free target that is 0 at every sample (the crank does not turn) identifies
/// nothing: refused before any run, naming the target and the cause; it used to run to
/// a result without an optimum, or to blame `target.weights`, which the file did not set.
#[test]
fn a_target_that_does_not_move_is_refused() {
    for exp in [LENGTHS, "experiments/identify/two-responses.toml"] {
        synth_rejected(
            exp,
            "rig.drive.omega=0",
            &[
                "simulated at the reference design: is 0 at every sample",
                "drive.omega = 0",
                "no design can be told from another",
            ],
        );
        let (_, err) = run(&["synth", exp, "--set", "rig.drive.omega=0"]);
        assert!(!err.contains("target.weights"), "{exp}: {err}");
    }
    // a response so small that its squares underflow is no better
    synth_rejected(
        LENGTHS,
        "rig.drive.omega=1e-100",
        &["is 0 at every sample, to f64 precision"],
    );
}

/// An entry of the file's own `rig_set` that does not apply is named as `rig_set`, not
/// as a `--set` the user never gave.
#[test]
fn a_files_rig_set_entry_is_named_as_written() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(root().join(LENGTHS)).unwrap();
    let rig = root().join("experiments/rigs/paper-rig.toml");
    let text = text.replace(
        "rig = \"../rigs/paper-rig.toml\"",
        &format!(
            "rig = {:?}\nrig_set = [\"rod.width=abc\"]",
            rig.to_str().unwrap()
        ),
    );
    let exp = dir.path().join("e.toml");
    std::fs::write(&exp, text).unwrap();
    let out = dir.path().join("res");
    let (o, e) = (out.to_str().unwrap(), exp.to_str().unwrap());
    common::assert_rejected(
        &["synth", e, "--out-dir", o],
        &["rig_set = rod.width=abc: rod.width"],
    );
    let (_, err) = run(&["synth", e, "--out-dir", o]);
    assert!(!err.contains("--set"), "{err}");
    assert!(!out.exists());
}

/// A damping ratio must be below critical: the message states the half-open range.
#[test]
fn damping_ratio_states_its_half_open_range() {
    for v in ["1", "-1", "1.5"] {
        simulate_rejected(
            &format!("rod.damping_ratio={v}"),
            &[&format!("rod.damping_ratio = {v}: must lie in [0, 1)")],
        );
    }
}

/// A run that diverges names the settings that govern it.
#[test]
fn a_diverging_run_names_the_settings_to_change() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.csv");
    let (code, err) = run(&[
        "simulate",
        "experiments/rigs/four-bar.toml",
        "--set",
        "drive.omega=300",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_ne!(code, 0, "{err}");
    assert!(err.contains("non-finite state"), "{err}");
    for field in ["drive.omega", "simulation.substeps"] {
        assert!(err.contains(field), "{err}");
    }
    assert!(!out.exists());
}

/// The mechanism is the rig file's own, and `design` must be `[[design]]` tables.
#[test]
fn the_mechanism_and_the_design_list_keep_their_kind() {
    for (rig, set) in [
        (RIG, "mechanism=four-bar"),
        ("experiments/rigs/four-bar.toml", "mechanism=slider-crank"),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("x.csv");
        rejected(
            &[
                "simulate",
                rig,
                "--set",
                set,
                "--out",
                out.to_str().unwrap(),
            ],
            dir.path(),
            &[&format!("--set {set}: the mechanism is the rig file's own")],
        );
    }
    for set in ["design=3", "design=[]"] {
        synth_rejected(
            LENGTHS,
            set,
            &["design = ", "must be one or more [[design]] tables"],
        );
    }
}

/// A bound corner that is no valid rig, here a rod lighter in inertia than its mass and
/// modes allow, is a penalised design like l1 >= l2: the run goes ahead (it was refused).
#[test]
fn a_corner_below_the_least_inertia_is_a_penalised_design() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("res");
    let mut args = vec!["synth", "experiments/identify/lengths-youngs.toml"];
    for set in [
        "design.2.key=rod.inertia",
        "design.2.bounds=[1e-12,1]",
        "design.2.reference=0.1",
        "optimizer.budget=20",
    ] {
        args.extend(["--set", set]);
    }
    args.extend(["--out-dir", out.to_str().unwrap()]);
    let (code, err) = run(&args);
    assert_eq!(code, 0, "{err}");
    assert!(out.join("summary.json").exists());
}

/// `synth` of a method other than the GA refuses a `--set ga.*` it would not read
/// (the population's size and the penalty are read by every method).
#[test]
fn ga_options_a_method_does_not_read_are_refused() {
    for set in ["ga.generations=3", "ga.crossover_probability=0.5"] {
        synth_rejected(
            LENGTHS,
            set,
            &[&format!(
                "--set {set}: this experiment's method is least-squares, which does not read it"
            )],
        );
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("res");
    let (code, err) = run(&[
        "synth",
        LENGTHS,
        "--set",
        "ga.population_size=4",
        "--set",
        "optimizer.budget=30",
        "--out-dir",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
}
