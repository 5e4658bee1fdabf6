//! Why a saved calibration cannot be used: every variant names the file and,
//! within it, the key to blame.

use std::path::PathBuf;

use robocal_common::InputError;
use robocal_model::tables::TableError;
use robocal_model::ModelError;
use robocal_solver::UnknownId;

use crate::records::NotRigid;

/// What is wrong at a key of a saved calibration.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Problem {
    /// A part that reports of earlier robocal versions lack.
    #[error("absent: the report was written by robocal {version}, before the calibration was saved in it; run `robocal run` again")]
    Absent {
        /// The version that wrote it.
        version: String,
    },
    /// A DH table that is not a model.
    #[error(transparent)]
    Table(#[from] TableError),
    /// A transform that is not rigid.
    #[error(transparent)]
    NotRigid(#[from] NotRigid),
    /// Models whose joints are not the chain's.
    #[error("the models' joints ({}; {}) are not the chain's ({})", nominal.join(", "), calibrated.join(", "), chain.join(", "))]
    ModelJoints {
        /// The nominal model's joints.
        nominal: Vec<String>,
        /// The calibrated model's joints.
        calibrated: Vec<String>,
        /// The chain's.
        chain: Vec<String>,
    },
    /// Frames with another number of markers than the nominal ones, or none.
    #[error("expected as many markers as models.nominal_frames, and at least one")]
    Markers,
    /// A covariance that is not square with one row and column per id.
    #[error("not {ids} × {ids}, one row and column per id")]
    Shape {
        /// The ids.
        ids: usize,
    },
    /// A row whose joint kind is not its URDF joint's.
    #[error("joint '{joint}': the row's kind is not its URDF joint's ({urdf})")]
    KindDiffers {
        /// The joint.
        joint: String,
        /// The URDF joint's type.
        urdf: String,
    },
    /// A number that is not finite.
    #[error("holds a number that is not finite")]
    NotFinite,
    /// A negative variance.
    #[error("the variance of {id} is negative")]
    NegativeVariance {
        /// Its parameter.
        id: String,
    },
    /// An asymmetric covariance.
    #[error("not symmetric: ({a}, {b}) is {ab} but ({b}, {a}) is {ba}")]
    NotSymmetric {
        /// One parameter.
        a: String,
        /// The other.
        b: String,
        /// Entry (a, b).
        ab: f64,
        /// Entry (b, a).
        ba: f64,
    },
    /// An id given twice.
    #[error("{id} appears twice")]
    Twice {
        /// The id.
        id: String,
    },
    /// An id that names no unknown of the model.
    #[error(transparent)]
    UnknownId(#[from] UnknownId),
    /// A marker the frames do not have.
    #[error("{id} names a marker the frames do not have")]
    NoSuchMarker {
        /// The id.
        id: String,
    },
    /// Units that are not the parameters'.
    #[error("the unit of {id} is {found}, but the parameter is in {expected}")]
    WrongUnit {
        /// The parameter.
        id: String,
        /// The unit written.
        found: &'static str,
        /// Its unit.
        expected: &'static str,
    },
    /// URDF joints that are not a chain.
    #[error(transparent)]
    Chain(#[from] ModelError),
    /// URDF joints whose chain moves other joints than the chain's.
    #[error("the joints' chain moves {}, not {}", found.join(", "), expected.join(", "))]
    ChainMoves {
        /// What the joints move.
        found: Vec<String>,
        /// The chain's joints.
        expected: Vec<String>,
    },
    /// A covariance with a negative eigenvalue: no variance can be negative
    /// in any direction.
    #[error("not positive semi-definite: its correlation matrix has the eigenvalue {eigenvalue:.3e} (below −{tolerance:e}), mostly along {id}")]
    NotPositiveSemiDefinite {
        /// The most negative eigenvalue of the correlation matrix.
        eigenvalue: f64,
        /// The tolerance it is held to.
        tolerance: f64,
        /// The id with the largest weight in its eigenvector.
        id: String,
    },
    /// A joint's limits reversed.
    #[error("joint '{joint}': lower limit {lower} is above upper limit {upper}")]
    LimitsReversed {
        /// The joint.
        joint: String,
        /// Its lower limit.
        lower: f64,
        /// Its upper limit.
        upper: f64,
    },
    /// The models' limits of a joint are not its URDF joint's.
    #[error("joint '{joint}': the model's limits [{}] {unit} are not its URDF joint's [{}] {unit} (chain.urdf_joints)", range(*model), range(*urdf))]
    LimitsDiffer {
        /// The joint.
        joint: String,
        /// `rad` or `m`.
        unit: &'static str,
        /// (lower, upper) in the model.
        model: (Option<f64>, Option<f64>),
        /// (lower, upper) in chain.urdf_joints.
        urdf: (Option<f64>, Option<f64>),
    },
    /// Keys this release does not know.
    #[error("unknown key(s) {}: written by another release of robocal, or edited by hand", keys.join(", "))]
    UnknownKeys {
        /// The keys, as paths (`models.extra`).
        keys: Vec<String>,
    },
    /// A layout version that is not a version.
    #[error("is {0}: versions start at 1")]
    Version(u32),
}

/// "lower, upper" of optional limits ("none" for a missing one).
fn range((lower, upper): (Option<f64>, Option<f64>)) -> String {
    let one = |v: Option<f64>| v.map_or("none".to_string(), |v| v.to_string());
    format!("{}, {}", one(lower), one(upper))
}

/// Why a saved calibration cannot be used.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SavedError {
    /// The file could not be read.
    #[error(transparent)]
    Input(#[from] InputError),
    /// Neither calibration.json nor report.json in a folder.
    #[error("{}: no calibration.json (nor report.json) in this folder: is it a robocal run's output folder?", dir.display())]
    Empty {
        /// The folder.
        dir: PathBuf,
    },
    /// Not JSON, or not the layout of a saved calibration.
    #[error("{}: line {}: not a robocal calibration.json or report.json: {cause}", path.display(), cause.line())]
    NotJson {
        /// The file.
        path: PathBuf,
        /// The JSON parser's explanation.
        cause: serde_json::Error,
    },
    /// A layout version this robocal does not know.
    #[error("{}: schema_version {version}: written by a later robocal, whose layout this one (robocal {}, layout {supported}) cannot read; use that robocal, or run the calibration again with this one", path.display(), env!("CARGO_PKG_VERSION"))]
    Newer {
        /// The file.
        path: PathBuf,
        /// Its version.
        version: u32,
        /// The version this robocal reads.
        supported: u32,
    },
    /// A value that cannot be used.
    #[error("{}: {key}: {problem}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The key, e.g. `covariance.matrix`.
        key: String,
        /// What is wrong there.
        problem: Box<Problem>,
    },
    /// A report.json beside a calibration.json that is not a report.
    #[error("{}: not a robocal report.json (line {}: {cause}), beside {}, which it should restate: remove or restore it", report.display(), cause.line(), calibration.display())]
    DamagedReport {
        /// The report.
        report: PathBuf,
        /// The calibration it sits beside.
        calibration: PathBuf,
        /// The JSON parser's explanation.
        cause: serde_json::Error,
    },
    /// The folder could not be locked for reading (another robocal process
    /// holds it, or its interrupted write could not be completed).
    #[error("cannot read the calibration in {}: {cause}", dir.display())]
    Folder {
        /// The folder.
        dir: PathBuf,
        /// Why.
        cause: robocal_outputs::Error,
    },
    /// A report.json that says otherwise than the calibration.json beside it.
    #[error("{} disagrees with {} at `{key}`: they are not from the same run; remove the one that does not belong, or run the calibration again", report.display(), calibration.display())]
    Disagree {
        /// The report.
        report: PathBuf,
        /// The calibration.
        calibration: PathBuf,
        /// The first key where they differ.
        key: &'static str,
    },
}

impl SavedError {
    /// The operating system's reason when the file could not be read.
    pub fn io_error_kind(&self) -> Option<std::io::ErrorKind> {
        match self {
            SavedError::Input(e) => e.io_error_kind(),
            _ => None,
        }
    }
}
