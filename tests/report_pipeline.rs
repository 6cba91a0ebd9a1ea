//! Report pipeline end to end on a reduced budget (issue 4): reproduce -> write_report;
//! every figure decodes as a PNG of its listed size, REPORT.md has a row for every
//! scenario and a verdict for every claim, and the output is deterministic.
//!
//! `FLEXCRANK_REPORT_OUT=dir cargo test --release --test report_pipeline -- --ignored`
//! writes a full-budget report (100 seeds, or `FLEXCRANK_REPORT_SEEDS`) into `dir`.

use common::{PAPER_SCENARIOS, VARIANT_SCENARIOS};
use flexcrank::experiment::studies::study::{reproduce, Reproduction};
use flexcrank::report::markdown::TIMING_HEADING;
use flexcrank::report::{write_report, ReportFiles};
use std::fs;
use std::path::Path;
use std::sync::OnceLock;

mod common;

fn small() -> &'static Reproduction {
    static REP: OnceLock<Reproduction> = OnceLock::new();
    REP.get_or_init(|| {
        reproduce(
            Path::new("experiments/paper"),
            &common::small_budget(2, 5, (9, 7), (2, 60)),
            &flexcrank::experiment::studies::study::Silent,
        )
        .expect("reduced-budget reproduction runs")
    })
}

