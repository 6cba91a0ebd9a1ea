//! The reproduction's figures as specs: the paper's Figs. 2, 5-15 from our
//! runs, the error landscape over the enlarged interval with the GA paths on it, and the
//! robustness of the final error over the seeds. Each [`FigureSpec`] holds the data,
//! styles, labels and caption of one figure; `report::plot` only draws it. Which
//! scenario goes into which figure comes from its `[meta]` (paper figures, family,
//! population size, generations), never from its name.
//!
//! Units in figures: lengths in mm, errors (paper eq. 7) in m, deflections in mm, time in
//! s. Every spec is a pure function of the [`Results`].

use crate::experiment::file::meta::{Family, Meta, Shows};
use crate::experiment::model::format::{error_m, mm, mm_pair, short};
use crate::experiment::results::{Results, ScenarioRecord};
use crate::experiment::studies::study::{deviation_mm, SeedOutcome};
use crate::solve::ga::GenerationRecord;
use serde::Serialize;

// ---------------------------------------------------------------------------
// Figure data model (drawn by report::plot)
// ---------------------------------------------------------------------------

/// How a series' points are joined.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub enum LineStyle {
    #[default]
    Solid,
    Dashed,
    /// No line: markers only.
    None,
}

/// Marker drawn at every point of a series.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub enum MarkerShape {
    #[default]
    None,
    Circle,
    Square,
    Triangle,
    Cross,
}

/// Appearance of one series: a colour index into the colour-blind-safe
/// palette (`report::PALETTE`) (wrapping), a line style and a marker.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct SeriesStyle {
    pub color: usize,
    pub line: LineStyle,
    pub marker: MarkerShape,
}

impl SeriesStyle {
    /// Solid line, no markers.
    pub const fn solid(color: usize) -> Self {
        Self {
            color,
            line: LineStyle::Solid,
            marker: MarkerShape::None,
        }
    }
    /// Dashed line, no markers.
    pub const fn dashed(color: usize) -> Self {
        Self {
            color,
            line: LineStyle::Dashed,
            marker: MarkerShape::None,
        }
    }
    /// Markers only, no line.
    pub const fn markers(color: usize, marker: MarkerShape) -> Self {
        Self {
            color,
            line: LineStyle::None,
            marker,
        }
    }
    /// The same style with markers added.
    pub const fn with_marker(self, marker: MarkerShape) -> Self {
        Self { marker, ..self }
    }
}

impl Default for SeriesStyle {
    fn default() -> Self {
        Self::solid(0)
    }
}

/// One named data series. An empty `name` keeps it out of the legend.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
    pub style: SeriesStyle,
    /// A band around the line, (lower, upper) at each point (e.g. the interquartile
    /// range of a median), filled in the series' colour; empty: none.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub band: Vec<(f64, f64)>,
}

impl Series {
    pub fn new(name: impl Into<String>, points: Vec<(f64, f64)>, style: SeriesStyle) -> Self {
        Self {
            name: name.into(),
            points,
            style,
            band: Vec::new(),
        }
    }
}

/// An x–y line chart. Axis labels should state units, e.g. `"Time (s)"`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LineChart {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    /// Logarithmic y axis; non-positive y values are skipped (lines break there).
    pub y_log: bool,
    /// Logarithmic x axis; points with non-positive x are skipped.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub x_log: bool,
    pub series: Vec<Series>,
    pub width: u32,
    pub height: u32,
}

impl Default for LineChart {
    fn default() -> Self {
        Self {
            title: String::new(),
            x_label: String::new(),
            y_label: String::new(),
            y_log: false,
            x_log: false,
            series: Vec::new(),
            width: CHART_SIZE.0,
            height: CHART_SIZE.1,
        }
    }
}

/// A labelled point drawn over a heatmap.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct Marker {
    pub x: f64,
    pub y: f64,
    pub label: String,
}

