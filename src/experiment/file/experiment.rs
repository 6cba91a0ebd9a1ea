//! The experiment file: one identification each, with its rig, design variables
//! (bounds, paper eq. 8), initial designs (paper Tables I and II), target, method and
//! the paper's reported numbers for the report. Lengths in the paper's form are in
//! millimetres, as in the paper's tables; they are converted to metres on load.

use super::{meta, optimizer, paper_form, spec, DesignSpec, OptimizerSpec, TargetSpec};
use crate::experiment::{invalid, ExperimentError};
use crate::problem::Bound;
use crate::rig::{apply_override, fmt_num, RigError};
use crate::solve::ga::GaOptions;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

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

/// One experiment, as loaded: every experiment has `[[design]]` tables (a file in the
/// paper's form has them made from its `reference_mm`, `bounds_mm` and `population`,
/// `paper_form`).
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
    #[serde(default)]
    pub ga: GaOptions,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub paper: Option<PaperResult>,
    /// Choices where the paper is silent or contradicts itself (shown in the report).
    #[serde(default)]
    pub notes: Vec<String>,
    /// What the report needs to know about the scenario (`meta::Meta`). Needed
    /// by `reproduce`, optional elsewhere; not written to `summary.json`.
    #[serde(default, skip_serializing)]
    pub meta: Option<meta::Meta>,
    /// Design variables ([`spec`]), SI.
    #[serde(default)]
    pub design: Vec<DesignSpec>,
    /// Target; none: simulated at the references.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target: Option<TargetSpec>,
    /// `[optimizer]` (`optimizer`); none: least squares with restarts (the
    /// paper's form: its GA, `ga-paper`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub optimizer: Option<OptimizerSpec>,
    /// The file was written in the paper's form: errors name its fields
    /// (`reference_mm`, `bounds_mm`), and its numbers are shown as written.
    #[serde(skip)]
    pub paper_form: Option<paper_form::PaperForm>,
}

/// The design variables of the paper: l1 = `crank.length`, l2 = `rod.length`.
pub(crate) const PAPER_KEYS: [&str; 2] = ["crank.length", "rod.length"];

