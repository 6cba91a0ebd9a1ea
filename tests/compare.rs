//! `flexcrank compare` / `merge` (issue 11): identical bytes for 1, 2 and 8 threads, for
//! reruns and for merged shards; bad input rejected on one line with exit 2 and nothing
//! written; the summary at a small budget as a golden snapshot.

use std::path::{Path, PathBuf};

use flexcrank::experiment::compare::{self, Comparison, Plan};
use flexcrank::experiment::LoadedExperiment;

mod common;
use common::{flexcrank as cli, sig};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn experiment(name: &str) -> LoadedExperiment {
    LoadedExperiment::load(&root().join("experiments/paper").join(name), &[]).unwrap()
}

/// Budget and seeds of the byte-identity tests: small, but every method restarts or
/// breeds several times within it.
const BUDGET: u64 = 40;
const SEEDS: u64 = 3;

fn run_on(threads: usize, exp: &LoadedExperiment, shard: Option<&str>) -> Comparison {
    let plan = Plan::new(None, BUDGET, SEEDS, shard).unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| compare::run(exp, &plan).unwrap().0)
}

fn bytes(c: &Comparison) -> [Vec<u8>; 3] {
    [c.runs_csv(), c.trace_csv(), c.summary_json()]
}

#[test]
fn bytes_identical_for_thread_counts_reruns_and_merged_shards() {
    let exp = experiment("reduced-10x50.toml");
    let one = run_on(1, &exp, None);
    assert_eq!(
        one.runs.len(),
        8 * (SEEDS as usize + 1),
        "a paper row and SEEDS instances per method"
    );
    let reference = bytes(&one);
    for threads in [2, 8, 2] {
        assert!(
            bytes(&run_on(threads, &exp, None)) == reference,
            "{threads} threads differ"
        );
    }
    let dir = tempfile::tempdir().unwrap();
    let [a, b, single, merged] = ["a", "b", "single", "merged"].map(|n| dir.path().join(n));
    run_on(2, &exp, Some("2/2")).write(&b, None).unwrap();
    run_on(1, &exp, Some("1/2")).write(&a, None).unwrap();
    one.write(&single, None).unwrap();
    compare::merge(&[b.as_path(), a.as_path()])
        .unwrap()
        .write(&merged, None)
        .unwrap();
    for file in [
        "runs.csv",
        "trace.csv",
        "instances.csv",
        "summary.json",
        "manifest.json",
        "ecdf.png",
        "error_vs_budget.png",
    ] {
        let s = std::fs::read(single.join(file)).unwrap();
        let m = std::fs::read(merged.join(file)).unwrap();
        assert!(s == m, "{file}: merged shards differ from one run");
    }
    // what a shard wrote reads back exactly
    assert_eq!(bytes(&compare::read(&single).unwrap()), reference);
}

#[test]
fn every_run_spends_its_budget_exactly() {
    let exp = experiment("enlarged-10x50.toml");
    let c = run_on(2, &exp, None);
    for r in &c.runs {
        assert_eq!(r.evaluations, BUDGET, "{} seed {}", r.method, r.seed);
        let last = r.trace.last().unwrap();
        assert!(last.evaluations <= BUDGET && last.best == r.best_error);
    }
}

fn rejected(args: &[&str], out: &Path, expect: &[&str]) {
    common::assert_rejected(args, expect);
    assert!(!out.exists(), "{args:?}: output written");
}