/// A colour map of `values` on a rectilinear grid, with optional polylines
/// (`paths`) and labelled points (`markers`) drawn on top.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Heatmap {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    /// Grid-cell centres along x, strictly ascending, at least 2.
    pub x: Vec<f64>,
    /// Grid-cell centres along y, strictly ascending, at least 2.
    pub y: Vec<f64>,
    /// Row-major: `values[iy * x.len() + ix]`.
    pub values: Vec<f64>,
    /// Colour by `log10(value)`; non-positive values get the lowest colour.
    pub log_color: bool,
    /// Label of the colour bar, with units.
    pub color_label: String,
    pub paths: Vec<Series>,
    pub markers: Vec<Marker>,
    pub width: u32,
    pub height: u32,
    /// Names of the x grid points (a categorical axis); empty: a numbered axis.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub x_names: Vec<String>,
    /// Names of the y grid points (a categorical axis); empty: a numbered axis.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub y_names: Vec<String>,
    /// Categorical colours: every value must be one category's `value` and is drawn in
    /// its colour, with a legend naming the categories instead of a colour bar. Empty: a
    /// continuous viridis colour bar over the data range.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub categories: Vec<Category>,
}

/// One category of a categorical heat map: the value that stands for it, its name and
/// its colour (sRGB).
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct Category {
    pub value: f64,
    pub label: String,
    pub color: (u8, u8, u8),
}

impl Default for Heatmap {
    fn default() -> Self {
        Self {
            title: String::new(),
            x_label: String::new(),
            y_label: String::new(),
            x: Vec::new(),
            y: Vec::new(),
            values: Vec::new(),
            log_color: false,
            color_label: String::new(),
            paths: Vec::new(),
            markers: Vec::new(),
            width: 1000,
            height: 750,
            x_names: Vec::new(),
            y_names: Vec::new(),
            categories: Vec::new(),
        }
    }
}

// ---------------------------------------------------------------------------
// The figures of a reproduction
// ---------------------------------------------------------------------------

/// Line-chart size (px).
pub(crate) const CHART_SIZE: (u32, u32) = (1000, 600);
/// Size of the robustness charts (taller: their legends have eight rows).
pub(crate) const TALL_CHART_SIZE: (u32, u32) = (1000, 720);
/// Window of the zoomed landscape (mm): l1 range, l2 range.
pub(crate) const ZOOM_MM: ([f64; 2], [f64; 2]) = ([40.0, 70.0], [340.0, 360.0]);
/// Heat-map size (px).
pub(crate) const MAP_SIZE: (u32, u32) = (1100, 820);
/// Landscape errors below this (m) get the lowest colour: the grid contains the
/// reference design, where the error is 0, and a log scale would otherwise span ~15
/// decades.
pub(crate) const LANDSCAPE_FLOOR_M: f64 = 1e-5;
/// Paper designs (and the reference) closer than this (mm) share one label on the map.
pub(crate) const LABEL_MERGE_MM: f64 = 3.0;

/// What a figure draws.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Drawing {
    Line(LineChart),
    Map(Heatmap),
}

/// One figure of the report: file name, drawing and caption.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FigureSpec {
    /// File name, e.g. `fig05_reduced-10x50_error.png`.
    pub name: String,
    /// What the figure shows (one paragraph, for REPORT.md).
    pub caption: String,
    pub drawing: Drawing,
}

impl FigureSpec {
    /// Pixel size of the PNG.
    pub(crate) fn size(&self) -> (u32, u32) {
        match &self.drawing {
            Drawing::Line(c) => (c.width, c.height),
            Drawing::Map(m) => (m.width, m.height),
        }
    }
}

/// The paper scenarios of family `fam`, in report order.
fn paper_family(rep: &Results, fam: Option<Family>) -> Vec<&ScenarioRecord> {
    rep.scenarios
        .iter()
        .filter(|s| s.is_paper() && s.meta().is_some_and(|m| fam.is_none_or(|f| m.family == f)))
        .collect()
}

/// "10 chromosomes x 50 generations" of a scenario.
fn size_words(s: &ScenarioRecord) -> String {
    s.meta().map_or_else(String::new, |m| {
        format!(
            "{} chromosomes x {} generations",
            m.population_size, m.generations
        )
    })
}

fn interval_words(s: &ScenarioRecord) -> String {
    let b = s.experiment.bounds_mm();
    format!(
        "l1 in [{}, {}] mm, l2 in [{}, {}] mm",
        b[0][0], b[0][1], b[1][0], b[1][1]
    )
}

