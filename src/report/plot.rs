//! PNG figures from the figure specs of `experiment::model::figures`: line charts and heat maps.
//!
//! Drawn with plotters into an in-memory RGB buffer at `SS`x resolution, box-filtered
//! down, encoded as PNG and written atomically. Text is the embedded DejaVu Sans (no
//! system font). Deterministic: equal specs give equal PNG bytes.
//!
//! plotters draws the chart areas, axes, ticks, tick labels, axis labels and grid
//! (`configure_mesh`), solid and dashed series (`LineSeries`, `DashedLineSeries`),
//! markers, cells and the legends (`configure_series_labels`). Hand-written, each because plotters 0.3.7 lacks it:
//! - `render`: supersampling and a box filter (the bitmap backend does not antialias);
//! - `Axis`: an f64 axis with given key points (`with_key_points` over f64 has no
//!   label formatter, so `configure_mesh` refuses it), linear or logarithmic; the points
//!   are plotters' own (`RangedCoordf64::key_points`), our log ticks or the names of a
//!   categorical axis;
//! - `legend_spot`: plotters puts a legend where it is told; our rule picks the corner
//!   hiding the fewest drawn points;
//! - `clip`: plotters does not clip series to the plotting area (map paths may leave a
//!   zoomed window);
//! - log axes: `LogCoord` labels only from the first power of ten above the range start,
//!   so `Axis::log` places our ticks (`log_ticks`), which label any range (`log_range`
//!   only pads it).
//!
//! Sizes are in output pixels: text at least 16 px em, titles 22 px, data lines 2.5 px,
//! axes 2 px, grid 1 px hairlines.

use std::path::Path;

use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::element::{ComposedElement, DashedPathElement, MultiLineText};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::style::{ensure_fonts, palette_color, FONT_FAMILY};
use super::ticks::{log_label, log_ticks, number_label};
use super::{write_atomic, ReportError};

pub use crate::experiment::model::figures::{
    Category, Heatmap, LineChart, LineStyle, Marker, MarkerShape, Series, SeriesStyle,
};

/// Draw `chart` into the PNG file `path` (written atomically).
pub fn draw_line_chart(path: &Path, chart: &LineChart) -> Result<(), ReportError> {
    let png = line_chart_png(chart).map_err(|f| f.at(path))?;
    write_atomic(path, &png)
}

/// Draw `map` into the PNG file `path` (written atomically).
pub fn draw_heatmap(path: &Path, map: &Heatmap) -> Result<(), ReportError> {
    let png = super::heatmap::heatmap_png(map).map_err(|f| f.at(path))?;
    write_atomic(path, &png)
}

/// Supersampling factor.
pub(super) const SS: u32 = 2;
// Font sizes are plotters' (ascent + descent); the em size is 1/1.164 of it for DejaVu
// Sans, so 19 -> 16.3 px em, 26 -> 22.3 px em.
const TITLE_PX: f64 = 26.0;
pub(super) const AXIS_LABEL_PX: f64 = 21.0;
pub(super) const TICK_LABEL_PX: f64 = 19.0;
const LEGEND_PX: f64 = 19.0;
pub(super) const LINE_W: f64 = 2.5;
pub(super) const AXIS_W: f64 = 2.0;
const TICK_LEN: f64 = 6.0;
const MARKER_R: f64 = 5.0;
// Butt-capped dashes (plotters'), a little longer than the old round-capped 11 / 7.
const DASH_ON: f64 = 12.0;
const DASH_OFF: f64 = 6.0;
const LEGEND_ICON: f64 = 42.0;
const LEGEND_INSET: f64 = 12.0;
const MIN_SIZE: (u32, u32) = (480, 360);
const MAX_SIZE: u32 = 8000;

pub(super) const INK: RGBColor = RGBColor(0, 0, 0);
const GRID_MAJOR: RGBColor = RGBColor(222, 222, 222);
const GRID_MINOR: RGBColor = RGBColor(242, 242, 242);
const LEGEND_EDGE: RGBColor = RGBColor(150, 150, 150);

pub(super) type Area<'b> = DrawingArea<BitMapBackend<'b>, Shift>;
pub(super) type Chart<'a, 'b> = ChartContext<'a, BitMapBackend<'b>, Cartesian2d<Axis, Axis>>;
/// A legend icon: a marker and a line.
type Icon<'b> = ComposedElement<
    (i32, i32),
    BitMapBackend<'b>,
    Polygon<(i32, i32)>,
    DashedPathElement<std::vec::IntoIter<(i32, i32)>, u32>,
>;

/// An f64 axis with given ticks (see the module doc for why): labelled majors
/// (plotters' bold key points) and unlabelled minors (light points: grid lines only), on
/// a linear or a logarithmic scale; the majors may be named (a categorical axis).
#[derive(Clone)]
pub(super) struct Axis {
    lo: f64,
    hi: f64,
    major: Vec<f64>,
    minor: Vec<f64>,
    /// Names of the majors, in order; empty: numbers.
    names: Vec<String>,
    log: bool,
}

