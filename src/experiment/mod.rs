//! Experiment files (`experiments/paper/*.toml`): one GA length identification each, with
//! its rig, bounds (paper eq. 8), initial population (paper Tables I and II), GA settings
//! (paper sec. III) and the paper's reported numbers for the report.
//!
//! Lengths in experiment files are in millimetres, as in the paper's tables; they are
//! converted to metres on load. Every result file is a pure function of the experiment
//! file and the seed; wall-clock times go to `timing.json` only.

pub mod claims;
pub mod compare;
pub mod figures;
pub mod format;
pub mod identify;
pub mod meta;
pub mod model;
pub mod model_compare;
pub mod model_diag;
pub mod output;
pub mod runs;
pub mod stats;
pub mod study;
pub mod synth;
pub mod variants;

use crate::identify::IdentifyError;
use crate::problem::Bound;
use crate::rig::{apply_override, fmt_num, RigError};
use crate::solve::ga::{GaError, GaOptions};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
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

// No `#[from]`: that would make the rig error a `source` and print its text twice.
impl From<RigError> for ExperimentError {
    fn from(e: RigError) -> Self {
        ExperimentError::Rig(e)
    }
}

fn invalid(field: &str, value: impl std::fmt::Display, rule: &str) -> ExperimentError {
    ExperimentError::Invalid {
        field: field.into(),
        value: value.to_string(),
        rule: rule.into(),
    }
}

/// Search interval per design variable, in mm (paper eq. 8).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct BoundsMm {
    pub l1: [f64; 2],
    pub l2: [f64; 2],
}

/// What to do with explicit chromosomes that lie outside the bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Outside {
    /// Reject the experiment (default).
    #[default]
    Error,
    /// Move the allele to the nearest bound (used for the paper's [30, 80] mm variants,
    /// where Table II's C10 = 28.9 mm and C12 = 22.1 mm lie below 30 mm).
    Clamp,
}

/// Initial population.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum Population {
    /// Chromosomes [l1, l2] in mm, in order (paper Tables I, II).
    Explicit {
        chromosomes_mm: Vec<[f64; 2]>,
        #[serde(default)]
        outside: Outside,
    },
    /// `ga.population_size` chromosomes drawn uniformly within the bounds from the seed.
    #[default]
    Random,
}

/// Numbers the paper reports for this scenario (shown beside ours in the report).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PaperResult {
    /// Where: section and figures, e.g. "sec. IV.B, Fig. 10".
    pub source: String,
    pub l1_mm: f64,
    pub l2_mm: f64,
    /// Reported error (eq. 7); the paper gives no unit. None where the text gives none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<f64>,
    /// Reported CPU time (s) on an Intel i7 3.4 GHz. None where the text gives none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cpu_s: Option<f64>,
    /// Reported convergence generation, where the text gives one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub convergence_generation: Option<usize>,
    /// How the numbers were read from the text (default: empty).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub remark: String,
}

/// One experiment file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Experiment {
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// Rig file, relative to the experiment file's folder.
    pub rig: PathBuf,
    /// Overrides applied to the rig, as `--set` assignments (default: none).
    #[serde(default)]
    pub rig_set: Vec<String>,
    pub seed: u64,
    /// Target design [l1, l2] in mm: its response is the target (Tables I, II "References").
    /// Required without `[[design]]`, refused with it ([`PAPER_ONLY_FIELDS`]).
    #[serde(default)]
    pub reference_mm: [f64; 2],
    #[serde(default)]
    pub bounds_mm: BoundsMm,
    #[serde(default)]
    pub population: Population,
    #[serde(default)]
    pub ga: GaOptions,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub paper: Option<PaperResult>,
    /// Choices where the paper is silent or contradicts itself (shown in the report).
    #[serde(default)]
    pub notes: Vec<String>,
    /// What the report needs to know about the scenario (issue 8; [`meta::Meta`]). Needed
    /// by `reproduce`, optional elsewhere; not written to `summary.json`.
    #[serde(default, skip_serializing)]
    pub meta: Option<meta::Meta>,
    /// Design variables (issue 12, [`identify::spec`]); none: the paper's (l1, l2).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub design: Vec<identify::DesignSpec>,
    /// Target (issue 12); none: simulated at the references.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target: Option<identify::TargetSpec>,
    /// `[optimizer]` (issue 12 item 3; [`identify::optimizer`]); none: `ga-paper`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub optimizer: Option<identify::OptimizerSpec>,
}

