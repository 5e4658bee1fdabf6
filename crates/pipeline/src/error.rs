//! Why a run could not be done. Every variant names the file and, where
//! there is one, the configuration key, line, joint, parameter or target;
//! [`Error::is_bad_input`] tells bad input (the files or settings) from a
//! calibration the data cannot support.

use std::path::{Path, PathBuf};

use robocal_model::export::ExportError;
use robocal_model::ModelError;
use robocal_solver::compensate::IkError;
use robocal_solver::measurement_file::MeasurementFileError;
use robocal_solver::IdentifyError;

/// Everything that can stop a run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A file could not be read.
    #[error("{}cannot read {}: {cause}", named_by(by), path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The configuration file and key that name it, if any.
        by: Option<String>,
        /// The operating system's reason.
        cause: std::io::Error,
    },
    /// A file is larger than robocal accepts for its kind.
    #[error("{}: larger than the {limit} bytes accepted for this kind of file", path.display())]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// The accepted maximum, bytes.
        limit: u64,
    },
    /// A text file that is not UTF-8.
    #[error("{} line {line}: not UTF-8 text", path.display())]
    NotUtf8 {
        /// The file.
        path: PathBuf,
        /// Line of the first offending byte.
        line: usize,
    },
    /// The configuration is not YAML, or does not follow the schema.
    #[error("{}: {cause}", path.display())]
    Yaml {
        /// The configuration file.
        path: PathBuf,
        /// The parser's explanation: key, line and column.
        cause: serde_yaml::Error,
    },
    /// A configuration nested deeper than any real one.
    #[error("{} line {line}: nested {depth} levels deep, deeper than the {} a configuration may be", path.display(), crate::config::MAX_DEPTH)]
    TooDeep {
        /// The configuration file.
        path: PathBuf,
        /// Where the limit was passed.
        line: usize,
        /// How deep it was there.
        depth: usize,
    },
    /// A run that would need more memory or time than robocal allows.
    #[error("{}: {what}: {estimate}, more than the {limit} robocal allows; {advice}", path.display())]
    Resources {
        /// The configuration file.
        path: PathBuf,
        /// What is too large.
        what: String,
        /// The estimate, with its unit.
        estimate: String,
        /// The limit, with its unit.
        limit: String,
        /// What to do instead.
        advice: String,
    },
    /// A configuration value that cannot be used.
    #[error("{}: {key}: {message}", path.display())]
    Invalid {
        /// The configuration file.
        path: PathBuf,
        /// The key, e.g. `measurements.noise.position`.
        key: String,
        /// What is wrong with it.
        message: String,
    },
    /// The robot description is unusable.
    #[error("{}: {cause}", path.display())]
    Urdf {
        /// The URDF file.
        path: PathBuf,
        /// What is wrong, and where.
        cause: ModelError,
    },
    /// A measurement file is malformed.
    #[error("{}: {cause}", path.display())]
    Measurements {
        /// The measurement file.
        path: PathBuf,
        /// What is wrong, and where.
        cause: MeasurementFileError,
    },
    /// A pose plan that cannot be made.
    #[error("{}: plan: {message}", path.display())]
    Plan {
        /// The configuration file.
        path: PathBuf,
        /// Why.
        message: String,
    },
    /// Measurements that contradict the robot or the configuration (units,
    /// joint limits).
    #[error("{}{message}", located(path, *line))]
    Data {
        /// The measurement file.
        path: PathBuf,
        /// The line, if one is to blame.
        line: Option<usize>,
        /// What is wrong.
        message: String,
    },
    /// Identification could not be done.
    #[error("{}: {}{cause}", path.display(), if cause.is_bad_request() { "" } else { "calibration failed: " })]
    Identify {
        /// The configuration file.
        path: PathBuf,
        /// Why.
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
    /// A compensator the calibration cannot make (a marker it lacks, joints
    /// that are not its own).
    #[error(transparent)]
    Compensator(#[from] robocal_solver::compensate::CompensatorError),
    /// A compensation setting that the calibration cannot honour.
    #[error("{setting}: {message}")]
    Setting {
        /// The setting (`joints`, `seed joints`, `controlled frame`).
        setting: &'static str,
        /// What is wrong.
        message: String,
    },
    /// A saved report that cannot be used.
    #[error("{}: {key}: {message}", path.display())]
    Saved {
        /// The report file.
        path: PathBuf,
        /// The key (or line) to blame.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// The identified model cannot be written into the URDF.
    #[error("{}: {cause}", path.display())]
    Export {
        /// The URDF file.
        path: PathBuf,
        /// Why.
        cause: ExportError,
    },
}

fn named_by(by: &Option<String>) -> String {
    by.as_ref().map(|b| format!("{b}: ")).unwrap_or_default()
}

fn located(path: &Path, line: Option<usize>) -> String {
    match line {
        Some(l) => format!("{} line {l}: ", path.display()),
        None => format!("{}: ", path.display()),
    }
}

impl Error {
    /// Whether the input is to blame (a file or setting to fix), rather than
    /// data that cannot support the calibration asked for.
    pub fn is_bad_input(&self) -> bool {
        match self {
            Error::Identify { cause, .. } => cause.is_bad_request(),
            Error::Unreachable { .. } | Error::Export { .. } => false,
            _ => true,
        }
    }

    /// The operating system's reason when a file could not be read.
    pub fn io_error_kind(&self) -> Option<std::io::ErrorKind> {
        match self {
            Error::Read { cause, .. } => Some(cause.kind()),
            Error::Urdf {
                cause: ModelError::Io { source, .. },
                ..
            } => Some(source.kind()),
            _ => None,
        }
    }

    /// A configuration error at `key`.
    pub(crate) fn invalid(path: &Path, key: &str, message: impl Into<String>) -> Error {
        Error::Invalid {
            path: path.to_path_buf(),
            key: key.to_string(),
            message: message.into(),
        }
    }
}
