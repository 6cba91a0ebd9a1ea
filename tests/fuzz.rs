//! Issue 9: a bounded, deterministic mutation fuzz over the rig and experiment parsers
//! and a small simulate / synth pipeline, in-process through the library entry points
//! the binary uses (`flexcrank::app`), plus a few real-binary cases.
//!
//! Each input is a preset text with mutations: `--set` overrides of a known field with
//! a hostile value, and byte-level edits of the TOML text (deleted, duplicated or
//! truncated lines, replaced characters). Asserted for every input: no panic, exit code
//! 0 or 2 only, a successful run's outputs hold no NaN or infinity, a failed run leaves
//! no file in its output folder. `FLEXCRANK_FUZZ_CASES` sets the number of inputs
//! (default 10,000) and `FLEXCRANK_FUZZ_SEED` the generator's seed; the issue-9 notes
//! record larger runs.

use flexcrank::app::{self, CommandError};
use flexcrank::experiment::{studies::synth, LoadedExperiment};
use flexcrank::mechanism::health::{self, Output};
use flexcrank::rig::Rig;
use std::path::{Path, PathBuf};

/// splitmix64: a tiny deterministic generator (the fuzz must replay exactly).
struct Gen(u64);

impl Gen {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    fn pick<'a>(&mut self, items: &[&'a str]) -> &'a str {
        items[self.below(items.len())]
    }
}

const RIG_FIELDS: &[&str] = &[
    "name",
    "gravity",
    "crank.length",
    "crank.mass_per_length",
    "crank.inertia",
    "rod.length",
    "rod.density",
    "rod.youngs_modulus",
    "rod.width",
    "rod.height",
    "rod.lateral_modes",
    "rod.axial",
    "rod.geometric_stiffening",
    "rod.stiffening",
    "rod.damping_ratio",
    "rod.inertia",
    "rod.axial_mass_scale",
    "rod.pi",
    "slider.mass_ratio",
    "slider.mass",
    "drive.mode",
    "drive.omega",
    "drive.theta0",
    "initial.kind",
    "initial.p",
    "initial.v",
    "initial.velocity_projection",
    "initial.position_projection",
    "simulation.t_end",
    "simulation.samples",
    "simulation.formulation",
    "simulation.integrator",
    "simulation.rtol",
    "simulation.atol",
    "simulation.substeps",
    "simulation.projection_tolerance",
    "rod",
    "simulation",
    "nosuch.field",
];

const EXP_FIELDS: &[&str] = &[
    "name",
    "seed",
    "reference_mm",
    "bounds_mm.l1",
    "bounds_mm.l2",
    "population.kind",
    "population.outside",
    "population.chromosomes_mm",
    "ga.population_size",
    "ga.generations",
    "ga.crossover_probability",
    "ga.mutation_probability",
    "ga.elitism",
    "ga.penalty_cost",
    "ga.fitness",
    "rig_set",
    "notes",
    "paper.l1_mm",
];

const VALUES: &[&str] = &[
    "0",
    "-1",
    "1",
    "2",
    "3",
    "0.5",
    "1e-300",
    "1e-5",
    "1e308",
    "-1e308",
    "nan",
    "inf",
    "-inf",
    "9223372036854775807",
    "4294967295",
    "1e6",
    "1e3",
    "51",
    "0.03",
    "0.3",
    "true",
    "false",
    "\"x\"",
    "\"../../x\"",
    "\"rk4\"",
    "\"numerov\"",
    "\"dopri5\"",
    "\"augmented\"",
    "\"reduced\"",
    "\"free\"",
    "\"explicit\"",
    "\"nonlinear\"",
    "[]",
    "[1.0]",
    "[350.0, 50.0]",
    "[50.0, 350.0]",
    "[[50.0, 350.0], [49.0, 351.0]]",
    "{length=0.3}",
    "{kind=\"rank\"}",
    "{kind=\"inverse\", epsilon=0}",
    "1e-12",
    "-0.0",
    "12",
    "1e-13",
    "0.9999",
    "x=y",
];

