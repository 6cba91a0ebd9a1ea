//! The reproduction's figures (issue 4): the paper's Figs. 2, 5-15 from our runs, the
//! error landscape over the enlarged interval with the GA paths on it, and the
//! robustness of the final error over the seeds.
//!
//! Units in figures: lengths in mm, errors (paper eq. 7) in m, deflections in mm, time in
//! s. Every figure is a pure function of the [`Reproduction`]; equal inputs give equal
//! PNG bytes.

use super::plot::{
    draw_heatmap, draw_line_chart, Heatmap, LineChart, Marker, MarkerShape, Series, SeriesStyle,
};
use super::ReportError;
use crate::experiment::study::{Reproduction, ScenarioOutcome, PAPER_SCENARIOS, SUCCESS_MM};
use crate::problem::LengthIdentification;
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// Line-chart size (px).
pub const CHART_SIZE: (u32, u32) = (1000, 600);
/// Size of the robustness charts (taller: their legends have eight rows).
pub const TALL_CHART_SIZE: (u32, u32) = (1000, 720);
/// Window of the zoomed landscape (mm): l1 range, l2 range.
pub const ZOOM_MM: ([f64; 2], [f64; 2]) = ([40.0, 70.0], [340.0, 360.0]);
/// Heat-map size (px).
pub const MAP_SIZE: (u32, u32) = (1100, 820);
/// Landscape errors below this (m) get the lowest colour: the grid contains the
/// reference design, where the error is 0, and a log scale would otherwise span ~15
/// decades.
pub const LANDSCAPE_FLOOR_M: f64 = 1e-5;
/// Paper designs (and the reference) closer than this (mm) share one label on the map.
pub const LABEL_MERGE_MM: f64 = 3.0;

/// The paper's error-evolution figure of each scenario.
pub const ERROR_FIGURES: [(&str, u32); 8] = [
    ("reduced-10x50", 5),
    ("reduced-10x250", 7),
    ("reduced-20x50", 9),
    ("reduced-20x250", 10),
    ("enlarged-10x50", 11),
    ("enlarged-10x250", 12),
    ("enlarged-20x50", 13),
    ("enlarged-20x250", 14),
];
/// The paper's response-after-the-GA figures.
pub const RESPONSE_FIGURES: [(&str, u32); 2] = [("reduced-10x50", 6), ("reduced-10x250", 8)];

/// A figure written by [`write_figures`].
#[derive(Debug, Clone, PartialEq)]
pub struct FigureFile {
    /// File name, e.g. `fig05_reduced-10x50_error.png`.
    pub name: String,
    /// Full path of the file.
    pub path: PathBuf,
    /// Pixel size of the PNG.
    pub width: u32,
    pub height: u32,
    /// What the figure shows (one paragraph, for REPORT.md).
    pub caption: String,
}

enum Drawing {
    Line(LineChart),
    Map(Heatmap),
}

struct Planned {
    name: String,
    drawing: Drawing,
    caption: String,
}

/// Scenario `name` of the reproduction.
pub fn scenario<'a>(rep: &'a Reproduction, name: &str) -> Option<&'a ScenarioOutcome> {
    rep.scenarios.iter().find(|s| s.experiment.name == name)
}

/// "10 chromosomes x 50 generations" of a scenario name like "reduced-10x50".
fn size_words(name: &str) -> String {
    let tail = name.rsplit('-').next().unwrap_or(name);
    match tail.split_once('x') {
        Some((c, g)) => format!("{c} chromosomes x {g} generations"),
        None => name.to_string(),
    }
}

fn interval_words(s: &ScenarioOutcome) -> String {
    let b = &s.experiment.bounds_mm;
    format!(
        "l1 in [{}, {}] mm, l2 in [{}, {}] mm",
        b.l1[0], b.l1[1], b.l2[0], b.l2[1]
    )
}

/// Our response (m) at the paper's reported design of `s`, if the paper gives one and
/// it simulates.
pub fn paper_design_response(s: &ScenarioOutcome) -> Option<Vec<f64>> {
    let p = s.experiment.paper.as_ref()?;
    let problem = LengthIdentification::new(
        s.seeded.rig.clone(),
        s.experiment.bounds(),
        s.experiment.reference(),
    )
    .ok()?;
    problem.response(&[p.l1_mm * 1e-3, p.l2_mm * 1e-3]).ok()
}