/// "(l1, l2)" (mm) of the seeded run's best design.
fn best_mm(s: &ScenarioRecord) -> String {
    let b = &s.ga.best_chromosome;
    format!("({}, {})", mm(b[0] * 1e3), mm(b[1] * 1e3))
}

/// Our error (m) at the paper's reported design, "n/a" without the check.
fn paper_design_error(s: &ScenarioRecord) -> String {
    s.paper_check
        .as_ref()
        .map_or("n/a".into(), |pc| error_m(pc.our_error_m))
}

pub(crate) fn mm_series(times: &[f64], w: &[f64]) -> Vec<(f64, f64)> {
    times
        .iter()
        .zip(w)
        .filter(|(t, v)| t.is_finite() && v.is_finite())
        .map(|(t, v)| (*t, v * 1e3))
        .collect()
}

pub(crate) fn chart(title: String, x_label: &str, y_label: &str, y_log: bool) -> LineChart {
    LineChart {
        title,
        x_label: x_label.into(),
        y_label: y_label.into(),
        y_log,
        ..LineChart::default()
    }
}

/// A w_mid(t) chart (linear axes).
fn response_chart(title: String) -> LineChart {
    chart(title, TIME_LABEL, DEFLECTION_LABEL, false)
}

pub(crate) const TIME_LABEL: &str = "Time t (s)";
const DEFLECTION_LABEL: &str = "Mid-span deflection w_mid (mm)";
const ERROR_LABEL: &str = "Error, eq. 7 (m)";

