//! Draw the figure specs of a [`ReportModel`](crate::experiment::model::ReportModel)
//! into `figures/*.png`, each with its data as `figures/*.csv` ([`super::data`]), in
//! parallel; equal specs give equal bytes.

use super::plot::{draw_heatmap, draw_line_chart};
use super::ReportError;
use crate::experiment::model::figures::{Drawing, FigureSpec};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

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
    /// File name of its data, `<stem>.csv` beside the PNG.
    pub data: String,
}

/// Draw `spec` into `dir/<name>` and write its data to `dir/<stem>.csv` (both
/// atomically; `dir` must exist).
pub(crate) fn write_figure(dir: &Path, spec: &FigureSpec) -> Result<FigureFile, ReportError> {
    let path = dir.join(&spec.name);
    match &spec.drawing {
        Drawing::Line(c) => draw_line_chart(&path, c)?,
        Drawing::Map(m) => draw_heatmap(&path, m)?,
    }
    let data = super::data::csv_name(&spec.name);
    super::write_atomic(&dir.join(&data), super::data::figure_csv(spec).as_bytes())?;
    let (width, height) = spec.size();
    Ok(FigureFile {
        name: spec.name.clone(),
        path,
        width,
        height,
        caption: spec.caption.clone(),
        data,
    })
}

/// Draw every spec into `figures_dir` (which must exist), in parallel. Returns the
/// figures in the specs' order.
pub fn write_figures(
    figures_dir: &Path,
    specs: &[FigureSpec],
) -> Result<Vec<FigureFile>, ReportError> {
    specs
        .par_iter()
        .map(|p| write_figure(figures_dir, p))
        .collect()
}