fn mm_series(times: &[f64], w: &[f64]) -> Vec<(f64, f64)> {
    times
        .iter()
        .zip(w)
        .filter(|(t, v)| t.is_finite() && v.is_finite())
        .map(|(t, v)| (*t, v * 1e3))
        .collect()
}

fn chart(title: String, x_label: &str, y_label: &str, y_log: bool) -> LineChart {
    LineChart {
        title,
        x_label: x_label.into(),
        y_label: y_label.into(),
        y_log,
        series: Vec::new(),
        width: CHART_SIZE.0,
        height: CHART_SIZE.1,
    }
}

const TIME_LABEL: &str = "Time t (s)";
const DEFLECTION_LABEL: &str = "Mid-span deflection w_mid (mm)";
const ERROR_LABEL: &str = "Error, eq. 7 (m)";

fn fig02(rep: &Reproduction) -> Option<Planned> {
    let pts = mm_series(&rep.times, &rep.target);
    if pts.is_empty() {
        return None;
    }
    let reference = rep
        .scenarios
        .first()
        .map(|s| s.experiment.reference_mm)
        .unwrap_or([50.0, 350.0]);
    let mut c = chart(
        format!(
            "Fig. 2: target response, reference design ({}, {}) mm",
            reference[0], reference[1]
        ),
        TIME_LABEL,
        DEFLECTION_LABEL,
        false,
    );
    let (lo, hi) = pts
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.1), b.max(p.1))
        });
    c.series
        .push(Series::new("", pts.clone(), SeriesStyle::solid(6)));
    Some(Planned {
        name: "fig02_target.png".into(),
        drawing: Drawing::Line(c),
        caption: format!(
            "Target response (paper Fig. 2): transversal deflection of the connecting-rod centre w_mid(t) of the reference design ({}, {}) mm on our assumed rig, {} samples over {} s; range {:.3} to {:.3} mm.",
            reference[0],
            reference[1],
            rep.times.len(),
            rep.times.last().copied().unwrap_or(0.0),
            lo,
            hi
        ),
    })
}

fn fig_error(s: &ScenarioOutcome, fig: u32) -> Option<Planned> {
    let h = &s.seeded.ga.history;
    if h.is_empty() {
        return None;
    }
    let name = &s.experiment.name;
    let mut c = chart(
        format!(
            "Fig. {fig}: error evolution, {name} (seed {})",
            s.seeded.seed
        ),
        "Generation",
        ERROR_LABEL,
        true,
    );
    let g = |f: &dyn Fn(&crate::ga::GenerationRecord) -> f64| -> Vec<(f64, f64)> {
        h.iter()
            .map(|r| (r.generation as f64, f(r)))
            .filter(|p| p.1.is_finite())
            .collect()
    };
    let last = h.last().map_or(0.0, |r| r.generation as f64);
    let mean = g(&|r| r.mean);
    if !mean.is_empty() {
        c.series.push(Series::new(
            "mean of generation",
            mean,
            SeriesStyle::solid(5),
        ));
    }
    let best = g(&|r| r.best);
    if !best.is_empty() {
        c.series.push(Series::new(
            "best of generation",
            best,
            SeriesStyle::solid(0),
        ));
    }
    let mut caption = format!(
        "Error evolution (paper Fig. {fig}) of {name}: {}, {}, seed {}. Best and mean error (eq. 7, m) of each generation, log scale. Final best error {} m at ({:.2}, {:.2}) mm, first reached within 1 % at generation {}.",
        size_words(name),
        interval_words(s),
        s.seeded.seed,
        super::claims::sci(s.seeded.ga.best_cost),
        s.seeded.ga.best_chromosome[0] * 1e3,
        s.seeded.ga.best_chromosome[1] * 1e3,
        s.seeded.ga.convergence_generation
    );
    if let Some(e) = s.experiment.paper.as_ref().and_then(|p| p.error) {
        if e > 0.0 {
            c.series.push(Series::new(
                "paper: reported final error",
                vec![(0.0, e), (last, e)],
                SeriesStyle::dashed(1),
            ));
            caption.push_str(&format!(
                " Dashed vermillion: the paper's reported error {} (unitless in the paper, read as m).",
                super::claims::sci(e)
            ));
        }
    }
    if let Some(pc) = &s.paper_check {
        if pc.our_error_m.is_finite() && pc.our_error_m > 0.0 {
            c.series.push(Series::new(
                "ours at the paper's design",
                vec![(0.0, pc.our_error_m), (last, pc.our_error_m)],
                SeriesStyle::dashed(2),
            ));
            caption.push_str(&format!(
                " Dashed green: our error at the paper's reported design, {} m.",
                super::claims::sci(pc.our_error_m)
            ));
        }
    }
    if c.series.is_empty() {
        return None;
    }
    Some(Planned {
        name: format!("fig{fig:02}_{name}_error.png"),
        drawing: Drawing::Line(c),
        caption,
    })
}