/// The paper's (l1, l2) fields: required without `[[design]]` tables, refused with them
/// (the design tables then hold bounds, references and the initial population, in SI).
pub const PAPER_ONLY_FIELDS: [&str; 3] = ["reference_mm", "bounds_mm", "population"];

/// Presence of the paper-only fields, checked on the TOML table before deserialising
/// (the struct holds defaults for them when absent).
fn check_paper_fields(table: &toml::Table) -> Result<(), ExperimentError> {
    let with_design = table
        .get("design")
        .and_then(|d| d.as_array())
        .is_some_and(|a| !a.is_empty());
    for field in PAPER_ONLY_FIELDS {
        match (with_design, table.contains_key(field)) {
            (false, false) => {
                return Err(invalid(
                    field,
                    "missing",
                    "is required when the experiment has no [[design]] tables",
                ))
            }
            (true, true) => {
                return Err(invalid(
                    field,
                    "given",
                    "is not used with [[design]] tables (give bounds, reference and initial values in SI in each [[design]] table)",
                ))
            }
            _ => {}
        }
    }
    Ok(())
}

/// An experiment with its file location (to resolve the rig path).
#[derive(Debug, Clone, PartialEq)]
pub struct LoadedExperiment {
    pub path: PathBuf,
    pub experiment: Experiment,
}

impl Experiment {
    /// Parse TOML text with `--set` overrides. Keys starting with `rig.` go to the rig
    /// (`rig.drive.omega=150` becomes a rig override `drive.omega=150`).
    pub fn from_toml_str(text: &str, overrides: &[String]) -> Result<Self, ExperimentError> {
        let mut table: toml::Table =
            text.parse()
                .map_err(|e: toml::de::Error| ExperimentError::File {
                    path: "<experiment>".into(),
                    reason: crate::rig::syntax_error(text, &e),
                })?;
        let mut rig_set = Vec::new();
        for o in overrides {
            match o.strip_prefix("rig.") {
                Some(rest) => rig_set.push(rest.to_string()),
                None => apply_override(&mut table, o)?,
            }
        }
        check_paper_fields(&table)?;
        let mut exp: Experiment =
            serde_path_to_error::deserialize(table).map_err(|e| ExperimentError::File {
                path: "<experiment>".into(),
                reason: crate::rig::describe(&e),
            })?;
        exp.rig_set.extend(rig_set);
        exp.validate()?;
        Ok(exp)
    }

    /// Bounds in metres.
    pub fn bounds(&self) -> [Bound; 2] {
        let b = &self.bounds_mm;
        [
            Bound::new(b.l1[0] * 1e-3, b.l1[1] * 1e-3),
            Bound::new(b.l2[0] * 1e-3, b.l2[1] * 1e-3),
        ]
    }

    /// Target design in metres.
    pub fn reference(&self) -> [f64; 2] {
        [self.reference_mm[0] * 1e-3, self.reference_mm[1] * 1e-3]
    }

    /// Initial chromosomes in metres (explicit populations; clamped if so configured).
    pub fn initial_chromosomes(&self) -> Option<Vec<Vec<f64>>> {
        let Population::Explicit {
            chromosomes_mm,
            outside,
        } = &self.population
        else {
            return None;
        };
        let b = self.bounds();
        Some(
            chromosomes_mm
                .iter()
                .map(|c| {
                    c.iter()
                        .zip(&b)
                        .map(|(&v, bound)| {
                            let m = v * 1e-3;
                            match outside {
                                Outside::Clamp => m.clamp(bound.lower, bound.upper),
                                Outside::Error => m,
                            }
                        })
                        .collect()
                })
                .collect(),
        )
    }

