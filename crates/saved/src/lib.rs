//! robocal-saved: a calibration saved on its own (calibration.json), the
//! file every tool that uses a finished calibration starts from.
//!
//! ```text
//! run ──▶ report (robocal-report builds it) ──▶ calibration.json ──▶ Saved::read ──┬──▶ compensation of programs
//!                                                                                 ├──▶ exports
//!                                                                                 ├──▶ a prior mean
//!                                                                                 └──▶ Python
//! ```
//!
//! [`mod@file`] defines the layout ([`CalibrationFile`], versioned by
//! [`SCHEMA_VERSION`]); [`records`] the parts report.json shares with it
//! under the same names; [`read`] reads it back with every check a
//! calibration's own inputs got ([`Saved`]).

pub mod error;
pub mod file;
#[doc(hidden)]
pub mod fixtures;
pub mod read;
pub mod records;

pub use error::SavedError;
pub use file::{CalibrationFile, SCHEMA_VERSION};
pub use read::Saved;
