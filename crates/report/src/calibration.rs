//! The saved calibration of a run (calibration.json, robocal-saved's
//! layout), made from the same parts as its report: one definition each.

use robocal_common::Verdict;
use robocal_config::setup::Validation;
use robocal_config::sources::Source;
use robocal_config::Setup;
use robocal_run::Judged;
use robocal_saved::records::InputFile;
use robocal_saved::{CalibrationFile, SCHEMA_VERSION};

use crate::report::build::{chain_report, covariance, inputs, marker_numbers, measurement, models};
use crate::report::VERSION;

/// The data files a run read, as the configuration names them, with
/// their sha256: measurements, simulated poses, validation file, the prior
/// mean's calibration.
fn data_files(setup: &Setup) -> Vec<InputFile> {
    let mut out = Vec::new();
    match &setup.source {
        Source::File(f) => out.push(InputFile {
            path: f.named.clone(),
            sha256: f.sha256.clone(),
        }),
        Source::Simulated(s) => out.extend(s.poses_file.as_ref().map(|f| InputFile {
            path: f.path.display().to_string(),
            sha256: f.sha256.clone(),
        })),
    }
    if let Some(Validation::File(f)) = &setup.validation {
        out.push(InputFile {
            path: f.named.clone(),
            sha256: f.sha256.clone(),
        });
    }
    if let Some(m) = &setup.prior_mean {
        out.push(InputFile {
            path: m.written.display().to_string(),
            sha256: m.sha256.clone(),
        });
    }
    out
}

/// The saved calibration of `setup` run and judged as `judged` (its
/// `outputs` are the front end's to fill in).
pub fn calibration_file(setup: &Setup, judged: &Judged) -> CalibrationFile {
    let outcome = &judged.outcome;
    let cal = &outcome.fit.calibration;
    let mut inputs = inputs(setup);
    inputs.data = data_files(setup);
    CalibrationFile {
        schema_version: SCHEMA_VERSION,
        robocal_version: VERSION.to_string(),
        inputs,
        robot: setup.robot.chain.robot.clone(),
        chain: chain_report(setup),
        measurement: measurement(setup),
        frames_estimated: setup.frames_estimated(),
        marker_numbers: marker_numbers(setup, cal.estimate.frames.markers.len()),
        models: models(setup, outcome),
        parameters: cal.parameters.iter().map(|p| p.detached()).collect(),
        covariance: covariance(cal),
        sigma_hat: cal.sigma_hat,
        quality: Verdict::of(&judged.problems),
        outputs: None,
    }
}