fn decode(path: &Path) -> (u32, u32, Vec<u8>) {
    let file = fs::File::open(path).expect("PNG file exists");
    let mut reader = png::Decoder::new(file)
        .read_info()
        .expect("valid PNG header");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("valid PNG data");
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

fn above_timing(text: &str) -> &str {
    let i = text
        .find(TIMING_HEADING)
        .expect("REPORT.md has a Timing section");
    &text[..i]
}

fn no_tmp_files(dir: &Path) {
    for d in [dir.to_path_buf(), dir.join("figures")] {
        for e in fs::read_dir(&d).unwrap() {
            let name = e.unwrap().file_name().to_string_lossy().into_owned();
            assert!(!name.ends_with(".tmp"), "temporary file left: {name}");
        }
    }
}

fn check(files: &ReportFiles, dir: &Path) {
    // The expected figures.
    let names: Vec<&str> = files.figures.iter().map(|f| f.name.as_str()).collect();
    for want in [
        "fig02_target.png",
        "fig05_reduced-10x50_error.png",
        "fig06_reduced-10x50_response.png",
        "fig07_reduced-10x250_error.png",
        "fig08_reduced-10x250_response.png",
        "fig09_reduced-20x50_error.png",
        "fig10_reduced-20x250_error.png",
        "fig11_enlarged-10x50_error.png",
        "fig12_enlarged-10x250_error.png",
        "fig13_enlarged-20x50_error.png",
        "fig14_enlarged-20x250_error.png",
        "fig15_enlarged-250_responses.png",
        "fig16_landscape.png",
        "fig16b_landscape_zoom.png",
        "fig17_robustness.png",
        "fig18_robustness_deviation.png",
    ] {
        assert!(names.contains(&want), "missing figure {want}: {names:?}");
    }
    for f in &files.figures {
        assert!(
            f.path.starts_with(dir.join("figures")),
            "{}",
            f.path.display()
        );
        let (w, h, px) = decode(&f.path);
        assert_eq!((w, h), (f.width, f.height), "{}", f.name);
        assert!(
            px.chunks(3).any(|p| p != &px[..3]),
            "{}: a blank image",
            f.name
        );
    }
    assert_eq!(files.report, dir.join("REPORT.md"));
    let text = fs::read_to_string(&files.report).unwrap();

    let bad = text
        .split(|c: char| !c.is_ascii_alphanumeric())
        .find(|w| ["NaN", "inf"].contains(w));
    assert!(bad.is_none(), "unformatted number {bad:?} in REPORT.md");
    // A table row for every one of the 12 scenarios in sections 2 and 3.
    for name in PAPER_SCENARIOS.iter().chain(VARIANT_SCENARIOS.iter()) {
        let rows = text
            .lines()
            .filter(|l| {
                l.strip_prefix(&format!("| {name}"))
                    .is_some_and(|rest| rest.starts_with(' '))
            })
            .count();
        assert!(rows >= 2, "{name}: {rows} table rows");
    }
    // A verdict line for each claim.
    for id in ["C1", "C2", "C3", "C4", "C5"] {
        let line = text
            .lines()
            .find(|l| l.starts_with(&format!("- **{id}:")))
            .unwrap_or_else(|| panic!("no verdict line for {id}"));
        assert!(line.contains("Verdict: **"), "{line}");
    }
    // Every figure embedded with a relative link.
    for f in &files.figures {
        assert!(
            text.contains(&format!("](figures/{})", f.name)),
            "{} not embedded",
            f.name
        );
    }
    // Sections in order, Timing last, no wall times above it.
    let mut at = 0;
    for h in [
        "## 1.", "## 2.", "## 3.", "## 4.", "## 5.", "## 6.", "## 7.", "## 8.", "## 9.", "## 10.",
    ] {
        let i = text[at..]
            .find(&format!("\n{h}"))
            .unwrap_or_else(|| panic!("section {h} missing or out of order"))
            + at;
        at = i + 1;
    }
    let after = &text[text.find(TIMING_HEADING).unwrap() + TIMING_HEADING.len()..];
    assert!(!after.contains("\n## "), "Timing is not the last section");

    // claims.json parses and carries every claim.
    let json: serde_json::Value =
        serde_json::from_slice(&fs::read(&files.claims).unwrap()).unwrap();
    let claims = json["claims"].as_array().unwrap();
    assert_eq!(
        claims.len(),
        8,
        "C1, C2, and C3-C5 for both enlarged readings"
    );
    assert!(json["thresholds"]["c5_alpha"].as_f64().is_some());
    no_tmp_files(dir);
}

#[test]
fn report_from_a_reduced_budget_is_complete_and_deterministic() {
    let start = std::time::Instant::now();
    let rep = small();
    assert_eq!(rep.scenarios.len(), 12);
    let elapsed = start.elapsed().as_secs_f64();
    assert!(
        elapsed < 60.0,
        "reduced-budget reproduction took {elapsed} s"
    );

    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    if let Ok(keep) = std::env::var("FLEXCRANK_REPORT_SMALL_OUT") {
        write_report(Path::new(&keep), rep).unwrap();
    }
    let fa = write_report(&a, rep).unwrap();
    check(&fa, &a);
    let fb = write_report(&b, rep).unwrap();
    check(&fb, &b);

    let ta = fs::read_to_string(&fa.report).unwrap();
    let tb = fs::read_to_string(&fb.report).unwrap();
    assert_eq!(
        ta, tb,
        "REPORT.md is byte-stable (issue 9): no wall times in it"
    );
    assert!(above_timing(&ta).len() < ta.len());
    assert_eq!(fs::read(&fa.claims).unwrap(), fs::read(&fb.claims).unwrap());
    assert_eq!(fa.figures.len(), fb.figures.len());
    for (x, y) in fa.figures.iter().zip(&fb.figures) {
        assert_eq!(x.name, y.name);
        assert_eq!(
            fs::read(&x.path).unwrap(),
            fs::read(&y.path).unwrap(),
            "{} differs",
            x.name
        );
    }

    // Rewriting into the same folder overwrites cleanly.
    let again = write_report(&a, rep).unwrap();
    assert_eq!(again.figures, fa.figures);
    check(&again, &a);
}

/// Every PNG under `dir`, recursively.
fn pngs(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for e in fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            pngs(&p, out);
        } else if p.extension().is_some_and(|x| x == "png") {
            out.push(p);
        }
    }
}