fn fig_response(s: &ScenarioOutcome, fig: u32) -> Option<Planned> {
    let name = &s.experiment.name;
    let times = &s.seeded.times;
    let mut c = chart(
        format!(
            "Fig. {fig}: response after {} generations, {name}",
            s.experiment.ga.generations
        ),
        TIME_LABEL,
        DEFLECTION_LABEL,
        false,
    );
    let best = &s.seeded.ga.best_chromosome;
    let mut caption = format!(
        "Response after the GA (paper Fig. {fig}) of {name} (seed {}): w_mid(t) of our best design ({:.2}, {:.2}) mm (dashed blue, RMS error {} m) over the target (black).",
        s.seeded.seed,
        best[0] * 1e3,
        best[1] * 1e3,
        super::claims::sci(s.seeded.ga.best_cost)
    );
    if let (Some(p), Some(w)) = (s.experiment.paper.as_ref(), paper_design_response(s)) {
        c.series.push(Series::new(
            format!("paper's design ({}, {}) mm", p.l1_mm, p.l2_mm),
            mm_series(times, &w),
            SeriesStyle::solid(1),
        ));
        caption.push_str(&format!(
            " Vermillion: our model's response at the paper's reported design ({}, {}) mm (RMS error {} m).",
            p.l1_mm,
            p.l2_mm,
            s.paper_check
                .as_ref()
                .map_or("n/a".into(), |pc| super::claims::sci(pc.our_error_m))
        ));
    }
    c.series.push(Series::new(
        format!(
            "target ({}, {}) mm",
            s.experiment.reference_mm[0], s.experiment.reference_mm[1]
        ),
        mm_series(times, &s.seeded.target),
        SeriesStyle::solid(6),
    ));
    c.series.push(Series::new(
        format!("ours ({:.2}, {:.2}) mm", best[0] * 1e3, best[1] * 1e3),
        mm_series(times, &s.seeded.best_response),
        SeriesStyle::dashed(0),
    ));
    c.series.retain(|s| !s.points.is_empty());
    if c.series.is_empty() {
        return None;
    }
    Some(Planned {
        name: format!("fig{fig:02}_{name}_response.png"),
        drawing: Drawing::Line(c),
        caption,
    })
}

