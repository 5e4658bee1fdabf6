//! robocal-report: a run's account, in every form a person or a program
//! reads.
//!
//! ```text
//! Setup + Judged ──Report::new──▶ Report ──▶ report.json (serde; schemas/report.schema.json)
//!                                    ├──▶ summary::render (text, mm and mrad)
//!                                    └──▶ html::render (report.html, with the residuals)
//! Setup + Judged ──calibration_file──▶ CalibrationFile ──▶ calibration.json (robocal-saved)
//! Setup + Outcome ──residuals::rows──▶ residuals.csv
//! ```
//!
//! The renderings read the [`Report`] alone, so that a report read back
//! from report.json renders the same; where a finding goes and how it is
//! marked comes from its severity. This layer never names the tools that
//! use a finished calibration.

pub mod again;
pub mod calibration;
pub mod html;
pub mod report;
pub mod residuals;
pub mod summary;
mod svg;

pub use calibration::calibration_file;
pub use report::Report;

#[cfg(test)]
mod fixture;
