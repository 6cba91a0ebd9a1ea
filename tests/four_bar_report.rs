//! The four-bar section's data files and figures: `four-bar/response.csv` and
//! `four-bar/landscape.csv` are the same bytes for 1 and 2 worker threads, the figures
//! are made from the written files (response, one map per declared slice, ECDF and
//! best-so-far cost), each drawn as a non-empty PNG, and REPORT.md shows each one in the
//! four-bar section. On a reduced copy of the shipped study file (one synthesis
//! experiment, one seed, one FE peer case, a small comparison and grid) to keep the test short.

use flexcrank::experiment::model::four_bar_figures;
use flexcrank::experiment::studies::four_bar;
use std::path::{Path, PathBuf};

mod common;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The shipped four-bar study with its paths absolute and a reduced budget: the first
/// synthesis experiment at one seed, the first FE peer case, 2 comparison instances of
/// 20 simulations and a 5 x 5 landscape grid (the slices as declared).
fn reduced_study(dir: &Path) -> PathBuf {
    let shipped = root().join("experiments/studies");
    let text = std::fs::read_to_string(shipped.join("four-bar.toml")).unwrap();
    let text = text.replace("\"../", &format!("\"{}/../", shipped.display()));
    let mut t: toml::Table = toml::from_str(&text).unwrap();
    let first = t["experiments"].as_array().unwrap()[0].clone();
    t.insert("experiments".into(), toml::Value::Array(vec![first]));
    t.insert("seeds".into(), toml::Value::Integer(1));
    // one FE peer case, the preset's (its curve is the response figure's second line)
    let peer = t["peer"].as_array().unwrap()[0].clone();
    t.insert("peer".into(), toml::Value::Array(vec![peer]));
    let c = t["comparison"].as_table_mut().unwrap();
    c.insert("seeds".into(), toml::Value::Integer(2));
    c.insert("budget".into(), toml::Value::Integer(20));
    let l = t
        .get_mut("landscape")
        .expect("the shipped study declares a landscape")
        .as_table_mut()
        .unwrap();
    l.insert("points".into(), toml::Value::Integer(5));
    let path = dir.join("four-bar.toml");
    std::fs::write(&path, toml::to_string(&t).unwrap()).unwrap();
    path
}

/// Run the reduced study on `threads` workers and write it under `out`; the figures
/// made from the written files, drawn into `out/figures`.
fn run_and_draw(
    study: &Path,
    out: &Path,
    threads: usize,
) -> (four_bar::FourBarResults, Vec<flexcrank::report::FigureFile>) {
    common::on_threads(threads, || {
        let r = four_bar::run(study).unwrap();
        four_bar::write(out, &r).unwrap();
        let specs = four_bar_figures::figures(out, r.landscape_slices).unwrap();
        let figs = out.join("figures");
        std::fs::create_dir_all(&figs).unwrap();
        let files = flexcrank::report::figures::write_figures(&figs, &specs).unwrap();
        (r, files)
    })
}

fn is_png(path: &Path) -> bool {
    let bytes = std::fs::read(path).unwrap_or_default();
    bytes.len() > 1000 && bytes.starts_with(b"\x89PNG\r\n\x1a\n")
}