/// The rows of a CSV (header first), fields split with quoted commas kept.
fn csv_rows(text: &str) -> Vec<Vec<String>> {
    text.lines()
        .map(|l| {
            let (mut fields, mut cur, mut quoted) = (Vec::new(), String::new(), false);
            for c in l.chars() {
                match c {
                    '"' => quoted = !quoted,
                    ',' if !quoted => fields.push(std::mem::take(&mut cur)),
                    _ => cur.push(c),
                }
            }
            fields.push(cur);
            fields
        })
        .collect()
}

#[test]
fn every_figure_has_its_data_beside_it() {
    use flexcrank::experiment::model::figures::Drawing;
    use flexcrank::experiment::model::ReportModel;
    let rep = small();
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let files = write_report(dir, rep).unwrap();
    // The comparisons' own folders, as `reproduce` writes them.
    for c in &rep.comparisons {
        let sub = dir.join("compare").join(&c.comparison.manifest.experiment);
        fs::create_dir_all(&sub).unwrap();
        c.comparison.write(&sub, None).unwrap();
    }
    let mut all = Vec::new();
    pngs(dir, &mut all);
    assert!(all.len() >= files.figures.len() + 2 * rep.comparisons.len());
    for png in &all {
        let csv = png.with_extension("csv");
        assert!(csv.is_file(), "{} has no data file", png.display());
        let rows = csv_rows(&fs::read_to_string(&csv).unwrap());
        assert!(rows.len() > 1, "{}: no rows", csv.display());
        assert!(
            rows.iter().all(|r| r.len() == rows[0].len()),
            "{}: ragged rows",
            csv.display()
        );
        assert!(
            rows.iter().flatten().all(|f| f != "-0" && f != "NaN"),
            "{}: -0 or NaN written",
            csv.display()
        );
    }
    // Every plotted series of every figure of the report, point for point.
    let model = ReportModel::load(dir).unwrap();
    let text = fs::read_to_string(&files.report).unwrap();
    for spec in &model.figures {
        let data = spec.name.replace(".png", ".csv");
        assert!(
            text.contains(&format!("](figures/{data})")),
            "REPORT.md does not name {data}"
        );
        let rows = csv_rows(&fs::read_to_string(dir.join("figures").join(&data)).unwrap());
        let count = |col: usize, v: &str| rows[1..].iter().filter(|r| r[col] == v).count();
        match &spec.drawing {
            Drawing::Line(c) => {
                assert_eq!(rows[0][0], "series", "{data}");
                for (k, s) in c.series.iter().enumerate() {
                    let name = flexcrank::report::data::series_name(&s.name, k);
                    assert_eq!(count(0, &name), s.points.len(), "{data}: series {name}");
                }
                let n: usize = c.series.iter().map(|s| s.points.len()).sum();
                assert_eq!(rows.len() - 1, n, "{data}: one row per point");
            }
            Drawing::Map(m) => {
                assert_eq!(count(0, "cell"), m.values.len(), "{data}: cells");
                for (k, p) in m.paths.iter().enumerate() {
                    let name = flexcrank::report::data::series_name(&p.name, k);
                    let n = rows[1..]
                        .iter()
                        .filter(|r| r[0] == "path" && r[1] == name)
                        .count();
                    assert_eq!(n, p.points.len(), "{data}: path {name}");
                }
                assert_eq!(
                    count(0, "point"),
                    m.markers.len(),
                    "{data}: labelled points"
                );
            }
        }
    }
    // Every table REPORT.md names exists.
    for t in flexcrank::report::tables::names(&model) {
        assert!(dir.join("tables").join(&t.name).is_file(), "{}", t.name);
        assert!(
            text.contains(&format!("](tables/{})", t.name)),
            "{}",
            t.name
        );
    }
}

/// What a reader sees speaks of the mechanism and the method: no issue numbers, source
/// files or Rust items.
#[test]
fn the_report_speaks_no_internal_language() {
    let tmp = tempfile::tempdir().unwrap();
    let files = write_report(tmp.path(), small()).unwrap();
    let text = fs::read_to_string(&files.report).unwrap();
    for bad in [
        "issue ",
        "Issue ",
        ".rs",
        "::",
        "src/",
        "SUCCESS_MM",
        "_MIN =",
        "0..",
        "1 threads",
    ] {
        assert!(!text.contains(bad), "REPORT.md contains {bad:?}");
    }
}

