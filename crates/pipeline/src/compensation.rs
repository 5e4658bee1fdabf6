//! Compensation of the configured targets, judged honestly.
//!
//! The controlled point is marker 1 (the first marker measured: the one at
//! `measurements.point` with known frames, the first of
//! `measurements.source.file.markers` otherwise). With known frames the
//! targets are in the base link frame. With estimated frames they are in
//! the measurement frame: the base link's placement trades with the
//! instrument's frame and cannot be observed on its own, so a base-frame
//! target would carry that unobservable offset. Each model is then seen
//! through its own frames: the nominal IK through the frames fitted on
//! nominal geometry, the correction through the identified ones, the true
//! robot (simulations) through the true ones.
//!
//! Each target reports the error the identified model predicts at the
//! corrected joints, and the 1σ uncertainty of that position from the
//! parameter covariance, √trace(J·C·Jᵀ): what the correction is worth on
//! real data, where no truth exists. Simulations add the true robot's
//! error before and after.

use nalgebra::Isometry3;
use robocal_solver::calibrate::Fit;
use robocal_solver::compensate::{
    compensate, target_error, Compensation, IkOptions, Placement, Target,
};
use robocal_solver::uncertainty::{orientation_variances, position_variances};
use robocal_solver::{Estimate, Frames, MarkerReading, Observation};

use crate::error::Error;
use crate::measured::Truth;
use crate::plan::{RunPlan, TargetFrame};

/// One compensated target, judged.
#[derive(Clone, Debug)]
pub struct Compensated {
    /// The target (in the compensation frame) and its joint solutions:
    /// the nominal model's IK and the corrected joints.
    pub solved: Compensation,
    /// Position (m) and orientation (rad) error the identified model
    /// predicts at the corrected joints.
    pub predicted_error: (f64, f64),
    /// 1σ position uncertainty (m, 3-D RMS) of the compensated point
    /// (`None` without a covariance: a fit with no redundancy).
    pub uncertainty_m: Option<f64>,
    /// Pose targets: 1σ orientation uncertainty (rad, 3-D RMS) of the
    /// compensated frame.
    pub orientation_uncertainty_rad: Option<f64>,
    /// Simulations: the true robot's error (m, rad) at the nominal solution.
    pub true_before: Option<(f64, f64)>,
    /// Simulations: the true robot's error (m, rad) at the corrected joints.
    pub true_after: Option<(f64, f64)>,
}

/// A model seen from the compensation frame through `frames`.
fn placement<'a>(
    model: &'a robocal_model::KinematicModel,
    frames: &Frames,
    frame: TargetFrame,
) -> Placement<'a> {
    Placement {
        model,
        base: match frame {
            TargetFrame::Base => Isometry3::identity(),
            TargetFrame::Measurement => frames.measurement_from_base,
        },
        marker: frames
            .markers
            .first()
            .copied()
            .unwrap_or_else(Isometry3::identity),
    }
}

/// Compensates every configured target.
pub fn compensate_all(
    plan: &RunPlan,
    fit: &Fit,
    baseline: &Estimate,
    truth: Option<&Truth>,
) -> Result<Vec<Compensated>, Error> {
    let Some(c) = &plan.compensation else {
        return Ok(Vec::new());
    };
    let cal = &fit.calibration;
    let identified = &cal.estimate;
    let nominal = placement(&baseline.model, &baseline.frames, c.frame);
    let calibrated = placement(&identified.model, &identified.frames, c.frame);
    let true_robot = truth.map(|t| placement(&t.model, &t.frames, c.frame));
    let mut out = Vec::new();
    for target in &c.targets {
        let done = compensate(
            &nominal,
            &calibrated,
            target,
            &c.joints,
            &IkOptions::default(),
        )
        .map_err(|cause| Error::Unreachable {
            path: plan.config_path.clone(),
            target_m: target.position().into(),
            cause,
        })?;
        // The position's covariance at the corrected joints, through the
        // identified frames (a trace: the same in any rotated frame).
        let probe = Observation {
            q: done.q_corrected.clone(),
            readings: vec![MarkerReading {
                marker: 0,
                position: target.position(),
                orientation: None,
            }],
            line: None,
        };
        let probe = std::slice::from_ref(&probe);
        let variance = position_variances(cal, probe).and_then(|v| v.first().copied());
        let turn = match target {
            Target::Pose(_) => orientation_variances(cal, probe).and_then(|v| v.first().copied()),
            Target::Position(_) => None,
        };
        out.push(Compensated {
            predicted_error: target_error(&calibrated, target, &done.q_corrected),
            uncertainty_m: variance.map(|v| v.max(0.0).sqrt()),
            orientation_uncertainty_rad: turn.map(|v| v.max(0.0).sqrt()),
            true_before: true_robot.map(|t| target_error(&t, target, &done.q_nominal)),
            true_after: true_robot.map(|t| target_error(&t, target, &done.q_corrected)),
            solved: done,
        });
    }
    Ok(out)
}