impl Axis {
    /// plotters' own key points (at most `n`) over `lo..hi`.
    pub(super) fn linear(lo: f64, hi: f64, n: usize) -> Self {
        let major = RangedCoordf64::from(lo..hi).key_points(n.max(2));
        Self::named(lo, hi, major, Vec::new())
    }
    /// A linear axis with key points at `centres`, labelled `names` (a categorical axis).
    pub(super) fn named(lo: f64, hi: f64, centres: Vec<f64>, names: Vec<String>) -> Self {
        Self {
            lo,
            hi,
            major: centres,
            minor: Vec::new(),
            names,
            log: false,
        }
    }
    /// An axis over `0..1` without ticks.
    pub(super) fn blank() -> Self {
        Self::named(0.0, 1.0, Vec::new(), Vec::new())
    }
    /// A log axis over positive `lo..hi` with our ticks ([`log_ticks`]), at most
    /// `max_labels` labelled.
    pub(super) fn log(lo: f64, hi: f64, max_labels: usize) -> Self {
        let (major, minor) = log_ticks(lo, hi, max_labels);
        Self {
            lo,
            hi,
            major,
            minor,
            names: Vec::new(),
            log: true,
        }
    }
    /// Label of a key point `v`: its name, a power of ten on a log axis, or the number
    /// at the precision of the key spacing.
    pub(super) fn label(&self, v: f64) -> String {
        let name = self.major.iter().position(|k| *k == v);
        if let Some(n) = name.and_then(|i| self.names.get(i)) {
            return n.clone();
        }
        if self.log {
            return log_label(v);
        }
        let step = match self.major.as_slice() {
            [a, b, ..] => b - a,
            _ => self.hi - self.lo,
        };
        number_label(v, step)
    }
}

impl Ranged for Axis {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;
    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        let t = if self.log {
            (v.max(f64::MIN_POSITIVE).log10() - self.lo.log10())
                / (self.hi.log10() - self.lo.log10())
        } else {
            (v - self.lo) / (self.hi - self.lo)
        };
        limit.0 + (f64::from(limit.1 - limit.0) * t).round() as i32
    }
    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            self.minor.clone()
        } else {
            self.major.clone()
        }
    }
    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }
}

/// Output pixels to render pixels.
pub(super) fn rp(v: f64) -> f64 {
    v * f64::from(SS)
}
pub(super) fn rpi(v: f64) -> i32 {
    rp(v).round() as i32
}
pub(super) fn rpu(v: f64) -> u32 {
    rp(v).round().max(0.0) as u32
}

pub(super) fn font(size: f64, bold: bool) -> TextStyle<'static> {
    let style = if bold {
        FontStyle::Bold
    } else {
        FontStyle::Normal
    };
    TextStyle::from(FontDesc::new(
        FontFamily::Name(FONT_FAMILY),
        rp(size),
        style,
    ))
    .color(&INK)
}

pub(super) fn stroke(color: RGBColor, width: f64) -> ShapeStyle {
    color.stroke_width(rpu(width).max(1))
}

pub(super) fn rgb((r, g, b): (u8, u8, u8)) -> RGBColor {
    RGBColor(r, g, b)
}

/// ab_glyph puts a `VPos::Center` baseline 0.1 size low, so digits and capitals (0.63
/// size tall) sit 0.2 size high; this moves them back (px).
pub(super) fn center_fix(style: &TextStyle) -> i32 {
    (style.font.get_size() * 0.2).round() as i32
}

/// Internal failure, turned into a [`ReportError`] once the path is known.
#[derive(Debug)]
pub(super) enum Fail {
    Data(String),
    Render(String),
}

impl Fail {
    fn at(self, path: &Path) -> ReportError {
        let path = path.to_path_buf();
        match self {
            Fail::Data(reason) => ReportError::InvalidData { path, reason },
            Fail::Render(reason) => ReportError::Render { path, reason },
        }
    }
}

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for Fail {
    fn from(e: DrawingAreaErrorKind<E>) -> Self {
        Fail::Render(e.to_string())
    }
}

pub(super) fn data_err<T>(msg: impl Into<String>) -> Result<T, Fail> {
    Err(Fail::Data(msg.into()))
}

pub(super) fn check_size(what: &str, w: u32, h: u32) -> Result<(), Fail> {
    if w < MIN_SIZE.0 || h < MIN_SIZE.1 || w > MAX_SIZE || h > MAX_SIZE {
        return data_err(format!(
            "{what} size {w}x{h} px is outside {}x{} ..= {MAX_SIZE}x{MAX_SIZE}",
            MIN_SIZE.0, MIN_SIZE.1
        ));
    }
    Ok(())
}

pub(super) fn check_series(kind: &str, idx: usize, s: &Series) -> Result<(), Fail> {
    let who = if s.name.is_empty() {
        format!("{kind} {idx}")
    } else {
        format!("{kind} {idx} ('{}')", s.name)
    };
    if s.points.is_empty() {
        return data_err(format!("{who} has no points"));
    }
    if s.style.line == LineStyle::None && s.style.marker == MarkerShape::None {
        return data_err(format!("{who} has neither a line nor markers"));
    }
    if let Some(i) = s
        .points
        .iter()
        .position(|(x, y)| !x.is_finite() || !y.is_finite())
    {
        let (x, y) = s.points[i];
        return data_err(format!("{who}: point {i} is not finite ({x}, {y})"));
    }
    Ok(())
}

/// Reject ranges too wide for f64 arithmetic (e.g. -1e308 ..= 1e308).
pub(super) fn check_span(axis: &str, lo: f64, hi: f64) -> Result<(), Fail> {
    if (hi - lo).is_finite() && lo.is_finite() && hi.is_finite() {
        Ok(())
    } else {
        data_err(format!("{axis} range {lo} ..= {hi} is too wide to draw"))
    }
}

/// `(min, max)` of an iterator of finite values.
pub(super) fn min_max(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values.fold(None, |acc, v| match acc {
        None => Some((v, v)),
        Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
    })
}

