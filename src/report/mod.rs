//! Report layer: figures and the results report built from experiment outputs.
//!
//! [`plot`] draws PNG figures from plain data structures (SI values in, axis
//! labels state the units). It knows nothing about the GA or the simulator.
//! [`figures`], [`claims`] and [`markdown`] turn a
//! [`Reproduction`](crate::experiment::study::Reproduction) into `figures/*.png`,
//! `claims.json` and `REPORT.md` ([`write_report`]).
//! Every file is written atomically with [`write_atomic`].

pub mod claims;
pub mod figures;
pub mod markdown;
pub mod plot;
mod style;
mod ticks;

pub use plot::{
    draw_heatmap, draw_line_chart, Heatmap, LineChart, LineStyle, Marker, MarkerShape, Series,
    SeriesStyle,
};
pub use style::{palette_color, viridis, PALETTE};

use crate::experiment::study::Reproduction;
pub use figures::FigureFile;
use std::fs;
use std::path::{Path, PathBuf};

/// Why a report file could not be produced. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// The data handed in cannot be drawn (empty, NaN, mismatched lengths...).
    #[error("{}: invalid figure data: {reason}", path.display())]
    InvalidData { path: PathBuf, reason: String },
    /// Rendering or PNG encoding failed.
    #[error("{}: rendering failed: {reason}", path.display())]
    Render { path: PathBuf, reason: String },
    /// The file could not be written.
    #[error("{}: cannot write file: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

impl ReportError {
    /// The file this error is about.
    pub fn path(&self) -> &Path {
        match self {
            ReportError::InvalidData { path, .. }
            | ReportError::Render { path, .. }
            | ReportError::Io { path, .. } => path,
        }
    }
}

/// Write `bytes` to `path` atomically: write a uniquely named temporary file
/// in the same directory (`<name>.<pid>-<n>.tmp`), flush it to disk, then
/// rename it onto `path`. An interrupted run leaves either the old file or
/// the complete new one, never a truncated file; on error the temporary file
/// is removed. The parent directory must exist.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ReportError> {
    crate::io::write_replacing(path, bytes).map_err(|source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// What [`write_report`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportFiles {
    /// `REPORT.md`.
    pub report: PathBuf,
    /// `claims.json`: thresholds, verdicts, calibration and robustness statistics.
    pub claims: PathBuf,
    /// `figures/*.png` with their pixel sizes, in the report's order.
    pub figures: Vec<FigureFile>,
}

/// Write the reproduction report under `dir` (normally `results/`): `figures/*.png`,
/// `claims.json` and `REPORT.md`, each atomically. Deterministic: equal reproductions
/// give equal figure and `claims.json` bytes, and equal `REPORT.md` bytes above its
/// Timing section ([`markdown::TIMING_HEADING`]), the only place with wall times.
pub fn write_report(dir: &Path, rep: &Reproduction) -> Result<ReportFiles, ReportError> {
    let fig_dir = dir.join("figures");
    fs::create_dir_all(&fig_dir).map_err(|source| ReportError::Io {
        path: fig_dir.clone(),
        source,
    })?;
    let start = std::time::Instant::now();
    let figures = figures::write_figures(&fig_dir, rep)?;
    let figures_wall_s = start.elapsed().as_secs_f64();
    let runs = claims::runs_of(rep);
    let verdicts = claims::evaluate(claims::Runs::new(&runs));
    let calibration = claims::calibration(rep);
    let claims_path = dir.join("claims.json");
    let json = serde_json::to_vec_pretty(&claims::ClaimsFile::new(rep, &verdicts, &calibration))
        .map_err(|e| ReportError::InvalidData {
            path: claims_path.clone(),
            reason: e.to_string(),
        })?;
    write_atomic(&claims_path, &json)?;
    let report = dir.join("REPORT.md");
    let text = markdown::render(rep, &figures, &verdicts, &calibration, figures_wall_s);
    write_atomic(&report, text.as_bytes())?;
    Ok(ReportFiles {
        report,
        claims: claims_path,
        figures,
    })
}
