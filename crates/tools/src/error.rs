//! Why the compensation of a program or an export could not be done (pose
//! planning's own errors are in [`crate::planning`]). Each names the file
//! and what is wrong there.

use std::path::PathBuf;

use robocal_common::InputError;
use robocal_model::export::ExportError;
use robocal_solver::compensate::CompensatorError;
use robocal_solver::TableError;

/// Why a program cannot be compensated.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ProgramError {
    /// The program could not be read.
    #[error(transparent)]
    Input(#[from] InputError),
    /// The program is not a CSV table.
    #[error("{}: {cause}", path.display())]
    Table {
        /// The program.
        path: PathBuf,
        /// The CSV reader's explanation.
        cause: TableError,
    },
    /// A header robocal cannot use.
    #[error("{} line 1: {problem}", path.display())]
    Columns {
        /// The program.
        path: PathBuf,
        /// What is wrong with the columns.
        problem: Box<ColumnProblem>,
    },
    /// More rows than a program may have.
    #[error("{}: more than {max} rows: split the program into parts of at most {max} rows", path.display())]
    TooManyRows {
        /// The program.
        path: PathBuf,
        /// The most.
        max: usize,
    },
    /// A program whose compensation would need more memory than allowed.
    #[error("{}: {lines} lines of {columns} columns would need about {:.2} GiB to compensate (at most {:.2} GiB): split the program into parts", path.display(), *bytes as f64 / (1u64 << 30) as f64, *limit as f64 / (1u64 << 30) as f64)]
    Memory {
        /// The program.
        path: PathBuf,
        /// Its lines.
        lines: usize,
        /// Its columns.
        columns: usize,
        /// The estimate, bytes.
        bytes: u64,
        /// The limit, bytes.
        limit: u64,
    },
    /// A compensation setting the calibration cannot honour.
    #[error("{setting}: {problem}")]
    Setting {
        /// The setting (`joints`, `seed joints`).
        setting: &'static str,
        /// What is wrong with it.
        problem: Box<SettingProblem>,
    },
    /// A compensator the calibration cannot make.
    #[error(transparent)]
    Compensator(#[from] CompensatorError),
}

impl ProgramError {
    /// Whether the input is to blame: always, for a program.
    pub fn is_bad_input(&self) -> bool {
        true
    }
}

/// What is wrong with a program's columns.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ColumnProblem {
    /// A column group given in part.
    #[error("{what} needs the columns {}; missing: {}", columns.join(","), missing.join(","))]
    Partial {
        /// What the group gives.
        what: &'static str,
        /// Its columns.
        columns: Vec<String>,
        /// Those missing.
        missing: Vec<String>,
    },
    /// Targets without positions.
    #[error("a targets file needs the columns x,y,z (m); the header is {header}")]
    NoPosition {
        /// The header.
        header: String,
    },
    /// Orientations for a position calibration.
    #[error("columns qw,qx,qy,qz give orientations, but the calibration in {} measured positions only, so it knows nothing of orientation errors; remove them (targets are then positions)", calibration.display())]
    Orientation {
        /// The calibration's file.
        calibration: PathBuf,
    },
    /// A trajectory without every joint.
    #[error("a trajectory needs a column for every moving joint ({}); the header is {header}", joints.join(","))]
    NoJoints {
        /// The chain's joints.
        joints: Vec<String>,
        /// The header.
        header: String,
    },
    /// A column robocal compensate writes.
    #[error("column '{column}' is one that robocal compensate writes (a compensated file given as input?); remove it")]
    Result {
        /// The column.
        column: String,
    },
}

/// What is wrong with a compensation setting.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SettingProblem {
    /// A joint that is not the chain's.
    #[error("'{joint}' is not a moving joint of the calibrated chain ({})", chain.join(", "))]
    NotAJoint {
        /// The joint named.
        joint: String,
        /// The chain's joints.
        chain: Vec<String>,
    },
    /// Seed joints of another count than the chain's.
    #[error("{given} values given, but the chain has {joints} joints ({})", chain.join(", "))]
    Count {
        /// Values given.
        given: usize,
        /// The chain's joints.
        joints: usize,
        /// Their names.
        chain: Vec<String>,
    },
    /// A seed joint that is not finite.
    #[error("{joint} = {value} is not a finite number")]
    NotFinite {
        /// The joint.
        joint: String,
        /// The value.
        value: f64,
    },
}

/// An export, or the calibrated URDF, that cannot be written.
#[derive(Debug, thiserror::Error)]
#[error("{}: {}{cause}", path.display(), what.map(|w| format!("{w}: ")).unwrap_or_default())]
pub struct ExportFailure {
    /// The calibration's file, or the URDF.
    pub path: PathBuf,
    /// The export format that could not be written (none for the
    /// calibrated URDF).
    pub what: Option<robocal_common::Format>,
    /// Why.
    pub cause: ExportError,
}
