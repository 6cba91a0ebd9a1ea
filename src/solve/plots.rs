//! The two figures of a comparison, drawn with plotters directly (self-contained: the
//! report layer is not used): `ecdf.png`, the fraction of (run, target) pairs reached
//! against simulations (log axis, one line per method, COCO's runtime ECDF), and
//! `error_vs_budget.png`, the median best-so-far error with its interquartile band
//! against simulations (log-log).

use std::sync::OnceLock;

use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};

use super::stats::{quantile, RunRecord};

/// Font family of the embedded DejaVu Sans (the `dejavu` crate; no system fonts).
const FONT: &str = "flexcrank-solve-dejavu-sans";
/// Figure size (px).
const SIZE: (u32, u32) = (900, 600);
/// Points of the evaluation grid (log-spaced).
const GRID: usize = 120;
/// Okabe-Ito colour-blind-safe palette (Okabe and Ito 2008), black first.
const PALETTE: [(u8, u8, u8); 8] = [
    (0, 0, 0),
    (230, 159, 0),
    (86, 180, 233),
    (0, 158, 115),
    (240, 228, 66),
    (0, 114, 178),
    (213, 94, 0),
    (204, 121, 167),
];

/// Why a figure could not be drawn.
#[derive(Debug, thiserror::Error)]
#[error("figure {figure}: {reason}")]
pub struct PlotError {
    pub figure: &'static str,
    pub reason: String,
}

fn fonts() -> Result<(), String> {
    static DONE: OnceLock<Result<(), String>> = OnceLock::new();
    DONE.get_or_init(|| {
        register_font(FONT, FontStyle::Normal, dejavu::sans::regular())
            .map_err(|_| "embedded DejaVu Sans is not a valid font".to_string())
    })
    .clone()
}

/// One method's runs.
pub struct Series<'a> {
    pub method: &'a str,
    pub runs: &'a [RunRecord],
}

/// Log-spaced evaluation counts 1..=budget (distinct, increasing).
fn grid(budget: u64) -> Vec<u64> {
    let mut g: Vec<u64> = (0..GRID)
        .map(|i| (budget as f64).powf(i as f64 / (GRID - 1) as f64).round() as u64)
        .collect();
    g.dedup();
    g
}

fn colour(i: usize) -> RGBColor {
    let (r, g, b) = PALETTE[i % PALETTE.len()];
    RGBColor(r, g, b)
}

fn fail(figure: &'static str) -> impl Fn(String) -> PlotError {
    move |reason| PlotError { figure, reason }
}

fn png(rgb: &[u8], figure: &'static str) -> Result<Vec<u8>, PlotError> {
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, SIZE.0, SIZE.1);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut w = enc
        .write_header()
        .map_err(|e| fail(figure)(e.to_string()))?;
    w.write_image_data(rgb)
        .map_err(|e| fail(figure)(e.to_string()))?;
    w.finish().map_err(|e| fail(figure)(e.to_string()))?;
    Ok(out)
}

/// `ecdf.png`: fraction of (run, target) pairs reached against simulations.
pub fn ecdf_png(series: &[Series<'_>], budget: u64, title: &str) -> Result<Vec<u8>, PlotError> {
    const FIG: &str = "ecdf.png";
    fonts().map_err(fail(FIG))?;
    let mut buf = vec![255u8; (SIZE.0 * SIZE.1 * 3) as usize];
    {
        let e = |x: DrawingAreaErrorKind<_>| fail(FIG)(x.to_string());
        let root = BitMapBackend::with_buffer(&mut buf, SIZE).into_drawing_area();
        let mut chart = ChartBuilder::on(&root)
            .caption(title, (FONT, 20))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d((1f64..budget.max(2) as f64).log_scale(), 0f64..1f64)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("simulations")
            .y_desc("fraction of (run, target) pairs")
            .x_label_formatter(&|x| format!("{x:.0}"))
            .label_style((FONT, 14))
            .draw()
            .map_err(e)?;
        for (i, s) in series.iter().enumerate() {
            let points: Vec<(f64, f64)> = grid(budget)
                .into_iter()
                .map(|g| (g as f64, super::stats::ecdf(s.runs, g)))
                .collect();
            let c = colour(i);
            chart
                .draw_series(LineSeries::new(points, c.stroke_width(2)))
                .map_err(e)?
                .label(s.method)
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], c.stroke_width(2)));
        }
        legend(&mut chart, SeriesLabelPosition::UpperLeft).map_err(e)?;
        root.present().map_err(e)?;
    }
    png(&buf, FIG)
}

/// `error_vs_budget.png`: median and IQR of the best-so-far error against simulations.
pub fn error_png(series: &[Series<'_>], budget: u64, title: &str) -> Result<Vec<u8>, PlotError> {
    const FIG: &str = "error_vs_budget.png";
    fonts().map_err(fail(FIG))?;
    let bands: Vec<Vec<(f64, f64, f64, f64)>> = series
        .iter()
        .map(|s| {
            grid(budget)
                .into_iter()
                .map(|g| {
                    let v: Vec<f64> = s.runs.iter().map(|r| r.best_after(g)).collect();
                    (
                        g as f64,
                        quantile(&v, 0.25),
                        quantile(&v, 0.5),
                        quantile(&v, 0.75),
                    )
                })
                .collect()
        })
        .collect();
    let finite = bands
        .iter()
        .flatten()
        .flat_map(|b| [b.1, b.3])
        .filter(|v| v.is_finite() && *v > 0.0);
    let (lo, hi) = finite.fold((f64::INFINITY, 0f64), |(lo, hi), v| (lo.min(v), hi.max(v)));
    let (lo, hi) = if lo < hi {
        (lo / 2.0, hi * 2.0)
    } else {
        (1e-12, 1.0)
    };
    let mut buf = vec![255u8; (SIZE.0 * SIZE.1 * 3) as usize];
    {
        let e = |x: DrawingAreaErrorKind<_>| fail(FIG)(x.to_string());
        let root = BitMapBackend::with_buffer(&mut buf, SIZE).into_drawing_area();
        let mut chart = ChartBuilder::on(&root)
            .caption(title, (FONT, 20))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d(
                (1f64..budget.max(2) as f64).log_scale(),
                (lo..hi).log_scale(),
            )
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("simulations")
            .y_desc("best-so-far error (m): median, IQR")
            .x_label_formatter(&|x| format!("{x:.0}"))
            .y_label_formatter(&|y| format!("{y:.0e}"))
            .label_style((FONT, 14))
            .draw()
            .map_err(e)?;
        let clip = |v: f64| v.clamp(lo, hi);
        for (i, band) in bands.iter().enumerate() {
            let c = colour(i);
            let mut area: Vec<(f64, f64)> = band.iter().map(|b| (b.0, clip(b.3))).collect();
            area.extend(band.iter().rev().map(|b| (b.0, clip(b.1))));
            chart
                .draw_series([Polygon::new(area, c.mix(0.15).filled())])
                .map_err(e)?;
            chart
                .draw_series(LineSeries::new(
                    band.iter().map(|b| (b.0, clip(b.2))),
                    c.stroke_width(2),
                ))
                .map_err(e)?
                .label(series[i].method)
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], c.stroke_width(2)));
        }
        legend(&mut chart, SeriesLabelPosition::LowerLeft).map_err(e)?;
        root.present().map_err(e)?;
    }
    png(&buf, FIG)
}

fn legend<'a, DB: DrawingBackend + 'a, CT: plotters::coord::CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    position: SeriesLabelPosition,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    chart
        .configure_series_labels()
        .label_font((FONT, 14))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(position)
        .draw()
}