/// A mutated TOML text: edits lines or characters of `base`.
fn mutate_text(g: &mut Gen, base: &str) -> String {
    let mut lines: Vec<String> = base.lines().map(String::from).collect();
    for _ in 0..1 + g.below(3) {
        if lines.is_empty() {
            break;
        }
        let i = g.below(lines.len());
        match g.below(6) {
            0 => {
                lines.remove(i);
            }
            1 => {
                let l = lines[i].clone();
                lines.insert(i, l);
            }
            2 => lines.truncate(i),
            3 => {
                let line = &mut lines[i];
                if !line.is_empty() {
                    let at = g.below(line.len());
                    let c = ['=', '[', ']', '"', '0', '-', 'e', '.', ' ', '#'][g.below(10)];
                    let mut bytes: Vec<char> = line.chars().collect();
                    let at = at.min(bytes.len() - 1);
                    bytes[at] = c;
                    *line = bytes.into_iter().collect();
                }
            }
            4 => {
                if let Some((k, _)) = lines[i].clone().split_once('=') {
                    lines[i] = format!("{k}= {}", g.pick(VALUES));
                }
            }
            _ => lines[i].push_str(g.pick(&[" = 1", "]", "\"", " # x", "x"])),
        }
    }
    lines.join("\n")
}

fn overrides(g: &mut Gen, fields: &[&str], prefix: &str) -> Vec<String> {
    (0..g.below(4))
        .map(|_| format!("{prefix}{}={}", g.pick(fields), g.pick(VALUES)))
        .collect()
}

#[derive(Default, Debug)]
struct Counts {
    inputs: usize,
    ok: usize,
    rejected: usize,
    skipped_budget: usize,
    panics: usize,
    bad_codes: usize,
    non_finite: usize,
    leftovers: usize,
}

fn leftovers(dir: &Path, keep: &[&Path]) -> Vec<PathBuf> {
    std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| !keep.contains(&p.as_path()))
        .collect()
}

/// No CSV field reads as NaN or an infinity.
fn finite_csv(bytes: &[u8]) -> bool {
    String::from_utf8_lossy(bytes).lines().all(|l| {
        l.split(',')
            .all(|f| f.trim().parse::<f64>().map_or(true, f64::is_finite))
    })
}

/// No JSON value is null (serde_json writes NaN and infinities as null; absent options
/// are skipped, not null).
/// Every number is a number: `null` only where `summary.json` withholds a value by rule
/// (an interval or standard error away from a verified optimum or at a bound, the
/// condition number of a singular J^T J, an unknown reference, the residual variance and
/// t quantile of a design whose optimality check could not be made).
fn finite_json(bytes: &[u8]) -> bool {
    const WITHHELD: [&str; 6] = [
        "ci95",
        "std_error",
        "condition_number",
        "reference",
        "residual_variance",
        "t_quantile",
    ];
    fn ok(v: &serde_json::Value) -> bool {
        match v {
            serde_json::Value::Null => false,
            serde_json::Value::Array(a) => a.iter().all(ok),
            serde_json::Value::Object(o) => o
                .iter()
                .all(|(k, v)| (v.is_null() && WITHHELD.contains(&k.as_str())) || ok(v)),
            _ => true,
        }
    }
    serde_json::from_slice(bytes).is_ok_and(|v: serde_json::Value| ok(&v))
}

/// Cheap enough to run inside the fuzz budget (the checks themselves always run).
fn affordable_rig(path: &Path, set: &[String]) -> bool {
    match Rig::load(path, set) {
        Ok(rig) => health::check_run(&rig, Output::Trajectory).map_or(true, |e| e.seconds < 5e-3),
        Err(_) => true,
    }
}

fn affordable_exp(path: &Path, set: &[String]) -> bool {
    let Ok(exp) = LoadedExperiment::load(path, set) else {
        return true;
    };
    let Ok(rig) = Rig::load(&exp.rig_path(), &exp.experiment.rig_set) else {
        return true;
    };
    if rig.validate().is_err() {
        return true;
    }
    let per = health::estimate(&rig, Output::Response);
    synth::check_budget(&exp.experiment, &per).map_or(true, |e| e.seconds < 2e-2)
}