fn fig02(rep: &Results) -> Option<FigureSpec> {
    let pts = mm_series(&rep.times, &rep.target);
    if pts.is_empty() {
        return None;
    }
    let reference = rep.landscape_reference_mm()?;
    let mut c = response_chart(format!(
        "Fig. 2: target response, reference design ({}, {}) mm",
        reference[0], reference[1]
    ));
    let (lo, hi) = pts
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.1), b.max(p.1))
        });
    c.series
        .push(Series::new("", pts.clone(), SeriesStyle::solid(6)));
    Some(FigureSpec {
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

/// The dashed horizontal lines of an error figure: the paper's reported error and our
/// error at the paper's design, with their caption words.
fn paper_error_lines(s: &ScenarioRecord, last: f64, c: &mut LineChart, caption: &mut String) {
    if let Some(e) = s.experiment.paper.as_ref().and_then(|p| p.error) {
        if e > 0.0 {
            c.series.push(Series::new(
                "paper: reported final error",
                vec![(0.0, e), (last, e)],
                SeriesStyle::dashed(1),
            ));
            caption.push_str(&format!(
                " Dashed vermillion: the paper's reported error {} (unitless in the paper, read as m).",
                error_m(e)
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
                error_m(pc.our_error_m)
            ));
        }
    }
}

fn fig_error(s: &ScenarioRecord, fig: u32) -> Option<FigureSpec> {
    let h = &s.ga.history;
    if h.is_empty() {
        return None;
    }
    let name = &s.experiment.name;
    let mut c = chart(
        format!("Fig. {fig}: error evolution, {name} (seed {})", s.seed),
        "Generation",
        ERROR_LABEL,
        true,
    );
    let last = h.last().map_or(0.0, |r| r.generation as f64);
    let points = |f: fn(&GenerationRecord) -> f64| -> Vec<(f64, f64)> {
        h.iter()
            .map(|r| (r.generation as f64, f(r)))
            .filter(|p| p.1.is_finite())
            .collect()
    };
    for (label, points, color) in [
        ("mean of generation", points(|r| r.mean), 5),
        ("best of generation", points(|r| r.best), 0),
    ] {
        if !points.is_empty() {
            c.series
                .push(Series::new(label, points, SeriesStyle::solid(color)));
        }
    }
    let mut caption = format!(
        "Error evolution (paper Fig. {fig}) of {name}: {}, {}, seed {}. Best and mean error (eq. 7, m) of each generation, log scale. Final best error {} m at {} mm, first reached within 1 % at generation {}.",
        size_words(s),
        interval_words(s),
        s.seed,
        error_m(s.ga.best_cost),
        best_mm(s),
        s.ga.convergence_generation
    );
    paper_error_lines(s, last, &mut c, &mut caption);
    if c.series.is_empty() {
        return None;
    }
    Some(FigureSpec {
        name: format!("fig{fig:02}_{name}_error.png"),
        drawing: Drawing::Line(c),
        caption,
    })
}

fn fig_response(s: &ScenarioRecord, fig: u32) -> Option<FigureSpec> {
    let name = &s.experiment.name;
    let times = &s.times;
    let mut c = response_chart(format!(
        "Fig. {fig}: response after {} generations, {name}",
        s.experiment.ga.generations
    ));
    let mut caption = format!(
        "Response after the GA (paper Fig. {fig}) of {name} (seed {}): w_mid(t) of our best design {} mm (dashed blue, RMS error {} m) over the target (black).",
        s.seed,
        best_mm(s),
        error_m(s.ga.best_cost)
    );
    if let (Some(p), Some(w)) = (s.experiment.paper.as_ref(), s.paper_response.clone()) {
        c.series.push(Series::new(
            format!("paper's design ({}, {}) mm", p.l1_mm, p.l2_mm),
            mm_series(times, &w),
            SeriesStyle::solid(1),
        ));
        caption.push_str(&format!(
            " Vermillion: our model's response at the paper's reported design ({}, {}) mm (RMS error {} m).",
            p.l1_mm,
            p.l2_mm,
            paper_design_error(s)
        ));
    }
    c.series.push(Series::new(
        format!(
            "target ({}, {}) mm",
            s.experiment.reference_mm()[0],
            s.experiment.reference_mm()[1]
        ),
        mm_series(times, &s.target[0]),
        SeriesStyle::solid(6),
    ));
    c.series.push(Series::new(
        format!("ours {} mm", best_mm(s)),
        mm_series(times, &s.best_response[0]),
        SeriesStyle::dashed(0),
    ));
    c.series.retain(|s| !s.points.is_empty());
    if c.series.is_empty() {
        return None;
    }
    Some(FigureSpec {
        name: format!("fig{fig:02}_{name}_response.png"),
        drawing: Drawing::Line(c),
        caption,
    })
}

/// The figures that show several scenarios' responses (Fig. 15), one per figure number.
fn fig_responses(rep: &Results) -> Vec<FigureSpec> {
    let all = paper_figures(rep, Shows::Responses);
    let mut numbers: Vec<u32> = all.iter().map(|(n, _)| *n).collect();
    numbers.sort();
    numbers.dedup();
    numbers
        .into_iter()
        .filter_map(|n| {
            let runs: Vec<&ScenarioRecord> = all
                .iter()
                .filter(|(k, _)| *k == n)
                .map(|(_, s)| *s)
                .collect();
            fig_responses_one(n, &runs)
        })
        .collect()
}

fn fig_responses_one(fig: u32, runs: &[&ScenarioRecord]) -> Option<FigureSpec> {
    let first = runs.first()?;
    let m = first.meta()?;
    let family = m.family.name();
    let times = &first.times;
    let mut c = response_chart(format!(
        "Fig. {fig}: responses after the GA, {family} interval"
    ));
    let mut parts = Vec::new();
    for (k, s) in runs.iter().enumerate() {
        if let (Some(p), Some(w)) = (s.experiment.paper.as_ref(), s.paper_response.clone()) {
            let label = s.meta().map_or(0, |m| m.population_size);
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
                paper_design_error(s)
            ));
        }
    }
    c.series.push(Series::new(
        "target",
        mm_series(times, &first.target[0]),
        SeriesStyle::solid(6),
    ));
    for (k, s) in runs.iter().enumerate() {
        let chromosomes = s.meta().map_or(0, |m| m.population_size);
        c.series.push(Series::new(
            format!("ours, {chromosomes} chr. {} mm", best_mm(s)),
            mm_series(times, &s.best_response[0]),
            SeriesStyle::dashed([0, 2][k % 2]),
        ));
        parts.push(format!(
            "our {} best design {} mm after {} generations (dashed, RMS error {} m)",
            s.experiment.name,
            best_mm(s),
            s.experiment.ga.generations,
            error_m(s.ga.best_cost)
        ));
    }
    c.series.retain(|s| !s.points.is_empty());
    Some(FigureSpec {
        name: format!("fig{fig:02}_{family}-{}_responses.png", m.generations),
        drawing: Drawing::Line(c),
        caption: format!(
            "Mechanism response for different initial population sizes on the {family} interval (paper Fig. {fig}): target (black), {}.",
            parts.join("; ")
        ),
    })
}

