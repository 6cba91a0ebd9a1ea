//! The paper's form of an experiment file: `reference_mm`, `bounds_mm` and `population`
//! (lengths in millimetres, as in the paper's Tables I and II and eq. 8), read and
//! checked as written and then turned into the two `[[design]]` tables every experiment
//! has once it is loaded (`crank.length` = l1, `rod.length` = l2, SI), so that one
//! problem, one synthesis and one comparison serve every experiment.
//!
//! The conversion is exact in the sense that matters: each length in metres is the
//! millimetre value times 1e-3 (one correctly rounded product), the value the paper
//! path always simulated with; a `[[design]]` file that writes those products gives the
//! same bytes in every result file.

use super::{fmt_pair, DesignSpec, OptimizerSpec};
use crate::experiment::{invalid, ExperimentError};
use crate::rig::{fmt_num, LENGTH};
use crate::solve::ga::{GaError, GaOptions};
use serde::{Deserialize, Serialize};

/// Success tolerance of the paper form (m): both lengths within 1 mm of the reference,
/// the rule of the robustness study (a reading of the paper's "accurate" designs, which
/// lie within 1 mm of (50, 350) mm in sec. IV).
pub(crate) const PAPER_TOLERANCE_M: f64 = 1e-3;

/// Search interval per length, in mm (paper eq. 8).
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
    /// A struct variant without fields, not a unit one: serde's internally tagged unit
    /// variants accept any other field (a `chromosomes_mm` beside `kind = "random"` was
    /// ignored silently); this one refuses them.
    Random {},
}

impl Default for Population {
    /// Random (the default of a file without a population).
    fn default() -> Self {
        Population::Random {}
    }
}

/// The paper-form fields of one file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PaperForm {
    /// Target design [l1, l2] in mm (Tables I, II "References").
    pub reference_mm: [f64; 2],
    pub bounds_mm: BoundsMm,
    pub population: Population,
}

/// The paper-form fields: all three present without `[[design]]` tables, none with them.
pub(crate) const FIELDS: [&str; 3] = ["reference_mm", "bounds_mm", "population"];

