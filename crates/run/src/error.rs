//! Why a run could not finish: identification the data cannot support, a
//! compensation target no configuration reaches, folds too small for
//! their fits.

use std::path::PathBuf;

use robocal_solver::compensate::{CompensatorError, IkError};
use robocal_solver::IdentifyError;

/// Everything that can stop a run once its set-up is made.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RunError {
    /// Identification could not be done.
    #[error("{}: {}{cause}", path.display(), if cause.is_bad_request() { "" } else { "calibration failed: " })]
    Identify {
        /// The configuration file.
        path: PathBuf,
        /// Why.
        cause: IdentifyError,
    },
    /// Cross-validation folds that leave each fit too few poses.
    #[error("{}: {key}: {folds} fold(s) of {poses} poses leave each fit too few: {cause}", path.display())]
    Folds {
        /// The configuration file.
        path: PathBuf,
        /// The validation key.
        key: &'static str,
        /// The folds.
        folds: usize,
        /// The poses.
        poses: usize,
        /// The fit's complaint.
        cause: IdentifyError,
    },
    /// A compensation target that no configuration reaches.
    #[error(
        "{}: compensation target ({:.3}, {:.3}, {:.3}) mm: {cause}",
        path.display(), target_m[0] * 1e3, target_m[1] * 1e3, target_m[2] * 1e3
    )]
    Unreachable {
        /// The configuration file.
        path: PathBuf,
        /// The target position, m.
        target_m: [f64; 3],
        /// Why.
        cause: IkError,
    },
    /// Compensation settings the calibration cannot honour.
    #[error(transparent)]
    Compensator(#[from] CompensatorError),
}

impl RunError {
    /// Whether the input is to blame (a setting to fix), rather than data
    /// that cannot support the calibration asked for.
    pub fn is_bad_input(&self) -> bool {
        match self {
            RunError::Identify { cause, .. } => cause.is_bad_request(),
            RunError::Unreachable { .. } => false,
            RunError::Folds { .. } | RunError::Compensator(_) => true,
        }
    }
}
