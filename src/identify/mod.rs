//! Identification, the engine side: any numeric rig field as a design
//! variable, simulated or measured (CSV) targets with optional seeded noise, several
//! weighted responses, a bounded least-squares fit and Gauss-Newton uncertainty. It uses
//! `problem`, `mechanism`, `rig`, `io`, `rng` and `solve` (the LM iteration) and nothing
//! above them; what reads experiment files, runs `flexcrank synth` and writes the report
//! section is `experiment::file`, one layer up.
//!
//! - [`design`]: a design key resolved against a rig (any `f64` field by its dotted
//!   `--set` name, see `crate::rig::apply_override`);
//! - [`target`]: the target series (the rig at the reference values, or a CSV file),
//!   the noise model ([`NoiseSpec`]) and the output columns of `flexcrank simulate`;
//! - [`problem`]: [`Identification`], the one identification problem: the paper's eq. 7
//!   problem (l1, l2 from w_mid) and its generalisation to any design vector and
//!   responses;
//! - [`lsq`]: the bounded Levenberg-Marquardt fit, a loop over the crate's one LM
//!   iteration ([`crate::solve::lm::Descent`]) with central differences and no restarts;
//! - [`uncertainty`]: covariance s^2 (J^T J)^-1, standard errors, Student-t 95 %
//!   intervals, correlations, the bound-scaled condition number and cost profiles;
//! - [`mod@assess`]: whether a method's best design is a verified least-squares optimum
//!   (polish, projected gradient, bounds, residual level) before any interval is given;
//! - [`levels`]: the target's noise and signal scales those two judge costs by;
//! - [`count`]: a problem wrapper that counts simulations (the budgets);
//! - [`run`]: one fit of a built problem with its uncertainty and profiles;
//! - [`stats`]: the Student-t quantile of the intervals.

pub mod assess;
pub mod count;
pub mod design;
pub mod levels;
pub mod lsq;
pub mod problem;
pub mod run;
pub mod stats;
pub mod target;
pub mod uncertainty;

pub use assess::{assess, assess_identification, ActiveBound, AssessOptions, Assessment, Side};
pub use design::Design;
pub use levels::Levels;
pub use lsq::{LeastSquares, LmOptions, LmResult};
pub use problem::Identification;
pub use run::IdentifySummary;
pub use target::{NoiseSpec, Target};
pub use uncertainty::{ParameterEstimate, Profile, Uncertainty};

use crate::rig::RigError;
use thiserror::Error;

/// Bad identification input: names the field, the value and the rule (one line).
#[derive(Debug, Clone, Error, PartialEq)]
pub enum IdentifyError {
    #[error("{field} = {value}: {rule}")]
    Invalid {
        field: String,
        value: String,
        rule: String,
    },
    #[error("rig: {0}")]
    Rig(#[from] RigError),
}

pub(crate) fn invalid(field: &str, value: impl std::fmt::Display, rule: &str) -> IdentifyError {
    IdentifyError::Invalid {
        field: field.to_string(),
        value: value.to_string(),
        rule: rule.to_string(),
    }
}