#[test]
fn four_bar_data_files_and_figures_are_the_same_for_any_thread_count() {
    let tmp = tempfile::tempdir().unwrap();
    let study = reduced_study(tmp.path());
    let (one, two) = (tmp.path().join("one"), tmp.path().join("two"));
    let (r, files) = run_and_draw(&study, &one, 1);
    let (_, files2) = run_and_draw(&study, &two, 2);
    for f in [
        "four-bar/response.csv",
        "four-bar/landscape.csv",
        "four-bar/synthesis.csv",
        "four-bar/compare/runs.csv",
    ] {
        let a = std::fs::read(one.join(f)).unwrap();
        assert!(!a.is_empty(), "{f}");
        assert_eq!(a, std::fs::read(two.join(f)).unwrap(), "{f} differs");
    }
    // the synthesis's and the comparison's coupler models against the preset's peer
    // curve over their own samples: the rig without its axial field (the shipped files),
    // a few per cent off, not the unstiffened model's 99 %
    assert!(
        std::fs::read(one.join("four-bar/summary.json")).unwrap()
            == std::fs::read(two.join("four-bar/summary.json")).unwrap()
    );
    let used: Vec<&str> = r
        .synthesis_models
        .iter()
        .flat_map(|m| m.used_by.iter().map(|u| u.as_str()))
        .collect();
    assert_eq!(used, ["four-bar-lengths-reduced", "comparison"]);
    for m in &r.synthesis_models {
        assert!(
            m.rig_set.iter().any(|s| s == "coupler.axial=false"),
            "{m:?}"
        );
        assert!(m.w_mid_gap > r.peer_goal && m.w_mid_gap < 0.03, "{m:?}");
        assert!(m.theta3_gap_rad < 1e-3, "{m:?}");
    }
    assert_eq!(r.synthesis_models[0].samples, 601);
    // what was declared: 3 slices, 5 x 5 cells and the reference each
    let slices = r.landscape.len();
    assert!(slices >= 1);
    let text = std::fs::read_to_string(one.join("four-bar/landscape.csv")).unwrap();
    assert_eq!(text.lines().count(), 1 + slices * (5 * 5 + 1));
    for s in &r.landscape {
        let top = s.cost.iter().copied().fold(0.0, f64::max);
        assert!(top > 0.0, "{s:?}");
        // the noise-free target is the reference's own response
        assert!(s.reference[2] <= 1e-9 * top, "{:?}", s.reference);
    }
    // the response: the engine and the peer curve at the preset
    let response = std::fs::read_to_string(one.join("four-bar/response.csv")).unwrap();
    assert!(response.starts_with("curve,t_s,w_mid_m,theta3_rad\n"));
    assert_eq!(r.response.len(), 2, "engine and the preset's peer curve");
    // every figure, drawn twice with the same bytes
    assert_eq!(files.len(), 2 + slices + 2);
    for (a, b) in files.iter().zip(&files2) {
        assert!(a.name.starts_with("fig_four_bar_"), "{}", a.name);
        assert!(is_png(&a.path), "{} is not a non-empty PNG", a.name);
        assert_eq!(
            std::fs::read(&a.path).unwrap(),
            std::fs::read(&b.path).unwrap(),
            "{}",
            a.name
        );
        let data = |d: &Path| std::fs::read(d.join("figures").join(&a.data)).unwrap();
        assert_eq!(data(&one), data(&two), "{}", a.data);
        assert!(!a.caption.contains('\n'), "{}: one-line caption", a.name);
    }
}

#[test]
fn the_four_bar_figures_are_made_from_the_files_and_a_broken_file_is_an_error() {
    let tmp = tempfile::tempdir().unwrap();
    let study = reduced_study(tmp.path());
    let out = tmp.path().join("out");
    let r = four_bar::run(&study).unwrap();
    four_bar::write(&out, &r).unwrap();
    let landscape = out.join("four-bar/landscape.csv");
    let text = std::fs::read_to_string(&landscape).unwrap();
    // a cell's cost changed in the file changes the figure's data
    let before = four_bar_figures::figures(&out, r.landscape_slices).unwrap();
    let edited: String = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i == 1 {
                let mut f: Vec<&str> = l.split(',').collect();
                f[6] = "12345";
                f.join(",")
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    std::fs::write(&landscape, edited + "\n").unwrap();
    let after = four_bar_figures::figures(&out, r.landscape_slices).unwrap();
    assert_ne!(before, after);
    // a value that is not a number names the file and the line
    std::fs::write(&landscape, text.replacen(",cell,", ",cell,x", 1)).unwrap();
    let e = four_bar_figures::figures(&out, r.landscape_slices)
        .unwrap_err()
        .to_string();
    assert!(e.contains("landscape.csv") && e.contains("line 2"), "{e}");
    assert_eq!(e.lines().count(), 1, "{e}");
    std::fs::write(&landscape, text.replace("layer", "kind")).unwrap();
    let e = four_bar_figures::figures(&out, r.landscape_slices)
        .unwrap_err()
        .to_string();
    assert!(e.contains("must be experiment,x_key"), "{e}");
    // the summary records the slices: a deleted file, or one of another study, is refused
    let n = r.landscape.len();
    assert_eq!(r.landscape_slices, Some(n));
    std::fs::remove_file(&landscape).unwrap();
    let e = four_bar_figures::figures(&out, r.landscape_slices)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("landscape.csv") && e.contains(&format!("records {n} landscape slices")),
        "{e}"
    );
    std::fs::write(&landscape, &text).unwrap();
    let e = four_bar_figures::figures(&out, Some(0))
        .unwrap_err()
        .to_string();
    assert!(e.contains("records no landscape"), "{e}");
    let e = four_bar_figures::figures(&out, Some(n + 1))
        .unwrap_err()
        .to_string();
    assert!(e.contains(&format!("holds {n} slices")), "{e}");
    // a folder of an older version (no record) takes the file as it is
    assert_eq!(four_bar_figures::figures(&out, None).unwrap(), before);
}