/// Widen `[lo, hi]` by `frac` of its span on both sides; a degenerate range is opened
/// around its value.
fn padded(lo: f64, hi: f64, frac: f64) -> (f64, f64) {
    let scale = lo.abs().max(hi.abs());
    if hi - lo <= scale * 1e-9 || hi - lo <= f64::MIN_POSITIVE {
        let mid = 0.5 * (lo + hi);
        let half = if mid == 0.0 { 1.0 } else { 0.1 * mid.abs() };
        return (mid - half, mid + half);
    }
    let pad = (hi - lo) * frac;
    (lo - pad, hi + pad)
}

/// A log axis range around positive `[lo, hi]`: padded by `frac` of its decades (a
/// single value is opened round it). The ticks ([`Axis::log`]) label at
/// least three values in any range, so the range is never widened to whole decades.
pub(super) fn log_range(lo: f64, hi: f64, frac: f64) -> (f64, f64) {
    let (a, b) = padded(lo.log10(), hi.log10(), frac);
    let (a, b) = if b - a < 1e-9 {
        (a - 0.5, b + 0.5)
    } else {
        (a, b)
    };
    (10f64.powf(a), 10f64.powf(b))
}

/// Split a polyline where y is not positive (on a log axis).
fn runs(points: &[(f64, f64)], log_y: bool) -> Vec<Vec<(f64, f64)>> {
    if !log_y {
        return vec![points.to_vec()];
    }
    points
        .split(|p| p.1 <= 0.0)
        .filter(|r| !r.is_empty())
        .map(<[_]>::to_vec)
        .collect()
}

// ---------------------------------------------------------------------------
// Canvas: render at SS x, downsample, encode
// ---------------------------------------------------------------------------

pub(super) fn render(
    w: u32,
    h: u32,
    draw: impl FnOnce(&Area) -> Result<(), Fail>,
) -> Result<Vec<u8>, Fail> {
    ensure_fonts().map_err(Fail::Render)?;
    let (bw, bh) = (w * SS, h * SS);
    let mut buf = vec![255u8; bw as usize * bh as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (bw, bh)).into_drawing_area();
        root.fill(&WHITE)?;
        draw(&root)?;
        root.present()?;
    }
    let small = downsample(&buf, bw as usize, bh as usize, SS as usize);
    encode_png(&small, w, h)
}

/// Box filter by an integer factor (rounded mean of each `f x f` block).
fn downsample(buf: &[u8], bw: usize, bh: usize, f: usize) -> Vec<u8> {
    let (w, h) = (bw / f, bh / f);
    let mut out = vec![0u8; w * h * 3];
    let n = (f * f) as u32;
    for (i, px) in out.iter_mut().enumerate() {
        let (c, x, y) = (i % 3, (i / 3) % w, i / 3 / w);
        let mut sum = 0u32;
        for dy in 0..f {
            let row = (y * f + dy) * bw;
            for dx in 0..f {
                sum += u32::from(buf[(row + x * f + dx) * 3 + c]);
            }
        }
        *px = ((sum + n / 2) / n) as u8;
    }
    debug_assert_eq!(out.len(), w * h * 3);
    out
}

fn encode_png(rgb: &[u8], w: u32, h: u32) -> Result<Vec<u8>, Fail> {
    let mut out = Vec::new();
    let render_err = |e: png::EncodingError| Fail::Render(format!("PNG encoding: {e}"));
    let mut enc = png::Encoder::new(&mut out, w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::Default);
    let mut writer = enc.write_header().map_err(render_err)?;
    writer.write_image_data(rgb).map_err(render_err)?;
    writer.finish().map_err(render_err)?;
    Ok(out)
}

// ---------------------------------------------------------------------------
// Chart frame: title, axes, mesh
// ---------------------------------------------------------------------------

/// Draw the title (if any) at the top; return the area below it.
pub(super) fn titled<'b>(root: &Area<'b>, title: &str) -> Result<Area<'b>, Fail> {
    let top = root.margin(rpi(10.0), 0, 0, 0);
    if title.trim().is_empty() {
        return Ok(top);
    }
    Ok(top
        .titled(title, font(TITLE_PX, true))?
        .margin(rpi(6.0), 0, 0, 0))
}

/// Room (render px) for a vertical axis: ticks, the widest of `axis`'s labels and (if
/// any) the axis description `desc`.
pub(super) fn y_room(area: &Area, axis: &Axis, desc: &str) -> Result<i32, Fail> {
    let tick = font(TICK_LABEL_PX, false);
    let mut w = 0;
    for k in &axis.major {
        w = w.max(area.estimate_text_size(&axis.label(*k), &tick)?.0 as i32);
    }
    room(area, w, desc)
}

/// Room (render px) for a horizontal axis: ticks, a line of labels and (if any) `desc`.
pub(super) fn x_room(area: &Area, desc: &str) -> Result<i32, Fail> {
    let h = area.estimate_text_size("0", &font(TICK_LABEL_PX, false))?.1 as i32;
    room(area, h, desc)
}

/// Room for an axis: ticks, labels `label_w` deep and (if any) the axis description.
fn room(area: &Area, label_w: i32, desc: &str) -> Result<i32, Fail> {
    let desc_w = if desc.is_empty() {
        0
    } else {
        area.estimate_text_size("Ag", &font(AXIS_LABEL_PX, false))?
            .1 as i32
            + rpi(12.0)
    };
    Ok(rpi(2.0 * TICK_LEN) + label_w + rpi(4.0) + desc_w)
}

/// Build the Cartesian chart on `area` with room `left` and `bottom` for the axes.
pub(super) fn build<'a, 'b>(
    area: &'a Area<'b>,
    (x, y): (Axis, Axis),
    (left, bottom, right): (i32, i32, i32),
) -> Result<Chart<'a, 'b>, Fail> {
    Ok(ChartBuilder::on(area)
        .margin_top(rpi(12.0))
        .margin_left(rpi(10.0))
        .margin_right(right)
        .margin_bottom(rpi(4.0))
        .x_label_area_size(bottom)
        .y_label_area_size(left)
        .build_cartesian_2d(x, y)?)
}

