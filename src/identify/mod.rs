//! Identification as a user runs it (issue 12): any numeric rig field as a design
//! variable, simulated or measured (CSV) targets with optional seeded noise, several
//! weighted responses, a bounded least-squares fit and Gauss-Newton uncertainty.
//!
//! - [`spec`]: the `[[design]]` and `[target]` tables of an experiment file and their
//!   static checks;
//! - [`design`]: a design key resolved against a rig (any `f64` field by its dotted
//!   `--set` name, see [`crate::rig::apply_override`]);
//! - [`target`]: the target series (the rig at the reference values, or a CSV file),
//!   the noise model and the output columns of `flexcrank simulate`;
//! - [`problem`]: [`Identification`], the generalisation of the paper's eq. 7 problem
//!   ([`crate::problem::LengthIdentification`]) to any design vector and responses;
//! - [`lsq`]: the bounded Levenberg-Marquardt fit, a loop over the crate's one LM
//!   iteration ([`crate::solve::lm::Descent`]) with central differences and no restarts;
//! - [`uncertainty`]: covariance s^2 (J^T J)^-1, standard errors, Student-t 95 %
//!   intervals, correlations, the bound-scaled condition number and cost profiles;
//! - [`optimizer`]: the `[optimizer]` table and the one-match seam to the methods;
//! - [`studies`]: the model-form and noise studies of item 5 (for the report section);
//! - [`synth`]: `flexcrank synth` on an experiment with `[[design]]`/`[target]`/`[optimizer]`.

pub mod design;
pub mod figures;
pub mod lsq;
pub mod optimizer;
pub mod problem;
pub mod report;
pub mod run;
pub mod spec;
pub mod stats;
pub mod studies;
pub mod synth;
pub mod target;
pub mod uncertainty;

pub use design::Design;
pub use lsq::{LeastSquares, LmOptions, LmResult};
pub use optimizer::OptimizerSpec;
pub use problem::Identification;
pub use run::IdentifySummary;
pub use spec::{DesignSpec, NoiseSpec, TargetKind, TargetSpec};
pub use target::Target;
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

impl From<IdentifyError> for crate::experiment::ExperimentError {
    fn from(e: IdentifyError) -> Self {
        match e {
            IdentifyError::Invalid { field, value, rule } => {
                crate::experiment::ExperimentError::Invalid { field, value, rule }
            }
            IdentifyError::Rig(r) => crate::experiment::ExperimentError::Rig(r),
        }
    }
}