fn fig15(rep: &Reproduction) -> Option<Planned> {
    let runs: Vec<&ScenarioOutcome> = ["enlarged-10x250", "enlarged-20x250"]
        .iter()
        .filter_map(|n| scenario(rep, n))
        .collect();
    let first = runs.first()?;
    let times = &first.seeded.times;
    let mut c = chart(
        "Fig. 15: responses after the GA, enlarged interval".into(),
        TIME_LABEL,
        DEFLECTION_LABEL,
        false,
    );
    let mut parts = Vec::new();
    for (k, s) in runs.iter().enumerate() {
        if let (Some(p), Some(w)) = (s.experiment.paper.as_ref(), paper_design_response(s)) {
            let label = size_words(&s.experiment.name)
                .split(" x ")
                .next()
                .unwrap_or("")
                .replace(" chromosomes", "");
            c.series.push(Series::new(
                format!("paper, {label} chr. ({}, {}) mm", p.l1_mm, p.l2_mm),
                mm_series(times, &w),
                SeriesStyle::solid([1, 3][k % 2]),
            ));
            parts.push(format!(
                "the paper's {} result ({}, {}) mm under our model (solid, RMS error {} m)",
                s.experiment.name,
                p.l1_mm,
                p.l2_mm,
                s.paper_check
                    .as_ref()
                    .map_or("n/a".into(), |pc| super::claims::sci(pc.our_error_m))
            ));
        }
    }
    c.series.push(Series::new(
        "target",
        mm_series(times, &first.seeded.target),
        SeriesStyle::solid(6),
    ));
    for (k, s) in runs.iter().enumerate() {
        let b = &s.seeded.ga.best_chromosome;
        let chromosomes = size_words(&s.experiment.name)
            .split(" x ")
            .next()
            .unwrap_or("")
            .replace(" chromosomes", "");
        c.series.push(Series::new(
            format!(
                "ours, {chromosomes} chr. ({:.2}, {:.2}) mm",
                b[0] * 1e3,
                b[1] * 1e3
            ),
            mm_series(times, &s.seeded.best_response),
            SeriesStyle::dashed([0, 2][k % 2]),
        ));
        parts.push(format!(
            "our {} best design ({:.2}, {:.2}) mm after {} generations (dashed, RMS error {} m)",
            s.experiment.name,
            b[0] * 1e3,
            b[1] * 1e3,
            s.experiment.ga.generations,
            super::claims::sci(s.seeded.ga.best_cost)
        ));
    }
    c.series.retain(|s| !s.points.is_empty());
    Some(Planned {
        name: "fig15_enlarged-250_responses.png".into(),
        drawing: Drawing::Line(c),
        caption: format!(
            "Mechanism response for different initial population sizes on the enlarged interval (paper Fig. 15): target (black), {}.",
            parts.join("; ")
        ),
    })
}

/// Consecutive duplicates removed.
fn dedup(points: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(points.len());
    for p in points {
        if out.last() != Some(&p) {
            out.push(p);
        }
    }
    out
}

/// Labelled points: the reference and the paper's reported designs of the enlarged
/// scenarios, merged when closer than [`LABEL_MERGE_MM`].
fn map_markers(rep: &Reproduction, enlarged: &[&ScenarioOutcome]) -> Vec<Marker> {
    let mut points: Vec<(f64, f64, Vec<String>)> = Vec::new();
    let mut add = |x: f64, y: f64, label: String| {
        if let Some(p) = points
            .iter_mut()
            .find(|p| (p.0 - x).hypot(p.1 - y) < LABEL_MERGE_MM)
        {
            if !p.2.contains(&label) {
                p.2.push(label);
            }
        } else {
            points.push((x, y, vec![label]));
        }
    };
    if let Some(s) = rep.scenarios.first() {
        let r = s.experiment.reference_mm;
        add(r[0], r[1], "reference".into());
    }
    for s in enlarged {
        if let Some(p) = &s.experiment.paper {
            let tail = s.experiment.name.rsplit('-').next().unwrap_or("");
            add(p.l1_mm, p.l2_mm, format!("paper {tail}"));
        }
    }
    points
        .into_iter()
        .map(|(x, y, labels)| {
            let mut parts: Vec<String> = Vec::new();
            let papers: Vec<&str> = labels
                .iter()
                .filter_map(|l| l.strip_prefix("paper "))
                .collect();
            if labels.iter().any(|l| l == "reference") {
                parts.push("reference".into());
            }
            if !papers.is_empty() {
                parts.push(format!("paper {}", papers.join(", ")));
            }
            Marker {
                x,
                y,
                label: parts.join("; "),
            }
        })
        .collect()
}

/// Index range of the grid `g` covering `[lo, hi]` (the nearest points at or outside
/// the window), at least two points.
fn window(g: &[f64], lo: f64, hi: f64) -> (usize, usize) {
    let n = g.len();
    let a = g.iter().rposition(|v| *v <= lo).unwrap_or(0);
    let b = g.iter().position(|v| *v >= hi).unwrap_or(n - 1);
    if b > a {
        (a, b)
    } else {
        (a.min(n - 2), a.min(n - 2) + 1)
    }
}

