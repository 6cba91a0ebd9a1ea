//! PNG figures: line charts and heatmaps, generic over plain data.
//!
//! Figures are rendered with plotters into an in-memory RGB buffer at
//! [`SS`]× resolution, box-filtered down (antialiasing), encoded as PNG and
//! written atomically. Text uses the embedded DejaVu Sans, so no system font
//! is needed. Rendering is deterministic: equal inputs give equal PNG bytes.
//!
//! All sizes below are in output pixels: text is at least 16 px (em size),
//! titles 22 px, data lines 2.5 px and axes 2 px wide (grid lines are 1 px
//! light-grey hairlines).
//!
//! What plotters 0.3.7 draws here: the chart areas and margins (`ChartBuilder`), the
//! axes, tick marks, tick labels and grid (`configure_mesh`, over our [`TickAxis`]),
//! rectangles, circles, polygons and text. What stays hand-written, and why:
//! - supersampling and the box filter: the bitmap backend does not antialias;
//! - thick polylines (`stroke_polyline`): the backend strokes each segment of a wide
//!   path separately, without joins, which notches dense curves (1001 samples); ours
//!   adds round joins;
//! - dashes (`dashes`): plotters' `DashedPathElement` carries the pattern across
//!   vertices too, but strokes each dash with the backend's join-less wide line;
//! - legend placement (`place_legend`): plotters' `SeriesLabelPosition` is a fixed
//!   corner or coordinate; ours picks the corner that hides the fewest drawn samples;
//! - log axes and tick labels (`ticks`): plotters' `LogCoord` chooses its own key
//!   points, and its key-point axis over f64 takes no label formatter in 0.3.7 (see
//!   [`TickAxis`]); we draw log10 values on a linear axis with 1-2-5 ticks and exponent
//!   labels. (Not re-measured against `LogCoord` for issue 8.)
//!
//! Issue 8 asked for a move to plotters' own dashed series, log axes and legend; it was
//! not done (see the closing note): the figures are byte-identical to before.

use std::path::Path;

use plotters::backend::BitMapBackend;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::style::{ensure_fonts, palette_color, viridis, FONT_FAMILY};
use super::ticks::{self, Ticks};
use super::{write_atomic, ReportError};

// ---------------------------------------------------------------------------
// Public data model
// ---------------------------------------------------------------------------

pub use crate::experiment::figures::{
    Heatmap, LineChart, LineStyle, Marker, MarkerShape, Series, SeriesStyle,
};

/// Draw `chart` into the PNG file `path` (written atomically).
pub fn draw_line_chart(path: &Path, chart: &LineChart) -> Result<(), ReportError> {
    let png = line_chart_png(chart).map_err(|f| f.at(path))?;
    write_atomic(path, &png)
}

/// Draw `map` into the PNG file `path` (written atomically).
pub fn draw_heatmap(path: &Path, map: &Heatmap) -> Result<(), ReportError> {
    let png = heatmap_png(map).map_err(|f| f.at(path))?;
    write_atomic(path, &png)
}

// ---------------------------------------------------------------------------
// Sizes (output pixels) and helpers
// ---------------------------------------------------------------------------

/// Supersampling factor.
const SS: u32 = 2;
// Font sizes are plotters' (ascent + descent height); the em size is 1/1.164
// of that for DejaVu Sans, so 19 -> 16.3 px em, 26 -> 22.3 px em.
const TITLE_PX: f64 = 26.0;
const AXIS_LABEL_PX: f64 = 21.0;
const TICK_LABEL_PX: f64 = 19.0;
const LEGEND_PX: f64 = 19.0;
const MARKER_LABEL_PX: f64 = 19.0;
const LINE_W: f64 = 2.5;
const AXIS_W: f64 = 2.0;
const GRID_W: f64 = 1.0;
const TICK_LEN: f64 = 6.0;
const MARKER_R: f64 = 5.0;
const DASH_ON: f64 = 11.0;
const DASH_OFF: f64 = 7.0;
const MIN_SIZE: (u32, u32) = (480, 360);
const MAX_SIZE: u32 = 8000;

const INK: RGBColor = RGBColor(0, 0, 0);
const GRID_MAJOR: RGBColor = RGBColor(222, 222, 222);
const GRID_MINOR: RGBColor = RGBColor(242, 242, 242);
const LEGEND_EDGE: RGBColor = RGBColor(150, 150, 150);

type Area<'b> = DrawingArea<BitMapBackend<'b>, Shift>;
type Chart<'a, 'b> = ChartContext<'a, BitMapBackend<'b>, Cartesian2d<TickAxis, TickAxis>>;

/// A linear f64 axis with our own tick positions (plotters' `WithKeyPoints`
/// over f64 cannot take a custom label formatter in 0.3.7).
struct TickAxis {
    lo: f64,
    hi: f64,
    major: Vec<f64>,
    minor: Vec<f64>,
}

impl TickAxis {
    fn new(lo: f64, hi: f64, ticks: &Ticks) -> Self {
        Self {
            lo,
            hi,
            major: ticks.major.clone(),
            minor: ticks.minor.clone(),
        }
    }
}

