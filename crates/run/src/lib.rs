//! robocal-run: a set-up executed and judged.
//!
//! ```text
//! Setup ──execute──▶ Outcome ──judge──▶ Problems (poor or not)
//!        (measure,              findings: the set-up's, parameters kept
//!         identify,             nominal or standing for a group, weak ones,
//!         validate,             signs of overfitting)
//!         compensate targets)
//! ```
//!
//! [`measure`] simulates a campaign or takes a file's rows (the true robot
//! kept beside the data, never inside it); [`execute()`] runs identification
//! (robocal-solver's calibrator), validation ([`validation`]), the
//! equivalent truth of simulations ([`truth`]), the prediction of the
//! validation error ([`stats`]) and the compensation of the configured
//! targets ([`targets`]); [`judge`] says whether the calibration is poor and
//! what is worth a word. [`campaign`] writes a simulated campaign as a
//! measurement file. Nothing here writes a file or prints: a front end
//! decides what to keep.
//!
//! This layer uses the set-up and the solver; it never names the report,
//! the saved calibration's writer or the tools that use a calibration.

pub mod campaign;
pub mod error;
pub mod execute;
pub mod judge;
pub mod measure;
pub mod stats;
pub mod targets;
pub mod truth;
pub mod validation;

use robocal_common::{Finding, Problem};
use robocal_config::Setup;
use robocal_solver::progress::Progress;

pub use error::RunError;
pub use execute::{execute, Outcome, Timing};

/// A run executed and judged.
#[derive(Clone, Debug)]
pub struct Judged {
    /// What it computed.
    pub outcome: Outcome,
    /// Why the calibration is poor (empty when it is good).
    pub problems: Vec<Problem>,
    /// What the run noticed, the set-up's findings first.
    pub findings: Vec<Finding>,
}

/// Executes and judges `setup`.
pub fn run(setup: &Setup, progress: &dyn Progress) -> Result<Judged, RunError> {
    let outcome = execute(setup, progress)?;
    let problems = judge::judge(setup, &outcome);
    let findings = judge::findings(setup, &outcome);
    Ok(Judged {
        outcome,
        problems,
        findings,
    })
}

#[cfg(test)]
mod fixture;
