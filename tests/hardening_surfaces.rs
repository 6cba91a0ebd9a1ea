//! The hostile tester's reproducers for `compare`, `merge`, identification `synth` and
//! `reproduce`'s comparison (the output-path and target-path reproducers are in
//! `hardening_paths.rs`). Bad input: exit 2, one line naming the file or option, the
//! field, the value and the rule, before any work, nothing written. Every run is a child
//! process under a deadline and a 4 GiB address-space limit, so a regression that hangs
//! or aborts fails the test instead of the machine.
#![cfg(unix)]

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const E: &str = "experiments/paper/reduced-10x50.toml";
const ID: &str = "experiments/identify/paper-lengths.toml";
/// A guard against a hang: a run still going after this is killed. (Refusals must come
/// before any work: `refused_within` bounds their time; the small reproduction of the
/// timing test does real work, the four-bar's validated peer runs included: about 40 s of
/// CPU on 2 cores, quiet.)
const DEADLINE: Duration = Duration::from_secs(120);

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// (exit code, standard error, seconds) of the binary run from the repository root.
fn run(args: &[&str]) -> (i32, String, f64) {
    let mut child = Command::new("sh")
        .arg("-c")
        .arg("ulimit -v 4194304 2>/dev/null; exec \"$0\" \"$@\"")
        .arg(env!("CARGO_BIN_EXE_flexcrank"))
        .args(args)
        .current_dir(root())
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("sh runs");
    let mut stderr = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = std::io::Read::read_to_string(&mut stderr, &mut s);
        s
    });
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if start.elapsed() > DEADLINE {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{args:?}: still running after {DEADLINE:?}");
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    let secs = start.elapsed().as_secs_f64();
    (status.code().unwrap_or(-1), reader.join().unwrap(), secs)
}