/// The short number form used in captions (rounded to 1e-6).
fn short(x: f64) -> String {
    format!("{}", (x * 1e6).round() / 1e6)
}

fn landscape_map(rep: &Reproduction, zoom: Option<([f64; 2], [f64; 2])>) -> Option<Planned> {
    let l = &rep.landscape;
    let (n1, n2) = (l.l1_mm.len(), l.l2_mm.len());
    if n1 < 2 || n2 < 2 || l.error_m.len() != n1 * n2 {
        return None;
    }
    let ((a1, b1), (a2, b2)) = match zoom {
        Some((w1, w2)) => (
            window(&l.l1_mm, w1[0], w1[1]),
            window(&l.l2_mm, w2[0], w2[1]),
        ),
        None => ((0, n1 - 1), (0, n2 - 1)),
    };
    let finite_max = l
        .error_m
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(f64::NAN, f64::max);
    let fill = if finite_max.is_finite() {
        finite_max
    } else {
        1.0
    };
    let mut values = Vec::with_capacity((b1 - a1 + 1) * (b2 - a2 + 1));
    let mut failed = 0;
    for i2 in a2..=b2 {
        for i1 in a1..=b1 {
            let v = l.error_m[i2 * n1 + i1];
            if !v.is_finite() {
                failed += 1;
            }
            values.push(if v.is_finite() { v } else { fill }.max(LANDSCAPE_FLOOR_M));
        }
    }
    let x = l.l1_mm[a1..=b1].to_vec();
    let y = l.l2_mm[a2..=b2].to_vec();
    let enlarged: Vec<&ScenarioOutcome> = PAPER_SCENARIOS
        .iter()
        .filter(|n| n.starts_with("enlarged-"))
        .filter_map(|n| scenario(rep, n))
        .collect();
    let mut paths = Vec::new();
    if let Some(s) = enlarged
        .iter()
        .max_by_key(|s| s.experiment.initial_chromosomes().map_or(0, |c| c.len()))
    {
        if let Some(init) = s.experiment.initial_chromosomes() {
            let pts: Vec<(f64, f64)> = init.iter().map(|c| (c[0] * 1e3, c[1] * 1e3)).collect();
            let (x0, x1, y0, y1) = (x[0], x[x.len() - 1], y[0], y[y.len() - 1]);
            let inside = pts
                .iter()
                .any(|p| p.0 >= x0 && p.0 <= x1 && p.1 >= y0 && p.1 <= y1);
            if inside {
                paths.push(Series::new(
                    format!("initial chromosomes C1-C{}", pts.len()),
                    pts,
                    SeriesStyle::markers(6, MarkerShape::Cross),
                ));
            }
        }
    }
    const COLORS: [usize; 4] = [1, 5, 4, 3];
    let mut path_words = Vec::new();
    for (k, s) in enlarged.iter().enumerate() {
        let pts = dedup(
            s.seeded
                .ga
                .history
                .iter()
                .map(|r| (r.best_chromosome[0] * 1e3, r.best_chromosome[1] * 1e3))
                .collect(),
        );
        let (Some(start), Some(end)) = (pts.first().copied(), pts.last().copied()) else {
            continue;
        };
        path_words.push(format!(
            "{} ({} moves from ({}, {}) to ({:.2}, {:.2}) mm)",
            s.experiment.name,
            pts.len() - 1,
            short(start.0),
            short(start.1),
            end.0,
            end.1
        ));
        paths.push(Series::new(
            format!("{} (seed {})", s.experiment.name, s.seeded.seed),
            pts,
            SeriesStyle::solid(COLORS[k % COLORS.len()]).with_marker(MarkerShape::Circle),
        ));
    }
    let markers = map_markers(rep, &enlarged);
    let marker_words: Vec<String> = enlarged
        .iter()
        .filter_map(|s| {
            s.experiment.paper.as_ref().map(|p| {
                format!(
                    "{} ({}, {}) mm",
                    s.experiment.name.trim_start_matches("enlarged-"),
                    p.l1_mm,
                    p.l2_mm
                )
            })
        })
        .collect();
    let (nx, ny) = (x.len(), y.len());
    let (x0, x1, y0, y1) = (x[0], x[nx - 1], y[0], y[ny - 1]);
    let map = Heatmap {
        title: match zoom {
            None => "Error landscape over the enlarged interval, with the GA paths".into(),
            Some(_) => "Error landscape near the reference (zoom), with the GA paths".into(),
        },
        x_label: "Crank length l1 (mm)".into(),
        y_label: "Rod length l2 (mm)".into(),
        x,
        y,
        values,
        log_color: true,
        color_label: "Error, eq. 7 (m)".into(),
        paths,
        markers,
        width: MAP_SIZE.0,
        height: MAP_SIZE.1,
    };
    let failed_words = if failed > 0 {
        format!("; {failed} designs that cannot be simulated are drawn with the highest error")
    } else {
        String::new()
    };
    let caption = match zoom {
        None => format!(
            "New (not in the paper): our error (eq. 7, m, log colour) on a {n1} x {n2} grid over l1 in [{}, {}] mm, l2 in [{}, {}] mm; errors below {LANDSCAPE_FLOOR_M:e} m share the lowest colour{failed_words}. Lines with dots: the best chromosome of each generation of the seeded runs, {}. Crosses: the initial chromosomes (Table II). Target symbols: the reference (50, 350) mm and the paper's reported designs, {} (labels merged within {LABEL_MERGE_MM} mm).",
            short(x0),
            short(x1),
            short(y0),
            short(y1),
            path_words.join(", "),
            marker_words.join(", ")
        ),
        Some(_) => format!(
            "New: the landscape of the previous figure cut to l1 in [{}, {}] mm, l2 in [{}, {}] mm ({nx} x {ny} of its grid points, cells drawn as computed, no interpolation){failed_words}, with the same paths and marks.",
            short(x0),
            short(x1),
            short(y0),
            short(y1)
        ),
    };
    Some(Planned {
        name: match zoom {
            None => "fig16_landscape.png".into(),
            Some(_) => "fig16b_landscape_zoom.png".into(),
        },
        drawing: Drawing::Map(map),
        caption,
    })
}

