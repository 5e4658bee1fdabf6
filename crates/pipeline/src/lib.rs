//! robocal-pipeline: a whole calibration as a library, the front door of
//! robocal's layers.
//!
//! The layers point one way, each using only those below it (the crates
//! are the guarantee: a layer cannot name one above it):
//!
//! ```text
//! robocal-model, robocal-solver            geometry; measurements, identification, compensation math
//!   └▶ robocal-common                      findings and verdicts, input files, names, formats
//!       └▶ robocal-saved                   calibration.json: its layout, read back with every check
//!           └▶ robocal-config              configuration: schema, units, checks ─▶ Setup
//!               └▶ robocal-run             measure, identify, validate, judge ─▶ Judged
//!                   └▶ robocal-report      report.json, summary, page, residuals; calibration.json built
//!                       └▶ robocal-tools   pose planning, compensation of programs, exports
//!                           └▶ robocal-pipeline (this crate): the whole calibration, one error type
//! ```
//!
//! [`calibrate`] runs a configuration file through them all: the set-up,
//! the run, its report and saved calibration, the calibrated URDF and the
//! exports the configuration asks for. No layer writes a file: a front end
//! (the `robocal` command, the Python package, a test) decides what to
//! write, and where.
//!
//! ```no_run
//! use robocal_pipeline::{calibrate, Silent};
//! let run = calibrate(std::path::Path::new("configs/puma.yaml"), &Silent)?;
//! println!("{}", run.report.to_json());
//! assert!(!run.report.quality.poor);
//! # Ok::<(), robocal_pipeline::Error>(())
//! ```
//!
//! A calibration saved by a run is what later work starts from:
//!
//! ```text
//! calibration.json ──▶ saved::Saved::read ──┬──▶ tools::program::compensate (targets, trajectories → corrected rows)
//!                                           ├──▶ tools::exports::export (dh, joint-origins, ur-kinematics)
//!                                           └──▶ a prior mean (parameters.prior.mean)
//! ```

use std::path::Path;

pub use robocal_common as common;
pub use robocal_config as config;
pub use robocal_report as report;
pub use robocal_run as run;
pub use robocal_saved as saved;
pub use robocal_solver::progress::{Progress, Silent};
pub use robocal_tools as tools;

pub use robocal_config::{ConfigFile, Setup};
pub use robocal_report::Report;
pub use robocal_run::{Judged, Outcome};
pub use robocal_saved::{CalibrationFile, Saved};

/// Everything that can stop a calibration or a tool, with whether the
/// input is to blame.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A file could not be read.
    #[error(transparent)]
    Input(#[from] robocal_common::InputError),
    /// The configuration cannot be run.
    #[error(transparent)]
    Config(#[from] robocal_config::ConfigError),
    /// A saved calibration cannot be used.
    #[error(transparent)]
    Saved(#[from] robocal_saved::SavedError),
    /// The run could not finish.
    #[error(transparent)]
    Run(#[from] robocal_run::RunError),
    /// Poses cannot be planned.
    #[error(transparent)]
    Plan(#[from] robocal_tools::PlanError),
    /// A program cannot be compensated.
    #[error(transparent)]
    Program(#[from] robocal_tools::ProgramError),
    /// An export, or the calibrated URDF, cannot be written.
    #[error(transparent)]
    Export(#[from] robocal_tools::ExportFailure),
}

impl Error {
    /// Whether the input is to blame (a file or setting to fix), rather than
    /// data that cannot support the calibration asked for.
    pub fn is_bad_input(&self) -> bool {
        match self {
            Error::Input(_) | Error::Config(_) | Error::Saved(_) => true,
            Error::Run(e) => e.is_bad_input(),
            Error::Plan(e) => e.is_bad_input(),
            Error::Program(e) => e.is_bad_input(),
            Error::Export(_) => false,
        }
    }

    /// The operating system's reason when a file could not be read.
    pub fn io_error_kind(&self) -> Option<std::io::ErrorKind> {
        match self {
            Error::Input(e) => e.io_error_kind(),
            Error::Config(e) => e.io_error_kind(),
            Error::Saved(e) => e.io_error_kind(),
            Error::Program(robocal_tools::ProgramError::Input(e)) => e.io_error_kind(),
            Error::Plan(robocal_tools::PlanError::Config(e)) => e.io_error_kind(),
            _ => None,
        }
    }
}

/// A finished calibration: the set-up, what the run computed and how it was
/// judged, the report, the saved calibration, the calibrated URDF and the
/// exports.
#[derive(Clone, Debug)]
pub struct Run {
    /// The set-up.
    pub setup: Setup,
    /// What the run computed.
    pub outcome: Outcome,
    /// Why the calibration is poor (empty when it is good).
    pub problems: Vec<robocal_common::Problem>,
    /// What the run noticed.
    pub findings: Vec<robocal_common::Finding>,
    /// The report.
    pub report: Report,
    /// The saved calibration.
    pub calibration: CalibrationFile,
    /// The calibrated URDF's text.
    pub calibrated_urdf: String,
    /// The exports `output.formats` asks for (files and findings).
    pub exports: robocal_tools::exports::Export,
    /// Wall-clock seconds of writing the calibrated URDF and the exports.
    pub export_s: f64,
}

impl Run {
    /// residuals.csv's text.
    pub fn residuals_csv(&self) -> String {
        let rows = robocal_report::residuals::rows(&self.setup, &self.outcome);
        robocal_report::residuals::csv(&rows)
    }
}

/// Runs, judges and reports a set-up, and writes (in memory) its
/// calibrated URDF and exports.
pub fn run_setup(setup: Setup, progress: &dyn Progress) -> Result<Run, Error> {
    let judged = robocal_run::run(&setup, progress)?;
    let report = Report::new(&setup, &judged);
    let calibration = robocal_report::calibration_file(&setup, &judged);
    let t = std::time::Instant::now();
    let written =
        robocal_tools::exports::of_run(&setup, &judged.outcome.fit.calibration.estimate.model)?;
    let export_s = t.elapsed().as_secs_f64();
    let Judged {
        outcome,
        problems,
        findings,
    } = judged;
    Ok(Run {
        setup,
        outcome,
        problems,
        findings,
        report,
        calibration,
        calibrated_urdf: written.calibrated_urdf,
        exports: written.export,
        export_s,
    })
}

/// The whole calibration a configuration file describes.
pub fn calibrate(config: &Path, progress: &dyn Progress) -> Result<Run, Error> {
    run_setup(Setup::new(ConfigFile::read(config)?)?, progress)
}