#[test]
fn bad_input_exits_2_on_one_line_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = out.to_str().unwrap();
    let e = "experiments/paper/reduced-10x50.toml";
    let base = [
        "compare",
        e,
        "--out-dir",
        o,
        "--seeds",
        "1",
        "--budget",
        "5",
    ];
    let with = |extra: &[&'static str]| {
        base.iter()
            .copied()
            .chain(extra.iter().copied())
            .collect::<Vec<_>>()
    };
    rejected(
        &with(&["--methods", "de,simplex"]),
        &out,
        &["--methods", "simplex", "unknown method"],
    );
    rejected(
        &with(&["--methods", "de,de"]),
        &out,
        &["--methods", "de", "twice"],
    );
    rejected(
        &["compare", e, "--out-dir", o, "--budget", "0"],
        &out,
        &["--budget = 0", "must lie in 1..="],
    );
    rejected(
        &with(&["--shard", "0/2"]),
        &out,
        &["--shard = 0/2", "1 <= K <= N"],
    );
    rejected(
        &with(&["--shard", "3/2"]),
        &out,
        &["--shard = 3/2", "1 <= K <= N"],
    );
    rejected(&with(&["--shard", "x"]), &out, &["--shard = x"]);
}

#[test]
fn merge_rejects_shards_of_different_runs() {
    let dir = tempfile::tempdir().unwrap();
    let d = |n: &str| dir.path().join(n);
    let reduced = experiment("reduced-10x50.toml");
    let enlarged = experiment("enlarged-10x50.toml");
    let shard = |exp: &LoadedExperiment, budget: u64, k: &str, to: &Path| {
        let plan = Plan::new(Some("random,de"), budget, 2, Some(k)).unwrap();
        compare::run(exp, &plan).unwrap().0.write(to, None).unwrap();
    };
    shard(&reduced, 5, "1/2", &d("r1"));
    shard(&reduced, 5, "2/2", &d("r2"));
    shard(&reduced, 6, "2/2", &d("r2b6"));
    shard(&enlarged, 5, "2/2", &d("e2"));
    let out = d("out");
    let path = |n: &str| d(n).to_str().unwrap().to_string();
    let o = out.to_str().unwrap().to_string();
    let r1_manifest = format!("differs from {}/manifest.json", path("r1"));
    for (other, expect) in [
        ("r2b6", vec!["budget = 6", "same budget", &r1_manifest]),
        (
            "e2",
            vec!["experiment_digest = enlarged-10x50", "same experiment"],
        ),
        ("r1", vec!["shard = 1/2", "twice"]),
    ] {
        let (r1, x) = (path("r1"), path(other));
        rejected(&["merge", &r1, &x, "--out-dir", &o], &out, &expect);
    }
    let r1 = path("r1");
    rejected(
        &["merge", &r1, "--out-dir", &o],
        &out,
        &["shard 2/2", "missing"],
    );
    let r2 = path("r2");
    let (code, err) = cli(&["merge", &r1, &r2, "--out-dir", &o]);
    assert_eq!(code, 0, "{err}");
}