/// What lies at one labelled point of the landscape map (within [`LABEL_MERGE_MM`] of
/// where the first of them lies).
#[derive(Default)]
struct MapPoint {
    x: f64,
    y: f64,
    reference: bool,
    /// The sizes of the paper scenarios reporting a design there.
    papers: Vec<String>,
    /// The final errors (m) of the local runs ending there.
    local: Vec<f64>,
}

/// The point of `points` within [`LABEL_MERGE_MM`] of (x, y), added if there is none.
fn point_near(points: &mut Vec<MapPoint>, x: f64, y: f64) -> &mut MapPoint {
    let i = points
        .iter()
        .position(|p| (p.x - x).hypot(p.y - y) < LABEL_MERGE_MM);
    let i = i.unwrap_or_else(|| {
        points.push(MapPoint {
            x,
            y,
            ..MapPoint::default()
        });
        points.len() - 1
    });
    &mut points[i]
}

/// Labelled points: the reference, the paper's reported designs of the enlarged
/// scenarios and the ends of the local runs, merged when closer than [`LABEL_MERGE_MM`].
fn map_markers(rep: &Results, enlarged: &[&ScenarioRecord]) -> Vec<Marker> {
    let mut points: Vec<MapPoint> = Vec::new();
    if let Some(r) = rep.landscape_reference_mm() {
        point_near(&mut points, r[0], r[1]).reference = true;
    }
    for s in enlarged {
        if let Some(p) = &s.experiment.paper {
            let size = s.meta().map_or_else(String::new, Meta::size);
            let papers = &mut point_near(&mut points, p.l1_mm, p.l2_mm).papers;
            if !papers.contains(&size) {
                papers.push(size);
            }
        }
    }
    for m in &rep.local_minima {
        point_near(&mut points, m.l1_mm, m.l2_mm)
            .local
            .push(m.error_m);
    }
    points
        .into_iter()
        .map(|p| {
            let mut parts: Vec<String> = Vec::new();
            if p.reference {
                parts.push("reference".into());
            }
            if !p.papers.is_empty() {
                parts.push(format!("paper {}", p.papers.join(", ")));
            }
            if let Some(worst) = p.local.into_iter().reduce(f64::max) {
                parts.push(format!("local end, error <= {} m", error_m(worst)));
            }
            Marker {
                x: p.x,
                y: p.y,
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

/// The landscape cells of a window of the grid (the whole grid without `zoom`).
struct Cells {
    x: Vec<f64>,
    y: Vec<f64>,
    values: Vec<f64>,
    /// Designs that cannot be simulated (drawn with the highest error).
    failed: usize,
}

fn landscape_cells(rep: &Results, zoom: Option<([f64; 2], [f64; 2])>) -> Option<Cells> {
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
    Some(Cells {
        x: l.l1_mm[a1..=b1].to_vec(),
        y: l.l2_mm[a2..=b2].to_vec(),
        values,
        failed,
    })
}

/// The initial chromosomes of the largest enlarged population, if any lies in the window.
fn initial_marks(enlarged: &[&ScenarioRecord], c: &Cells) -> Option<Series> {
    let s = enlarged
        .iter()
        .max_by_key(|s| s.experiment.initial_chromosomes().map_or(0, |c| c.len()))?;
    let init = s.experiment.initial_chromosomes()?;
    let pts: Vec<(f64, f64)> = init.iter().map(|c| (c[0] * 1e3, c[1] * 1e3)).collect();
    let (x0, x1, y0, y1) = (c.x[0], c.x[c.x.len() - 1], c.y[0], c.y[c.y.len() - 1]);
    let inside = pts
        .iter()
        .any(|p| p.0 >= x0 && p.0 <= x1 && p.1 >= y0 && p.1 <= y1);
    inside.then(|| {
        Series::new(
            format!("initial chromosomes C1-C{}", pts.len()),
            pts,
            SeriesStyle::markers(6, MarkerShape::Cross),
        )
    })
}

/// The GA paths (best chromosome of each generation) of the seeded enlarged runs, with
/// their caption words.
fn ga_paths(enlarged: &[&ScenarioRecord]) -> (Vec<Series>, Vec<String>) {
    const COLORS: [usize; 4] = [1, 5, 4, 3];
    let (mut paths, mut words) = (Vec::new(), Vec::new());
    for (k, s) in enlarged.iter().enumerate() {
        let mut pts: Vec<(f64, f64)> =
            s.ga.history
                .iter()
                .map(|r| (r.best_chromosome[0] * 1e3, r.best_chromosome[1] * 1e3))
                .collect();
        pts.dedup(); // a generation that keeps its best is one point
        let (Some(start), Some(end)) = (pts.first().copied(), pts.last().copied()) else {
            continue;
        };
        words.push(format!(
            "{} ({} moves from ({}, {}) to ({}, {}) mm)",
            s.experiment.name,
            pts.len() - 1,
            short(start.0),
            short(start.1),
            mm(end.0),
            mm(end.1)
        ));
        paths.push(Series::new(
            format!("{} (seed {})", s.experiment.name, s.seed),
            pts,
            SeriesStyle::solid(COLORS[k % COLORS.len()]).with_marker(MarkerShape::Circle),
        ));
    }
    (paths, words)
}

fn landscape_caption(
    rep: &Results,
    c: &Cells,
    zoomed: bool,
    path_words: &[String],
    marker_words: &[String],
) -> String {
    let (nx, ny) = (c.x.len(), c.y.len());
    let (x0, x1, y0, y1) = (c.x[0], c.x[nx - 1], c.y[0], c.y[ny - 1]);
    let failed_words = if c.failed > 0 {
        format!(
            "; {} designs that cannot be simulated are drawn with the highest error",
            c.failed
        )
    } else {
        String::new()
    };
    if zoomed {
        return format!(
            "New: the landscape of the previous figure cut to l1 in [{}, {}] mm, l2 in [{}, {}] mm ({nx} x {ny} of its grid points, cells drawn as computed, no interpolation){failed_words}, with the same paths and marks.",
            short(x0),
            short(x1),
            short(y0),
            short(y1)
        );
    }
    let (n1, n2) = (rep.landscape.l1_mm.len(), rep.landscape.l2_mm.len());
    format!(
        "New (not in the paper): our error (eq. 7, m, log colour) on a {n1} x {n2} grid over l1 in [{}, {}] mm, l2 in [{}, {}] mm; errors below {LANDSCAPE_FLOOR_M:e} m share the lowest colour{failed_words}. Lines with dots: the best chromosome of each generation of the seeded runs, {}. Crosses: the initial chromosomes (Table II). Target symbols: the reference {} mm and the paper's reported designs, {} (labels merged within {LABEL_MERGE_MM} mm).",
        short(x0),
        short(x1),
        short(y0),
        short(y1),
        path_words.join(", "),
        rep.landscape_reference_mm()
            .map_or_else(String::new, mm_pair),
        marker_words.join(", ")
    )
}

/// Caption words on the local minima: how many local runs end where, and their errors.
fn local_minima_words(rep: &Results) -> String {
    let m = &rep.local_minima;
    let worst = m.iter().map(|m| m.error_m).fold(f64::NAN, f64::max);
    let r = rep.landscape_reference_mm().unwrap_or([f64::NAN; 2]);
    let near = m
        .iter()
        .filter(|m| (m.l1_mm - r[0]).hypot(m.l2_mm - r[1]) < LABEL_MERGE_MM)
        .count();
    format!(
        " Local minima (rings labelled \"local end\"): {} runs of {} from each initial chromosome alone ({} simulations each, not checked for convergence) end at the marked points, {near} of them within {LABEL_MERGE_MM} mm of the reference; the largest final error is {} m.",
        m.len(),
        rep.rules.local_minima.methods.join(" and "),
        rep.rules.local_minima.budget,
        error_m(worst)
    )
}

fn landscape_map(rep: &Results, zoom: Option<([f64; 2], [f64; 2])>) -> Option<FigureSpec> {
    let cells = landscape_cells(rep, zoom)?;
    let enlarged = paper_family(rep, Some(Family::Enlarged));
    let mut paths: Vec<Series> = initial_marks(&enlarged, &cells).into_iter().collect();
    let (ga, path_words) = ga_paths(&enlarged);
    paths.extend(ga);
    let marker_words: Vec<String> = enlarged
        .iter()
        .filter_map(|s| {
            let p = s.experiment.paper.as_ref()?;
            let size = s.meta().map_or_else(String::new, Meta::size);
            Some(format!("{size} ({}, {}) mm", p.l1_mm, p.l2_mm))
        })
        .collect();
    let mut caption = landscape_caption(rep, &cells, zoom.is_some(), &path_words, &marker_words);
    if !rep.local_minima.is_empty() && zoom.is_none() {
        caption.push_str(&local_minima_words(rep));
    }
    let map = Heatmap {
        title: match zoom {
            None => "Error landscape over the enlarged interval, with the GA paths".into(),
            Some(_) => "Error landscape near the reference (zoom), with the GA paths".into(),
        },
        x_label: "Crank length l1 (mm)".into(),
        y_label: "Rod length l2 (mm)".into(),
        x: cells.x,
        y: cells.y,
        values: cells.values,
        log_color: true,
        color_label: "Error, eq. 7 (m)".into(),
        paths,
        markers: map_markers(rep, &enlarged),
        width: MAP_SIZE.0,
        height: MAP_SIZE.1,
        ..Heatmap::default()
    };
    Some(FigureSpec {
        name: match zoom {
            None => "fig16_landscape.png".into(),
            Some(_) => "fig16b_landscape_zoom.png".into(),
        },
        drawing: Drawing::Map(map),
        caption,
    })
}

/// Colour (by population x generations, in report order) and line (solid for the
/// reduced interval, dashed otherwise) of each paper scenario.
fn scenario_styles(paper: &[&ScenarioRecord]) -> Vec<SeriesStyle> {
    let mut sizes: Vec<(usize, usize)> = Vec::new();
    for m in paper.iter().filter_map(|s| s.meta()) {
        if !sizes.contains(&(m.population_size, m.generations)) {
            sizes.push((m.population_size, m.generations));
        }
    }
    sizes.sort();
    paper
        .iter()
        .map(|s| {
            let Some(m) = s.meta() else {
                return SeriesStyle::solid(0);
            };
            let color = sizes
                .iter()
                .position(|z| *z == (m.population_size, m.generations))
                .unwrap_or(0);
            if m.family == Family::Reduced {
                SeriesStyle::solid(color)
            } else {
                SeriesStyle::dashed(color)
            }
        })
        .collect()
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

/// A log-y robustness chart ([`TALL_CHART_SIZE`]) titled and labelled `text`: per paper
/// scenario (styles of [`scenario_styles`]) the [`sorted_curve`] of the `values` of its
/// robustness runs; with the scenarios drawn. None without a curve.
fn robustness_chart<'a>(
    rep: &'a Results,
    (title, x_label, y_label): (&str, &str, &str),
    values: fn(&ScenarioRecord) -> Vec<f64>,
) -> Option<(LineChart, Vec<&'a ScenarioRecord>)> {
    let mut c = LineChart {
        width: TALL_CHART_SIZE.0,
        height: TALL_CHART_SIZE.1,
        ..chart(title.into(), x_label, y_label, true)
    };
    let paper = paper_family(rep, None);
    let mut drawn = Vec::new();
    for (s, style) in paper.iter().zip(scenario_styles(&paper)) {
        let pts = sorted_curve(values(s));
        if !pts.is_empty() {
            c.series.push(Series::new(&*s.experiment.name, pts, style));
            drawn.push(*s);
        }
    }
    (!drawn.is_empty()).then_some((c, drawn))
}

fn fig18(rep: &Results) -> Option<FigureSpec> {
    let success = rep.success_mm();
    let limit = short(success);
    let text = (
        "Robustness: distance of the final design from the reference",
        "Seeds, sorted by deviation (%)",
        "Largest length deviation (mm)",
    );
    let deviations = |s: &ScenarioRecord| -> Vec<f64> {
        let r = s.experiment.reference_mm();
        let dev = |o: &SeedOutcome| deviation_mm([o.best_l1_mm, o.best_l2_mm], r);
        s.robustness.iter().map(dev).collect()
    };
    let (mut c, drawn) = robustness_chart(rep, text, deviations)?;
    c.series.push(Series::new(
        format!("success limit ({limit} mm)"),
        vec![(0.0, success), (100.0, success)],
        SeriesStyle::solid(6),
    ));
    let words: Vec<String> = drawn
        .iter()
        .map(|s| {
            let worst = deviations(s).into_iter().fold(f64::NAN, f64::max);
            format!("{} {} mm", s.experiment.name, mm(worst))
        })
        .collect();
    let mut references: Vec<[f64; 2]> = Vec::new();
    for s in paper_family(rep, None) {
        let r = s.experiment.reference_mm();
        if !references.contains(&r) {
            references.push(r);
        }
    }
    let reference = references
        .iter()
        .map(|r| format!("{} mm", mm_pair(*r)))
        .collect::<Vec<_>>()
        .join(" or ");
    Some(FigureSpec {
        name: "fig18_robustness_deviation.png".into(),
        drawing: Drawing::Line(c),
        caption: format!(
            "New: largest deviation max(|l1 - l1_ref|, |l2 - l2_ref|) from the reference {reference} (mm, log scale) of the final design of every robustness run, sorted, per paper scenario (styles as in the previous figure). Runs below the black line at {limit} mm are successes (the success test of the robustness table: deviation at most {limit} mm); the success fraction is where a curve crosses the line. Worst runs: {}.",
            words.join(", ")
        ),
    })
}

fn fig17(rep: &Results) -> Option<FigureSpec> {
    let text = (
        "Robustness: final error over the seeds",
        "Seeds, sorted by final error (%)",
        "Final error, eq. 7 (m)",
    );
    let (c, drawn) = robustness_chart(rep, text, |s| {
        s.robustness.iter().map(|r| r.best_error_m).collect()
    })?;
    let n_seeds = drawn.iter().map(|s| s.robustness.len()).max();
    Some(FigureSpec {
        name: "fig17_robustness.png".into(),
        drawing: Drawing::Line(c),
        caption: format!(
            "New: final best error (m, log scale) of every robustness run (seeds 0 to {}), sorted, per paper scenario (solid: reduced interval, dashed: enlarged [20, 80] mm interval; colour: population size x generations). A curve's height at 50 % is the median of the robustness table.",
            n_seeds.unwrap_or(0).saturating_sub(1)
        ),
    })
}

/// The scenarios reproducing paper figures of kind `shows`, as (figure, scenario).
fn paper_figures(rep: &Results, shows: Shows) -> Vec<(u32, &ScenarioRecord)> {
    let mut out = Vec::new();
    for s in &rep.scenarios {
        for f in s.meta().map_or(&[][..], |m| &m.figures) {
            if f.shows == shows {
                out.push((f.number, s));
            }
        }
    }
    out
}

/// Every figure of `rep`, in document order.
pub(crate) fn figures(rep: &Results) -> Vec<FigureSpec> {
    let mut out = Vec::new();
    out.extend(fig02(rep));
    let mut numbered: Vec<(u32, FigureSpec)> = Vec::new();
    for (fig, s) in paper_figures(rep, Shows::Error) {
        numbered.extend(fig_error(s, fig).map(|p| (fig, p)));
    }
    for (fig, s) in paper_figures(rep, Shows::Response) {
        numbered.extend(fig_response(s, fig).map(|p| (fig, p)));
    }
    numbered.sort_by_key(|(f, _)| *f);
    out.extend(numbered.into_iter().map(|(_, p)| p));
    out.extend(fig_responses(rep));
    out.extend(landscape_map(rep, None));
    out.extend(landscape_map(rep, Some(ZOOM_MM)));
    out.extend(fig17(rep));
    out.extend(fig18(rep));
    out
}
