//! Report layer: renders a [`ReportModel`] (built by the experiment layer) into
//! `figures/*.png` with their data `figures/*.csv`, `tables/*.csv`, `claims.json` and
//! `REPORT.md` ([`write_report`]). It computes nothing
//! about the mechanism and imports neither `mechanism` nor `problem` nor `ga`.
//!
//! `plot` draws PNG figures from the figure specs (SI values in, axis labels state the
//! units); [`figures`] writes them; [`markdown`] renders the template.
//! Every file is written atomically with `write_atomic`.

pub mod data;
pub mod figures;
mod heatmap;
pub mod markdown;
pub(crate) mod plot;
mod style;
pub mod tables;
mod ticks;

pub use plot::{
    draw_heatmap, draw_line_chart, Category, Heatmap, LineChart, LineStyle, Marker, MarkerShape,
    Series, SeriesStyle,
};

use crate::experiment::model::ReportModel;
use crate::experiment::studies::study::Reproduction;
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
    /// The results folder the report is made from cannot be read.
    #[error("{}: cannot make the report from this results folder: {reason}", path.display())]
    Results { path: PathBuf, reason: String },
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
            | ReportError::Results { path, .. }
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
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ReportError> {
    crate::io::write_replacing(path, bytes).map_err(io_error(path))
}

/// An I/O error as the [`ReportError::Io`] of `path`.
fn io_error(path: &Path) -> impl Fn(std::io::Error) -> ReportError + '_ {
    move |source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    }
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

/// Write the data files of a reproduction under `dir` (normally `results/`), then the
/// report made from them ([`render`]). Deterministic: equal reproductions give equal
/// bytes in every file but `timing.json`.
pub fn write_report(dir: &Path, rep: &Reproduction) -> Result<ReportFiles, ReportError> {
    crate::experiment::results::output::write_reproduction(dir, rep).map_err(io_error(dir))?;
    crate::experiment::results::write_index(dir, rep, &[]).map_err(io_error(dir))?;
    render(dir)
}

/// The report of the results folder `dir`, made from its files only
/// ([`ReportModel::load`]): `figures/*.png` with their data `figures/*.csv`,
/// `tables/*.csv`, `claims.json` and `REPORT.md`, each atomically.
pub fn render(dir: &Path) -> Result<ReportFiles, ReportError> {
    let model = ReportModel::load(dir).map_err(|e| ReportError::Results {
        path: dir.to_path_buf(),
        reason: e.to_string(),
    })?;
    write_model(dir, &model)
}

/// The places the report writes (`figures/`, `tables/`, `claims.json`, `REPORT.md`)
/// that exist with the wrong kind, a file where a folder goes or the other way round:
/// refused before anything is written, naming the place.
fn check_places(dir: &Path) -> Result<(), ReportError> {
    for (name, folder) in [
        ("figures", true),
        ("tables", true),
        ("claims.json", false),
        ("REPORT.md", false),
    ] {
        let path = dir.join(name);
        let Ok(meta) = fs::metadata(&path) else {
            continue; // absent: made below
        };
        let fits = if folder {
            meta.is_dir()
        } else {
            meta.is_file()
        };
        if !fits {
            let want = if folder { "a folder" } else { "a regular file" };
            return Err(ReportError::Results {
                path: path.clone(),
                reason: format!(
                    "must be {want} (the report writes its {name} there); move it away or remove it"
                ),
            });
        }
    }
    Ok(())
}

/// [`render`] from a model.
pub fn write_model(dir: &Path, model: &ReportModel) -> Result<ReportFiles, ReportError> {
    check_places(dir)?;
    let fig_dir = dir.join("figures");
    fs::create_dir_all(&fig_dir).map_err(io_error(&fig_dir))?;
    let figures = figures::write_figures(&fig_dir, &model.figures)?;
    let table_dir = dir.join("tables");
    fs::create_dir_all(&table_dir).map_err(io_error(&table_dir))?;
    for (file, text) in tables::tables(model) {
        write_atomic(&table_dir.join(&file.name), text.as_bytes())?;
    }
    let claims_path = dir.join("claims.json");
    let json = serde_json::to_vec_pretty(&model.claims).map_err(|e| ReportError::InvalidData {
        path: claims_path.clone(),
        reason: e.to_string(),
    })?;
    write_atomic(&claims_path, &json)?;
    let report = dir.join("REPORT.md");
    let text = markdown::render(model, &figures).map_err(|e| ReportError::Render {
        path: report.clone(),
        reason: format!("{e:#}"),
    })?;
    write_atomic(&report, text.as_bytes())?;
    Ok(ReportFiles {
        report,
        claims: claims_path,
        figures,
    })
}