#[test]
fn a_second_reproduction_gives_the_same_report() {
    let first = small();
    let second = reproduce(
        Path::new("experiments/paper"),
        &first.budget,
        &flexcrank::experiment::studies::study::Silent,
    )
    .unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let fa = write_report(&tmp.path().join("a"), first).unwrap();
    let fb = write_report(&tmp.path().join("b"), &second).unwrap();
    let ta = fs::read_to_string(&fa.report).unwrap();
    let tb = fs::read_to_string(&fb.report).unwrap();
    assert_eq!(ta, tb, "two reproductions give the same REPORT.md bytes");
    for (x, y) in fa.figures.iter().zip(&fb.figures) {
        assert_eq!(
            fs::read(&x.path).unwrap(),
            fs::read(&y.path).unwrap(),
            "{}",
            x.name
        );
    }
}

#[test]
fn a_missing_output_folder_is_created_and_a_file_in_the_way_is_an_error() {
    let tmp = tempfile::tempdir().unwrap();
    let deep = tmp.path().join("x").join("results");
    write_report(&deep, small()).unwrap();
    assert!(deep.join("REPORT.md").is_file());
    let blocked = tmp.path().join("blocked");
    fs::write(&blocked, b"not a folder").unwrap();
    let err = write_report(&blocked, small()).unwrap_err();
    assert!(
        err.path().starts_with(&blocked),
        "error names the path: {err}"
    );
}

/// A place the report writes that exists with the wrong kind (a file where its figures
/// folder goes, a folder where REPORT.md goes) stops it before anything is written,
/// naming the place, as a results-folder error (exit 2 from the command line).
#[test]
fn a_report_place_of_the_wrong_kind_is_refused_before_writing() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    write_report(dir, small()).unwrap();
    for (name, folder) in [
        ("figures", false),
        ("tables", false),
        ("REPORT.md", true),
        ("claims.json", true),
    ] {
        let path = dir.join(name);
        let saved = tmp.path().join("saved");
        fs::rename(&path, &saved).unwrap();
        if folder {
            fs::create_dir(&path).unwrap();
        } else {
            fs::write(&path, b"in the way").unwrap();
        }
        let before = tree(dir);
        let err = flexcrank::report::render(dir).unwrap_err();
        assert!(
            matches!(err, flexcrank::report::ReportError::Results { .. }),
            "{name}: {err}"
        );
        assert!(err.path().ends_with(name), "{name}: {err}");
        assert!(err.to_string().contains("must be a"), "{name}: {err}");
        assert_eq!(tree(dir), before, "{name}: nothing written");
        if folder {
            fs::remove_dir(&path).unwrap();
        } else {
            fs::remove_file(&path).unwrap();
        }
        fs::rename(&saved, &path).unwrap();
    }
}

#[test]
#[ignore = "full budget; set FLEXCRANK_REPORT_OUT"]
fn full_report() {
    let Ok(out) = std::env::var("FLEXCRANK_REPORT_OUT") else {
        return;
    };
    let seeds = std::env::var("FLEXCRANK_REPORT_SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(100);
    let rep = reproduce(
        Path::new("experiments/paper"),
        &flexcrank::experiment::studies::study::Budget {
            seeds,
            ..common::study_budget()
        },
        &flexcrank::experiment::studies::study::Silent,
    )
    .unwrap();
    let start = std::time::Instant::now();
    let files = write_report(Path::new(&out), &rep).unwrap();
    eprintln!(
        "report: {} figures in {:.2} s",
        files.figures.len(),
        start.elapsed().as_secs_f64()
    );
}

/// Every file under `dir` with its bytes, by path relative to `dir`.
fn tree(dir: &Path) -> std::collections::BTreeMap<std::path::PathBuf, Vec<u8>> {
    let mut out = std::collections::BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.insert(
                    p.strip_prefix(dir).unwrap().to_path_buf(),
                    fs::read(&p).unwrap(),
                );
            }
        }
    }
    out
}

