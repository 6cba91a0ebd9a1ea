//! Experiments and studies: what a file declares, what is computed from it, and the typed
//! results and report model that come out. Split by concept:
//!
//! - [`file`](mod@file): experiment and study files, read and checked (the paper's form in
//!   millimetres, as in its Tables I and II, becomes `[[design]]` tables in SI on load);
//! - [`studies`]: one synthesis run and its honest description, the studies over the
//!   paper scenarios and the identification studies;
//! - [`results`]: the result files, written and read back (the report is made from them
//!   alone);
//! - [`compare`]: the optimiser comparison over problem instances, its merge and its
//!   report section;
//! - [`verdicts`]: the paper's claims as data and their verdicts across rig assumptions;
//! - [`model`]: the report as data (numbers, tables, figure specs) that `report` renders.
//!
//! Every result file is a pure function of the files and the seed; wall-clock times go
//! to `timing.json` only.

pub mod compare;
pub mod file;
pub mod model;
pub mod results;
pub mod studies;
pub mod verdicts;

pub use file::experiment::{Experiment, LoadedExperiment};
pub(crate) use file::experiment::{PaperResult, PAPER_KEYS};

use crate::identify::IdentifyError;
use crate::rig::RigError;
use crate::solve::ga::GaError;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum ExperimentError {
    #[error("{field} = {value}: {rule}")]
    Invalid {
        field: String,
        value: String,
        rule: String,
    },
    #[error("{path}: {reason}")]
    File { path: String, reason: String },
    /// A rig field; the field is named as the experiment addresses it (`rig.rod.height`).
    #[error("{}", .0.in_experiment())]
    Rig(RigError),
    #[error(transparent)]
    Ga(#[from] GaError),
}

/// Identification input errors keep their field, value and rule (one line).
impl From<IdentifyError> for ExperimentError {
    fn from(e: IdentifyError) -> Self {
        match e {
            IdentifyError::Invalid { field, value, rule } => {
                ExperimentError::Invalid { field, value, rule }
            }
            IdentifyError::Rig(r) => ExperimentError::Rig(r),
        }
    }
}

/// An input file that cannot be read keeps its field, path and rule (one line).
impl From<crate::io::InputFileError> for ExperimentError {
    fn from(e: crate::io::InputFileError) -> Self {
        ExperimentError::Invalid {
            field: e.field,
            value: e.value,
            rule: e.rule,
        }
    }
}

// No `#[from]`: that would make the rig error a `source` and print its text twice.
impl From<RigError> for ExperimentError {
    fn from(e: RigError) -> Self {
        ExperimentError::Rig(e)
    }
}

pub(crate) fn invalid(field: &str, value: impl std::fmt::Display, rule: &str) -> ExperimentError {
    ExperimentError::Invalid {
        field: field.into(),
        value: value.to_string(),
        rule: rule.into(),
    }
}