fn one_case(
    g: &mut Gen,
    work: &Path,
    rig_text: &str,
    exp_text: &str,
    c: &mut Counts,
    what: &mut String,
) {
    let rig_path = work.join("rig.toml");
    let exp_path = work.join("exp.toml");
    let out_dir = work.join("out");
    std::fs::create_dir_all(&out_dir).unwrap();
    let synth_case = g.below(5) == 0;
    let text_mut = g.below(3) == 0;
    let rig = if text_mut && !synth_case {
        mutate_text(g, rig_text)
    } else {
        rig_text.to_string()
    };
    std::fs::write(&rig_path, &rig).unwrap();
    let shown: Vec<String>;
    let result: Result<Option<Vec<u8>>, CommandError> = if synth_case {
        let exp = if text_mut {
            mutate_text(g, exp_text)
        } else {
            exp_text.to_string()
        };
        std::fs::write(&exp_path, &exp).unwrap();
        let mut set = overrides(g, EXP_FIELDS, "");
        set.extend(overrides(g, RIG_FIELDS, "rig."));
        shown = set.clone();
        *what = format!("synth --set {set:?}\nexperiment:\n{exp}\nrig:\n{rig}");
        if !affordable_exp(&exp_path, &set) {
            c.skipped_budget += 1;
            return;
        }
        let dir = out_dir.join("res");
        app::synth(&exp_path, Some(g.next() % 4), &set, Some(&dir), false).map(|o| {
            let mut all = std::fs::read(dir.join("history.csv")).unwrap();
            all.extend(std::fs::read(dir.join("response.csv")).unwrap());
            assert!(o.result.solution.cost.is_finite());
            assert!(
                finite_json(&std::fs::read(dir.join("summary.json")).unwrap()),
                "summary.json holds a non-finite number (--set {set:?})"
            );
            Some(all)
        })
    } else {
        let set = overrides(g, RIG_FIELDS, "");
        shown = set.clone();
        *what = format!("simulate --set {set:?}\nrig:\n{rig}");
        if !affordable_rig(&rig_path, &set) {
            c.skipped_budget += 1;
            return;
        }
        let out = out_dir.join("t.csv");
        app::simulate(&rig_path, &set, Some(&out)).map(|o| {
            assert_eq!(std::fs::read(&out).unwrap(), o.csv);
            Some(o.csv)
        })
    };
    judge(
        result,
        &out_dir,
        &format!("--set {shown:?}, rig {rig:?}"),
        c,
    );
    let _ = std::fs::remove_dir_all(&out_dir);
}

/// Count one outcome: a success must hold only finite numbers, a failure must exit 2
/// and leave nothing in `out_dir`.
fn judge(
    result: Result<Option<Vec<u8>>, CommandError>,
    out_dir: &Path,
    shown: &str,
    c: &mut Counts,
) {
    match result {
        Ok(Some(bytes)) => {
            c.ok += 1;
            if !finite_csv(&bytes) {
                c.non_finite += 1;
                eprintln!("non-finite output: {shown}");
            }
        }
        Ok(None) => c.ok += 1,
        Err(e) => {
            c.rejected += 1;
            if e.exit_code() != 2 {
                c.bad_codes += 1;
                eprintln!("exit {}: {e} ({shown})", e.exit_code());
            }
            let left = leftovers(out_dir, &[]);
            if !left.is_empty() {
                c.leftovers += 1;
                eprintln!("failed run left {left:?}: {e} ({shown})");
            }
        }
    }
}