#[test]
fn the_report_is_made_from_the_result_files_and_they_hold_the_reproduction() {
    use flexcrank::experiment::results::Results;
    let rep = small();
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    write_report(dir, rep).unwrap();
    // What the files hold is what was computed, to the bit.
    let r = Results::load(dir).unwrap();
    assert_eq!(r.scenarios.len(), rep.scenarios.len());
    for (a, b) in r.scenarios.iter().zip(&rep.scenarios) {
        let name = &b.experiment.name;
        assert_eq!(a.experiment, b.experiment, "{name}: experiment");
        assert_eq!(
            Some(&a.ga),
            b.seeded.solution.ga.as_ref(),
            "{name}: GA record"
        );
        assert_eq!(a.rig, b.seeded.rig, "{name}: rig");
        assert_eq!(a.seed, b.seeded.seed, "{name}: seed");
        assert_eq!(a.times, b.seeded.times, "{name}: times");
        assert_eq!(a.target, b.seeded.target, "{name}: target");
        assert_eq!(a.best_response, b.seeded.best_response, "{name}: response");
        assert_eq!(a.robustness, b.robustness, "{name}: robustness");
        assert_eq!(a.paper_check, b.paper_check, "{name}: paper check");
        assert_eq!(a.paper_response, b.paper_response, "{name}: paper response");
    }
    assert_eq!(
        (r.budget.seeds, r.budget.max_generations, r.budget.landscape),
        (
            rep.budget.seeds,
            rep.budget.max_generations,
            rep.budget.landscape
        )
    );
    assert_eq!(r.landscape, rep.landscape);
    assert_eq!((&r.times, &r.target), (&rep.times, &rep.target));
    assert_eq!(r.local_minima, rep.local_minima);
    assert_eq!(r.identification, rep.identification);
    assert!(!rep.comparisons.is_empty(), "the budget runs a comparison");
    assert_eq!(r.comparisons.len(), rep.comparisons.len());
    for (a, b) in r.comparisons.iter().zip(&rep.comparisons) {
        assert_eq!((a.family, a.scenario), (b.family, b.scenario));
        assert_eq!(a.comparison, b.comparison);
    }
    // Made again from the files alone, with every report file removed first: the same
    // bytes.
    let before = tree(dir);
    for made in ["REPORT.md", "claims.json", "figures", "tables"] {
        let p = dir.join(made);
        if p.is_dir() {
            fs::remove_dir_all(&p).unwrap();
        } else {
            fs::remove_file(&p).unwrap();
        }
    }
    flexcrank::report::render(dir).unwrap();
    let after = tree(dir);
    let differ: Vec<_> = before
        .keys()
        .filter(|k| before.get(*k) != after.get(*k))
        .collect();
    assert!(
        differ.is_empty(),
        "differ after rendering again: {differ:?}"
    );
    assert_eq!(before.len(), after.len());
}