/// Axes, ticks, labels (each axis's own, [`Axis::label`]), the axis descriptions `x_desc`
/// and `y_desc` (if any) and (if `grid`) grid lines, then the box round the plot.
pub(super) fn mesh(chart: &mut Chart, x_desc: &str, y_desc: &str, grid: bool) -> Result<(), Fail> {
    let spec = chart.as_coord_spec();
    let (x, y) = (spec.x_spec().clone(), spec.y_spec().clone());
    let (x_fmt, y_fmt) = (|v: &f64| x.label(*v), |v: &f64| y.label(*v));
    let tick = font(TICK_LABEL_PX, false);
    let mut m = chart.configure_mesh();
    m.label_style(tick.clone())
        .axis_desc_style(font(AXIS_LABEL_PX, false))
        .axis_style(stroke(INK, AXIS_W))
        .bold_line_style(stroke(GRID_MAJOR, 1.0))
        .light_line_style(stroke(GRID_MINOR, 1.0))
        .set_all_tick_mark_size(rpi(TICK_LEN))
        .y_label_offset(center_fix(&tick))
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt);
    if !x_desc.is_empty() {
        m.x_desc(x_desc);
    }
    if !y_desc.is_empty() {
        m.y_desc(y_desc);
    }
    if !grid {
        m.disable_mesh();
    }
    m.draw()?;
    frame_box(chart.plotting_area())
}

/// Close the box round a plotting area (plotters draws only the left and bottom axes).
pub(super) fn frame_box<C: CoordTranslate>(
    area: &DrawingArea<BitMapBackend, C>,
) -> Result<(), Fail> {
    let (px, py) = area.get_pixel_range();
    let (l, t, r, b) = (px.start - 1, py.start, px.end, py.end);
    let root = area.strip_coord_spec();
    let (ox, oy) = (px.start, py.start);
    let p = |x: i32, y: i32| (x - ox, y - oy);
    let pts = vec![p(l, t), p(r, t), p(r, b), p(l, b), p(l, t)];
    root.draw(&PathElement::new(pts, stroke(INK, AXIS_W)))?;
    Ok(())
}

// ---------------------------------------------------------------------------
// Series, markers, legend
// ---------------------------------------------------------------------------

/// The outline of a marker (render px round its centre), `grow` px larger (halos).
fn marker_outline(shape: MarkerShape, grow: f64) -> Vec<(i32, i32)> {
    let r = rp(MARKER_R) + grow;
    let polar = |n: usize, r: f64, turn: f64| -> Vec<(f64, f64)> {
        (0..n)
            .map(|i| (turn + i as f64 / n as f64) * std::f64::consts::TAU)
            .map(|a| (r * a.sin(), -r * a.cos()))
            .collect()
    };
    let pts = match shape {
        MarkerShape::None => Vec::new(),
        MarkerShape::Circle => polar(24, r, 0.0),
        MarkerShape::Square => polar(4, r * 1.2, 0.125),
        MarkerShape::Triangle => polar(3, r * 1.2, 0.0),
        MarkerShape::Cross => {
            // A plus sign (arms `h` long, `w` half-wide) as a 12-gon, turned 45 degrees.
            let (h, w) = (r * 0.9 * 2f64.sqrt(), (1.0 + grow / rp(1.0)) * rp(1.0));
            let quarter = |(x, y): (f64, f64)| (y, -x);
            let mut arm = [(-w, h), (w, h), (w, w)];
            let mut v = Vec::new();
            for _ in 0..4 {
                v.extend(arm);
                arm = arm.map(quarter);
            }
            let c = std::f64::consts::FRAC_1_SQRT_2;
            v.iter().map(|&(x, y)| (c * (x - y), c * (x + y))).collect()
        }
    };
    pts.iter()
        .map(|p| (p.0.round() as i32, p.1.round() as i32))
        .collect()
}

/// The legend icon of a series at `p` (its left end): its marker and its line, drawn
/// as a dash pattern (solid: one dash the icon's length; none: no dash).
fn legend_icon<'b>(p: (i32, i32), style: SeriesStyle) -> Icon<'b> {
    let color = rgb(palette_color(style.color));
    let w = rpi(LEGEND_ICON);
    let mut outline = marker_outline(style.marker, 0.0);
    outline.iter_mut().for_each(|q| q.0 += w / 2);
    let (on, off) = match style.line {
        LineStyle::None => (0, 0),
        LineStyle::Solid => (w as u32, 0),
        LineStyle::Dashed => (rpu(DASH_ON), rpu(DASH_OFF)),
    };
    let line = DashedPathElement::new(vec![(0, 0), (w, 0)], on, off, stroke(color, LINE_W));
    EmptyElement::at(p) + Polygon::new(outline, color.filled()) + line
}