#[test]
fn mutated_inputs_never_panic_nan_or_leave_files() {
    let cases: usize = std::env::var("FLEXCRANK_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(10_000);
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    // a small rig (21 samples, Numerov at h = 1.25e-4 s) keeps each case cheap
    let rig_text = std::fs::read_to_string(root.join("experiments/rigs/paper-rig.toml"))
        .unwrap()
        .replace("t_end = 0.1 ", "t_end = 0.005")
        .replace("samples = 1001", "samples = 21");
    let exp_text = std::fs::read_to_string(root.join("experiments/paper/reduced-10x50.toml"))
        .unwrap()
        .replace("rig = \"../rigs/paper-rig.toml\"", "rig = \"rig.toml\"")
        .replace("generations = 50 ", "generations = 3  ");
    assert!(rig_text.contains("samples = 21") && exp_text.contains("generations = 3 "));
    // tmpfs where there is one: the atomic writes fsync, which a disk makes slow
    let shm = Path::new("/dev/shm");
    let work = if shm.is_dir() {
        tempfile::tempdir_in(shm).unwrap()
    } else {
        tempfile::tempdir().unwrap()
    };
    let seed = std::env::var("FLEXCRANK_FUZZ_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0x1559_0009);
    let mut g = Gen(seed);
    let mut c = Counts::default();
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let start = std::time::Instant::now();
    for i in 0..cases {
        c.inputs += 1;
        let mut what = String::new();
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            one_case(&mut g, work.path(), &rig_text, &exp_text, &mut c, &mut what)
        }));
        if let Err(payload) = r {
            c.panics += 1;
            let msg = payload
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            eprintln!("panic in case {i}: {msg}\n{what}\n----");
            let _ = std::fs::remove_dir_all(work.path().join("out"));
        }
    }
    std::panic::set_hook(hook);
    let secs = start.elapsed().as_secs_f64();
    eprintln!("fuzz: {c:?} in {secs:.1} s");
    assert_eq!(
        (c.panics, c.bad_codes, c.non_finite, c.leftovers),
        (0, 0, 0, 0),
        "{c:?}"
    );
    assert!(
        c.ok > cases / 20 && c.rejected > cases / 20,
        "{c:?}: too one-sided"
    );
}

/// A handful of real-binary cases: exit codes and leftovers as a user sees them.
#[test]
fn real_binary_cases() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o.csv");
    for (set, code) in [
        ("simulation.samples=11", 2),
        ("simulation.samples=501", 0),
        ("rod.height=1e-300", 2),
        ("simulation.samples=51", 2),
        ("rod={length=0.3}", 0),
        ("initial.kind=\"explicit\"", 2),
        // a state given beside kind = "rigid", which would ignore it
        ("initial.p=[0.0,0.0,0.4,0.0,0.0,0.0]", 2),
        ("simulation.integrator=\"rk4\"", 0),
    ] {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_flexcrank"))
            .args(["simulate", "experiments/rigs/paper-rig.toml", "--set", set])
            .args(["--out", out.to_str().unwrap()])
            .current_dir(&root)
            .output()
            .unwrap();
        assert_eq!(
            o.status.code(),
            Some(code),
            "{set}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        if code == 0 {
            assert!(finite_csv(&std::fs::read(&out).unwrap()));
            std::fs::remove_file(&out).unwrap();
        }
        assert!(leftovers(dir.path(), &[]).is_empty(), "{set}");
    }
}

/// Values for the identification tables and the files `merge` reads.
const ID_VALUES: &[&str] = &[
    "\"simulated\"",
    "\"csv\"",
    "\"least-squares\"",
    "\"de\"",
    "\"ga-paper\"",
    "\"random\"",
    "\"nelder-mead\"",
    "\"w_mid\"",
    "[\"w_mid\", \"dx\"]",
    "\"target.csv\"",
    "\"/dev/zero\"",
    "\".\"",
    "[0.045, 0.055]",
    "[0.055, 0.045]",
    "[0.0, 1e308]",
    "[0.345, 0.355]",
    "[1e300]",
    "[1.0, 2.0]",
    "{snr_db = -7000, seed = 1}",
    "{sigma_m = 1e200, seed = 1}",
    "{sigma_m = 1e-4, seed = 1}",
    "\"crank.length\"",
    "\"rod.youngs_modulus\"",
    "\"rod.length\"",
    "1e200",
    "-7000",
    "18446744073709551615",
    "1000000000000",
];

/// A hostile token for a CSV or JSON field.
const FIELD_VALUES: &[&str] = &[
    "NaN",
    "nan",
    "inf",
    "-inf",
    "-1",
    "0",
    "1",
    "2",
    "3",
    "-0.001",
    "1e308",
    "1e-320",
    "",
    "x",
    "paper",
    "seed",
    "de",
    "random",
    "xx",
    "true",
    "false",
    "18446744073709551615",
    "1000000000000",
    "null",
    "[]",
    "\"de\"",
];