impl Ranged for TickAxis {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        let t = (v - self.lo) / (self.hi - self.lo);
        let len = f64::from(limit.1 - limit.0);
        limit.0 + (len * t).round() as i32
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
fn rp(v: f64) -> f64 {
    v * f64::from(SS)
}
fn rpi(v: f64) -> i32 {
    rp(v).round() as i32
}
fn rpu(v: f64) -> u32 {
    rp(v).round().max(0.0) as u32
}

fn font(size: f64, bold: bool) -> TextStyle<'static> {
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

fn stroke(color: RGBColor, width: f64) -> ShapeStyle {
    ShapeStyle {
        color: color.to_rgba(),
        filled: false,
        stroke_width: rpu(width).max(1),
    }
}

fn rgb((r, g, b): (u8, u8, u8)) -> RGBColor {
    RGBColor(r, g, b)
}

/// Internal failure, turned into a [`ReportError`] once the path is known.
#[derive(Debug)]
enum Fail {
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

fn data_err<T>(msg: impl Into<String>) -> Result<T, Fail> {
    Err(Fail::Data(msg.into()))
}

fn check_size(what: &str, w: u32, h: u32) -> Result<(), Fail> {
    if w < MIN_SIZE.0 || h < MIN_SIZE.1 || w > MAX_SIZE || h > MAX_SIZE {
        return data_err(format!(
            "{what} size {w}x{h} px is outside {}x{} ..= {MAX_SIZE}x{MAX_SIZE}",
            MIN_SIZE.0, MIN_SIZE.1
        ));
    }
    Ok(())
}

fn check_series(kind: &str, idx: usize, s: &Series) -> Result<(), Fail> {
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
fn check_span(axis: &str, lo: f64, hi: f64) -> Result<(), Fail> {
    if (hi - lo).is_finite() && lo.is_finite() && hi.is_finite() {
        Ok(())
    } else {
        data_err(format!("{axis} range {lo} ..= {hi} is too wide to draw"))
    }
}

/// `(min, max)` of an iterator of finite values.
fn min_max(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values.fold(None, |acc, v| match acc {
        None => Some((v, v)),
        Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
    })
}

/// Widen `[lo, hi]` by `frac` of its span on both sides; a degenerate range
/// is opened around its value (by half a decade on a log axis).
fn padded(lo: f64, hi: f64, frac: f64, log: bool) -> (f64, f64) {
    let scale = lo.abs().max(hi.abs());
    if hi - lo <= scale * 1e-9 || hi - lo <= f64::MIN_POSITIVE {
        let mid = 0.5 * (lo + hi);
        let half = if log {
            0.5
        } else if mid == 0.0 {
            1.0
        } else {
            0.1 * mid.abs()
        };
        return (mid - half, mid + half);
    }
    let pad = (hi - lo) * frac;
    (lo - pad, hi + pad)
}

/// Split a polyline where `keep` fails (e.g. non-positive y on a log axis).
fn runs(points: &[(f64, f64)], log_y: bool) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut cur = Vec::new();
    for &(x, y) in points {
        if log_y {
            if y > 0.0 {
                cur.push((x, y.log10()));
            } else if !cur.is_empty() {
                out.push(std::mem::take(&mut cur));
            }
        } else {
            cur.push((x, y));
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

// ---------------------------------------------------------------------------
// Canvas: render at SS x, downsample, encode
// ---------------------------------------------------------------------------

fn render(w: u32, h: u32, draw: impl FnOnce(&Area) -> Result<(), Fail>) -> Result<Vec<u8>, Fail> {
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
    for y in 0..h {
        for x in 0..w {
            for c in 0..3 {
                let mut sum = 0u32;
                for dy in 0..f {
                    let row = (y * f + dy) * bw;
                    for dx in 0..f {
                        sum += u32::from(buf[(row + x * f + dx) * 3 + c]);
                    }
                }
                out[(y * w + x) * 3 + c] = ((sum + n / 2) / n) as u8;
            }
        }
    }
    out
}

fn encode_png(rgb: &[u8], w: u32, h: u32) -> Result<Vec<u8>, Fail> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::Default);
        let render_err = |e: png::EncodingError| Fail::Render(format!("PNG encoding: {e}"));
        let mut writer = enc.write_header().map_err(render_err)?;
        writer.write_image_data(rgb).map_err(render_err)?;
        writer.finish().map_err(render_err)?;
    }
    Ok(out)
}

// ---------------------------------------------------------------------------
// Text
// ---------------------------------------------------------------------------

/// Draw `text` anchored at `pos` (render px on `area`). plotters' ab_glyph
/// path places glyphs a little high for `VPos::Center`; `center_fix` moves
/// them down so digits and capitals are centred on the anchor.
fn draw_text(
    area: &Area,
    text: &str,
    style: &TextStyle,
    pos: (i32, i32),
    anchor: (HPos, VPos),
) -> Result<(), Fail> {
    let dy = match anchor.1 {
        VPos::Center => center_fix(style),
        _ => 0,
    };
    area.draw_text(
        text,
        &style.pos(Pos::new(anchor.0, anchor.1)),
        (pos.0, pos.1 + dy),
    )?;
    Ok(())
}

fn center_fix(style: &TextStyle) -> i32 {
    // ab_glyph puts the baseline 0.1 size below a centred anchor; digits and
    // capitals (0.63 size tall) then sit 0.2 size too high.
    (style.font.get_size() * 0.2).round() as i32
}

fn text_width(area: &Area, text: &str, style: &TextStyle) -> Result<i32, Fail> {
    Ok(area.estimate_text_size(text, style)?.0 as i32)
}

fn max_text_width<'s>(
    area: &Area,
    texts: impl IntoIterator<Item = &'s String>,
    style: &TextStyle,
) -> Result<i32, Fail> {
    let mut m = 0;
    for t in texts {
        m = m.max(text_width(area, t, style)?);
    }
    Ok(m)
}

/// Draw the title (if any) at the top; return the area below it.
fn split_title<'b>(root: &Area<'b>, title: &str) -> Result<Area<'b>, Fail> {
    if title.trim().is_empty() {
        let (_, rest) = root.split_vertically(rpi(8.0));
        return Ok(rest);
    }
    let h = rpi(TITLE_PX * 1.9);
    let (top, rest) = root.split_vertically(h);
    let (w, _) = top.dim_in_pixel();
    draw_text(
        &top,
        title,
        &font(TITLE_PX, true),
        (w as i32 / 2, h / 2 + rpi(3.0)),
        (HPos::Center, VPos::Center),
    )?;
    Ok(rest)
}

// ---------------------------------------------------------------------------
// Axes
// ---------------------------------------------------------------------------

/// One axis: range, ticks and description.
struct AxisSpec<'t> {
    lo: f64,
    hi: f64,
    ticks: Ticks,
    label: &'t str,
}

/// Linear ticks for an axis `len_px` render pixels long whose labels do not
/// collide (horizontal labels) or crowd (vertical).
fn fit_linear(area: &Area, lo: f64, hi: f64, len_px: i32, horizontal: bool) -> Result<Ticks, Fail> {
    let style = font(TICK_LABEL_PX, false);
    let per_tick = if horizontal { rp(95.0) } else { rp(70.0) };
    let mut target = ((f64::from(len_px) / per_tick) as usize).clamp(2, 10);
    if !horizontal {
        // Vertical labels have room: ask for at least three.
        let mut t = ticks::linear(lo, hi, target);
        while t.major.len() < 3 && target < 12 {
            target += 1;
            t = ticks::linear(lo, hi, target);
        }
        return Ok(t);
    }
    loop {
        let t = ticks::linear(lo, hi, target);
        if target <= 2 {
            return Ok(t);
        }
        let widest = max_text_width(area, &t.labels, &style)?;
        let room = f64::from(len_px) / t.major.len().max(1) as f64;
        if f64::from(widest) + rp(16.0) <= room {
            return Ok(t);
        }
        target -= 1;
    }
}