#[test]
fn a_missing_or_broken_result_file_stops_the_report_naming_it() {
    let rep = small();
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    write_report(dir, rep).unwrap();
    let report = fs::read(dir.join("REPORT.md")).unwrap();
    let name = &rep.scenarios[1].experiment.name;
    let err = |dir: &Path| match flexcrank::report::render(dir) {
        Ok(_) => panic!("the report was made from a broken folder"),
        Err(e) => e.to_string(),
    };

    let robustness = dir.join("robustness").join(format!("{name}.csv"));
    let text = fs::read_to_string(&robustness).unwrap();
    fs::remove_file(&robustness).unwrap();
    let e = err(dir);
    assert!(e.contains(&robustness.display().to_string()), "{e}");
    assert!(!e.contains('\n'), "one line: {e}");

    // a number that is not one: the file, the line and the column
    let mut rows: Vec<String> = text.lines().map(str::to_string).collect();
    let cut = rows[1].rfind(',').unwrap();
    rows[1] = format!("{},maybe", &rows[1][..cut]);
    fs::write(&robustness, rows.join("\n") + "\n").unwrap();
    let e = err(dir);
    assert!(
        e.contains(&robustness.display().to_string())
            && e.contains("line 2")
            && e.contains("success"),
        "{e}"
    );
    // a success flag the lengths beside it contradict: the line and both lengths
    let mut rows: Vec<String> = text.lines().map(str::to_string).collect();
    let cut = rows[1].rfind(',').unwrap();
    let flipped = if rows[1].ends_with("true") {
        "false"
    } else {
        "true"
    };
    rows[1] = format!("{},{flipped}", &rows[1][..cut]);
    fs::write(&robustness, rows.join("\n") + "\n").unwrap();
    let e = err(dir);
    assert!(
        e.contains(&robustness.display().to_string())
            && e.contains(&format!("line 2: success = {flipped}, but ("))
            && e.contains("within the tolerance of the reference"),
        "{e}"
    );
    fs::write(&robustness, &text).unwrap();

    let history = dir.join("scenarios").join(name).join("history.csv");
    let h = fs::read_to_string(&history).unwrap();
    let mut lines: Vec<String> = h.lines().map(str::to_string).collect();
    lines[3] = lines[3].replacen(',', ",x", 1);
    fs::write(&history, lines.join("\n") + "\n").unwrap();
    let e = err(dir);
    assert!(
        e.contains(&history.display().to_string())
            && e.contains("line 4")
            && e.contains("best_error"),
        "{e}"
    );
    fs::write(&history, &h).unwrap();

    let index = dir.join("reproduction.json");
    let i = fs::read_to_string(&index).unwrap();
    fs::write(
        &index,
        i.replacen(
            "\"landscape_scenario\": \"",
            "\"landscape_scenario\": \"no-",
            1,
        ),
    )
    .unwrap();
    let e = err(dir);
    assert!(
        e.contains("reproduction.json") && e.contains("landscape_scenario"),
        "{e}"
    );
    // the verdict rules are the folder's: a rule without its comparison's rule is an
    // error, and a changed threshold is what the report states and applies
    let cheapest = i
        .find("\"cheapest\": {")
        .expect("the index holds the cheapest rule");
    let end = cheapest + i[cheapest..].find('}').unwrap() + 1;
    fs::write(
        &index,
        format!("{}\"cheapest\": null{}", &i[..cheapest], &i[end..]),
    )
    .unwrap();
    let e = err(dir);
    assert!(
        e.contains("reproduction.json") && e.contains("rules.cheapest is null"),
        "{e}"
    );
    // a rule out of its range in the folder: the index, the field and the rule
    fs::write(
        &index,
        i.replacen("\"c3_success_max\": 0.5", "\"c3_success_max\": 0.95", 1),
    )
    .unwrap();
    let e = err(dir);
    assert!(
        e.contains(
            "reproduction.json: claims.c3_success_max = 0.95: must not exceed c1_success_min (0.9)"
        ),
        "{e}"
    );
    fs::write(
        &index,
        i.replacen("\"c5_alpha\": 0.05", "\"c5_alpha\": 0.01", 1),
    )
    .unwrap();
    flexcrank::report::render(dir).unwrap();
    let claims = fs::read_to_string(dir.join("claims.json")).unwrap();
    assert!(claims.contains("\"c5_alpha\": 0.01"), "{claims}");
    assert!(claims.contains("gives p >= 0.01"));
    assert!(!claims.contains("gives p >= 0.05"));
    fs::write(&index, &i).unwrap();
    flexcrank::report::render(dir).unwrap();
    assert_eq!(fs::read(dir.join("REPORT.md")).unwrap(), report);

    // a study the index lists, without its file
    let ident = dir.join("identification").join("summary.json");
    let id = fs::read(&ident).unwrap();
    fs::remove_file(&ident).unwrap();
    let e = err(dir);
    assert!(e.contains(&ident.display().to_string()), "{e}");
    fs::write(&ident, &id).unwrap();

    // a landscape whose rows are not the grid
    let land = dir.join("landscape.csv");
    let l = fs::read_to_string(&land).unwrap();
    let mut rows: Vec<&str> = l.lines().collect();
    rows.swap(1, 2);
    fs::write(&land, rows.join("\n") + "\n").unwrap();
    let e = err(dir);
    assert!(e.contains("landscape.csv") && e.contains("grid"), "{e}");
    fs::write(&land, &l).unwrap();

    // target and best swapped in a response's header
    let response = dir.join("scenarios").join(name).join("response.csv");
    let r = fs::read_to_string(&response).unwrap();
    fs::write(
        &response,
        r.replacen("target_w_mid,best_w_mid", "best_w_mid,target_w_mid", 1),
    )
    .unwrap();
    let e = err(dir);
    assert!(
        e.contains(&response.display().to_string()) && e.contains("target_<column>"),
        "{e}"
    );
    fs::write(&response, &r).unwrap();

    // nothing of the report was written by the failed attempts
    assert_eq!(fs::read(dir.join("REPORT.md")).unwrap(), report);
    flexcrank::report::render(dir).unwrap();
    assert_eq!(fs::read(dir.join("REPORT.md")).unwrap(), report);
}