/// Draw `s`: lines along `runs`, markers at `marks`; `halo` adds a white casing (maps).
/// Named series enter the legend.
pub(super) fn draw_series<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    s: &Series,
    runs: &[Vec<(f64, f64)>],
    marks: &[(f64, f64)],
    halo: bool,
) -> Result<(), Fail> {
    let color = rgb(palette_color(s.style.color));
    let st = stroke(color, LINE_W);
    let (on, off) = (rpu(DASH_ON), rpu(DASH_OFF));
    for run in runs.iter().filter(|_| s.style.line != LineStyle::None) {
        if halo {
            chart.draw_series(LineSeries::new(run.clone(), stroke(WHITE, LINE_W + 2.5)))?;
        }
        match s.style.line {
            LineStyle::Dashed => chart.draw_series(DashedLineSeries::new(run.clone(), on, off, st)),
            _ => chart.draw_series(LineSeries::new(run.clone(), st)),
        }?;
    }
    let pts = || marks.iter().copied();
    let at = |p, grow, c: RGBColor| {
        EmptyElement::at(p) + Polygon::new(marker_outline(s.style.marker, grow), c.filled())
    };
    if s.style.marker != MarkerShape::None && halo {
        chart.draw_series(pts().map(|p| at(p, rp(1.5), WHITE)))?;
    }
    let anno = chart.draw_series(pts().map(|p| at(p, 0.0, color)))?;
    if !s.name.is_empty() {
        let style = s.style;
        anno.label(s.name.as_str())
            .legend(move |p| legend_icon(p, style));
    }
    Ok(())
}

/// Size (render px) of the legend plotters draws for `names`.
pub(super) fn legend_size(names: &[&str]) -> Result<Option<(i32, i32)>, Fail> {
    if names.is_empty() {
        return Ok(None);
    }
    let style = font(LEGEND_PX, false);
    let mut text = MultiLineText::<_, &str>::new((0, 0), &style);
    names.iter().for_each(|n| text.push_line(*n));
    let (w, h) = text
        .estimate_dimension()
        .map_err(|e| Fail::Render(format!("{e:?}")))?;
    let margin = rpi(9.0);
    Ok(Some((w + legend_area() + 2 * margin, h + 2 * margin)))
}

fn legend_area() -> i32 {
    rpi(LEGEND_ICON + 10.0)
}

/// Spacing (output px) of the legend positions tried beyond the corners.
const LEGEND_STEP: f64 = 16.0;

/// Our rule for the legend: of the positions of its box inside the plot (the four
/// corners, upper right, upper left, lower right, lower left, first, then every
/// [`LEGEND_STEP`] px along both axes), the first that covers the fewest of `points`
/// (plotting-area px, with a weight each: a marker counts more than a sample of a line);
/// returns the box's top-left corner and the weight it covers.
pub(super) fn legend_spot(
    plot: (i32, i32),
    (w, h): (i32, i32),
    points: &[((i32, i32), usize)],
) -> ((i32, i32), usize) {
    let i = rpi(LEGEND_INSET);
    let right = (plot.0 - i - w).max(i);
    let bottom = (plot.1 - i - h).max(i);
    let mut spots = vec![(right, i), (i, i), (right, bottom), (i, bottom)];
    let step = rpi(LEGEND_STEP).max(1);
    let mut y = i;
    while y <= bottom {
        let mut x = i;
        while x <= right {
            spots.push((x, y));
            x += step;
        }
        y += step;
    }
    let m = rpi(4.0);
    let covered = |(x, y): (i32, i32)| -> usize {
        points
            .iter()
            .filter(|(p, _)| p.0 >= x - m && p.0 <= x + w + m && p.1 >= y - m && p.1 <= y + h + m)
            .map(|(_, k)| k)
            .sum()
    };
    let mut best = ((i, i), usize::MAX);
    for c in spots {
        let n = covered(c);
        if n < best.1 {
            best = (c, n);
            if n == 0 {
                break;
            }
        }
    }
    best
}

/// A label box: top-left corner and size (px).
pub(super) type LabelBox = ((i32, i32), (i32, i32));

fn boxes_overlap(a: LabelBox, b: LabelBox) -> bool {
    let ((ax, ay), (aw, ah)) = a;
    let ((bx, by), (bw, bh)) = b;
    ax < bx + bw && bx < ax + aw && ay < by + bh && by < ay + ah
}

/// Our rule for a point's label of `size` px: of the boxes upper right, upper left,
/// lower right and lower left of the point at `off` px, then the same one and two label
/// heights farther up or down, the first that lies inside the plot, overlaps no label
/// placed before (`placed`) and covers the fewest `points`; a box overlapping a placed
/// label is taken only when every candidate does. Returns the top-left corner.
pub(super) fn place_label(
    at: (i32, i32),
    (w, h): (i32, i32),
    off: i32,
    plot: (i32, i32),
    placed: &[LabelBox],
    points: &[(i32, i32)],
) -> (i32, i32) {
    let (x, y) = at;
    let mut cands = Vec::new();
    for k in 0..3 {
        let dy = k * (h + off / 2);
        cands.push((x + off, y - off - h - dy));
        cands.push((x - off - w, y - off - h - dy));
        cands.push((x + off, y + off + dy));
        cands.push((x - off - w, y + off + dy));
    }
    let score = |c: (i32, i32)| -> (usize, usize, usize) {
        let outside = usize::from(c.0 < 0 || c.1 < 0 || c.0 + w > plot.0 || c.1 + h > plot.1);
        let overlaps = placed
            .iter()
            .filter(|b| boxes_overlap(**b, (c, (w, h))))
            .count();
        let covered = points
            .iter()
            .filter(|p| p.0 >= c.0 && p.0 <= c.0 + w && p.1 >= c.1 && p.1 <= c.1 + h)
            .count();
        (outside, overlaps, covered)
    };
    let best = cands
        .iter()
        .copied()
        .min_by_key(|c| score(*c))
        .unwrap_or((x + off, y - off - h));
    (
        best.0.clamp(0, (plot.0 - w).max(0)),
        best.1.clamp(0, (plot.1 - h).max(0)),
    )
}