    /// Check name, bounds, reference, population and GA options; errors name the field.
    /// Ranges (README "Experiment files"): lengths in [0.1, 1e5] mm (the rig's length
    /// range), reference l1 < l2, a name that is a plain file name (it becomes the
    /// default output folder), `ga.penalty_cost` above every attainable error.
    pub fn validate(&self) -> Result<(), ExperimentError> {
        validate_name(&self.name)?;
        identify::optimizer::validate(self.optimizer.as_ref())?;
        if !self.design.is_empty() {
            identify::spec::validate(&self.design, self.target.as_ref())?;
            identify::spec::validate_initial(&self.design)?;
            return Ok(()); // the GA's checks need the resolved keys: validate_solver
        }
        let mm = (crate::rig::LENGTH.0 * 1e3, crate::rig::LENGTH.1 * 1e3);
        let pair = |b: [f64; 2]| format!("[{}, {}]", fmt_num(b[0]), fmt_num(b[1]));
        for (field, b) in [
            ("bounds_mm.l1", self.bounds_mm.l1),
            ("bounds_mm.l2", self.bounds_mm.l2),
        ] {
            if !b.iter().all(|v| v.is_finite() && *v >= mm.0 && *v <= mm.1) {
                return Err(invalid(
                    field,
                    pair(b),
                    "bounds must be finite and lie in [0.1, 1e5] mm (the rig's length range)",
                ));
            }
            if b[0] > b[1] {
                return Err(invalid(
                    field,
                    pair(b),
                    "the lower bound must not exceed the upper bound",
                ));
            }
        }
        for (i, v) in self.reference_mm.iter().enumerate() {
            if !(v.is_finite() && *v >= mm.0 && *v <= mm.1) {
                return Err(invalid(
                    &format!("reference_mm[{i}]"),
                    fmt_num(*v),
                    "must lie in [0.1, 1e5] mm (the rig's length range)",
                ));
            }
        }
        if self.reference_mm[0] >= self.reference_mm[1] {
            return Err(invalid(
                "reference_mm",
                pair(self.reference_mm),
                "the reference crank length l1 (first) must be smaller than the rod length l2 (second) so that the crank can turn",
            ));
        }
        self.validate_penalty()?;
        self.validate_paper()?;
        self.validate_population()?;
        identify::spec::validate(&self.design, self.target.as_ref())?;
        let size = match &self.population {
            Population::Explicit { chromosomes_mm, .. } => chromosomes_mm.len(),
            Population::Random => self.ga.population_size,
        };
        self.ga.validate(2).map_err(short_values)?;
        self.ga
            .check_population_size(size, "population (number of chromosomes)")
            .map_err(short_values)?;
        Ok(())
    }

    /// With `[[design]]` tables and the GA as method (after the design keys are resolved,
    /// so that a bad key is named first): the GA options for the design's dimension and
    /// the size of the initial population. Other methods do not read `[ga]`.
    fn validate_solver(&self) -> Result<(), ExperimentError> {
        if self.design.is_empty()
            || identify::optimizer::method(self.optimizer.as_ref()) != "ga-paper"
        {
            return Ok(());
        }
        let size =
            identify::spec::validate_initial(&self.design)?.unwrap_or(self.ga.population_size);
        self.ga.validate(self.design.len())?;
        self.ga
            .check_population_size(size, "design[].initial (number of values)")?;
        Ok(())
    }

    /// Every simulation whose |w_mid| exceeds its rod length is an error (numerical
    /// health), so an attainable eq. 7 error is below max l2 + reference l2 (RMS of a
    /// difference of two series bounded by those). `ga.penalty_cost` must exceed that
    /// bound, or a design that cannot be simulated would beat a real one.
    fn validate_penalty(&self) -> Result<(), ExperimentError> {
        let bound = (self.bounds_mm.l2[1] + self.reference_mm[1]) * 1e-3;
        let p = self.ga.penalty_cost;
        if !(p.is_finite() && p > bound) {
            return Err(invalid(
                "ga.penalty_cost",
                fmt_num(p),
                &format!(
                    "must be finite and exceed every attainable error, bounds_mm.l2 upper + reference_mm[1] = {} m (|w_mid| <= l2 for every simulated design)",
                    fmt_num(bound)
                ),
            ));
        }
        Ok(())
    }

