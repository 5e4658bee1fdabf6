//! Validation of a calibration: fresh noise-free poses of a simulation's
//! true robot, a separate measurement file, or cross-validation that
//! re-makes every choice without the held-out poses. Cross-validation
//! refits the whole plan in each fold (starting frames, rank decision,
//! model selection): a fold that reused the full fit's choices would have
//! seen its held-out poses, and would flatter the calibration.

use robocal_solver::calibrate::{predicted_positions, CrossValidation, Fit, HeldOut};
use robocal_solver::progress::Progress;
use robocal_solver::{Estimate, Observation};

use robocal_common::ValidationKind;
use robocal_config::setup::Validation;
use robocal_config::Setup;

use crate::error::RunError;
use crate::measure::Measured;

/// The held-out readings of the validation.
#[derive(Clone, Debug)]
pub struct Validated {
    /// The scheme.
    pub kind: ValidationKind,
    /// Each reading with its prediction before and after calibration
    /// (`pose` indexes the validation poses, simulated or file, or the
    /// fitted poses for cross-validation), and for cross-validation the
    /// robot parameters each fold kept.
    pub held_out: CrossValidation,
}

/// Held-out readings of `data` predicted by `before` and `after`.
fn held_out(before: &Estimate, after: &Estimate, data: &[Observation]) -> Vec<HeldOut> {
    let b = predicted_positions(before, data);
    let a = predicted_positions(after, data);
    let readings = data
        .iter()
        .enumerate()
        .flat_map(|(pose, o)| o.readings.iter().map(move |r| (pose, r)));
    readings
        .zip(b.into_iter().zip(a))
        .map(|((pose, r), (before, after))| HeldOut {
            fold: 0,
            pose,
            marker: r.marker,
            measured: r.position,
            before,
            after,
        })
        .collect()
}

/// A fold's fit failed: too few training poses is the validation's
/// setting to change; anything else is the data's.
fn fold_error(
    setup: &Setup,
    v: &Validation,
    poses: usize,
    folds: usize,
    cause: robocal_solver::IdentifyError,
) -> RunError {
    if !cause.is_bad_request() {
        return RunError::Identify {
            path: setup.config_path.clone(),
            cause,
        };
    }
    let key = match v {
        Validation::Loo => "validation.loo",
        Validation::Kfold { .. } => "validation.kfold",
        Validation::Holdout { .. } => "validation.holdout",
        Validation::File(_) => "validation.file",
    };
    RunError::Folds {
        path: setup.config_path.clone(),
        key,
        folds,
        poses,
        cause,
    }
}

/// The configured validation (a simulation's fresh poses when none is
/// configured); `baseline` is the uncalibrated reference.
pub fn validate(
    setup: &Setup,
    measured: &Measured,
    fit: &Fit,
    baseline: &Estimate,
    progress: &dyn Progress,
) -> Result<Option<Validated>, RunError> {
    let after = &fit.calibration.estimate;
    let direct = |kind, data: &[Observation]| Validated {
        kind,
        held_out: CrossValidation {
            readings: held_out(baseline, after, data),
            model_sizes: Vec::new(),
            candidates: Vec::new(),
        },
    };
    Ok(match (&setup.validation, &measured.truth) {
        // No validation poses asked for: nothing to report, not a perfect 0.
        (None, Some(truth)) if truth.validation.is_empty() => None,
        (None, Some(truth)) => Some(direct(ValidationKind::Simulated, &truth.validation)),
        (None, None) => None,
        (Some(Validation::File(f)), _) => Some(direct(ValidationKind::File, &f.data.observations)),
        (Some(v), _) => {
            let all = measured.all();
            let folds = v.folds(all.len());
            let (kind, task) = match v {
                Validation::Loo => (ValidationKind::Loo, "leave-one-out folds"),
                Validation::Kfold { .. } => (ValidationKind::Kfold, "k-fold folds"),
                _ => (ValidationKind::Holdout, "hold-out fit"),
            };
            progress.begin(task, Some(folds.len()));
            let held_out = setup
                .calibrator
                .cross_validate(&all, &folds, progress)
                .map_err(|cause| fold_error(setup, v, all.len(), folds.len(), cause))?;
            progress.end();
            Some(Validated { kind, held_out })
        }
    })
}