/// Draw the named series' legend with its top-left corner at `at` (plotting-area px).
pub(super) fn draw_legend<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    at: (i32, i32),
) -> Result<(), Fail> {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::Coordinate(at.0, at.1))
        .legend_area_size(legend_area())
        .margin(rpi(9.0))
        .label_font(font(LEGEND_PX, false))
        .background_style(WHITE.mix(0.92))
        .border_style(stroke(LEGEND_EDGE, 1.0))
        .draw()?;
    Ok(())
}

/// The legend of the named `series` in the column right of `chart`'s plot, drawn on
/// `body` (the chart's own legend is clipped to the plot): a box of `size` px (as
/// [`legend_size`] measured it) at the plot's top, each entry's icon in its series' style
/// and its name.
pub(super) fn draw_legend_beside(
    body: &Area,
    chart: &Chart,
    series: &[Series],
    size: (i32, i32),
) -> Result<(), Fail> {
    let entries: Vec<&Series> = series.iter().filter(|s| !s.name.is_empty()).collect();
    if entries.is_empty() {
        return Ok(());
    }
    let (px, py) = chart.plotting_area().get_pixel_range();
    let base = body.get_base_pixel();
    let (x0, y0) = (px.end - base.0 + rpi(LEGEND_INSET), py.start - base.1);
    let margin = rpi(9.0);
    let corners = [(x0, y0), (x0 + size.0, y0 + size.1)];
    body.draw(&Rectangle::new(corners, WHITE.mix(0.92).filled()))?;
    body.draw(&Rectangle::new(corners, stroke(LEGEND_EDGE, 1.0)))?;
    let line_h = (size.1 - 2 * margin) as f64 / entries.len() as f64;
    let text = font(LEGEND_PX, false).pos(Pos::new(HPos::Left, VPos::Center));
    for (i, s) in entries.iter().enumerate() {
        let y = y0 + margin + (line_h * (i as f64 + 0.5)).round() as i32;
        body.draw(&legend_icon((x0 + margin, y), s.style))?;
        body.draw_text(&s.name, &text, (x0 + margin + legend_area(), y))?;
    }
    Ok(())
}

/// The points of `runs` in plotting-area px, and (if `joined`) points every 6 px along
/// the lines between them (for the legend rule).
pub(super) fn pixels(chart: &Chart, runs: &[Vec<(f64, f64)>], joined: bool) -> Vec<(i32, i32)> {
    let mut out = Vec::new();
    for run in runs {
        let p: Vec<_> = run.iter().map(|q| plot_px(chart, q)).collect();
        out.extend(p.first().copied());
        if !joined {
            out.extend(p.iter().skip(1));
            continue;
        }
        for s in p.windows(2) {
            // Samples every 6 px along each segment, so long segments count.
            let n = ((s[1].0 - s[0].0).abs().max((s[1].1 - s[0].1).abs()) / rpi(6.0)).max(1);
            out.extend((1..=n).map(|i| {
                let f = |a: i32, b: i32| a + (b - a) * i / n;
                (f(s[0].0, s[1].0), f(s[0].1, s[1].1))
            }));
        }
    }
    out
}

/// `p` in plotting-area px.
pub(super) fn plot_px(chart: &Chart, p: &(f64, f64)) -> (i32, i32) {
    let (px, py) = chart.plotting_area().get_pixel_range();
    let c = chart.backend_coord(p);
    (c.0 - px.start, c.1 - py.start)
}

// ---------------------------------------------------------------------------
// Line chart
// ---------------------------------------------------------------------------

/// The drawable runs of every series (x as log10(x) on a log x axis) and the x and y
/// ranges of a line chart (x in the same transformed units).
type Runs = Vec<Vec<Vec<(f64, f64)>>>;
type Span = (f64, f64);
fn chart_data(c: &LineChart) -> Result<(Runs, Span, Span), Fail> {
    check_size("chart", c.width, c.height)?;
    if c.series.is_empty() {
        return data_err("line chart has no series");
    }
    for (i, s) in c.series.iter().enumerate() {
        check_series("series", i, s)?;
    }
    let all: Runs = c
        .series
        .iter()
        .map(|s| {
            let pts: Vec<(f64, f64)> = s
                .points
                .iter()
                .filter_map(|p| Some((chart_x(c, p.0)?, p.1)))
                .collect();
            runs(&pts, c.y_log)
        })
        .collect();
    let pts = || all.iter().flatten().flatten();
    let bands = || {
        c.series
            .iter()
            .flat_map(|s| s.band.iter().flat_map(|b| [b.0, b.1]))
            .filter(|v| v.is_finite() && (!c.y_log || *v > 0.0))
    };
    let (Some((xmin, xmax)), Some((ymin, ymax))) = (
        min_max(pts().map(|p| p.0)),
        min_max(pts().map(|p| p.1).chain(bands())),
    ) else {
        return data_err(
            "log-scale axis: no positive y values to plot (non-positive values are skipped)",
        );
    };
    let (x0, x1) = padded(xmin, xmax, 0.03);
    check_span("x", x0, x1)?;
    let (y0, y1) = if c.y_log {
        log_range(ymin, ymax, 0.04)
    } else {
        padded(ymin, ymax, 0.04)
    };
    check_span("y", y0, y1)?;
    Ok((all, (x0, x1), (y0, y1)))
}

/// A plain count or decimal where short (10⁻² ..= 10⁴), else a power of ten.
fn log_x_label(v: f64) -> String {
    if (1e-2..=1e4).contains(&v) {
        number_label(v, v)
    } else {
        log_label(v)
    }
}

