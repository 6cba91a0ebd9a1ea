//! Scenario metadata: the `[meta]` table of an experiment file says what the
//! report needs to know about the scenario (the paper figures it reproduces, the table of
//! its initial population, its family, paper scenario or variant, and the two factors the
//! paper varies: population size and generations). No code reads meaning from a
//! scenario's name; a new scenario is a new file with its own `[meta]`.

use crate::experiment::{invalid, Experiment, ExperimentError};
use serde::{Deserialize, Serialize};

/// Paper scenario (sec. IV, V) or a variant of one (ours).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    Paper,
    Variant,
}

/// The search interval family (paper eq. 8), in report order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Family {
    /// l1 in [45, 55] mm, l2 in [345, 355] mm (sec. IV, Table I).
    Reduced,
    /// l1 in [20, 80] mm, l2 in [300, 400] mm (sec. V.B, Table II header).
    Enlarged,
    /// l1 in [30, 80] mm (sec. V, V.A), our variant of the enlarged scenarios.
    Enlarged30,
}

impl Family {
    /// The family's name as written in experiment files ("enlarged30").
    pub(crate) fn name(self) -> &'static str {
        match self {
            Family::Reduced => "reduced",
            Family::Enlarged => "enlarged",
            Family::Enlarged30 => "enlarged30",
        }
    }
}

/// What a paper figure shows of the scenario.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Shows {
    /// Error evolution over the generations (Figs. 5, 7, 9-14).
    Error,
    /// Response after the GA against the target (Figs. 6, 8).
    Response,
    /// Responses of several scenarios in one figure (Fig. 15).
    Responses,
}

/// One paper figure the scenario reproduces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PaperFigure {
    pub number: u32,
    pub shows: Shows,
}

/// The `[meta]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Meta {
    pub kind: Kind,
    pub family: Family,
    /// The paper table of the initial population, e.g. "Table I".
    pub table: String,
    /// What the scenario varies: number of chromosomes (must equal the population's).
    pub population_size: usize,
    /// What the scenario varies: generations (must equal `ga.generations`).
    pub generations: usize,
    /// The paper figures it reproduces (none for a variant).
    #[serde(default)]
    pub figures: Vec<PaperFigure>,
    /// The paper itself calls its result inaccurate (sec. V.A on Fig. 12).
    #[serde(default)]
    pub paper_calls_inaccurate: bool,
}

impl Meta {
    /// "10x50": population size x generations, as in file names and legends.
    pub(crate) fn size(&self) -> String {
        format!("{}x{}", self.population_size, self.generations)
    }

    /// The order of the report: paper scenarios first, then by family, population size,
    /// generations.
    pub(crate) fn order_key(&self) -> (Kind, Family, usize, usize) {
        (
            self.kind,
            self.family,
            self.population_size,
            self.generations,
        )
    }

    /// Check the metadata against the experiment it describes (before any budget cap).
    pub(crate) fn check(&self, exp: &Experiment) -> Result<(), ExperimentError> {
        let chromosomes = exp.population_size();
        if self.population_size != chromosomes {
            return Err(invalid(
                "meta.population_size",
                self.population_size,
                &format!("must equal the population's {chromosomes} chromosomes"),
            ));
        }
        if self.generations != exp.ga.generations {
            return Err(invalid(
                "meta.generations",
                self.generations,
                &format!("must equal ga.generations = {}", exp.ga.generations),
            ));
        }
        if self.table.trim().is_empty() {
            return Err(invalid("meta.table", "\"\"", "must name a paper table"));
        }
        for (i, f) in self.figures.iter().enumerate() {
            if f.number == 0 || self.figures[..i].iter().any(|g| g == f) {
                return Err(invalid(
                    &format!("meta.figures[{i}].number"),
                    f.number,
                    "must be a positive figure number, listed once per kind",
                ));
            }
        }
        if self.kind == Kind::Variant && !self.figures.is_empty() {
            return Err(invalid(
                "meta.figures",
                format!("[{} figures]", self.figures.len()),
                "a variant reproduces no paper figure",
            ));
        }
        Ok(())
    }
}

/// The metadata of `exp`, required (`reproduce` needs every scenario's `[meta]`).
pub(crate) fn required(exp: &Experiment) -> Result<&Meta, ExperimentError> {
    let meta = exp.meta.as_ref().ok_or_else(|| {
        invalid(
            "meta",
            "(missing)",
            "reproduce needs a [meta] table in every experiment file",
        )
    })?;
    meta.check(exp)?;
    Ok(meta)
}
