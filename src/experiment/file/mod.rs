//! What an experiment or study file declares, read and checked (each error names the
//! file, the field, the value and what is allowed):
//!
//! - `experiment`: the experiment file ([`crate::experiment::Experiment`]);
//! - `paper_form`: the paper's form of it (`reference_mm`, `bounds_mm`, `population`);
//! - `meta`: the `[meta]` table the report reads;
//! - [`spec`]: the `[[design]]` and `[target]` tables and the identification they build;
//! - `optimizer`: the `[optimizer]` table and the one seam to the methods;
//! - [`plan`]: the study files of `reproduce`;
//! - [`study_file`]: the identification study file;
//! - `four_bar_study`: the four-bar study file.

pub(crate) mod experiment;
pub(crate) mod four_bar_study;
pub(crate) mod meta;
pub(crate) mod optimizer;
pub(crate) mod paper_form;
pub mod plan;
pub mod spec;
pub mod study_file;

pub(crate) use optimizer::OptimizerSpec;
pub(crate) use spec::{DesignSpec, TargetKind, TargetSpec};

/// `[a, b]` with each number in short form ([`crate::rig::fmt_num`]).
pub(crate) fn fmt_pair([a, b]: [f64; 2]) -> String {
    format!("[{}, {}]", crate::rig::fmt_num(a), crate::rig::fmt_num(b))
}

/// A study file's text as `T`, read as the experiment and rig files are: the TOML parsed
/// first (a syntax error names its line and column), then deserialised from the table,
/// so that a fixed-size array with more values than its field holds (`[a, b, c]` for a
/// pair) is an error naming the field, never silently cut.
pub(crate) fn from_toml<T: serde::de::DeserializeOwned>(text: &str) -> Result<T, String> {
    let table: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| crate::rig::syntax_error(text, &e))?;
    serde_path_to_error::deserialize(table).map_err(|e| crate::rig::describe(&e))
}