fn line_chart_png(c: &LineChart) -> Result<Vec<u8>, Fail> {
    let (all, (x0, x1), (y0, y1)) = chart_data(c)?;
    render(c.width, c.height, |root| {
        let body = titled(root, &c.title)?;
        let (bw, bh) = body.dim_in_pixel();
        let nx = ((f64::from(bw) / rp(95.0)) as usize).max(3);
        let x = if c.x_log {
            // Ticks of the log axis at log10 positions, named by their values.
            let (major, _) = log_ticks(10f64.powf(x0), 10f64.powf(x1), nx);
            let names = major.iter().map(|v| log_x_label(*v)).collect();
            Axis::named(x0, x1, major.iter().map(|v| v.log10()).collect(), names)
        } else {
            Axis::linear(x0, x1, nx)
        };
        let y = if c.y_log {
            // At most one label per 40 px (labelled ticks: see `log_ticks`).
            Axis::log(y0, y1, ((f64::from(bh) / rp(40.0)) as usize).max(3))
        } else {
            Axis::linear(y0, y1, ((f64::from(bh) / rp(70.0)) as usize).max(3))
        };
        LineFig { c, all: &all, x }.draw(&body, y)
    })
}

/// A line chart being drawn: its spec, the runs of its series and its x axis.
struct LineFig<'c> {
    c: &'c LineChart,
    all: &'c Runs,
    x: Axis,
}

/// Where a chart's legend goes: inside the plot at a corner that hides no data, else in
/// a column to the right of the plot (the plot narrowed for it). Never over data.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum LegendPlace {
    Inside((i32, i32)),
    Right,
}

/// Our legend rule on a plot of `plot` px with the data at `points`: the emptiest corner
/// if it hides none of them, else outside to the right.
pub(super) fn legend_place(
    plot: (i32, i32),
    size: (i32, i32),
    points: &[(i32, i32)],
) -> LegendPlace {
    let weighted: Vec<((i32, i32), usize)> = points.iter().map(|p| (*p, 1)).collect();
    let (at, covered) = legend_spot(plot, size, &weighted);
    if covered == 0 && size.0 + 2 * rpi(LEGEND_INSET) <= plot.0 && size.1 <= plot.1 {
        LegendPlace::Inside(at)
    } else {
        LegendPlace::Right
    }
}

impl LineFig<'_> {
    /// Draw the chart with the y axis `y`; the legend inside where it hides no data,
    /// else beside the plot.
    fn draw(&self, body: &Area, y: Axis) -> Result<(), Fail> {
        let c = self.c;
        let named = c
            .series
            .iter()
            .map(|s| s.name.as_str())
            .filter(|n| !n.is_empty());
        let legend = legend_size(&named.collect::<Vec<_>>())?;
        let left = y_room(body, &y, &c.y_label)?;
        let bottom = x_room(body, &c.x_label)?;
        let last = self
            .x
            .major
            .last()
            .map_or(String::new(), |v| self.x.label(*v));
        let right = (body
            .estimate_text_size(&last, &font(TICK_LABEL_PX, false))?
            .0 as i32
            / 2
            + rpi(6.0))
        .max(rpi(22.0));
        let mut place = None;
        if let Some(sz) = legend {
            let chart = build(body, (self.x.clone(), y.clone()), (left, bottom, right))?;
            let pts = self.data_pixels(&chart);
            let dim = chart.plotting_area().dim_in_pixel();
            place = Some((legend_place((dim.0 as i32, dim.1 as i32), sz, &pts), sz));
        }
        let right = match place {
            Some((LegendPlace::Right, sz)) => right.max(sz.0 + 2 * rpi(LEGEND_INSET)),
            _ => right,
        };
        let mut chart = build(body, (self.x.clone(), y), (left, bottom, right))?;
        mesh(&mut chart, &c.x_label, &c.y_label, true)?;
        for s in &c.series {
            if !s.band.is_empty() {
                draw_band(&mut chart, s, c)?;
            }
        }
        for (s, runs) in c.series.iter().zip(self.all) {
            let marks: Vec<_> = runs.iter().flatten().copied().collect();
            draw_series(&mut chart, s, runs, &marks, false)?;
        }
        match place {
            Some((LegendPlace::Inside(at), _)) => draw_legend(&mut chart, at)?,
            Some((LegendPlace::Right, sz)) => draw_legend_beside(body, &chart, &c.series, sz)?,
            None => {}
        }
        Ok(())
    }

    /// Every drawn point (lines sampled along their length, bands at their edges) in
    /// plotting-area px.
    fn data_pixels(&self, chart: &Chart) -> Vec<(i32, i32)> {
        let joined = |s: &Series| s.style.line != LineStyle::None;
        let mut pts: Vec<(i32, i32)> = (self.c.series.iter().zip(self.all))
            .flat_map(|(s, r)| pixels(chart, r, joined(s)))
            .collect();
        for s in &self.c.series {
            for edge in [0, 1] {
                let run: Vec<(f64, f64)> = band_points(s, self.c)
                    .iter()
                    .map(|(x, lo, hi)| (*x, if edge == 0 { *lo } else { *hi }))
                    .collect();
                pts.extend(pixels(chart, &[run], true));
            }
        }
        pts
    }
}

/// `x` as drawn on the x axis of `c`: log10(x) on a log axis (None where x is not
/// positive), else x.
fn chart_x(c: &LineChart, x: f64) -> Option<f64> {
    if c.x_log {
        (x > 0.0).then(|| x.log10())
    } else {
        Some(x)
    }
}

/// The band of `s` as (x, lower, upper), x transformed as the chart's, values that a
/// log axis cannot show dropped.
fn band_points(s: &Series, c: &LineChart) -> Vec<(f64, f64, f64)> {
    s.points
        .iter()
        .zip(&s.band)
        .filter(|(_, b)| !c.y_log || (b.0 > 0.0 && b.1 > 0.0))
        .filter_map(|(p, b)| Some((chart_x(c, p.0)?, b.0, b.1)))
        .collect()
}