/// Exit 2, one line, containing every `expect`, within `secs` seconds.
fn refused_within(args: &[&str], expect: &[&str], secs: f64) -> String {
    let (code, err, t) = run(args);
    assert_eq!(code, 2, "{args:?}: exit {code}, stderr {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
    for e in expect {
        assert!(err.contains(e), "{args:?}: {err:?} lacks {e:?}");
    }
    assert!(
        t < secs,
        "{args:?}: refused after {t:.1} s (work done first)"
    );
    err
}

fn refused(args: &[&str], expect: &[&str]) -> String {
    refused_within(args, expect, 10.0)
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Two shards of `compare E --methods de --budget 20 --seeds 2`.
fn shards(dir: &Path) -> (PathBuf, PathBuf) {
    let (a, b) = (dir.join("a"), dir.join("b"));
    for (k, d) in [("1/2", &a), ("2/2", &b)] {
        let (code, err, _) = run(&[
            "compare",
            E,
            "--methods",
            "de",
            "--budget",
            "20",
            "--seeds",
            "2",
            "--shard",
            k,
            "--out-dir",
            s(d),
        ]);
        assert_eq!(code, 0, "{err}");
    }
    (a, b)
}

/// Edit `file` of shard `dir` with `f`.
fn edit(dir: &Path, file: &str, f: impl FnOnce(String) -> String) {
    let p = dir.join(file);
    let t = std::fs::read_to_string(&p).unwrap();
    std::fs::write(&p, f(t)).unwrap();
}

/// Merge the edited shards: refused, naming `expect`, and nothing written beside them.
fn merge_refused(edit_shards: impl FnOnce(&Path, &Path), expect: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = shards(dir.path());
    edit_shards(&a, &b);
    let out = dir.path().join("m");
    refused(&["merge", s(&a), s(&b), "--out-dir", s(&out)], expect);
    let mut left: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    left.sort();
    assert_eq!(left, ["a", "b"], "a refused merge wrote or left something");
}

fn set_json(t: String, key: &str, value: &str) -> String {
    let mut v: serde_json::Value = serde_json::from_str(&t).unwrap();
    let mut at = &mut v;
    let parts: Vec<&str> = key.split('.').collect();
    for p in &parts[..parts.len() - 1] {
        at = &mut at[*p];
    }
    at[parts[parts.len() - 1]] = serde_json::from_str(value).unwrap_or(serde_json::Value::Null);
    // raw text for values serde_json cannot hold (u64 beyond its range is held)
    serde_json::to_string_pretty(&v).unwrap()
}

fn manifest(dir: &Path, key: &str, value: &str) {
    edit(dir, "manifest.json", |t| set_json(t, key, value));
}

/// Replace field `col` of data line `line` (1 = first row) of a CSV.
fn csv_field(dir: &Path, file: &str, line: usize, col: usize, value: &str) {
    edit(dir, file, |t| {
        let mut lines: Vec<String> = t.lines().map(String::from).collect();
        let mut f: Vec<String> = lines[line].split(',').map(String::from).collect();
        f[col] = value.to_string();
        lines[line] = f.join(",");
        lines.join("\n") + "\n"
    });
}

/// Shards whose manifests differ in what was identified (the reference, the success
/// tolerances, the bounds) are not one comparison: each field is compared, not only the
/// experiment's digest, the budget and the counts (other design keys are refused by the
/// shard's own runs.csv header). Other bounds are caught sooner, by the shard alone: its
/// recorded instance references are not draws in the bounds its manifest now claims.
#[test]
fn merge_refuses_shards_of_another_problem() {
    for (key, value, expect) in [
        ("reference", "[0.0501, 0.35]", "manifest.json reference"),
        ("tolerances", "[0.002, 0.002]", "manifest.json tolerances"),
        (
            "bounds",
            "[[0.019, 0.08], [0.3, 0.4]]",
            "b/instances.csv line 2",
        ),
    ] {
        merge_refused(|_, b| manifest(b, key, value), &[expect]);
    }
}

#[test]
fn merge_refuses_shard_index_0() {
    merge_refused(
        |_, b| manifest(b, "shard.index", "0"),
        &["manifest.json shard", "0/2"],
    );
}

#[test]
fn merge_refuses_shard_index_above_count() {
    merge_refused(
        |_, b| manifest(b, "shard.index", "3"),
        &["manifest.json shard", "3/2"],
    );
}

#[test]
fn merge_refuses_shard_count_0() {
    merge_refused(
        |_, b| manifest(b, "shard.count", "0"),
        &["manifest.json shard", "2/0"],
    );
}

#[test]
fn merge_refuses_shard_count_u64_max() {
    merge_refused(
        |_, b| manifest(b, "shard.count", "18446744073709551615"),
        &["manifest.json shard"],
    );
}

#[test]
fn merge_refuses_shard_count_1e12() {
    merge_refused(
        |_, b| manifest(b, "shard.count", "1000000000000"),
        &["manifest.json shard"],
    );
}

#[test]
fn merge_refuses_budget_u64_max_without_looping() {
    merge_refused(
        |a, b| {
            manifest(a, "budget", "18446744073709551615");
            manifest(b, "budget", "18446744073709551615");
        },
        &["manifest.json budget", "18446744073709551615"],
    );
}

#[test]
fn merge_refuses_zero_seeds_methods_and_budget() {
    for (key, value, expect) in [
        ("seeds", "0", "seeds = 0"),
        ("methods", "[]", "methods = []"),
        ("budget", "0", "budget = 0"),
        ("methods", "[\"xx\"]", "unknown method"),
    ] {
        merge_refused(
            |a, b| {
                manifest(a, key, value);
                manifest(b, key, value);
            },
            &[expect],
        );
    }
}

#[test]
fn merge_refuses_non_finite_or_negative_errors() {
    for v in ["NaN", "inf", "-0.5"] {
        merge_refused(
            |_, b| csv_field(b, "runs.csv", 1, 6, v),
            &["runs.csv line 2 best_error", v],
        );
        merge_refused(
            |_, b| csv_field(b, "trace.csv", 1, 4, v),
            &["trace.csv line 2 best_error", v],
        );
    }
}

#[test]
fn merge_refuses_a_duplicated_row() {
    merge_refused(
        |_, b| {
            edit(b, "runs.csv", |t| {
                let row = t.lines().nth(1).unwrap().to_string();
                format!("{t}{row}\n")
            })
        },
        &["runs.csv line 3", "one run per method and instance"],
    );
}

#[test]
fn merge_refuses_a_seed_outside_its_shard() {
    merge_refused(
        |_, b| {
            csv_field(b, "runs.csv", 1, 2, "0");
            edit(b, "trace.csv", |t| t.replace("de,seed,1,", "de,seed,0,"));
        },
        &["runs.csv line 2", "shard 2/2"],
    );
}

#[test]
fn merge_refuses_an_unknown_method_row() {
    merge_refused(
        |_, b| {
            csv_field(b, "runs.csv", 1, 0, "xx");
            edit(b, "trace.csv", |t| t.replace("de,seed", "xx,seed"));
        },
        &["runs.csv line 2", "xx"],
    );
}

#[test]
fn merge_refuses_evaluations_over_the_budget() {
    merge_refused(
        |_, b| csv_field(b, "runs.csv", 1, 3, "21"),
        &["runs.csv line 2 evaluations", "budget 20"],
    );
}

#[test]
fn merge_refuses_a_best_outside_the_bounds_or_off_its_trace() {
    merge_refused(
        |_, b| {
            csv_field(b, "runs.csv", 1, 7, "5");
            csv_field(b, "runs.csv", 1, 9, "5000");
        },
        &["runs.csv line 2 best_crank.length", "bounds"],
    );
    merge_refused(
        |_, b| csv_field(b, "runs.csv", 1, 6, "0.5"),
        &["runs.csv line 2 best_error", "trace.csv"],
    );
    merge_refused(
        |a, _| {
            edit(a, "runs.csv", |t| {
                let mut l: Vec<String> = t.lines().map(String::from).collect();
                l[1] = l[1].replace(",false", ",true");
                l.join("\n") + "\n"
            })
        },
        &["runs.csv line 2 success"],
    );
}

#[test]
fn merge_refuses_an_out_dir_that_is_or_holds_an_input() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = shards(dir.path());
    let before = std::fs::read(b.join("runs.csv")).unwrap();
    refused(&["merge", s(&a), s(&b), "--out-dir", s(&b)], &["--out-dir"]);
    refused(
        &["merge", s(&a), s(&b), "--out-dir", s(dir.path())],
        &["--out-dir"],
    );
    assert_eq!(std::fs::read(b.join("runs.csv")).unwrap(), before);
}

#[test]
fn compare_refuses_an_empty_shard() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    refused(
        &[
            "compare",
            E,
            "--methods",
            "de",
            "--budget",
            "20",
            "--seeds",
            "2",
            "--shard",
            "3/3",
            "--out-dir",
            s(&out),
        ],
        &["--shard", "3/3"],
    );
    assert!(!out.exists());
}