/// Take the paper-form fields out of an experiment table: `Some` when the file is in
/// the paper's form, `None` when it has `[[design]]` tables. A file with both, or with
/// neither, is refused naming the field.
pub(crate) fn take(
    table: &mut toml::Table,
    blame: impl FnOnce(serde_path_to_error::Error<toml::de::Error>) -> ExperimentError,
) -> Result<Option<PaperForm>, ExperimentError> {
    let with_design = match table.get("design") {
        None => false,
        Some(toml::Value::Array(a)) if !a.is_empty() && a.iter().all(toml::Value::is_table) => {
            true
        }
        Some(other) => {
            return Err(invalid(
                "design",
                other,
                "must be one or more [[design]] tables (key, bounds, ...), or absent in the paper's form",
            ))
        }
    };
    for field in FIELDS {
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
    if with_design {
        return Ok(None);
    }
    // the paper form's method is its GA unless `[optimizer]` names another
    if let Some(toml::Value::Table(o)) = table.get_mut("optimizer") {
        o.entry("method")
            .or_insert_with(|| toml::Value::String("ga-paper".into()));
    }
    let mut sub = toml::Table::new();
    for field in FIELDS {
        sub.insert(field.into(), table.remove(field).expect("checked above"));
    }
    let form: PaperForm = serde_path_to_error::deserialize(sub).map_err(blame)?;
    Ok(Some(form))
}

impl PaperForm {
    /// Check bounds, reference, population and the GA options they meet; errors name
    /// the field as written. Ranges: lengths in [0.1, 1e5] mm (the rig's length range),
    /// reference l1 < l2, `ga.penalty_cost` above every attainable error.
    pub(crate) fn validate(&self, ga: &GaOptions) -> Result<(), ExperimentError> {
        let mm = (LENGTH.0 * 1e3, LENGTH.1 * 1e3);
        for (field, b) in [
            ("bounds_mm.l1", self.bounds_mm.l1),
            ("bounds_mm.l2", self.bounds_mm.l2),
        ] {
            if !b.iter().all(|v| v.is_finite() && *v >= mm.0 && *v <= mm.1) {
                return Err(invalid(
                    field,
                    fmt_pair(b),
                    "bounds must be finite and lie in [0.1, 1e5] mm (the rig's length range)",
                ));
            }
            if b[0] >= b[1] {
                return Err(invalid(
                    field,
                    fmt_pair(b),
                    "the lower bound must be smaller than the upper bound",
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
                fmt_pair(self.reference_mm),
                "the reference crank length l1 (first) must be smaller than the rod length l2 (second) so that the crank can turn",
            ));
        }
        self.validate_penalty(ga)?;
        self.validate_population()?;
        ga.validate(2).map_err(short_values)?;
        ga.check_population_size(self.size(ga), "population (number of chromosomes)")
            .map_err(short_values)?;
        Ok(())
    }

    /// Chromosomes of the population (explicit ones, else `ga.population_size`).
    fn size(&self, ga: &GaOptions) -> usize {
        match &self.population {
            Population::Explicit { chromosomes_mm, .. } => chromosomes_mm.len(),
            Population::Random {} => ga.population_size,
        }
    }

    /// Every simulation whose |w_mid| exceeds its rod length is an error (numerical
    /// health), so an attainable eq. 7 error is below max l2 + reference l2 (RMS of a
    /// difference of two series bounded by those). `ga.penalty_cost` must exceed that
    /// bound, or a design that cannot be simulated would beat a real one.
    fn validate_penalty(&self, ga: &GaOptions) -> Result<(), ExperimentError> {
        let bound = (self.bounds_mm.l2[1] + self.reference_mm[1]) * 1e-3;
        let p = ga.penalty_cost;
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

    /// The two `[[design]]` tables of this form: l1 = `crank.length`, l2 = `rod.length`
    /// (SI, shown in mm), with the explicit chromosomes (clamped if so configured) as
    /// initial values and the 1 mm success tolerance.
    pub(crate) fn designs(&self) -> Vec<DesignSpec> {
        let b = [self.bounds_mm.l1, self.bounds_mm.l2];
        let initial: Vec<Vec<f64>> = match &self.population {
            Population::Explicit {
                chromosomes_mm,
                outside,
            } => (0..2)
                .map(|j| {
                    let (lo, hi) = (b[j][0] * 1e-3, b[j][1] * 1e-3);
                    chromosomes_mm
                        .iter()
                        .map(|c| match outside {
                            Outside::Clamp => (c[j] * 1e-3).clamp(lo, hi),
                            Outside::Error => c[j] * 1e-3,
                        })
                        .collect()
                })
                .collect(),
            Population::Random {} => vec![Vec::new(), Vec::new()],
        };
        ["crank.length", "rod.length"]
            .iter()
            .zip(initial)
            .enumerate()
            .map(|(j, (key, initial))| DesignSpec {
                key: key.to_string(),
                bounds: [b[j][0] * 1e-3, b[j][1] * 1e-3],
                reference: Some(self.reference_mm[j] * 1e-3),
                display_unit: Some("mm".into()),
                display_scale: Some(1000.0),
                tolerance: Some(PAPER_TOLERANCE_M),
                initial,
            })
            .collect()
    }

    /// The method of the paper form: its GA (sec. III), unless the file names another.
    pub(crate) fn optimizer(given: Option<OptimizerSpec>) -> OptimizerSpec {
        given.unwrap_or(OptimizerSpec {
            method: "ga-paper".into(),
            budget: None,
        })
    }
}

/// A GA option's value in short form (`1e-300`, not 300 digits).
pub(super) fn short_values(e: GaError) -> GaError {
    match e {
        GaError::InvalidOption { field, value, rule } => GaError::InvalidOption {
            field,
            value: value.parse::<f64>().map_or(value, fmt_num),
            rule,
        },
        other => other,
    }
}