/// The band of `s`, filled in its colour at low opacity.
fn draw_band(chart: &mut Chart, s: &Series, c: &LineChart) -> Result<(), Fail> {
    let b = band_points(s, c);
    if b.len() < 2 {
        return Ok(());
    }
    let mut outline: Vec<(f64, f64)> = b.iter().map(|(x, _, hi)| (*x, *hi)).collect();
    outline.extend(b.iter().rev().map(|(x, lo, _)| (*x, *lo)));
    let color = rgb(palette_color(s.style.color));
    chart.draw_series(std::iter::once(Polygon::new(
        outline,
        color.mix(BAND_ALPHA).filled(),
    )))?;
    Ok(())
}

/// Opacity of a series' band (interquartile range).
const BAND_ALPHA: f64 = 0.14;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_split_at_non_positive_values_on_log_axes() {
        let r = runs(&[(0.0, 1.0), (1.0, 0.0), (2.0, 10.0), (3.0, 100.0)], true);
        assert_eq!(r, vec![vec![(0.0, 1.0)], vec![(2.0, 10.0), (3.0, 100.0)]]);
        assert_eq!(runs(&[(0.0, -1.0)], false), vec![vec![(0.0, -1.0)]]);
    }

    #[test]
    fn padded_opens_degenerate_ranges() {
        assert_eq!(padded(2.0, 2.0, 0.05), (1.8, 2.2));
        assert_eq!(padded(0.0, 0.0, 0.05), (-1.0, 1.0));
        assert_eq!(padded(0.0, 10.0, 0.1), (-1.0, 11.0));
    }

    #[test]
    fn log_range_fits_the_data() {
        // 1.1e-3 .. 1.3e-3: padded only, not widened to the decade 1e-3 .. 1e-2.
        let (a, b) = log_range(1.1e-3, 1.3e-3, 0.05);
        assert!(
            a < 1.1e-3 && a > 1.0e-3 && b > 1.3e-3 && b < 1.4e-3,
            "{a} {b}"
        );
        // Fig. 18's case: 2.4 mm at most, the axis ends near it (not at 1e3 mm).
        let (_, b) = log_range(1e-4, 2.4, 0.04);
        assert!(b < 4.0, "{b}");
        // A single value: opened round it.
        let (a, b) = log_range(1e-3, 1e-3, 0.05);
        assert!(a < 1e-3 && b > 1e-3 && b / a < 10.0, "{a} {b}");
    }

    #[test]
    fn legend_goes_to_the_emptiest_corner() {
        // Points in the upper right: the legend goes upper left.
        let pts = vec![((950, 30), 1), ((900, 40), 1)];
        let ((x, y), n) = legend_spot((1000, 600), (200, 100), &pts);
        assert_eq!((x, y, n), (rpi(LEGEND_INSET), rpi(LEGEND_INSET), 0));
    }

    #[test]
    fn a_legend_that_would_hide_data_goes_beside_the_plot() {
        // Data everywhere (a response filling the plot): outside, to the right.
        let pts: Vec<(i32, i32)> = (0..1000)
            .step_by(5)
            .flat_map(|x| (0..600).step_by(40).map(move |y| (x, y)))
            .collect();
        assert_eq!(
            legend_place((1000, 600), (200, 100), &pts),
            LegendPlace::Right
        );
        // An empty middle band on top: inside, hiding nothing.
        let sparse: Vec<(i32, i32)> = (0..1000).step_by(5).map(|x| (x, 550)).collect();
        match legend_place((1000, 600), (200, 100), &sparse) {
            LegendPlace::Inside((x, y)) => assert!(y + 100 < 550 - rpi(4.0), "{x} {y}"),
            p => panic!("{p:?}"),
        }
    }

    #[test]
    fn a_legend_avoids_markers_before_lines() {
        // A marker (weight 50) in every corner, a line along the middle (weight 1 per
        // sample): the legend covers line samples rather than a marker.
        let mut pts: Vec<((i32, i32), usize)> = [(20, 20), (980, 20), (20, 580), (980, 580)]
            .iter()
            .map(|p| (*p, 50))
            .collect();
        pts.extend((0..1000).step_by(6).map(|x| ((x, 300), 1)));
        let ((x, y), n) = legend_spot((1000, 600), (200, 100), &pts);
        assert!(n < 50, "covers a marker at ({x}, {y})");
    }

    #[test]
    fn overlapping_point_labels_are_moved_apart() {
        // Fig. 16's case: "paper 10x50, 10x250, 20x50" at (440, 250) and "local end" at
        // (450, 262): upper right of both would overlap.
        let size = (260, 24);
        let first = place_label((440, 250), size, 11, (1000, 700), &[], &[]);
        assert_eq!(first, (451, 215), "upper right of the point");
        let placed = [(first, size)];
        let second = place_label((450, 262), size, 11, (1000, 700), &placed, &[]);
        assert!(
            !boxes_overlap((second, size), placed[0]),
            "{second:?} overlaps {first:?}"
        );
        // At the right edge the label goes to the left of the point.
        let edge = place_label((990, 300), size, 11, (1000, 700), &[], &[]);
        assert!(edge.0 + size.0 <= 990, "{edge:?}");
    }

    #[test]
    fn downsample_averages_blocks() {
        let buf = [0u8, 0, 0, 255, 255, 255, 255, 255, 255, 255, 255, 255];
        assert_eq!(downsample(&buf, 2, 2, 2), vec![191, 191, 191]);
    }
}
