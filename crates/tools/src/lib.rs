//! robocal-tools: what uses a calibration, or plans one.
//!
//! ```text
//! Setup ──planning::plan──▶ PosePlan (poses.csv, plan.json)
//! Saved ──program::compensate──▶ Program (corrected joints of a whole program)
//! Saved ──exports::export──▶ DH table, joint origins, UR kinematics
//! Setup + identified model ──exports::of_run──▶ calibrated URDF and the run's exports
//! ```
//!
//! [`planning`] chooses the poses to measure for the calibration a
//! configuration describes; [`program`] corrects the joint commands of a
//! program with a saved calibration; [`exports`] writes a calibration in the
//! forms other tools read, each file read back and checked first. This is
//! the top layer of the library: nothing below it names it.

pub mod error;
pub mod exports;
pub mod fk;
pub mod planning;
pub mod program;

pub use error::{ExportFailure, ProgramError};
pub use planning::{PlanError, PlanProblem};
