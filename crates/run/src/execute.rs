//! Executing a set-up: measure (or read), fit, validate, compensate.
//!
//! One function, [`execute`], in the order the results depend on each
//! other; each step is a function of its own module, so a front end or a
//! test can also run one alone. Nothing here writes a file or prints: the
//! outcome is returned whole, and a front end decides what to keep.

use std::time::Instant;

use robocal_config::Setup;
use robocal_solver::calibrate::{Fit, ModelSelection};
use robocal_solver::progress::Progress;
use robocal_solver::{Estimate, IdentifyError, Observation};

use crate::error::RunError;
use crate::measure::{measure, Measured};
use crate::targets::{compensate_targets, Compensated};
use crate::validation::{validate, Validated};

/// Everything a run computed.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// The measurements.
    pub measured: Measured,
    /// The chosen fit, with its model-selection steps.
    pub fit: Fit,
    /// Nominal geometry with the frames fitted (or known): the "before".
    pub baseline: Estimate,
    /// Simulations: the equivalent truth of each estimated parameter, see
    /// [`crate::truth`].
    pub equivalent_truth: Option<std::collections::BTreeMap<robocal_solver::Unknown, f64>>,
    /// The configured validation, or a simulation's fresh poses.
    pub validation: Option<Validated>,
    /// The validation RMS (m) the covariance predicts
    /// ([`crate::stats::predicted_validation_rms`]; `None` without validation).
    pub predicted_validation_rms_m: Option<f64>,
    /// The same at the declared noise (m): a function of the poses alone.
    pub predicted_validation_rms_declared_m: Option<f64>,
    /// Pose data: the validation orientation RMS (rad) the covariance
    /// predicts ([`crate::stats::predicted_validation_orientation_rms`]).
    pub predicted_validation_orientation_rms_rad: Option<f64>,
    /// The compensated targets.
    pub compensation: Vec<Compensated>,
    /// Wall-clock time of each stage (not part of the report: it changes
    /// from run to run).
    pub timing: Timing,
}

/// Wall-clock seconds of the stages of [`execute`]; timing.json holds them.
/// Identification and the baseline run at the same time, and so do the
/// validation and the equivalent truth: their times overlap.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Timing {
    /// Simulating the campaign (0 for a file, read with the set-up).
    pub measure_s: f64,
    /// Identification: the start frames, the iterations, model selection.
    pub identify_s: f64,
    /// The uncalibrated reference (frames fitted on nominal geometry).
    pub baseline_s: f64,
    /// Validation (cross-validation refits, or predictions).
    pub validate_s: f64,
    /// The equivalent truth (simulations) and the predicted validation RMS.
    pub truth_s: f64,
    /// Compensation of the configured targets.
    pub compensate_s: f64,
}

impl Outcome {
    /// The poses of the final fit (all of them, or the newest batch, unless
    /// the iterations stopped early): what its statistics describe.
    pub fn fitted(&self) -> std::borrow::Cow<'_, [Observation]> {
        self.fit.calibration.fitted_poses(&self.measured.batches)
    }
}

fn identify_error(setup: &Setup) -> impl Fn(IdentifyError) -> RunError + '_ {
    |cause| RunError::Identify {
        path: setup.config_path.clone(),
        cause,
    }
}

/// `f`'s result and its wall-clock time, s.
fn timed<T>(f: impl FnOnce() -> T) -> (T, f64) {
    let t = Instant::now();
    (f(), t.elapsed().as_secs_f64())
}

