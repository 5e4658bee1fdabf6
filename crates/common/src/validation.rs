//! The kinds of validation a run reports (robocal-run validates; the report
//! and its renderings name the kind).

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Which validation produced the held-out errors.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ValidationKind {
    /// Fresh noise-free poses of the true robot (simulations).
    Simulated,
    /// Leave-one-out cross-validation.
    Loo,
    /// K-fold cross-validation.
    Kfold,
    /// A held-out fraction of the poses.
    Holdout,
    /// A separate measurement file.
    File,
}

impl ValidationKind {
    /// `simulated`, `loo`, `kfold`, `holdout` or `file`, as in the report.
    pub fn as_str(self) -> &'static str {
        match self {
            ValidationKind::Simulated => "simulated",
            ValidationKind::Loo => "loo",
            ValidationKind::Kfold => "kfold",
            ValidationKind::Holdout => "holdout",
            ValidationKind::File => "file",
        }
    }

    /// Whether the held-out poses are the fitted ones, each predicted by a
    /// fit without it (cross-validation).
    pub fn is_cross_validation(self) -> bool {
        matches!(
            self,
            ValidationKind::Loo | ValidationKind::Kfold | ValidationKind::Holdout
        )
    }
}