/// Tampered robustness and history data are refused, naming the file, the row and the
/// rule (before, the report was made from them with exit 0 and its verdicts changed):
/// robustness rows must be the declared seeds 0..N-1 once each, with finite
/// non-negative values, a convergence generation within the run's generations and at
/// least one simulation; history rows the generations 0..G in order, finite, with the
/// run's best equal to summary.json's best_error.
#[test]
fn tampered_robustness_and_history_rows_stop_the_report() {
    let rep = small();
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    write_report(dir, rep).unwrap();
    let name = &rep.scenarios[0].experiment.name;
    let err = |dir: &Path| match flexcrank::report::render(dir) {
        Ok(_) => panic!("the report was made from a tampered folder"),
        Err(e) => e.to_string(),
    };
    let robustness = dir.join("robustness").join(format!("{name}.csv"));
    let text = fs::read_to_string(&robustness).unwrap();
    let rows: Vec<String> = text.lines().map(str::to_string).collect();
    assert_eq!(rows.len(), 3, "two seeds: {text}");
    // (rows after the header, what the error must say)
    let field = |row: &str, k: usize, v: &str| {
        let mut f: Vec<&str> = row.split(',').collect();
        f[k] = v;
        f.join(",")
    };
    let cases: Vec<(Vec<String>, Vec<&str>)> = vec![
        (vec![], vec!["has 0 rows", "budget.seeds = 2"]),
        (
            vec![rows[1].clone()],
            vec!["has 1 rows", "budget.seeds = 2"],
        ),
        (
            vec![rows[1].clone(), rows[1].clone()],
            vec!["line 3", "seed = 0", "listed twice"],
        ),
        (
            vec![rows[1].clone(), rows[2].clone(), rows[2].clone()],
            vec!["line 4", "seed = 1", "listed twice"],
        ),
        (
            vec![field(&rows[1], 3, "NaN"), rows[2].clone()],
            vec!["line 2", "best_error_m = NaN", "finite and non-negative"],
        ),
        (
            vec![field(&rows[1], 3, "-1"), rows[2].clone()],
            vec!["line 2", "best_error_m = -1", "finite and non-negative"],
        ),
        (
            vec![field(&rows[1], 4, "6"), rows[2].clone()],
            vec!["line 2", "convergence_generation = 6", "0..=5"],
        ),
        (
            vec![field(&rows[1], 5, "0"), rows[2].clone()],
            vec!["line 2", "evaluations = 0"],
        ),
    ];
    for (body, expect) in cases {
        let mut t = rows[0].clone() + "\n";
        for r in &body {
            t.push_str(r);
            t.push('\n');
        }
        fs::write(&robustness, &t).unwrap();
        let e = err(dir);
        assert!(e.contains(&robustness.display().to_string()), "{e}");
        for x in expect {
            assert!(e.contains(x), "{t}: {e:?} lacks {x:?}");
        }
        assert!(!e.contains('\n'), "one line: {e}");
    }
    fs::write(&robustness, &text).unwrap();

    // the declared seeds no longer those of the rows
    let index = dir.join("reproduction.json");
    let i = fs::read_to_string(&index).unwrap();
    assert!(i.contains("\"seeds\": 2"), "{i}");
    fs::write(&index, i.replacen("\"seeds\": 2", "\"seeds\": 3", 1)).unwrap();
    let e = err(dir);
    assert!(
        e.contains("has 2 rows") && e.contains("budget.seeds = 3"),
        "{e}"
    );
    fs::write(&index, i.replacen("\"seeds\": 2", "\"seeds\": 1", 1)).unwrap();
    let e = err(dir);
    assert!(e.contains("line 3") && e.contains("seed = 1"), "{e}");
    fs::write(&index, &i).unwrap();

    let history = dir.join("scenarios").join(name).join("history.csv");
    let h = fs::read_to_string(&history).unwrap();
    let lines: Vec<String> = h.lines().map(str::to_string).collect();
    assert_eq!(lines.len(), 7, "generations 0 to 5: {h}");
    let first = |row: &str, v: &str| {
        let (_, rest) = row.split_once(',').unwrap();
        let (_, rest) = rest.split_once(',').unwrap();
        format!("{},{v},{rest}", row.split(',').next().unwrap())
    };
    let cases: Vec<(Vec<String>, Vec<&str>)> = vec![
        (vec![], vec!["has 0 rows", "6 rows"]),
        (lines[1..4].to_vec(), vec!["has 3 rows", "6 rows"]),
        (
            [&lines[1..3], &lines[4..7], &lines[6..7]].concat(),
            vec!["line 4", "generation = 3", "must be 2"],
        ),
        (
            [&lines[1..3], &[first(&lines[3], "NaN")][..], &lines[4..7]].concat(),
            vec!["line 4", "best_error = NaN", "finite"],
        ),
    ];
    for (body, expect) in cases {
        let mut t = lines[0].clone() + "\n";
        for r in &body {
            t.push_str(r);
            t.push('\n');
        }
        fs::write(&history, &t).unwrap();
        let e = err(dir);
        assert!(e.contains(&history.display().to_string()), "{e}");
        for x in expect {
            assert!(e.contains(x), "{t}: {e:?} lacks {x:?}");
        }
    }
    fs::write(&history, &h).unwrap();

    // summary.json's best error no longer the run's
    let summary = dir.join("scenarios").join(name).join("summary.json");
    let s = fs::read_to_string(&summary).unwrap();
    let at = s
        .find("\"best_error\": ")
        .expect("summary.json has best_error");
    let end = at + s[at..].find(',').unwrap();
    let written = s[at..end].to_string();
    let best: f64 = written["\"best_error\": ".len()..].parse().unwrap();
    fs::write(
        &summary,
        s.replacen(&written, &format!("\"best_error\": {}", best * 0.5), 1),
    )
    .unwrap();
    let e = err(dir);
    assert!(
        e.contains(&history.display().to_string())
            && e.contains("must equal summary.json's best_error"),
        "{e}"
    );
    fs::write(&summary, s.replacen(&written, "\"best_error\": -1.0", 1)).unwrap();
    let e = err(dir);
    assert!(
        e.contains("best_error = -1") && e.contains("non-negative"),
        "{e}"
    );
    fs::write(&summary, &s).unwrap();
    flexcrank::report::render(dir).expect("the folder as written is accepted");
}
