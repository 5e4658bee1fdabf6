//! Errors with the exit code they deserve.

/// Exit code of a calibration that could not be done.
pub const CALIBRATION_FAILED: u8 = 1;
/// Exit code of bad input.
pub const BAD_INPUT: u8 = 2;
/// Exit code of a poor calibration without `--allow-poor`.
pub const POOR: u8 = 3;

/// An error and its exit code.
#[derive(Debug)]
pub struct Failure {
    /// 1 (calibration failed), 2 (bad input) or 3 (poor calibration).
    pub code: u8,
    /// What went wrong.
    pub error: anyhow::Error,
}

impl Failure {
    /// Bad input: exit code 2.
    pub fn input(error: anyhow::Error) -> Failure {
        Failure {
            code: BAD_INPUT,
            error,
        }
    }
}

impl From<robocal_pipeline::Error> for Failure {
    fn from(e: robocal_pipeline::Error) -> Failure {
        Failure {
            code: if e.is_bad_input() {
                BAD_INPUT
            } else {
                CALIBRATION_FAILED
            },
            error: e.into(),
        }
    }
}

/// Each layer's error through the library's, which knows whether the input
/// is to blame.
macro_rules! through_pipeline {
    ($($t:ty),*) => {$(
        impl From<$t> for Failure {
            fn from(e: $t) -> Failure {
                robocal_pipeline::Error::from(e).into()
            }
        }
    )*};
}

through_pipeline!(
    robocal_pipeline::common::InputError,
    robocal_pipeline::config::ConfigError,
    robocal_pipeline::saved::SavedError,
    robocal_pipeline::run::RunError,
    robocal_pipeline::tools::PlanError,
    robocal_pipeline::tools::ProgramError,
    robocal_pipeline::tools::ExportFailure
);

/// Marks a result's error as bad input.
pub trait FailExt<T> {
    /// Error → [`Failure::input`].
    fn input(self) -> Result<T, Failure>;
}

impl<T, E: Into<anyhow::Error>> FailExt<T> for Result<T, E> {
    fn input(self) -> Result<T, Failure> {
        self.map_err(|e| Failure::input(e.into()))
    }
}
