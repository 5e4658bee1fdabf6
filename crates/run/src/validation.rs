//! Validation of a calibration: fresh noise-free poses of a simulation's
//! true robot, a separate measurement file, or cross-validation that
//! re-makes every choice without the held-out poses. Cross-validation
//! refits the whole plan in each fold (starting frames, rank decision,
//! model selection): a fold that reused the full fit's choices would have
//! seen its held-out poses, and would flatter the calibration.

use robocal_solver::calibrate::{held_out_readings, CrossValidation, Fit, HeldOut};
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
    /// A validation file whose frames were re-fitted fold by fold: the
    /// covariance's prediction leaves out the re-fitted frames' error.
    pub reregistered: bool,
}

/// Held-out readings of `data` predicted by `before` and `after`.
fn held_out(before: &Estimate, after: &Estimate, data: &[Observation]) -> Vec<HeldOut> {
    let poses: Vec<usize> = (0..data.len()).collect();
    held_out_readings(0, &poses, data, before, after)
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
        reregistered: false,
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
        (Some(Validation::File(f)), _) => match setup.reregister {
            None => Some(direct(ValidationKind::File, &f.data.observations)),
            Some(what) => {
                // The robot fixed, the file's own frames re-fitted fold by fold.
                let weighting = robocal_solver::MeasurementSetup {
                    kind: setup.setup().kind,
                    noise: fit.calibration.weighting,
                };
                let data = &f.data.observations;
                let readings = robocal_solver::calibrate::reregister::reregistered_held_out(
                    baseline,
                    after,
                    &weighting,
                    &setup.calibrator.options,
                    data,
                    what,
                )
                .map_err(|cause| RunError::Folds {
                    path: setup.config_path.clone(),
                    key: "validation.reregister",
                    folds: robocal_solver::calibrate::reregister::REREGISTER_FOLDS.min(data.len()),
                    poses: data.len(),
                    cause,
                })?;
                Some(Validated {
                    kind: ValidationKind::File,
                    reregistered: true,
                    held_out: CrossValidation {
                        readings,
                        model_sizes: Vec::new(),
                        candidates: Vec::new(),
                    },
                })
            }
        },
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
            Some(Validated {
                kind,
                held_out,
                reregistered: false,
            })
        }
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]

    use nalgebra::{Point3, Vector3};
    use robocal_model::{tip_pose, Workspace};
    use robocal_solver::progress::Silent;

    use super::*;
    use crate::fixture::puma_tool;
    use robocal_config::fixtures::{puma, setup};

    /// Marker 0's position at `q` multiplied out by hand: measurement
    /// frame · tip pose · marker.
    fn by_hand(e: &Estimate, q: &[f64]) -> Vector3<f64> {
        let mut ws = Workspace::new(&e.model);
        let tip = tip_pose(&e.model, q, &mut ws);
        (e.frames.measurement_from_base * tip * e.frames.markers[0] * Point3::origin()).coords
    }

    #[test]
    fn a_simulation_is_judged_at_its_fresh_poses_before_and_after() {
        let (_, outcome) = puma_tool();
        let v = outcome.validation.as_ref().unwrap();
        assert_eq!(v.kind, ValidationKind::Simulated);
        let fresh = &outcome.measured.truth.as_ref().unwrap().validation;
        // configs/puma-tool.yaml: 100 validation poses of one marker.
        assert_eq!(fresh.len(), 100);
        let readings = &v.held_out.readings;
        assert_eq!(readings.len(), 100);
        for (k, r) in readings.iter().enumerate() {
            assert_eq!((r.pose, r.marker, r.fold), (k, 0, 0));
            let o = &fresh[k];
            assert_eq!(r.measured, o.readings[0].position);
            let before = by_hand(&outcome.baseline, &o.q);
            let after = by_hand(&outcome.fit.calibration.estimate, &o.q);
            assert!((r.before - before).norm() < 1e-12);
            assert!((r.after - after).norm() < 1e-12);
        }
        assert!(v.held_out.model_sizes.is_empty() && v.held_out.candidates.is_empty());
    }

    #[test]
    fn no_validation_asked_for_gives_none_rather_than_a_perfect_score() {
        let (setup, outcome) = puma_tool();
        let mut measured = outcome.measured.clone();
        measured.truth.as_mut().unwrap().validation.clear();
        let v = validate(setup, &measured, &outcome.fit, &outcome.baseline, &Silent).unwrap();
        assert!(v.is_none());
        measured.truth = None;
        let v = validate(setup, &measured, &outcome.fit, &outcome.baseline, &Silent).unwrap();
        assert!(v.is_none());
    }

    #[test]
    fn kfold_holds_every_pose_out_once_in_the_fold_the_seed_draws() {
        let s = setup(
            &(puma("{simulate: {seed: 3, poses: 12, validation_poses: 0}}")
                + "validation: {kfold: 3, seed: 5}\n"),
        )
        .unwrap();
        let outcome = crate::execute(&s, &Silent).unwrap();
        let v = outcome.validation.unwrap();
        assert_eq!(v.kind, ValidationKind::Kfold);
        let folds = robocal_solver::calibrate::kfold(12, 3, 5);
        let mut seen: Vec<usize> = v.held_out.readings.iter().map(|r| r.pose).collect();
        seen.sort_unstable();
        assert_eq!(seen, (0..12).collect::<Vec<_>>());
        for r in &v.held_out.readings {
            assert!(
                folds[r.fold].contains(&r.pose),
                "{} in fold {}",
                r.pose,
                r.fold
            );
            let all = outcome.measured.all();
            assert_eq!(r.measured, all[r.pose].readings[0].position);
        }
        assert_eq!(v.held_out.model_sizes.len(), 3);
    }

    #[test]
    fn folds_too_small_to_fit_name_the_validation_key() {
        // 5 poses: 15 equations for 12 parameters, but a fold of 2 leaves
        // its fit 2 or 3 poses (6 or 9 equations).
        let s = setup(
            &(puma("{simulate: {seed: 3, poses: 5, validation_poses: 0}}")
                + "validation: {kfold: 2}\n"),
        )
        .unwrap();
        match crate::execute(&s, &Silent) {
            Err(e @ RunError::Folds { .. }) => {
                assert!(e.is_bad_input());
                let RunError::Folds {
                    key, folds, poses, ..
                } = e
                else {
                    unreachable!()
                };
                assert_eq!((key, folds, poses), ("validation.kfold", 2, 5));
            }
            other => panic!("{other:?}"),
        }
    }
}