/// What the report reads back from `four-bar/summary.json` is checked against what it can
/// derive: the optimiser table against `compare/runs.csv`, each synthesis verdict against
/// its best design and reference, gaps and statistics as numbers of their kind; and a
/// landscape cost that no RMS can be is refused.
#[test]
fn a_four_bar_summary_that_its_data_do_not_give_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let study = reduced_study(tmp.path());
    let out = tmp.path().join("out");
    let r = four_bar::run(&study).unwrap();
    four_bar::write(&out, &r).unwrap();
    let summary = out.join("four-bar/summary.json");
    let compare = out.join("four-bar/compare");
    let text = std::fs::read_to_string(&summary).unwrap();
    let read = |t: &str| -> four_bar::FourBarResults { serde_json::from_str(t).unwrap() };
    let check = |t: &str| {
        four_bar::check_read(&summary, read(t), &compare)
            .map(|_| ())
            .map_err(|e| e.to_string())
    };
    assert_eq!(check(&text), Ok(()));
    let edit = |f: &dyn Fn(&mut serde_json::Value)| {
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        f(&mut v);
        serde_json::to_string(&v).unwrap()
    };
    for (what, edited, expect) in [
        (
            "successes",
            edit(&|v| v["comparison"]["methods"][0]["successes"] = 2.into()),
            "comparison.methods",
        ),
        (
            "seeds",
            edit(&|v| v["comparison"]["seeds"] = 50.into()),
            "comparison:",
        ),
        (
            "recovered",
            edit(&|v| v["synthesis"][0]["recovered"] = false.into()),
            "synthesis[0].recovered",
        ),
        (
            "error",
            edit(&|v| v["synthesis"][0]["max_relative_error"] = 0.5.into()),
            "synthesis[0].max_relative_error",
        ),
        (
            "best",
            edit(&|v| v["synthesis"][0]["best"][0] = 0.2.into()),
            "synthesis[0].max_relative_error",
        ),
        (
            "correlation",
            edit(&|v| v["synthesis"][0]["max_correlation"] = 1.7.into()),
            "synthesis[0].condition_number",
        ),
        (
            "peer gap",
            edit(&|v| v["peer"][0]["w_mid_gap"] = (-0.01).into()),
            "peer[0]",
        ),
        (
            "model t_end",
            edit(&|v| v["synthesis_models"][0]["t_end_s"] = 5.into()),
            "synthesis_models[0]",
        ),
    ] {
        let e = check(&edited).expect_err(what);
        assert!(e.contains(expect), "{what}: {e}");
        assert_eq!(e.lines().count(), 1, "{what}: {e}");
    }
    let landscape = out.join("four-bar/landscape.csv");
    let csv = std::fs::read_to_string(&landscape).unwrap();
    let row = csv.lines().nth(1).unwrap();
    let mut f: Vec<&str> = row.split(',').collect();
    f[6] = "-0.5";
    std::fs::write(&landscape, csv.replacen(row, &f.join(","), 1)).unwrap();
    let e = four_bar_figures::figures(&out, r.landscape_slices)
        .unwrap_err()
        .to_string();
    assert!(e.contains("finite and >= 0"), "{e}");
}

#[test]
fn the_report_shows_every_four_bar_figure_in_its_section() {
    let tmp = tempfile::tempdir().unwrap();
    let study = reduced_study(tmp.path());
    let out = tmp.path().join("out");
    std::fs::create_dir_all(&out).unwrap();
    let rep = flexcrank::experiment::studies::study::reproduce(
        Path::new("experiments/paper"),
        &common::small_budget(1, 2, (3, 3), (2, 10)),
        &flexcrank::experiment::studies::study::Silent,
    )
    .unwrap();
    let r = four_bar::run(&study).unwrap();
    four_bar::write(&out, &r).unwrap();
    // as `reproduce` makes it: from the files
    flexcrank::experiment::results::output::write_reproduction(&out, &rep).unwrap();
    flexcrank::experiment::results::write_index(&out, &rep, &["four-bar"]).unwrap();
    let files = flexcrank::report::render(&out).unwrap();
    let report = std::fs::read_to_string(&files.report).unwrap();
    let section = &report[report.find("A second mechanism").unwrap()..];
    let section = &section[..section.find("Files and timing").unwrap()];
    let four_bar: Vec<_> = files
        .figures
        .iter()
        .filter(|f| f.name.starts_with("fig_four_bar_"))
        .collect();
    assert!(four_bar.len() >= 5, "{four_bar:?}");
    for f in four_bar {
        assert!(is_png(&f.path), "{}", f.name);
        assert!(
            section.contains(&format!("(figures/{})", f.name)),
            "{} not in the four-bar section",
            f.name
        );
    }
    assert!(report.contains("`four-bar/` (the four-bar: summary.json"));
    for heading in [
        "Response at the preset",
        "The synthesis's model",
        "The cost around the truth",
    ] {
        assert!(
            section.contains(&format!("\n\n**{heading}.**")),
            "{heading}: its own paragraph"
        );
    }
    // its models are above the validated model's 0.1 %, and the section says so
    assert!(
        section.contains("above the validated model's 0.1 %"),
        "{section}"
    );
}
