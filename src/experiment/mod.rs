//! Experiment files (`experiments/paper/*.toml`): one GA length identification each, with
//! its rig, bounds (paper eq. 8), initial population (paper Tables I and II), GA settings
//! (paper sec. III) and the paper's reported numbers for the report.
//!
//! Lengths in experiment files are in millimetres, as in the paper's tables; they are
//! converted to metres on load. Every result file is a pure function of the experiment
//! file and the seed; wall-clock times go to `timing.json` only.

pub mod claims;
pub mod figures;
pub mod format;
pub mod meta;
pub mod model;
pub mod model_diag;
pub mod output;
pub mod stats;
pub mod study;
pub mod synth;
pub mod variants;

use crate::ga::{GaError, GaOptions};
use crate::problem::Bound;
use crate::rig::{apply_override, RigError};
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
    #[error("rig: {0}")]
    Rig(#[from] RigError),
    #[error(transparent)]
    Ga(#[from] GaError),
}

fn invalid(field: &str, value: impl std::fmt::Display, rule: &str) -> ExperimentError {
    ExperimentError::Invalid {
        field: field.into(),
        value: value.to_string(),
        rule: rule.into(),
    }
}

/// Search interval per design variable, in mm (paper eq. 8).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum Population {
    /// Chromosomes [l1, l2] in mm, in order (paper Tables I, II).
    Explicit {
        chromosomes_mm: Vec<[f64; 2]>,
        #[serde(default)]
        outside: Outside,
    },
    /// `ga.population_size` chromosomes drawn uniformly within the bounds from the seed.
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
    pub reference_mm: [f64; 2],
    pub bounds_mm: BoundsMm,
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
                    reason: e.message().to_string(),
                })?;
        let mut rig_set = Vec::new();
        for o in overrides {
            match o.strip_prefix("rig.") {
                Some(rest) => rig_set.push(rest.to_string()),
                None => apply_override(&mut table, o)?,
            }
        }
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

    /// Check bounds, population and GA options; errors name the field.
    pub fn validate(&self) -> Result<(), ExperimentError> {
        for (field, b) in [
            ("bounds_mm.l1", self.bounds_mm.l1),
            ("bounds_mm.l2", self.bounds_mm.l2),
        ] {
            if !(b[0].is_finite() && b[1].is_finite()) || b[0] <= 0.0 {
                return Err(invalid(
                    field,
                    format!("[{}, {}]", b[0], b[1]),
                    "bounds must be finite and positive",
                ));
            }
            if b[0] > b[1] {
                return Err(invalid(
                    field,
                    format!("[{}, {}]", b[0], b[1]),
                    "the lower bound must not exceed the upper bound",
                ));
            }
        }
        for (i, v) in self.reference_mm.iter().enumerate() {
            if !v.is_finite() || *v <= 0.0 {
                return Err(invalid(
                    &format!("reference_mm[{i}]"),
                    v,
                    "must be positive",
                ));
            }
        }
        self.validate_population()?;
        let size = match &self.population {
            Population::Explicit { chromosomes_mm, .. } => chromosomes_mm.len(),
            Population::Random => self.ga.population_size,
        };
        self.ga.validate(2)?;
        self.ga
            .check_population_size(size, "population (number of chromosomes)")?;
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
        Ok(Self {
            path: path.to_path_buf(),
            experiment,
        })
    }

    /// The rig file's path, resolved against the experiment file's folder.
    pub fn rig_path(&self) -> PathBuf {
        self.path
            .parent()
            .unwrap_or(Path::new("."))
            .join(&self.experiment.rig)
    }
}