/// An error of an experiment's own `--set KEY=VALUE`, named as the user wrote it.
fn by_override(assignment: &str, rule: String) -> ExperimentError {
    let (key, value) = assignment.split_once('=').unwrap_or((assignment, ""));
    ExperimentError::Invalid {
        field: format!("--set {}", key.trim()),
        value: value.trim().to_string(),
        rule,
    }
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
        let mut own = Vec::new();
        for o in overrides {
            match o.strip_prefix("rig.") {
                Some(rest) => rig_set.push(rest.to_string()),
                None => {
                    apply_override(&mut table, o).map_err(|e| match e {
                        RigError::Override { assignment, reason } => {
                            by_override(&assignment, reason)
                        }
                        other => other.into(),
                    })?;
                    own.push(o);
                }
            }
        }
        let blame = |e: serde_path_to_error::Error<toml::de::Error>| {
            let reason = crate::rig::describe(&e);
            let path = e.path().to_string();
            match own.iter().rev().find(|o| crate::rig::wrote(o, &path)) {
                Some(o) => by_override(o, reason),
                None => ExperimentError::File {
                    path: "<experiment>".into(),
                    reason,
                },
            }
        };
        let form = paper_form::take(&mut table, blame)?;
        let mut exp: Experiment = serde_path_to_error::deserialize(table).map_err(blame)?;
        validate_name(&exp.name)?;
        if let Some(form) = form {
            form.validate(&exp.ga)?;
            exp.design = form.designs();
            exp.optimizer = Some(paper_form::PaperForm::optimizer(exp.optimizer.take()));
            exp.paper_form = Some(form);
        }
        // an override is named as the user wrote it (the file's entries by validate)
        for entry in &rig_set {
            if let Some(rule) = exp.rig_set_conflict(entry) {
                let (key, value) = entry.split_once('=').unwrap_or((entry, ""));
                return Err(invalid(
                    &format!("--set rig.{}", key.trim()),
                    value.trim(),
                    &rule,
                ));
            }
        }
        exp.rig_set.extend(rig_set);
        exp.validate()?;
        exp.check_meta(text, overrides)?;
        Ok(exp)
    }

    /// The `[meta]` table against the experiment it describes, wherever the file is read:
    /// the file as written must agree with it, and so must an override of `meta.*`. An
    /// override of what it describes (`ga.generations=5`) makes a run that is not the
    /// scenario: its `[meta]` is dropped rather than written beside the other settings.
    fn check_meta(&mut self, text: &str, overrides: &[String]) -> Result<(), ExperimentError> {
        let Some(meta) = &self.meta else {
            return Ok(());
        };
        let Err(e) = meta.check(self) else {
            return Ok(());
        };
        let touches_meta = overrides.iter().any(|o| {
            let key = o.split('=').next().unwrap_or("").trim();
            key == "meta" || key.starts_with("meta.")
        });
        if overrides.is_empty() || touches_meta {
            return Err(e);
        }
        // the file as written is checked (an error names its own field)
        Self::from_toml_str(text, &[])?;
        self.meta = None;
        Ok(())
    }

    /// Bounds (SI), one per design variable.
    pub(crate) fn bounds(&self) -> Vec<Bound> {
        self.design
            .iter()
            .map(|d| Bound::new(d.bounds[0], d.bounds[1]))
            .collect()
    }

    /// The design keys, in order.
    pub fn keys(&self) -> Vec<&str> {
        self.design.iter().map(|d| d.key.as_str()).collect()
    }

    /// Whether the design is the paper's (l1, l2).
    pub fn is_paper_design(&self) -> bool {
        self.keys() == PAPER_KEYS
    }

    /// The reference (SI) per design variable, where every one has one.
    pub fn reference(&self) -> Option<Vec<f64>> {
        self.design.iter().map(|d| d.reference).collect()
    }

    /// The success tolerance (SI) per design variable: the file's `tolerance`, else 1 %
    /// of the bound width.
    pub fn tolerances(&self) -> Vec<f64> {
        self.design.iter().map(|d| d.success_tolerance()).collect()
    }

    /// Whether `x` (SI) succeeds: every design variable within its tolerance of the
    /// reference (`super::spec::within_tolerances`); false without a reference.
    pub fn is_success(&self, x: &[f64]) -> bool {
        self.reference()
            .is_some_and(|r| super::spec::within_tolerances(x, &r, &self.tolerances()))
    }

    /// Bounds `[[l1], [l2]]` in mm of a paper design (as written in the paper's form).
    pub fn bounds_mm(&self) -> [[f64; 2]; 2] {
        match &self.paper_form {
            Some(f) => [f.bounds_mm.l1, f.bounds_mm.l2],
            None => {
                let b = self.bounds();
                let at = |i: usize| {
                    b.get(i)
                        .map_or([f64::NAN; 2], |b| [b.lower * 1e3, b.upper * 1e3])
                };
                [at(0), at(1)]
            }
        }
    }

    /// Reference [l1, l2] in mm of a paper design (as written in the paper's form).
    pub fn reference_mm(&self) -> [f64; 2] {
        match &self.paper_form {
            Some(f) => f.reference_mm,
            None => {
                let r = |i: usize| {
                    self.design
                        .get(i)
                        .and_then(|d| d.reference)
                        .map_or(f64::NAN, |v| v * 1e3)
                };
                [r(0), r(1)]
            }
        }
    }

    /// The explicit initial chromosomes [l1, l2] in mm of a paper design, as written
    /// (unclamped) in the paper's form.
    pub fn chromosomes_mm(&self) -> Option<Vec<[f64; 2]>> {
        match &self.paper_form {
            Some(f) => match &f.population {
                paper_form::Population::Explicit { chromosomes_mm, .. } => {
                    Some(chromosomes_mm.clone())
                }
                paper_form::Population::Random {} => None,
            },
            None => self
                .initial_chromosomes()
                .map(|c| c.iter().map(|x| [x[0] * 1e3, x[1] * 1e3]).collect()),
        }
    }

    /// The explicit initial designs (SI), if given.
    pub fn initial_chromosomes(&self) -> Option<Vec<Vec<f64>>> {
        spec::initial_chromosomes(&self.design)
    }

    /// Chromosomes of the initial population: the explicit ones, else
    /// `ga.population_size`.
    pub(crate) fn population_size(&self) -> usize {
        self.initial_chromosomes()
            .map_or(self.ga.population_size, |c| c.len())
    }

    /// The method that runs (the `[optimizer]` table, or the default).
    pub fn method(&self) -> &str {
        optimizer::method(self.optimizer.as_ref())
    }

    /// No `rig_set` entry sets a design variable ([`Experiment::rig_set_conflict`]).
    fn validate_rig_set(&self) -> Result<(), ExperimentError> {
        for entry in &self.rig_set {
            if let Some(rule) = self.rig_set_conflict(entry) {
                return Err(invalid("rig_set", entry, &rule));
            }
        }
        Ok(())
    }

    /// Why the rig override `entry` (`key=value`) contradicts the experiment, if it
    /// does: it sets a design variable, which the search sets at every simulation (the
    /// target takes the reference), so its value would be ignored. A table entry
    /// (`crank={length=0.2}`) counts where it holds the variable's field.
    fn rig_set_conflict(&self, entry: &str) -> Option<String> {
        let (key, value) = entry.split_once('=').unwrap_or((entry, ""));
        let (key, value) = (key.trim(), value.trim());
        let sets = |k: &str| match k.strip_prefix(key).and_then(|r| r.strip_prefix('.')) {
            _ if k == key => true,
            Some(rest) => format!("v = {value}")
                .parse::<toml::Table>()
                .ok()
                .and_then(|t| {
                    rest.split('.')
                        .try_fold(t.get("v")?, |v, part| v.as_table()?.get(part))
                        .map(|_| ())
                })
                .is_some(),
            None => false,
        };
        let (i, d) = self.design.iter().enumerate().find(|(_, d)| sets(&d.key))?;
        let (whose, reference) = match &self.paper_form {
            Some(_) => ("the paper's design".to_string(), "reference_mm".to_string()),
            None => (format!("design[{i}]"), format!("design[{i}].reference")),
        };
        Some(format!(
            "sets {}, a design variable of {whose}: the search sets it at every simulation (and the target takes {reference}), so this value would be ignored",
            d.key
        ))
    }

    /// Static checks of the loaded experiment; errors name the field.
    pub(crate) fn validate(&self) -> Result<(), ExperimentError> {
        validate_name(&self.name)?;
        optimizer::validate(self.optimizer.as_ref())?;
        if self.design.is_empty() {
            return Err(invalid(
                "design",
                "none",
                "an experiment needs [[design]] tables or the paper's reference_mm, bounds_mm and population",
            ));
        }
        spec::validate(&self.design, self.target.as_ref())?;
        spec::validate_initial(&self.design)?;
        self.validate_rig_set()?;
        if self.paper_form.is_none() {
            // an error is zero or positive: a penalty at or below zero would make a
            // design that cannot be simulated the best (the paper's form has its own,
            // stricter bound)
            let p = self.ga.penalty_cost;
            if !(p.is_finite() && p > 0.0) {
                return Err(invalid(
                    "ga.penalty_cost",
                    crate::rig::fmt_num(p),
                    "must be finite and positive: the cost of a design that cannot be simulated, above every error of one that can",
                ));
            }
        }
        self.validate_paper()
    }

    /// With the GA as method (after the design keys are resolved, so that a bad key is
    /// named first): the GA options for the design's dimension and the size of the
    /// initial population. Other methods do not read `[ga]`.
    fn validate_solver(&self) -> Result<(), ExperimentError> {
        if self.method() != "ga-paper" {
            return Ok(());
        }
        let size = spec::validate_initial(&self.design)?.unwrap_or(self.ga.population_size);
        self.ga
            .validate(self.design.len())
            .map_err(paper_form::short_values)?;
        self.ga
            .check_population_size(size, "design[].initial (number of values)")
            .map_err(paper_form::short_values)?;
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
}