/// Measures (or reads), identifies, validates and compensates.
pub fn execute(setup: &Setup, progress: &dyn Progress) -> Result<Outcome, RunError> {
    let simulated = setup.simulation().is_some();
    if simulated {
        progress.begin("simulating the campaign", None);
    }
    let mut timing = Timing::default();
    let mut clock = Instant::now();
    let mut lap = || {
        let now = Instant::now();
        let s = (now - clock).as_secs_f64();
        clock = now;
        s
    };
    let measured = measure(setup);
    if simulated {
        progress.end();
    }
    timing.measure_s = lap();
    // Model selection reports its own steps; a single fit is one task.
    let single = setup.calibrator.selection == ModelSelection::None;
    if single {
        progress.begin("identification", None);
    }
    // Identification and the baseline are independent: together, each
    // core fills the other's serial stretches. (The first error is the
    // identification's, as when they ran one after the other.)
    let ((fit, identify_s), (baseline, baseline_s)) = rayon::join(
        || timed(|| setup.calibrator.fit_with(&measured.batches, progress)),
        || timed(|| setup.calibrator.baseline(&measured.batches)),
    );
    if single {
        progress.end();
    }
    let fit = fit.map_err(identify_error(setup))?;
    let baseline = baseline.map_err(identify_error(setup))?;
    (timing.identify_s, timing.baseline_s) = (identify_s, baseline_s);
    lap();
    // Validation and the equivalent truth, likewise.
    let fitted = fit.calibration.fitted_poses(&measured.batches);
    let ((validation, validate_s), (equivalent_truth, truth_s)) = rayon::join(
        || timed(|| validate(setup, &measured, &fit, &baseline, progress)),
        || {
            timed(|| {
                let truth = measured.truth.as_ref()?;
                Some(crate::truth::equivalent_truth(setup, &fit, truth, &fitted))
            })
        },
    );
    let validation = validation?;
    let predicted = crate::stats::predicted_validation_rms(
        setup,
        &fit.calibration,
        &measured,
        validation.as_ref(),
    );
    let predicted_validation_rms_m = predicted.map(|p| p.0);
    let predicted_validation_rms_declared_m = predicted.map(|p| p.1).filter(|v| v.is_finite());
    let predicted_validation_orientation_rms_rad =
        crate::stats::predicted_validation_orientation_rms(
            setup,
            &fit.calibration,
            &measured,
            validation.as_ref(),
        );
    (timing.validate_s, timing.truth_s) = (validate_s, truth_s);
    lap();
    let compensation = compensate_targets(setup, &fit, &baseline, measured.truth.as_ref())?;
    timing.compensate_s = lap();
    Ok(Outcome {
        measured,
        fit,
        baseline,
        equivalent_truth,
        validation,
        predicted_validation_rms_m,
        predicted_validation_rms_declared_m,
        predicted_validation_orientation_rms_rad,
        compensation,
        timing,
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]

    use robocal_solver::progress::Silent;

    use super::*;
    use crate::fixture::puma_tool;
    use robocal_config::fixtures::{puma, setup};

    #[test]
    fn a_cumulative_campaign_fits_and_describes_all_its_poses() {
        let (setup, outcome) = puma_tool();
        // configs/puma-tool.yaml: 4 batches of 10 poses, fit cumulative.
        assert_eq!(outcome.measured.batches.len(), 4);
        assert!(outcome.measured.batches.iter().all(|b| b.len() == 10));
        assert_eq!(outcome.fit.calibration.fitted, 0..4);
        assert_eq!(outcome.fitted().into_owned(), outcome.measured.all());
        // The baseline: nominal geometry, the known frames.
        assert_eq!(outcome.baseline.model, *setup.nominal());
        assert_eq!(outcome.baseline.frames, setup.simulation().unwrap().frames);
        assert!(outcome.equivalent_truth.is_some());
        assert!(outcome.predicted_validation_rms_m.unwrap() > 0.0);
        assert!(outcome.predicted_validation_rms_declared_m.unwrap() > 0.0);
        assert_eq!(outcome.compensation.len(), 1);
        let t = outcome.timing;
        for s in [
            t.measure_s,
            t.identify_s,
            t.baseline_s,
            t.validate_s,
            t.truth_s,
            t.compensate_s,
        ] {
            assert!(s.is_finite() && s >= 0.0, "{t:?}");
        }
    }

    #[test]
    fn a_newest_batch_campaign_describes_the_batch_it_fitted_last() {
        let s = setup(&puma(
            "{simulate: {seed: 2, poses: 10, batches: 3, fit: newest, validation_poses: 0}}",
        ))
        .unwrap();
        let outcome = execute(&s, &Silent).unwrap();
        let range = outcome.fit.calibration.fitted.clone();
        // One batch at a time: the final fit's poses are one batch of 10.
        assert_eq!(range, 2..3);
        let fitted = outcome.fitted();
        assert_eq!(fitted.len(), 10);
        assert_eq!(fitted[..], outcome.measured.batches[range.start][..]);
        // No validation poses: nothing validated, nothing predicted.
        assert!(outcome.validation.is_none());
        assert_eq!(outcome.predicted_validation_rms_m, None);
        assert_eq!(outcome.predicted_validation_rms_declared_m, None);
        assert!(outcome.compensation.is_empty());
    }

    #[test]
    fn a_fit_the_data_cannot_support_is_an_identification_error_of_the_config() {
        // Three poses: 9 equations for 12 parameters.
        let s = setup(&puma(
            "{simulate: {seed: 2, poses: 3, validation_poses: 0}}",
        ))
        .unwrap();
        match execute(&s, &Silent) {
            Err(e @ RunError::Identify { .. }) => {
                assert!(e.is_bad_input());
                let RunError::Identify { path, cause } = e else {
                    unreachable!()
                };
                assert_eq!(path, s.config_path);
                assert!(cause.is_bad_request(), "{cause}");
            }
            other => panic!("{:?}", other.map(|o| o.fit.calibration.residual_dof)),
        }
    }
}