#[test]
fn compare_refuses_a_budget_beyond_its_limits_before_any_work() {
    refused(
        &[
            "compare",
            E,
            "--methods",
            "random",
            "--seeds",
            "1",
            "--budget",
            "1000000000000",
            "--check",
        ],
        &["--budget = 1000000000000"],
    );
    refused(
        &[
            "compare",
            E,
            "--methods",
            "random",
            "--seeds",
            "1000000000",
            "--budget",
            "5",
            "--check",
        ],
        &["--seeds = 1000000000"],
    );
    // within the ranges, beyond the time and memory limits: the estimate refuses it
    refused(
        &[
            "compare",
            E,
            "--seeds",
            "100000",
            "--budget",
            "1000000000",
            "--check",
        ],
        &["--budget", "would need about", "lower --budget, --seeds"],
    );
}

#[test]
fn synth_identification_estimates_time_and_memory_first() {
    refused(
        &[
            "synth",
            ID,
            "--set",
            "ga.generations=100000000",
            "--set",
            "optimizer.method=\"ga-paper\"",
        ],
        &["ga.generations = 100000000", "would need about"],
    );
    refused(
        &["synth", ID, "--set", "optimizer.budget=1000000000000"],
        &["optimizer.budget", "would need about"],
    );
    refused(
        &["synth", ID, "--set", "rig.simulation.samples=200000000"],
        &["rig.simulation.samples = 200000000", "would need about"],
    );
}

const QUICK: [&str; 10] = [
    "reproduce",
    "--seeds",
    "1",
    "--max-generations",
    "1",
    "--landscape",
    "2",
    "2",
    "--no-variants",
    "--no-four-bar",
];

#[test]
fn reproduce_checks_its_comparison_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    for (flag, value, expect) in [
        (
            "--compare-budget",
            "1000000000000",
            "--compare-budget = 1000000000000",
        ),
        (
            "--compare-seeds",
            "1000000000",
            "--compare-seeds = 1000000000",
        ),
        ("--compare-seeds", "0", "--compare-seeds = 0"),
    ] {
        let mut args = QUICK.to_vec();
        args.extend([flag, value, "--out-dir", s(&out)]);
        refused_within(&args, &[expect], 1.0);
    }
    let mut args = QUICK.to_vec();
    args.extend([
        "--compare-seeds",
        "100000",
        "--compare-budget",
        "1000000000",
        "--out-dir",
        s(&out),
    ]);
    refused_within(&args, &["--compare-budget", "would need about"], 1.0);
    assert!(!out.exists());
}

/// `paper-lengths.toml` with its `[target]` table replaced (rig path made absolute).
fn identification_with(dir: &Path, name: &str, target: &str) -> PathBuf {
    let text = std::fs::read_to_string(root().join(ID)).unwrap();
    let head = text.split("[target]").next().unwrap().replace(
        "rig = \"../rigs/paper-rig.toml\"",
        &format!(
            "rig = {:?}",
            s(&root().join("experiments/rigs/paper-rig.toml"))
        ),
    );
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, format!("{head}{target}\n")).unwrap();
    p
}