/// A shard edited after the run: a seeded run's success flipped, an instance's
/// reference moved or its record deleted. `merge` checks each seeded run's success
/// against the reference recorded for its instance, and that reference against the
/// draws the instance can make, without simulating.
#[test]
fn merge_rechecks_each_seeded_runs_success_against_its_instance() {
    let dir = tempfile::tempdir().unwrap();
    let d = |n: &str| dir.path().join(n);
    let exp = experiment("reduced-10x50.toml");
    for k in ["1/2", "2/2"] {
        let plan = Plan::new(Some("levenberg-marquardt,random"), 30, 2, Some(k)).unwrap();
        let c = compare::run(&exp, &plan).unwrap().0;
        assert_eq!(
            c.instances.as_ref().unwrap().len(),
            1,
            "one seeded instance a shard"
        );
        c.write(&d(&k.replace('/', "of")), None).unwrap();
    }
    let out = d("out");
    let o = out.to_str().unwrap().to_string();
    let path = |n: &Path| n.to_str().unwrap().to_string();
    let (a, b) = (d("1of2"), d("2of2"));
    // a folder of another run without its manifest: its timing.json is not carried
    // over beside the merged results (a merge has no timing of its own)
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("timing.json"), "{\"wall_s\": 1}\n").unwrap();
    std::fs::write(out.join("notes.txt"), "mine\n").unwrap();
    let (code, err) = cli(&["merge", &path(&a), &path(&b), "--out-dir", &o]);
    assert_eq!(code, 0, "{err}");
    assert!(
        !out.join("timing.json").exists(),
        "a stale timing.json stays"
    );
    assert!(
        out.join("notes.txt").exists(),
        "a foreign file is carried over"
    );
    let instances = std::fs::read_to_string(out.join("instances.csv")).unwrap();
    assert_eq!(instances.lines().count(), 3, "{instances}");
    assert!(instances.starts_with("seed,reference_crank.length,reference_rod.length\n0,"));
    std::fs::remove_dir_all(&out).unwrap();
    // a cost of -0 (a run writes 0): refused rather than written back as -0
    let runs = std::fs::read_to_string(b.join("runs.csv")).unwrap();
    let line = runs.lines().nth(1).unwrap();
    let mut f: Vec<String> = line.split(',').map(String::from).collect();
    f[6] = "-0".into();
    std::fs::write(b.join("runs.csv"), runs.replace(line, &f.join(","))).unwrap();
    rejected(
        &["merge", &path(&a), &path(&b), "--out-dir", &o],
        &out,
        &["runs.csv line 2 best_error = -0", "never -0"],
    );
    std::fs::write(b.join("runs.csv"), &runs).unwrap();
    // the shard files are CSV: a quoted field reads as the plain one, so the merge of a
    // shard whose runs.csv quotes every field is byte-identical to the plain merge
    let merged = |what: &str| {
        let (code, err) = cli(&["merge", &path(&a), &path(&b), "--out-dir", &o]);
        assert_eq!(code, 0, "{what}: {err}");
        let bytes = std::fs::read(out.join("runs.csv")).unwrap();
        std::fs::remove_dir_all(&out).unwrap();
        bytes
    };
    let plain = merged("plain");
    let quoted: String = (runs.lines().enumerate())
        .map(|(i, l)| match i {
            0 => format!("{l}\n"),
            _ => {
                let f: Vec<String> = l.split(',').map(|v| format!("\"{v}\"")).collect();
                format!("{}\n", f.join(","))
            }
        })
        .collect();
    std::fs::write(b.join("runs.csv"), &quoted).unwrap();
    assert_eq!(merged("quoted"), plain);
    std::fs::write(b.join("runs.csv"), &runs).unwrap();
    // a seeded run's success flipped (a plausible edit: the row otherwise intact)
    let runs = std::fs::read_to_string(b.join("runs.csv")).unwrap();
    let (n, line) = runs
        .lines()
        .enumerate()
        .skip(1)
        .find(|(_, l)| l.split(',').nth(1) == Some("seed"))
        .unwrap();
    let flipped = match line.rsplit_once(',') {
        Some((head, "true")) => format!("{head},false"),
        Some((head, _)) => format!("{head},true"),
        None => unreachable!(),
    };
    let edited = runs.replace(line, &flipped);
    std::fs::write(b.join("runs.csv"), &edited).unwrap();
    rejected(
        &["merge", &path(&a), &path(&b), "--out-dir", &o],
        &out,
        &[
            &format!("runs.csv line {} success", n + 1),
            "instance's reference",
        ],
    );
    std::fs::write(b.join("runs.csv"), &runs).unwrap();
    // an instance's reference moved inside the bounds
    let inst = std::fs::read_to_string(b.join("instances.csv")).unwrap();
    let row = inst.lines().nth(1).unwrap();
    let mut f: Vec<String> = row.split(',').map(String::from).collect();
    f[1] = "0.05".into();
    std::fs::write(b.join("instances.csv"), inst.replace(row, &f.join(","))).unwrap();
    rejected(
        &["merge", &path(&a), &path(&b), "--out-dir", &o],
        &out,
        &["instances.csv line 2", "instance 1 draws"],
    );
    // no record: merge cannot check the shard's runs
    std::fs::remove_file(b.join("instances.csv")).unwrap();
    rejected(
        &["merge", &path(&a), &path(&b), "--out-dir", &o],
        &out,
        &["instances.csv = (missing)", "must record"],
    );
}

