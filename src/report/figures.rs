//! Draw the figure specs of a [`ReportModel`](crate::experiment::model::ReportModel)
//! into `figures/*.png` (in parallel; equal specs give equal PNG bytes).

use super::plot::{draw_heatmap, draw_line_chart};
use super::ReportError;
use crate::experiment::figures::{Drawing, FigureSpec};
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
}

/// Draw every spec into `figures_dir` (which must exist), in parallel. Returns the
/// figures in the specs' order.
pub fn write_figures(
    figures_dir: &Path,
    specs: &[FigureSpec],
) -> Result<Vec<FigureFile>, ReportError> {
    specs
        .par_iter()
        .map(|p| {
            let path = figures_dir.join(&p.name);
            match &p.drawing {
                Drawing::Line(c) => draw_line_chart(&path, c)?,
                Drawing::Map(m) => draw_heatmap(&path, m)?,
            }
            let (width, height) = p.size();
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