/// Colour (by population x generations) and line (by interval) of a paper scenario.
fn scenario_style(name: &str) -> SeriesStyle {
    let tail = name.rsplit('-').next().unwrap_or(name);
    let color = match tail {
        "10x50" => 0,
        "10x250" => 1,
        "20x50" => 2,
        _ => 3,
    };
    if name.starts_with("reduced") {
        SeriesStyle::solid(color)
    } else {
        SeriesStyle::dashed(color)
    }
}

/// Sorted-curve points (x in %, y sorted ascending) of positive finite values.
fn sorted_curve(mut v: Vec<f64>) -> Vec<(f64, f64)> {
    v.retain(|x| x.is_finite() && *x > 0.0);
    v.sort_by(f64::total_cmp);
    let n = v.len() as f64;
    v.iter()
        .enumerate()
        .map(|(i, y)| (100.0 * (i as f64 + 0.5) / n, *y))
        .collect()
}

fn fig18(rep: &Reproduction) -> Option<Planned> {
    let mut c = chart(
        "Robustness: distance of the final design from the reference".into(),
        "Seeds, sorted by deviation (%)",
        "Largest length deviation (mm)",
        true,
    );
    c.width = TALL_CHART_SIZE.0;
    c.height = TALL_CHART_SIZE.1;
    let mut words = Vec::new();
    for name in PAPER_SCENARIOS {
        let Some(s) = scenario(rep, name) else {
            continue;
        };
        let r = s.experiment.reference_mm;
        let dev: Vec<f64> = s
            .robustness
            .iter()
            .map(|o| (o.best_l1_mm - r[0]).abs().max((o.best_l2_mm - r[1]).abs()))
            .collect();
        let worst = dev.iter().copied().fold(f64::NAN, f64::max);
        let pts = sorted_curve(dev);
        if pts.is_empty() {
            continue;
        }
        words.push(format!("{name} {:.2} mm", worst));
        c.series.push(Series::new(name, pts, scenario_style(name)));
    }
    if c.series.is_empty() {
        return None;
    }
    c.series.push(Series::new(
        format!("success limit ({SUCCESS_MM} mm)"),
        vec![(0.0, SUCCESS_MM), (100.0, SUCCESS_MM)],
        SeriesStyle::solid(6),
    ));
    Some(Planned {
        name: "fig18_robustness_deviation.png".into(),
        drawing: Drawing::Line(c),
        caption: format!(
            "New: largest deviation max(|l1 - 50|, |l2 - 350|) (mm, log scale) of the final design of every robustness run, sorted, per paper scenario (styles as in the previous figure). Runs below the black line at {SUCCESS_MM} mm are successes; the success fraction of the robustness table is where a curve crosses it. Worst runs: {}.",
            words.join(", ")
        ),
    })
}