/// Pixel-space description of the chart's plotting rectangle and mapping.
#[derive(Clone, Copy)]
struct Frame {
    /// Data ranges.
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
    /// Render-pixel positions of (x0, y0) and (x1, y1).
    p0: (f64, f64),
    p1: (f64, f64),
    /// Plotting rectangle in render pixels (left, top, right, bottom), inclusive.
    rect: (i32, i32, i32, i32),
}

impl Frame {
    fn of(chart: &Chart) -> Self {
        let xr = chart.x_range();
        let yr = chart.y_range();
        let a = chart.backend_coord(&(xr.start, yr.start));
        let b = chart.backend_coord(&(xr.end, yr.end));
        let (px, py) = chart.plotting_area().get_pixel_range();
        Self {
            x0: xr.start,
            x1: xr.end,
            y0: yr.start,
            y1: yr.end,
            p0: (f64::from(a.0), f64::from(a.1)),
            p1: (f64::from(b.0), f64::from(b.1)),
            rect: (px.start, py.start, px.end - 1, py.end - 1),
        }
    }

    fn map(&self, (x, y): (f64, f64)) -> (f64, f64) {
        (
            self.p0.0 + (x - self.x0) / (self.x1 - self.x0) * (self.p1.0 - self.p0.0),
            self.p0.1 + (y - self.y0) / (self.y1 - self.y0) * (self.p1.1 - self.p0.1),
        )
    }

    fn contains(&self, (x, y): (f64, f64)) -> bool {
        x >= self.x0.min(self.x1)
            && x <= self.x0.max(self.x1)
            && y >= self.y0.min(self.y1)
            && y <= self.y0.max(self.y1)
    }

    /// Clip the segment a-b to the data rectangle (Liang–Barsky).
    fn clip(&self, a: (f64, f64), b: (f64, f64)) -> Option<((f64, f64), (f64, f64))> {
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let mut t0 = 0.0f64;
        let mut t1 = 1.0f64;
        let checks = [
            (-dx, a.0 - self.x0.min(self.x1)),
            (dx, self.x0.max(self.x1) - a.0),
            (-dy, a.1 - self.y0.min(self.y1)),
            (dy, self.y0.max(self.y1) - a.1),
        ];
        for (p, q) in checks {
            if p == 0.0 {
                if q < 0.0 {
                    return None;
                }
            } else {
                let r = q / p;
                if p < 0.0 {
                    t0 = t0.max(r);
                } else {
                    t1 = t1.min(r);
                }
                if t0 > t1 {
                    return None;
                }
            }
        }
        Some((
            (a.0 + t0 * dx, a.1 + t0 * dy),
            (a.0 + t1 * dx, a.1 + t1 * dy),
        ))
    }
}

/// Layout decisions shared by the main chart and a heatmap's colour bar.
struct Layout {
    top: i32,
    bottom_area: i32,
}

fn layout_for(area: &Area, x: &AxisSpec, y_offset: bool) -> Result<Layout, Fail> {
    let tick = font(TICK_LABEL_PX, false);
    let desc = font(AXIS_LABEL_PX, false);
    let (_, label_h) = area.estimate_text_size("0", &tick)?;
    let desc_h = if x.label.is_empty() && x.ticks.offset.is_none() {
        0
    } else {
        area.estimate_text_size("Ag", &desc)?.1 as i32 + rpi(10.0)
    };
    let top = rpi(12.0)
        + if y_offset {
            rpi(TICK_LABEL_PX + 8.0)
        } else {
            0
        };
    let bottom_area = rpi(2.0 * TICK_LEN) + label_h as i32 + rpi(4.0) + desc_h + rpi(2.0);
    Ok(Layout { top, bottom_area })
}

/// Build the Cartesian chart (nothing drawn yet).
fn build_axes<'a, 'b>(
    area: &'a Area<'b>,
    x: &AxisSpec,
    y: &AxisSpec,
    layout: &Layout,
    right_margin: i32,
) -> Result<Chart<'a, 'b>, Fail> {
    let tick = font(TICK_LABEL_PX, false);
    let desc = font(AXIS_LABEL_PX, false);
    let ylab_w = max_text_width(area, &y.ticks.labels, &tick)?;
    let ydesc_w = if y.label.is_empty() {
        0
    } else {
        area.estimate_text_size("Ag", &desc)?.1 as i32 + rpi(12.0)
    };
    let left_area = rpi(2.0 * TICK_LEN) + ylab_w + rpi(4.0) + ydesc_w;

    let chart = ChartBuilder::on(area)
        .margin_top(layout.top)
        .margin_left(rpi(10.0))
        .margin_right(right_margin)
        .margin_bottom(rpi(4.0))
        .x_label_area_size(layout.bottom_area)
        .y_label_area_size(left_area)
        .build_cartesian_2d(
            TickAxis::new(x.lo, x.hi, &x.ticks),
            TickAxis::new(y.lo, y.hi, &y.ticks),
        )?;
    Ok(chart)
}

/// Draw axes, ticks, tick labels, axis labels and (if `grid`) grid lines.
fn draw_mesh(chart: &mut Chart, x: &AxisSpec, y: &AxisSpec, grid: bool) -> Result<(), Fail> {
    let xf = |v: &f64| x.ticks.label_for(*v);
    let yf = |v: &f64| y.ticks.label_for(*v);
    let mut mesh = chart.configure_mesh();
    mesh.label_style(font(TICK_LABEL_PX, false))
        .axis_desc_style(font(AXIS_LABEL_PX, false))
        .axis_style(stroke(INK, AXIS_W))
        .bold_line_style(stroke(GRID_MAJOR, GRID_W))
        .light_line_style(stroke(GRID_MINOR, GRID_W))
        .set_all_tick_mark_size(rpi(TICK_LEN))
        .y_label_offset(center_fix(&font(TICK_LABEL_PX, false)))
        .x_label_formatter(&xf)
        .y_label_formatter(&yf);
    if !x.label.is_empty() {
        mesh.x_desc(x.label);
    }
    if !y.label.is_empty() {
        mesh.y_desc(y.label);
    }
    if !grid {
        mesh.disable_mesh();
    }
    mesh.draw()?;
    Ok(())
}