fn all_penalised_refused(target: &str, expect: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("big.csv");
    let rows: String = (0..1001)
        .map(|k| format!("{},{}\n", k as f64 * 1e-4, 1e200))
        .collect();
    std::fs::write(&csv, format!("t,w_mid\n{rows}")).unwrap();
    let target = target.replace("BIG", s(&csv));
    let exp = identification_with(dir.path(), "x", &target);
    let out = dir.path().join("o");
    refused(&["synth", s(&exp), "--out-dir", s(&out)], expect);
    refused(
        &[
            "compare",
            s(&exp),
            "--methods",
            "de",
            "--budget",
            "5",
            "--seeds",
            "1",
            "--out-dir",
            s(&out),
        ],
        expect,
    );
    assert!(!out.exists());
}

#[test]
fn identification_refuses_a_target_with_w_mid_1e200() {
    all_penalised_refused(
        "[target]\nkind = \"csv\"\npath = \"BIG\"\ntime_column = \"t\"\ncolumn = \"w_mid\"",
        &["target.path"],
    );
}

#[test]
fn identification_refuses_sigma_m_1e200_and_1e308() {
    for v in ["1e200", "1e308"] {
        all_penalised_refused(
            &format!("[target]\nkind = \"simulated\"\n[target.noise]\nsigma_m = {v}\nseed = 3"),
            &["target.noise.sigma_m"],
        );
    }
}

#[test]
fn identification_refuses_snr_db_minus_7000() {
    all_penalised_refused(
        "[target]\nkind = \"simulated\"\n[target.noise]\nsnr_db = -7000\nseed = 3",
        &["target.noise.snr_db = -7000"],
    );
}

#[test]
fn identification_refuses_weights_1e300() {
    all_penalised_refused(
        "[target]\nkind = \"simulated\"\nweights = [1e300]",
        &["target.weights = [1e300]"],
    );
}

#[test]
fn compare_on_an_identification_file_names_none_of_the_paper_fields() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let (code, err, _) = run(&[
        "compare",
        ID,
        "--methods",
        "de",
        "--budget",
        "5",
        "--seeds",
        "1",
        "--out-dir",
        s(&out),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(!err.contains("reference_mm"), "{err}");
}

#[test]
fn synth_identification_names_the_working_field_as_the_user_wrote_it() {
    let err = refused(
        &["synth", ID, "--set", "rig.simulation.samples=11"],
        &["rig.simulation.substeps", "rig.simulation.samples = 11"],
    );
    assert!(
        !err.contains("design.reference") && !err.contains("blew up"),
        "{err}"
    );
}

#[test]
fn de_with_a_zero_budget_is_refused_not_nan() {
    let dir = tempfile::tempdir().unwrap();
    let exp = identification_with(
        dir.path(),
        "de0",
        "[target]\nkind = \"simulated\"\n[optimizer]\nmethod = \"de\"\nbudget = 0",
    );
    let err = refused(&["synth", s(&exp)], &["optimizer.budget = 0"]);
    assert!(!err.to_lowercase().contains("nan"), "{err}");
}

#[test]
fn compare_default_folder_is_not_the_one_reproduce_writes() {
    assert_ne!(
        Path::new(flexcrank::app::COMPARE_DIR),
        Path::new("results/compare")
    );
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    assert!(readme.contains("results/comparisons/<name>"));
}

#[test]
fn reproduce_timing_covers_every_stage_and_the_wall_time() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let start = Instant::now();
    let (code, err, _) = run(&[
        "reproduce",
        "--seeds",
        "2",
        "--max-generations",
        "2",
        "--landscape",
        "3",
        "3",
        "--variant-seeds",
        "2",
        "--compare-seeds",
        "2",
        "--compare-budget",
        "20",
        "--no-four-bar",
        "--out-dir",
        s(&out),
    ]);
    let wall = start.elapsed().as_secs_f64();
    assert_eq!(code, 0, "{err}");
    let t: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("timing.json")).unwrap()).unwrap();
    let total = t["total_s"].as_f64().unwrap();
    let names: Vec<&str> = t["stages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["name"].as_str().unwrap())
        .collect();
    for stage in [
        "robustness",
        "landscape",
        "identification studies",
        "optimiser comparison",
        "variants",
        "figures and report",
    ] {
        assert!(names.contains(&stage), "{stage} missing from {names:?}");
    }
    let sum: f64 = t["stages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["wall_s"].as_f64().unwrap())
        .sum();
    assert!(sum <= total * 1.0001, "stages {sum} s > total {total} s");
    // the process's own start-up and exit are outside total_s: at most 2 % or 0.1 s
    assert!(
        (wall - total).abs() <= (0.02 * wall).max(0.1),
        "total_s {total} s for a {wall:.2} s run"
    );
    assert!(
        !err.contains(": 0.00 s"),
        "a stage logged at 0.00 s:\n{err}"
    );
    for stage in [
        "identification studies",
        "optimiser comparison",
        "figures and report",
    ] {
        assert!(
            err.contains(&format!("] {stage}")),
            "no progress for {stage}:\n{err}"
        );
    }
}