/// A mutated CSV or JSON text: lines deleted, duplicated, truncated, swapped, or one
/// field (a comma-separated field, or a JSON value after `:`) replaced.
fn mutate_lines(g: &mut Gen, base: &str) -> String {
    let mut lines: Vec<String> = base.lines().map(String::from).collect();
    for _ in 0..1 + g.below(3) {
        if lines.is_empty() {
            break;
        }
        let i = g.below(lines.len());
        match g.below(6) {
            0 => {
                lines.remove(i);
            }
            1 => {
                let l = lines[i].clone();
                lines.insert(g.below(lines.len() + 1), l);
            }
            2 => lines.truncate(i),
            3 => {
                let j = g.below(lines.len());
                lines.swap(i, j);
            }
            _ => {
                let v = g.pick(FIELD_VALUES);
                let line = lines[i].clone();
                lines[i] = if let Some((k, rest)) = line.split_once(':') {
                    let comma = if rest.trim_end().ends_with(',') {
                        ","
                    } else {
                        ""
                    };
                    format!("{k}: {v}{comma}")
                } else {
                    let mut f: Vec<&str> = line.split(',').collect();
                    let at = g.below(f.len());
                    f[at] = v;
                    f.join(",")
                };
            }
        }
    }
    let mut s = lines.join("\n");
    if g.below(4) != 0 {
        s.push('\n');
    }
    s
}

/// A mutated identification experiment: line edits of its `[[design]]`, `[target]` and
/// `[optimizer]` tables with identification values, or the paper-path mutations.
fn mutate_identification(g: &mut Gen, base: &str) -> String {
    let mut lines: Vec<String> = base.lines().map(String::from).collect();
    let first = lines
        .iter()
        .position(|l| l.starts_with("[[design]]"))
        .unwrap_or(0);
    for _ in 0..1 + g.below(3) {
        let i = first + g.below(lines.len() - first);
        match g.below(5) {
            0 => {
                lines.remove(i);
            }
            1 => {
                let l = lines[i].clone();
                lines.insert(i, l);
            }
            2 => {
                let table = g.pick(&[
                    "[[design]]\nkey = \"rod.length\"\nbounds = [0.34, 0.36]\nreference = 0.35",
                    "[optimizer]\nmethod = \"de\"",
                    "[target.noise]\nsnr_db = 30.0\nseed = 1",
                    "initial = [0.05]",
                    "weights = [1.0, 1.0]",
                ]);
                lines.insert(i, table.to_string());
            }
            _ => {
                if let Some((k, _)) = lines[i].clone().split_once('=') {
                    let v = if g.below(3) == 0 {
                        g.pick(VALUES)
                    } else {
                        g.pick(ID_VALUES)
                    };
                    lines[i] = format!("{k}= {v}");
                }
            }
        }
        if lines.len() <= first {
            break;
        }
    }
    lines.join("\n")
}