fn fig17(rep: &Reproduction) -> Option<Planned> {
    let mut c = chart(
        "Robustness: final error over the seeds".into(),
        "Seeds, sorted by final error (%)",
        "Final error, eq. 7 (m)",
        true,
    );
    c.width = TALL_CHART_SIZE.0;
    c.height = TALL_CHART_SIZE.1;
    let mut n_seeds = 0;
    for name in PAPER_SCENARIOS {
        let Some(s) = scenario(rep, name) else {
            continue;
        };
        let pts = sorted_curve(s.robustness.iter().map(|r| r.best_error_m).collect());
        if pts.is_empty() {
            continue;
        }
        n_seeds = n_seeds.max(s.robustness.len());
        c.series.push(Series::new(name, pts, scenario_style(name)));
    }
    if c.series.is_empty() {
        return None;
    }
    Some(Planned {
        name: "fig17_robustness.png".into(),
        drawing: Drawing::Line(c),
        caption: format!(
            "New: final best error (m, log scale) of every robustness run (seeds 0..{}), sorted, per paper scenario (solid: reduced interval, dashed: enlarged [20, 80] mm interval; colour: population size x generations). A curve's height at 50 % is the median of the robustness table.",
            n_seeds.saturating_sub(1)
        ),
    })
}

fn plan(rep: &Reproduction) -> Vec<Planned> {
    let mut out = Vec::new();
    out.extend(fig02(rep));
    let mut numbered: Vec<(u32, Planned)> = Vec::new();
    for (name, fig) in ERROR_FIGURES {
        if let Some(p) = scenario(rep, name).and_then(|s| fig_error(s, fig)) {
            numbered.push((fig, p));
        }
    }
    for (name, fig) in RESPONSE_FIGURES {
        if let Some(p) = scenario(rep, name).and_then(|s| fig_response(s, fig)) {
            numbered.push((fig, p));
        }
    }
    numbered.sort_by_key(|(f, _)| *f);
    out.extend(numbered.into_iter().map(|(_, p)| p));
    out.extend(fig15(rep));
    out.extend(landscape_map(rep, None));
    out.extend(landscape_map(rep, Some(ZOOM_MM)));
    out.extend(fig17(rep));
    out.extend(fig18(rep));
    out
}

/// Draw every figure of `rep` into `figures_dir` (which must exist), in parallel.
/// Returns the figures in document order.
pub fn write_figures(
    figures_dir: &Path,
    rep: &Reproduction,
) -> Result<Vec<FigureFile>, ReportError> {
    let planned = plan(rep);
    planned
        .par_iter()
        .map(|p| {
            let path = figures_dir.join(&p.name);
            let (width, height) = match &p.drawing {
                Drawing::Line(c) => {
                    draw_line_chart(&path, c)?;
                    (c.width, c.height)
                }
                Drawing::Map(m) => {
                    draw_heatmap(&path, m)?;
                    (m.width, m.height)
                }
            };
            Ok(FigureFile {
                name: p.name.clone(),
                path,
                width,
                height,
                caption: p.caption.clone(),
            })
        })
        .collect()
}