/// An experiment name becomes the default output folder (`results/synth/<name>`) and a
/// scenario folder: it must be a plain file name, 1-64 characters from `A-Z a-z 0-9 . _ -`,
/// not starting with `.` (so never `..` or a hidden or absolute path).
pub(crate) fn validate_name(name: &str) -> Result<(), ExperimentError> {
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

/// An experiment with its file location (to resolve the rig path).
#[derive(Debug, Clone, PartialEq)]
pub struct LoadedExperiment {
    pub path: PathBuf,
    pub experiment: Experiment,
}

impl LoadedExperiment {
    /// Read an experiment file with overrides.
    pub fn load(path: &Path, overrides: &[String]) -> Result<Self, ExperimentError> {
        use crate::io::{read_input_to_string, MAX_TOML_BYTES};
        let text = read_input_to_string("experiment", path, MAX_TOML_BYTES)?;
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
        spec::check(&loaded).map_err(|e| match e {
            // an entry of the file's own rig_set is named as the file wrote it
            crate::identify::IdentifyError::Rig(RigError::Override { assignment, reason })
                if !overrides
                    .iter()
                    .any(|o| o.strip_prefix("rig.") == Some(&assignment)) =>
            {
                invalid("rig_set", assignment, &reason)
            }
            other => other.into(),
        })?;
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