    /// The paper's reported numbers: lengths in the length range, error and CPU time
    /// finite and not negative (they reach the report and `summary.json`).
    fn validate_paper(&self) -> Result<(), ExperimentError> {
        let Some(p) = &self.paper else {
            return Ok(());
        };
        for (field, v) in [("paper.l1_mm", p.l1_mm), ("paper.l2_mm", p.l2_mm)] {
            if !(v.is_finite() && (1e-1..=1e5).contains(&v)) {
                return Err(invalid(
                    field,
                    fmt_num(v),
                    "must lie in [0.1, 1e5] mm (the rig's length range)",
                ));
            }
        }
        for (field, v) in [("paper.error", p.error), ("paper.cpu_s", p.cpu_s)] {
            if let Some(v) = v.filter(|v| !(v.is_finite() && *v >= 0.0)) {
                return Err(invalid(
                    field,
                    fmt_num(v),
                    "must be finite and not negative",
                ));
            }
        }
        Ok(())
    }

    fn validate_population(&self) -> Result<(), ExperimentError> {
        let Population::Explicit {
            chromosomes_mm,
            outside,
        } = &self.population
        else {
            return Ok(());
        };
        if chromosomes_mm.len() < 2 {
            return Err(invalid(
                "population.chromosomes_mm",
                format!("[{} chromosomes]", chromosomes_mm.len()),
                "needs at least 2 chromosomes",
            ));
        }
        let b = [self.bounds_mm.l1, self.bounds_mm.l2];
        for (i, c) in chromosomes_mm.iter().enumerate() {
            for (j, (&v, bound)) in c.iter().zip(&b).enumerate() {
                let name = ["l1", "l2"][j];
                let field = format!("population.chromosomes_mm[{i}] (C{}) {name}", i + 1);
                if !v.is_finite() {
                    return Err(invalid(&field, v, "must be finite"));
                }
                if *outside == Outside::Error && (v < bound[0] || v > bound[1]) {
                    return Err(invalid(
                        &field,
                        v,
                        &format!(
                            "lies outside bounds_mm.{name} = [{}, {}] (set population.outside = \"clamp\" to move it to the bound)",
                            bound[0], bound[1]
                        ),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// A GA option's value in short form (`1e-300`, not 300 digits).
fn short_values(e: GaError) -> GaError {
    match e {
        GaError::InvalidOption { field, value, rule } => GaError::InvalidOption {
            field,
            value: value.parse::<f64>().map_or(value, fmt_num),
            rule,
        },
        other => other,
    }
}

/// An experiment name becomes the default output folder (`results/synth/<name>`) and a
/// scenario folder: it must be a plain file name, 1-64 characters from `A-Z a-z 0-9 . _ -`,
/// not starting with `.` (so never `..` or a hidden or absolute path).
fn validate_name(name: &str) -> Result<(), ExperimentError> {
    let ok = (1..=64).contains(&name.len())
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-'));
    if ok {
        Ok(())
    } else {
        let shown: String = name.chars().take(80).collect();
        Err(invalid(
            "name",
            format!("{shown:?}"),
            "must be 1-64 characters from A-Z a-z 0-9 . _ - and not start with '.' (it names the output folder)",
        ))
    }
}

impl LoadedExperiment {
    /// Read an experiment file with overrides.
    pub fn load(path: &Path, overrides: &[String]) -> Result<Self, ExperimentError> {
        let text = std::fs::read_to_string(path).map_err(|e| ExperimentError::File {
            path: path.display().to_string(),
            reason: e.to_string(),
        })?;
        let experiment = Experiment::from_toml_str(&text, overrides).map_err(|e| match e {
            ExperimentError::File { reason, .. } => ExperimentError::File {
                path: path.display().to_string(),
                reason,
            },
            other => other,
        })?;
        let loaded = Self {
            path: path.to_path_buf(),
            experiment,
        };
        identify::spec::check(&loaded)?;
        loaded.experiment.validate_solver()?;
        Ok(loaded)
    }

    /// The rig file's path, resolved against the experiment file's folder.
    pub fn rig_path(&self) -> PathBuf {
        self.path
            .parent()
            .unwrap_or(Path::new("."))
            .join(&self.experiment.rig)
    }
}
