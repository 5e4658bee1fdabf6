//! robocal-pipeline: a whole calibration as a library.
//!
//! The stages are types, each taking the previous one:
//!
//! ```text
//! ConfigFile::read ──▶ RunPlan::new ──▶ execute ──▶ judge ──▶ Report::new
//!   (YAML schema)      (checked, SI,     (measure, fit,   (quality     (typed, Serialize;
//!                       files read)       validate,        problems)    summary::render,
//!                                         compensate,                   residuals::csv)
//!                                         export)
//! ```
//!
//! [`calibrate`] runs them all. No stage writes a file: a front end (the
//! `robocal` command, a Python binding, a test) decides what to write.
//!
//! A report is also the saved calibration that later work starts from:
//!
//! ```text
//! report.json ──▶ saved::Saved::read ──┬──▶ program::compensate (targets, trajectories → corrected rows)
//!                                      └──▶ exports::export (dh, joint-origins, ur-kinematics)
//! ```
//!
//! ```no_run
//! use robocal_pipeline::{calibrate, Silent};
//! let run = calibrate(std::path::Path::new("configs/puma.yaml"), &Silent)?;
//! println!("{}", run.report.to_json());
//! assert!(!run.report.quality.poor);
//! # Ok::<(), robocal_pipeline::Error>(())
//! ```

pub mod campaign;
pub mod compensation;
pub mod config;
pub mod configurations;
pub mod error;
pub mod execute;
pub mod exports;
pub mod html;
pub mod inputs;
pub mod limits;
pub mod measured;
pub mod notes;
pub mod params;
pub mod plan;
pub mod planning;
pub mod program;
pub mod quality;
pub mod report;
pub mod residuals;
mod resolve;
pub mod saved;
pub mod sources;
pub mod stats;
pub mod summary;
mod svg;
pub mod truth;
pub mod units;
pub mod validation;

use std::path::Path;

pub use error::Error;
pub use execute::{execute, Outcome};
pub use plan::{ConfigFile, RunPlan};
pub use quality::{judge, Problem};
pub use report::Report;
pub use robocal_solver::progress::{Progress, Silent};

/// The column names of a CSV text (for estimates made before the rows are read).
fn csv_header(text: &str) -> Result<Vec<String>, robocal_solver::TableError> {
    robocal_solver::csv::Table::new(text).map(|t| t.header().to_vec())
}

/// A finished run: the plan, what it computed, the verdict and the report.
#[derive(Clone, Debug)]
pub struct Run {
    /// The plan.
    pub plan: RunPlan,
    /// What it computed.
    pub outcome: Outcome,
    /// Why the calibration is poor (empty when it is good).
    pub problems: Vec<Problem>,
    /// The report.
    pub report: Report,
}

impl Run {
    /// residuals.csv's text.
    pub fn residuals_csv(&self) -> String {
        residuals::csv(&residuals::rows(&self.plan, &self.outcome))
    }
}

/// Executes, judges and reports a plan.
pub fn run_plan(plan: RunPlan, progress: &dyn Progress) -> Result<Run, Error> {
    let outcome = execute(&plan, progress)?;
    let problems = judge(&plan, &outcome);
    let report = Report::new(&plan, &outcome, &problems);
    Ok(Run {
        plan,
        outcome,
        problems,
        report,
    })
}

/// The whole calibration a configuration file describes.
pub fn calibrate(config: &Path, progress: &dyn Progress) -> Result<Run, Error> {
    run_plan(RunPlan::new(ConfigFile::read(config)?)?, progress)
}