/// An error to 4 significant digits; below 1e-12 m it is round-off (the model
/// reproduces the target exactly at the reference) and shown as "< 1e-12".
fn rounded(e: f64) -> String {
    if e < 1e-12 {
        "< 1e-12".into()
    } else {
        sig(e, 4)
    }
}

/// Summary text: success, median error and ERT at each decade, rounded as the other
/// snapshots (errors to 4 significant digits, ERT to 4).
fn summary_text(c: &Comparison) -> String {
    let s = c.summary();
    let mut t = format!(
        "experiment: {}\nbudget: {}\nseeds: {}\n",
        s.experiment, s.budget, s.seeds
    );
    t.push_str("method | success | median error (m) | ERT 1e-3 | 1e-4 | 1e-5 | 1e-6 | 1e-7 | 1e-8 (simulations, reached fraction)\n");
    for m in &s.methods {
        let erts: Vec<String> = m
            .targets
            .iter()
            .step_by(5)
            .map(|x| match x.ert_evaluations {
                Some(e) => format!("{} ({:.2})", sig(e, 4), x.reached_fraction),
                None => "-".into(),
            })
            .collect();
        t.push_str(&format!(
            "{} | {:.2} | {} | {}\n",
            m.method,
            m.success_fraction,
            rounded(m.median_error_m),
            erts.join(" | ")
        ));
    }
    t
}

#[test]
fn summary_snapshot_at_a_small_budget() {
    let exp = experiment("reduced-10x50.toml");
    let plan = Plan::new(None, 60, 4, None).unwrap();
    let c = compare::run(&exp, &plan).unwrap().0;
    golden!("compare_reduced-10x50_budget60_seeds4", summary_text(&c));
}

/// Seeds are problem instances: the same instance (reference and initial population)
/// for every method of one seed, another one for another seed, so that a deterministic
/// method's runs differ across seeds; the experiment's own instance is its own row.
#[test]
fn seeds_are_instances_shared_by_the_methods() {
    let exp = experiment("reduced-10x50.toml");
    let plan = Plan::new(Some("levenberg-marquardt,nelder-mead"), 30, 3, None).unwrap();
    let c = compare::run(&exp, &plan).unwrap().0;
    let rows =
        |m: &str| -> Vec<&compare::RunRow> { c.runs.iter().filter(|r| r.method == m).collect() };
    for m in ["levenberg-marquardt", "nelder-mead"] {
        let r = rows(m);
        assert_eq!(r.len(), 4);
        assert_eq!(r[0].instance, compare::PAPER_INSTANCE);
        assert!(r[1..]
            .iter()
            .all(|r| r.instance == compare::SEEDED_INSTANCE));
        for i in 1..4 {
            for j in i + 1..4 {
                assert_ne!(
                    r[i].best, r[j].best,
                    "{m}: seeds {} and {} ran one run",
                    r[i].seed, r[j].seed
                );
            }
        }
    }
    // Both local methods evaluate the instance's initial population first, in order, so
    // their first trace point is the cost of its first design: equal on one instance
    // (same population and target), and it would differ if the methods saw two.
    let lm = rows("levenberg-marquardt");
    let nm = rows("nelder-mead");
    for (a, b) in lm.iter().zip(&nm) {
        assert_eq!((a.instance.as_str(), a.seed), (b.instance.as_str(), b.seed));
        assert_eq!(
            a.trace[0].best.to_bits(),
            b.trace[0].best.to_bits(),
            "seed {}: different instances",
            a.seed
        );
    }
    let s = c.summary();
    assert!(s.instance_rule.contains("instance"));
    assert_eq!(s.paper_instance.len(), 2);
    assert!(s.methods.iter().all(|m| m.runs == 3));
}