/// Inputs to identification `synth` (mutated experiments and target CSVs) and to
/// `merge` (mutated manifest.json, runs.csv, trace.csv of two shards), in-process:
/// no panic, exit code 2 only for a refusal (nothing left in the output folder), a
/// success holds only finite numbers (null only where a value is withheld by rule).
#[test]
fn mutated_identification_and_merge_inputs() {
    let cases: usize = std::env::var("FLEXCRANK_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .map_or(6_000, |n: usize| n * 3 / 5);
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let rig_text = std::fs::read_to_string(root.join("experiments/rigs/paper-rig.toml"))
        .unwrap()
        .replace("t_end = 0.1 ", "t_end = 0.005")
        .replace("samples = 1001", "samples = 21");
    let id_text = std::fs::read_to_string(root.join("experiments/identify/paper-lengths.toml"))
        .unwrap()
        .replace("rig = \"../rigs/paper-rig.toml\"", "rig = \"rig.toml\"")
        + "\n[optimizer]\nbudget = 12\n";
    let csv_text = id_text.replace(
        "kind = \"simulated\"",
        "kind = \"csv\"\npath = \"target.csv\"\ntime_column = \"t\"\ncolumn = \"w_mid\"",
    );
    let shm = Path::new("/dev/shm");
    let work = if shm.is_dir() {
        tempfile::tempdir_in(shm).unwrap()
    } else {
        tempfile::tempdir().unwrap()
    };
    let w = work.path();
    std::fs::write(w.join("rig.toml"), &rig_text).unwrap();
    // the target CSV: the small rig's w_mid at the reference
    let traj = app::simulate(&w.join("rig.toml"), &[], None).unwrap();
    let text = String::from_utf8(traj.csv).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let (ti, wi) = (
        header.iter().position(|h| *h == "t").unwrap(),
        header.iter().position(|h| *h == "w_mid").unwrap(),
    );
    let target_csv: String = std::iter::once("t,w_mid".to_string())
        .chain(text.lines().skip(1).map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            format!("{},{}", f[ti], f[wi])
        }))
        .collect::<Vec<_>>()
        .join("\n");
    // two shards of a small comparison
    let exp_text = std::fs::read_to_string(root.join("experiments/paper/reduced-10x50.toml"))
        .unwrap()
        .replace("rig = \"../rigs/paper-rig.toml\"", "rig = \"rig.toml\"");
    std::fs::write(w.join("cmp.toml"), &exp_text).unwrap();
    let shards: Vec<Vec<(&str, String)>> = (1..=2)
        .map(|k| {
            let d = w.join(format!("shard{k}"));
            app::compare(
                &w.join("cmp.toml"),
                Some("de,random"),
                16,
                3,
                Some(&format!("{k}/2")),
                Some(&d),
            )
            .unwrap();
            ["manifest.json", "runs.csv", "trace.csv"]
                .map(|f| (f, std::fs::read_to_string(d.join(f)).unwrap()))
                .to_vec()
        })
        .collect();
    let mut g = Gen(0x1559_0018);
    let mut c = Counts::default();
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let start = std::time::Instant::now();
    for i in 0..cases {
        c.inputs += 1;
        let mut what = String::new();
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            if i % 3 == 0 {
                identification_case(
                    &mut g,
                    w,
                    &id_text,
                    &csv_text,
                    &target_csv,
                    &mut c,
                    &mut what,
                )
            } else {
                merge_case(&mut g, w, &shards, i % 25 == 1, &mut c, &mut what)
            }
        }));
        if let Err(payload) = r {
            c.panics += 1;
            let msg = payload
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            eprintln!("panic in case {i}: {msg}\n{what}\n----");
        }
        let _ = std::fs::remove_dir_all(w.join("out"));
    }
    std::panic::set_hook(hook);
    let secs = start.elapsed().as_secs_f64();
    eprintln!("fuzz (identification, merge): {c:?} in {secs:.1} s");
    assert_eq!(
        (c.panics, c.bad_codes, c.non_finite, c.leftovers),
        (0, 0, 0, 0),
        "{c:?}"
    );
    assert!(
        c.ok > cases / 20 && c.rejected > cases / 20,
        "{c:?}: too one-sided"
    );
}

fn identification_case(
    g: &mut Gen,
    w: &Path,
    id_text: &str,
    csv_text: &str,
    target_csv: &str,
    c: &mut Counts,
    what: &mut String,
) {
    let csv_target = g.below(2) == 0;
    let base = if csv_target { csv_text } else { id_text };
    let exp = if g.below(5) == 0 && csv_target {
        base.to_string()
    } else {
        mutate_identification(g, base)
    };
    let target = if csv_target && g.below(2) == 0 {
        mutate_lines(g, target_csv)
    } else {
        target_csv.to_string()
    };
    let path = w.join("id.toml");
    std::fs::write(&path, &exp).unwrap();
    std::fs::write(w.join("target.csv"), &target).unwrap();
    *what = format!("identification:\n{exp}\ntarget:\n{target}");
    if !affordable_exp(&path, &[]) {
        c.skipped_budget += 1;
        return;
    }
    let out_dir = w.join("out");
    std::fs::create_dir_all(&out_dir).unwrap();
    let dir = out_dir.join("res");
    let result = app::synth(&path, None, &[], Some(&dir), false).map(|o| {
        assert!(o.result.solution.cost.is_finite());
        assert!(
            finite_json(&std::fs::read(dir.join("summary.json")).unwrap()),
            "summary.json holds a non-finite number:\n{exp}"
        );
        let mut all = std::fs::read(dir.join("history.csv")).unwrap_or_default();
        all.extend(std::fs::read(dir.join("response.csv")).unwrap());
        Some(all)
    });
    judge(result, &out_dir, what, c);
}