/// Close the box around the plotting area and print common axis factors.
fn finish_axes(root: &Area, fr: &Frame, x: &AxisSpec, y: &AxisSpec) -> Result<(), Fail> {
    let (l, t, r, b) = fr.rect;
    let st = stroke(INK, AXIS_W);
    // plotters draws the left axis at l - 1 and the bottom one at b + 1.
    root.draw(&PathElement::new(
        vec![
            (l - 1, t),
            (r + 1, t),
            (r + 1, b + 1),
            (l - 1, b + 1),
            (l - 1, t),
        ],
        st,
    ))?;
    let tick = font(TICK_LABEL_PX, false);
    if let Some(off) = &y.ticks.offset {
        draw_text(
            root,
            off,
            &tick,
            (l, t - rpi(6.0)),
            (HPos::Left, VPos::Bottom),
        )?;
    }
    if let Some(off) = &x.ticks.offset {
        let (_, h) = root.dim_in_pixel();
        draw_text(
            root,
            off,
            &tick,
            (r, h as i32 - rpi(6.0)),
            (HPos::Right, VPos::Bottom),
        )?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------
// Lines and markers (render pixels, on the root area)
// ---------------------------------------------------------------------------

/// A thick polyline in render pixels: one quad per segment, round joins.
fn stroke_polyline(
    root: &Area,
    pts: &[(f64, f64)],
    color: RGBColor,
    width: f64,
) -> Result<(), Fail> {
    let hw = rp(width) / 2.0;
    let fill = color.filled();
    for seg in pts.windows(2) {
        let (a, b) = (seg[0], seg[1]);
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let len = (dx * dx + dy * dy).sqrt();
        if len < 1e-9 {
            continue;
        }
        let (nx, ny) = (-dy / len * hw, dx / len * hw);
        let quad = vec![
            ((a.0 + nx).round() as i32, (a.1 + ny).round() as i32),
            ((b.0 + nx).round() as i32, (b.1 + ny).round() as i32),
            ((b.0 - nx).round() as i32, (b.1 - ny).round() as i32),
            ((a.0 - nx).round() as i32, (a.1 - ny).round() as i32),
        ];
        root.draw(&Polygon::new(quad, fill))?;
    }
    {
        let r = hw.floor().max(1.0) as u32;
        for p in pts {
            root.draw(&Circle::new(
                (p.0.round() as i32, p.1.round() as i32),
                r,
                fill,
            ))?;
        }
    }
    Ok(())
}

/// Cut a polyline into dashes (pattern continues across vertices).
fn dashes(pts: &[(f64, f64)], on: f64, off: f64) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    let mut drawing = true;
    let mut left = on;
    for seg in pts.windows(2) {
        let (mut a, b) = (seg[0], seg[1]);
        let mut len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
        while len > 0.0 {
            let step = left.min(len);
            let t = step / len;
            let p = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
            if drawing {
                if cur.is_empty() {
                    cur.push(a);
                }
                cur.push(p);
            }
            left -= step;
            len -= step;
            a = p;
            if left <= 1e-9 {
                if drawing && !cur.is_empty() {
                    out.push(std::mem::take(&mut cur));
                }
                drawing = !drawing;
                left = if drawing { on } else { off };
            }
        }
    }
    if cur.len() >= 2 {
        out.push(cur);
    }
    out
}

/// Drop vertices closer than `min_d` render px to the previous kept one.
fn thin(pts: Vec<(f64, f64)>, min_d: f64) -> Vec<(f64, f64)> {
    let n = pts.len();
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(n);
    for (i, p) in pts.into_iter().enumerate() {
        match out.last() {
            Some(q) if i + 1 < n && (p.0 - q.0).hypot(p.1 - q.1) < min_d => {}
            _ => out.push(p),
        }
    }
    out
}

/// Map a data polyline to render pixels, clipped to the frame; returns the
/// visible pieces.
fn to_pixels(fr: &Frame, pts: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    if pts.len() == 1 {
        if fr.contains(pts[0]) {
            out.push(vec![fr.map(pts[0])]);
        }
        return out;
    }
    for seg in pts.windows(2) {
        match fr.clip(seg[0], seg[1]) {
            Some((a, b)) => {
                let (pa, pb) = (fr.map(a), fr.map(b));
                let joined = cur
                    .last()
                    .is_some_and(|q| (q.0 - pa.0).abs() < 1e-6 && (q.1 - pa.1).abs() < 1e-6);
                if !joined {
                    if cur.len() >= 2 {
                        out.push(std::mem::take(&mut cur));
                    }
                    cur.clear();
                    cur.push(pa);
                }
                cur.push(pb);
            }
            None => {
                if cur.len() >= 2 {
                    out.push(std::mem::take(&mut cur));
                }
                cur.clear();
            }
        }
    }
    if cur.len() >= 2 {
        out.push(cur);
    }
    out.into_iter().map(|p| thin(p, 1.0)).collect()
}

fn draw_line(
    root: &Area,
    pts: &[(f64, f64)],
    line: LineStyle,
    color: RGBColor,
    width: f64,
) -> Result<(), Fail> {
    match line {
        LineStyle::None => Ok(()),
        LineStyle::Solid => stroke_polyline(root, pts, color, width),
        LineStyle::Dashed => {
            for d in dashes(pts, rp(DASH_ON), rp(DASH_OFF)) {
                stroke_polyline(root, &d, color, width)?;
            }
            Ok(())
        }
    }
}

/// One marker centred at `p` (render px); `grow` enlarges it (for halos).
fn draw_marker(
    root: &Area,
    p: (f64, f64),
    shape: MarkerShape,
    color: RGBColor,
    grow: f64,
) -> Result<(), Fail> {
    let r = rp(MARKER_R) + grow;
    let (x, y) = p;
    let fill = color.filled();
    let ip = |x: f64, y: f64| (x.round() as i32, y.round() as i32);
    match shape {
        MarkerShape::None => {}
        MarkerShape::Circle => {
            root.draw(&Circle::new(ip(x, y), r.round() as u32, fill))?;
        }
        MarkerShape::Square => {
            let h = r * 0.85;
            root.draw(&Rectangle::new([ip(x - h, y - h), ip(x + h, y + h)], fill))?;
        }
        MarkerShape::Triangle => {
            let r = r * 1.2;
            root.draw(&Polygon::new(
                vec![
                    ip(x, y - r),
                    ip(x - r * 0.866, y + r * 0.5),
                    ip(x + r * 0.866, y + r * 0.5),
                ],
                fill,
            ))?;
        }
        MarkerShape::Cross => {
            let h = r * 0.9;
            let w = 2.0 + 2.0 * grow / rp(1.0);
            stroke_polyline(root, &[(x - h, y - h), (x + h, y + h)], color, w)?;
            stroke_polyline(root, &[(x - h, y + h), (x + h, y - h)], color, w)?;
        }
    }
    Ok(())
}

/// Draw one series in the frame; `halo` adds a white casing (for maps).
fn draw_series(
    root: &Area,
    fr: &Frame,
    pts: &[(f64, f64)],
    style: &SeriesStyle,
    halo: bool,
) -> Result<(), Fail> {
    let color = rgb(palette_color(style.color));
    if style.line != LineStyle::None {
        for piece in &to_pixels(fr, pts) {
            if halo {
                draw_line(root, piece, LineStyle::Solid, WHITE, LINE_W + 2.5)?;
            }
            draw_line(root, piece, style.line, color, LINE_W)?;
        }
    }
    if style.marker != MarkerShape::None {
        for &p in pts.iter().filter(|p| fr.contains(**p)) {
            let q = fr.map(p);
            if halo {
                draw_marker(root, q, style.marker, WHITE, rp(1.5))?;
            }
            draw_marker(root, q, style.marker, color, 0.0)?;
        }
    }
    Ok(())
}

/// Render-pixel samples along what [`draw_series`] draws (legend placement).
fn series_samples(fr: &Frame, pts: &[(f64, f64)], style: &SeriesStyle, out: &mut Vec<(f64, f64)>) {
    if style.line != LineStyle::None {
        for piece in &to_pixels(fr, pts) {
            for seg in piece.windows(2) {
                let n = (((seg[1].0 - seg[0].0).hypot(seg[1].1 - seg[0].1)) / rp(6.0)).ceil();
                for i in 0..n as usize {
                    let t = i as f64 / n;
                    out.push((
                        seg[0].0 + (seg[1].0 - seg[0].0) * t,
                        seg[0].1 + (seg[1].1 - seg[0].1) * t,
                    ));
                }
            }
        }
    }
    out.extend(pts.iter().filter(|p| fr.contains(**p)).map(|&p| fr.map(p)));
}

// ---------------------------------------------------------------------------
// Legend
// ---------------------------------------------------------------------------

/// Where a legend goes: top-left corner, size (render px) and how many
/// drawn samples it would cover.
struct LegendBox {
    x: f64,
    y: f64,
    w: f64,
    h: f64,
    covered: usize,
}

const LEGEND_PAD: f64 = 9.0;
const LEGEND_ICON: f64 = 42.0;
const LEGEND_GAP: f64 = 9.0;
const LEGEND_INSET: f64 = 12.0;

fn legend_row_h() -> f64 {
    rp(LEGEND_PX * 1.45)
}

/// Choose the corner of the plotting area (upper right, upper left, lower
/// right, lower left) whose legend box covers the fewest samples. `None`
/// when no series is named.
fn place_legend(
    area: &Area,
    fr: &Frame,
    entries: &[&Series],
    samples: &[(f64, f64)],
) -> Result<Option<LegendBox>, Fail> {
    if entries.is_empty() {
        return Ok(None);
    }
    let style = font(LEGEND_PX, false);
    let mut text_w = 0;
    for s in entries {
        text_w = text_w.max(text_width(area, &s.name, &style)?);
    }
    let w = rp(LEGEND_PAD) + rp(LEGEND_ICON) + rp(LEGEND_GAP) + f64::from(text_w) + rp(LEGEND_PAD);
    let h = 2.0 * rp(6.0) + legend_row_h() * entries.len() as f64;
    let (l, t, r, b) = fr.rect;
    let (l, t, r, b) = (f64::from(l), f64::from(t), f64::from(r), f64::from(b));
    let inset = rp(LEGEND_INSET);
    // A legend wider than the plot starts at the left inset (never over the
    // y tick labels) and sticks out on the right.
    let right_x = (r - inset - w).max(l + inset);
    let corners = [
        (right_x, t + inset),
        (l + inset, t + inset),
        (right_x, b - inset - h),
        (l + inset, b - inset - h),
    ];
    let margin = rp(4.0);
    let covered = |(x, y): (f64, f64)| {
        samples
            .iter()
            .filter(|p| {
                p.0 >= x - margin
                    && p.0 <= x + w + margin
                    && p.1 >= y - margin
                    && p.1 <= y + h + margin
            })
            .count()
    };
    let mut best = LegendBox {
        x: corners[0].0,
        y: corners[0].1,
        w,
        h,
        covered: covered(corners[0]),
    };
    for &c in &corners[1..] {
        let n = covered(c);
        if n < best.covered {
            best = LegendBox {
                x: c.0,
                y: c.1,
                w,
                h,
                covered: n,
            };
        }
    }
    Ok(Some(best))
}

/// Draw the legend box with one row per named series.
fn draw_legend(root: &Area, bx: &LegendBox, entries: &[&Series]) -> Result<(), Fail> {
    let style = font(LEGEND_PX, false);
    let (x, y) = (bx.x, bx.y);
    let ip = |x: f64, y: f64| (x.round() as i32, y.round() as i32);
    let corners = [ip(x, y), ip(x + bx.w, y + bx.h)];
    root.draw(&Rectangle::new(corners, WHITE.mix(0.92).filled()))?;
    root.draw(&Rectangle::new(corners, stroke(LEGEND_EDGE, 1.0)))?;
    let icon = rp(LEGEND_ICON);
    for (i, s) in entries.iter().enumerate() {
        let cy = y + rp(6.0) + legend_row_h() * (i as f64 + 0.5);
        let color = rgb(palette_color(s.style.color));
        let x0 = x + rp(LEGEND_PAD);
        match s.style.line {
            LineStyle::None => {}
            LineStyle::Solid => stroke_polyline(root, &[(x0, cy), (x0 + icon, cy)], color, LINE_W)?,
            LineStyle::Dashed => {
                // dash - gap - dash, centred in the icon
                let d = (icon - rp(DASH_OFF)) / 2.0;
                stroke_polyline(root, &[(x0, cy), (x0 + d, cy)], color, LINE_W)?;
                stroke_polyline(root, &[(x0 + icon - d, cy), (x0 + icon, cy)], color, LINE_W)?;
            }
        }
        if s.style.marker != MarkerShape::None {
            draw_marker(root, (x0 + icon / 2.0, cy), s.style.marker, color, 0.0)?;
        }
        draw_text(
            root,
            &s.name,
            &style,
            ip(x0 + icon + rp(LEGEND_GAP), cy),
            (HPos::Left, VPos::Center),
        )?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------
// Line chart
// ---------------------------------------------------------------------------

/// The drawable runs of every series (log10 y on a log axis) and the padded x and y
/// ranges of a line chart.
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
    let all_runs: Runs = c.series.iter().map(|s| runs(&s.points, c.y_log)).collect();
    let pts = || all_runs.iter().flatten().flatten();
    let (Some((xmin, xmax)), Some((ymin, ymax))) =
        (min_max(pts().map(|p| p.0)), min_max(pts().map(|p| p.1)))
    else {
        return data_err(
            "log-scale y axis: no positive y values to plot (non-positive values are skipped)",
        );
    };
    let (x0, x1) = padded(xmin, xmax, 0.03, false);
    let (y0, y1) = padded(ymin, ymax, 0.05, c.y_log);
    check_span("x", x0, x1)?;
    check_span("y", y0, y1)?;
    Ok((all_runs, (x0, x1), (y0, y1)))
}

fn line_chart_png(c: &LineChart) -> Result<Vec<u8>, Fail> {
    let (all_runs, (x0, x1), (y0, y1)) = chart_data(c)?;

    let named: Vec<&Series> = c.series.iter().filter(|s| !s.name.is_empty()).collect();

    render(c.width, c.height, |root| {
        let body = split_title(root, &c.title)?;
        let (bw, bh) = body.dim_in_pixel();
        let xt = fit_linear(&body, x0, x1, bw as i32 - rpi(180.0), true)?;
        let x = AxisSpec {
            lo: x0,
            hi: x1,
            ticks: xt,
            label: &c.x_label,
        };
        let right = right_margin(&body, &x)?;
        let y_axis = |y1: f64| -> Result<AxisSpec, Fail> {
            let ticks = if c.y_log {
                ticks::log10(y0, y1, ((f64::from(bh) / rp(45.0)) as usize).max(2))
            } else {
                fit_linear(&body, y0, y1, bh as i32 - rpi(110.0), false)?
            };
            Ok(AxisSpec {
                lo: y0,
                hi: y1,
                ticks,
                label: &c.y_label,
            })
        };

        // Lay out; if every corner's legend would hide data, raise the top of
        // the y range once so the legend fits above the data.
        let mut y = y_axis(y1)?;
        let mut layout = layout_for(&body, &x, y.ticks.offset.is_some())?;
        let mut chart = build_axes(&body, &x, &y, &layout, right)?;
        let mut fr = Frame::of(&chart);
        let samples = |fr: &Frame| {
            let mut out = Vec::new();
            for (s, rs) in c.series.iter().zip(&all_runs) {
                for run in rs {
                    series_samples(fr, run, &s.style, &mut out);
                }
            }
            out
        };
        let mut legend = place_legend(&body, &fr, &named, &samples(&fr))?;
        if let Some(lb) = legend.as_ref().filter(|lb| lb.covered > 0) {
            let plot_h = f64::from(fr.rect.3 - fr.rect.1).max(1.0);
            let frac = ((lb.h + 2.0 * rp(LEGEND_INSET)) / plot_h).min(0.5);
            y = y_axis(y0 + (y1 - y0) / (1.0 - frac))?;
            layout = layout_for(&body, &x, y.ticks.offset.is_some())?;
            chart = build_axes(&body, &x, &y, &layout, right)?;
            fr = Frame::of(&chart);
            legend = place_legend(&body, &fr, &named, &samples(&fr))?;
        }

        draw_mesh(&mut chart, &x, &y, true)?;
        for (s, rs) in c.series.iter().zip(&all_runs) {
            for run in rs {
                draw_series(root, &fr, run, &s.style, false)?;
            }
        }
        finish_axes(root, &fr, &x, &y)?;
        if let Some(lb) = legend {
            draw_legend(root, &lb, &named)?;
        }
        Ok(())
    })
}

/// Room right of the plot for half of the last x tick label.
fn right_margin(area: &Area, x: &AxisSpec) -> Result<i32, Fail> {
    let tick = font(TICK_LABEL_PX, false);
    let last = x
        .ticks
        .labels
        .last()
        .map_or(Ok(0), |l| text_width(area, l, &tick))?;
    Ok((last / 2 + rpi(6.0)).max(rpi(22.0)))
}

// ---------------------------------------------------------------------------
// Heatmap
// ---------------------------------------------------------------------------

fn check_grid(name: &str, g: &[f64]) -> Result<(), Fail> {
    if g.len() < 2 {
        return data_err(format!(
            "heatmap {name} grid needs at least 2 points, got {}",
            g.len()
        ));
    }
    if let Some(i) = g.iter().position(|v| !v.is_finite()) {
        return data_err(format!("heatmap {name}[{i}] is not finite ({})", g[i]));
    }
    if let Some(i) = g.windows(2).position(|w| w[1] <= w[0]) {
        return data_err(format!(
            "heatmap {name} grid must be strictly ascending: {name}[{}] = {} >= {name}[{}] = {}",
            i,
            g[i],
            i + 1,
            g[i + 1]
        ));
    }
    Ok(())
}

/// Cell edges around ascending centres (midpoints, ends mirrored).
fn edges(c: &[f64]) -> Vec<f64> {
    let n = c.len();
    let mut e = Vec::with_capacity(n + 1);
    e.push(c[0] - 0.5 * (c[1] - c[0]));
    for w in c.windows(2) {
        e.push(0.5 * (w[0] + w[1]));
    }
    e.push(c[n - 1] + 0.5 * (c[n - 1] - c[n - 2]));
    e
}

/// Reject heatmap data that cannot be drawn.
fn check_heatmap(m: &Heatmap) -> Result<(), Fail> {
    check_size("heatmap", m.width, m.height)?;
    check_grid("x", &m.x)?;
    check_grid("y", &m.y)?;
    let (nx, ny) = (m.x.len(), m.y.len());
    if Some(m.values.len()) != nx.checked_mul(ny) {
        return data_err(format!(
            "heatmap values has {} entries, expected x.len() * y.len() = {nx} * {ny}",
            m.values.len()
        ));
    }
    if let Some(i) = m.values.iter().position(|v| !v.is_finite()) {
        return data_err(format!(
            "heatmap value at ix = {}, iy = {} is not finite ({})",
            i % nx,
            i / nx,
            m.values[i]
        ));
    }
    for (i, s) in m.paths.iter().enumerate() {
        check_series("path", i, s)?;
    }
    if let Some((i, mk)) = m
        .markers
        .iter()
        .enumerate()
        .find(|(_, mk)| !mk.x.is_finite() || !mk.y.is_finite())
    {
        return data_err(format!(
            "marker {i} ('{}') is not finite ({}, {})",
            mk.label, mk.x, mk.y
        ));
    }
    Ok(())
}

/// The values the colours stand for (log10 of the values on a log colour scale).
fn color_values(m: &Heatmap) -> Result<Vec<f64>, Fail> {
    Ok(if m.log_color {
        let Some(floor) = m
            .values
            .iter()
            .copied()
            .filter(|v| *v > 0.0)
            .min_by(f64::total_cmp)
        else {
            return data_err("log colour scale: heatmap has no positive values");
        };
        m.values.iter().map(|v| v.max(floor).log10()).collect()
    } else {
        m.values.clone()
    })
}

/// Where the colour bar goes and what it shows.
struct ColorBar<'t> {
    top: i32,
    bottom_area: i32,
    bar_gap: i32,
    right_area: i32,
    c0: f64,
    c1: f64,
    ct: &'t Ticks,
}

/// The colour bar's 256 steps of viridis over `(c0, c1)`.
fn draw_gradient(root: &Area, cfr: &Frame, (c0, c1): (f64, f64)) -> Result<(), Fail> {
    let ip = |p: (f64, f64)| (p.0.round() as i32, p.1.round() as i32);
    let steps = 256;
    for i in 0..steps {
        let va = c0 + (c1 - c0) * i as f64 / steps as f64;
        let vb = c0 + (c1 - c0) * (i + 1) as f64 / steps as f64;
        let t = (i as f64 + 0.5) / steps as f64;
        let a = cfr.map((0.0, va));
        let b = cfr.map((1.0, vb));
        root.draw(&Rectangle::new([ip(a), ip(b)], rgb(viridis(t)).filled()))?;
    }
    Ok(())
}

/// The colour bar beside a heatmap: 256 steps of viridis, its axis and label.
fn draw_color_bar(root: &Area, cb_area: &Area, m: &Heatmap, bar: &ColorBar) -> Result<(), Fail> {
    let ColorBar {
        top,
        bottom_area,
        bar_gap,
        right_area: cb_right_area,
        c0,
        c1,
        ct,
    } = *bar;
    let tick = font(TICK_LABEL_PX, false);
    let desc = font(AXIS_LABEL_PX, false);
    let mut cb = ChartBuilder::on(cb_area)
        .margin_top(top)
        .margin_left(bar_gap)
        .margin_right(rpi(10.0))
        .margin_bottom(rpi(4.0))
        .x_label_area_size(bottom_area)
        .set_label_area_size(LabelAreaPosition::Right, cb_right_area)
        .build_cartesian_2d(
            TickAxis {
                lo: 0.0,
                hi: 1.0,
                major: vec![],
                minor: vec![],
            },
            TickAxis::new(c0, c1, ct),
        )?;
    let cfr = Frame::of(&cb);
    draw_gradient(root, &cfr, (c0, c1))?;
    let cf = |v: &f64| ct.label_for(*v);
    {
        let mut mesh = cb.configure_mesh();
        mesh.label_style(tick.clone())
            .axis_desc_style(desc.clone())
            .axis_style(stroke(INK, AXIS_W))
            .set_all_tick_mark_size(rpi(TICK_LEN))
            .y_label_offset(center_fix(&tick))
            .y_label_formatter(&cf)
            .disable_mesh()
            .disable_x_axis();
        mesh.draw()?;
    }
    let (l, t, r, b) = cfr.rect;
    if !m.color_label.is_empty() {
        // Reads bottom to top, like the y-axis label.
        let (aw, _) = cb_area.dim_in_pixel();
        let (ax, _) = cb_area.get_base_pixel();
        draw_text(
            root,
            &m.color_label,
            &desc.transform(FontTransform::Rotate270),
            (ax + aw as i32 - rpi(10.0), (t + b) / 2),
            (HPos::Center, VPos::Bottom),
        )?;
    }
    root.draw(&PathElement::new(
        vec![
            (l - 1, t),
            (r + 1, t),
            (r + 1, b + 1),
            (l - 1, b + 1),
            (l - 1, t),
        ],
        stroke(INK, AXIS_W),
    ))?;
    if let Some(off) = &ct.offset {
        draw_text(
            root,
            off,
            &tick,
            (l, t - rpi(6.0)),
            (HPos::Left, VPos::Bottom),
        )?;
    }
    Ok(())
}

/// The heatmap's cells, coloured by `cvals` over the colour range `(c0, c1)`.
fn draw_cells(
    root: &Area,
    fr: &Frame,
    cvals: &[f64],
    (ex, ey): (&[f64], &[f64]),
    (c0, c1): (f64, f64),
) -> Result<(), Fail> {
    let (nx, ny) = (ex.len() - 1, ey.len() - 1);
    let ip = |p: (f64, f64)| (p.0.round() as i32, p.1.round() as i32);
    for iy in 0..ny {
        for ix in 0..nx {
            let t = (cvals[iy * nx + ix] - c0) / (c1 - c0);
            let a = fr.map((ex[ix], ey[iy]));
            let b = fr.map((ex[ix + 1], ey[iy + 1]));
            root.draw(&Rectangle::new([ip(a), ip(b)], rgb(viridis(t)).filled()))?;
        }
    }
    Ok(())
}

/// Paths, labelled points and the legend over a heatmap.
fn draw_overlays(root: &Area, fr: &Frame, m: &Heatmap) -> Result<(), Fail> {
    let mut samples = Vec::new();
    for p in &m.paths {
        draw_series(root, fr, &p.points, &p.style, true)?;
        series_samples(fr, &p.points, &p.style, &mut samples);
    }
    for mk in &m.markers {
        draw_point_marker(root, fr, mk, &mut samples)?;
    }
    let named: Vec<&Series> = m.paths.iter().filter(|s| !s.name.is_empty()).collect();
    if let Some(lb) = place_legend(root, fr, &named, &samples)? {
        draw_legend(root, &lb, &named)?;
    }
    Ok(())
}

fn heatmap_png(m: &Heatmap) -> Result<Vec<u8>, Fail> {
    check_heatmap(m)?;
    let (nx, ny) = (m.x.len(), m.y.len());
    let cvals = color_values(m)?;
    let (cmin, cmax) = min_max(cvals.iter().copied()).unwrap_or((0.0, 1.0));
    let (c0, c1) = padded(cmin, cmax, 0.0, m.log_color);
    let ex = edges(&m.x);
    let ey = edges(&m.y);
    let (x0, x1) = (ex[0], ex[nx]);
    let (y0, y1) = (ey[0], ey[ny]);
    check_span("x", x0, x1)?;
    check_span("y", y0, y1)?;
    check_span("colour", c0, c1)?;

    render(m.width, m.height, |root| {
        let body = split_title(root, &m.title)?;
        let (bw, bh) = body.dim_in_pixel();

        // Colour-bar axis first: its width decides the map's.
        let ct = if m.log_color {
            ticks::log10(c0, c1, ((f64::from(bh) / rp(45.0)) as usize).max(2))
        } else {
            fit_linear(&body, c0, c1, bh as i32 - rpi(110.0), false)?
        };
        let tick = font(TICK_LABEL_PX, false);
        let desc = font(AXIS_LABEL_PX, false);
        let ct_w = max_text_width(&body, &ct.labels, &tick)?;
        let cdesc_w = if m.color_label.is_empty() {
            0
        } else {
            body.estimate_text_size("Ag", &desc)?.1 as i32 + rpi(12.0)
        };
        let bar_gap = rpi(22.0);
        let bar_w = rpi(24.0);
        let cb_right_area = rpi(2.0 * TICK_LEN) + ct_w + rpi(4.0) + cdesc_w;
        let cb_w = bar_gap + bar_w + cb_right_area + rpi(10.0);
        let main_w = bw as i32 - cb_w;

        let xt = fit_linear(&body, x0, x1, main_w - rpi(150.0), true)?;
        let yt = fit_linear(&body, y0, y1, bh as i32 - rpi(110.0), false)?;
        let x = AxisSpec {
            lo: x0,
            hi: x1,
            ticks: xt,
            label: &m.x_label,
        };
        let y = AxisSpec {
            lo: y0,
            hi: y1,
            ticks: yt,
            label: &m.y_label,
        };
        let layout = layout_for(&body, &x, y.ticks.offset.is_some() || ct.offset.is_some())?;
        let (main_area, cb_area) = body.split_horizontally(main_w);
        let right = right_margin(&main_area, &x)?.min(rpi(12.0));

        // Cells (drawn first; the axes go over their edges).
        let mut chart = build_axes(&main_area, &x, &y, &layout, right)?;
        let fr = Frame::of(&chart);
        draw_cells(root, &fr, &cvals, (&ex, &ey), (c0, c1))?;
        draw_mesh(&mut chart, &x, &y, false)?;
        finish_axes(root, &fr, &x, &y)?;

        draw_overlays(root, &fr, m)?;

        draw_color_bar(
            root,
            &cb_area,
            m,
            &ColorBar {
                top: layout.top,
                bottom_area: layout.bottom_area,
                bar_gap,
                right_area: cb_right_area,
                c0,
                c1,
                ct: &ct,
            },
        )
    })
}

/// A labelled point: black/white target symbol with its label in a box.
fn draw_point_marker(
    root: &Area,
    fr: &Frame,
    mk: &Marker,
    samples: &mut Vec<(f64, f64)>,
) -> Result<(), Fail> {
    if !fr.contains((mk.x, mk.y)) {
        return Ok(());
    }
    let (x, y) = fr.map((mk.x, mk.y));
    let c = (x.round() as i32, y.round() as i32);
    root.draw(&Circle::new(c, rpu(8.0), INK.filled()))?;
    root.draw(&Circle::new(c, rpu(5.5), WHITE.filled()))?;
    root.draw(&Circle::new(c, rpu(2.0), INK.filled()))?;
    samples.push((x, y));
    if mk.label.is_empty() {
        return Ok(());
    }
    let style = font(MARKER_LABEL_PX, false);
    let (tw, th) = root.estimate_text_size(&mk.label, &style)?;
    let (tw, th) = (f64::from(tw), f64::from(th));
    let pad = rp(4.0);
    let off = rp(11.0);
    let (l, t, r, b) = fr.rect;
    // Upper right of the point, flipped if it would leave the plot.
    let mut bx = x + off;
    if bx + tw + 2.0 * pad > f64::from(r) {
        bx = x - off - tw - 2.0 * pad;
    }
    let mut by = y - off - th - 2.0 * pad;
    if by < f64::from(t) {
        by = y + off;
    }
    bx = bx.max(f64::from(l));
    by = by.min(f64::from(b) - th - 2.0 * pad);
    let ip = |x: f64, y: f64| (x.round() as i32, y.round() as i32);
    root.draw(&Rectangle::new(
        [ip(bx, by), ip(bx + tw + 2.0 * pad, by + th + 2.0 * pad)],
        WHITE.mix(0.85).filled(),
    ))?;
    draw_text(
        root,
        &mk.label,
        &style,
        ip(bx + pad, by + pad + th / 2.0),
        (HPos::Left, VPos::Center),
    )?;
    for i in 0..=4 {
        for j in 0..=2 {
            samples.push((
                bx + (tw + 2.0 * pad) * i as f64 / 4.0,
                by + (th + 2.0 * pad) * j as f64 / 2.0,
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edges_are_midpoints() {
        assert_eq!(edges(&[0.0, 1.0, 3.0]), vec![-0.5, 0.5, 2.0, 4.0]);
    }

    #[test]
    fn runs_split_at_non_positive_values_on_log_axes() {
        let r = runs(&[(0.0, 1.0), (1.0, 0.0), (2.0, 10.0), (3.0, 100.0)], true);
        assert_eq!(r, vec![vec![(0.0, 0.0)], vec![(2.0, 1.0), (3.0, 2.0)]]);
        assert_eq!(runs(&[(0.0, -1.0)], false), vec![vec![(0.0, -1.0)]]);
    }

    #[test]
    fn padded_opens_degenerate_ranges() {
        assert_eq!(padded(2.0, 2.0, 0.05, false), (1.8, 2.2));
        assert_eq!(padded(0.0, 0.0, 0.05, false), (-1.0, 1.0));
        assert_eq!(padded(-3.0, -3.0, 0.05, true), (-3.5, -2.5));
        assert_eq!(padded(0.0, 10.0, 0.1, false), (-1.0, 11.0));
    }

    #[test]
    fn dashes_alternate() {
        let d = dashes(&[(0.0, 0.0), (30.0, 0.0)], 10.0, 5.0);
        assert_eq!(d.len(), 2);
        assert_eq!(d[0], vec![(0.0, 0.0), (10.0, 0.0)]);
        assert_eq!(d[1], vec![(15.0, 0.0), (25.0, 0.0)]);
    }

    #[test]
    fn downsample_averages_blocks() {
        let buf = [0u8, 0, 0, 255, 255, 255, 255, 255, 255, 255, 255, 255];
        assert_eq!(downsample(&buf, 2, 2, 2), vec![191, 191, 191]);
    }
}