/// Every JSON number finite; null only where infinite by rule: the ERT of a target no
/// run reached, and a fixed-budget error at a budget before some run's first scored
/// design (its best-so-far is infinite there).
fn finite_summary(bytes: &[u8]) -> bool {
    fn ok(v: &serde_json::Value, key: &str, in_budget: bool) -> bool {
        match v {
            serde_json::Value::Null => {
                ["ert_evaluations", "ert_ci95", "reference"].contains(&key)
                    || (in_budget && key.ends_with("_error_m"))
            }
            serde_json::Value::Array(a) => a
                .iter()
                .all(|x| ok(x, key, in_budget || key == "fixed_budget")),
            serde_json::Value::Object(o) => o.iter().all(|(k, v)| ok(v, k, in_budget)),
            _ => true,
        }
    }
    serde_json::from_slice(bytes).is_ok_and(|v: serde_json::Value| ok(&v, "", false))
}

fn merge_case(
    g: &mut Gen,
    w: &Path,
    shards: &[Vec<(&str, String)>],
    write: bool,
    c: &mut Counts,
    what: &mut String,
) {
    let out_dir = w.join("out");
    let dirs: Vec<PathBuf> = (0..shards.len())
        .map(|k| out_dir.join(format!("in{k}")))
        .collect();
    let (ms, mf) = (g.below(shards.len()), g.below(3));
    *what = String::from("merge:");
    for (k, files) in shards.iter().enumerate() {
        std::fs::create_dir_all(&dirs[k]).unwrap();
        for (f, (name, text)) in files.iter().enumerate() {
            let text = if (k, f) == (ms, mf) || g.below(12) == 0 {
                let t = mutate_lines(g, text);
                what.push_str(&format!("\n{k}/{name}:\n{t}"));
                t
            } else {
                text.clone()
            };
            std::fs::write(dirs[k].join(name), text).unwrap();
        }
    }
    let merged = out_dir.join("merged");
    if write {
        let result = app::merge(&dirs, &merged).map(|o| {
            assert!(finite_summary(
                &std::fs::read(merged.join("summary.json")).unwrap()
            ));
            let mut all = o.comparison.runs_csv();
            all.extend(o.comparison.trace_csv());
            Some(all)
        });
        if let Err(e) = &result {
            let left: Vec<PathBuf> = leftovers(&out_dir, &[dirs[0].as_path(), dirs[1].as_path()]);
            if !left.is_empty() {
                c.leftovers += 1;
                eprintln!("failed merge left {left:?}: {e}");
            }
        }
        judge_codes(result, what, c);
    } else {
        let refs: Vec<&Path> = dirs.iter().map(PathBuf::as_path).collect();
        let result = flexcrank::experiment::compare::merge(&refs)
            .map(|m| {
                if !finite_summary(&m.summary_json()) {
                    c.non_finite += 1;
                    eprintln!("summary.json holds null: {what}");
                }
                let mut all = m.runs_csv();
                all.extend(m.trace_csv());
                Some(all)
            })
            .map_err(|e| CommandError::Input(e.to_string()));
        judge_codes(result, what, c);
    }
}

/// [`judge`] without the leftover check (the caller made it).
fn judge_codes(result: Result<Option<Vec<u8>>, CommandError>, shown: &str, c: &mut Counts) {
    match result {
        Ok(Some(bytes)) => {
            c.ok += 1;
            if !finite_csv(&bytes) {
                c.non_finite += 1;
                eprintln!("non-finite output: {shown}");
            }
        }
        Ok(None) => c.ok += 1,
        Err(e) => {
            c.rejected += 1;
            if e.exit_code() != 2 {
                c.bad_codes += 1;
                eprintln!("exit {}: {e} ({shown})", e.exit_code());
            }
        }
    }
}
