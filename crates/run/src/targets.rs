//! Compensation of the configured targets during a run, judged honestly
//! ([`compensate_targets`]): the solver's [`Compensator`] corrects each target
//! on the identified model, and simulations add the true robot's error
//! before and after.

use robocal_config::Setup;
use robocal_solver::calibrate::Fit;
use robocal_solver::compensate::{
    default_start, place, target_error, Compensation, Compensator, Controlled, PoseError, Target,
};
use robocal_solver::Estimate;

use crate::error::RunError;
use crate::measure::Truth;

/// One compensated target, judged.
#[derive(Clone, Debug)]
pub struct Compensated {
    /// The target (in the compensation frame) and its joint solutions:
    /// the nominal model's IK and the corrected joints.
    pub solved: Compensation,
    /// The error the identified model predicts at the corrected joints.
    pub predicted: PoseError,
    /// 1σ position uncertainty (m, 3-D RMS) of the compensated point
    /// (`None` without a covariance: a fit with no redundancy).
    pub uncertainty_m: Option<f64>,
    /// Pose targets: 1σ orientation uncertainty (rad, 3-D RMS) of the
    /// compensated frame.
    pub orientation_uncertainty_rad: Option<f64>,
    /// Simulations: the true robot's error at the nominal solution.
    pub true_before: Option<PoseError>,
    /// Simulations: the true robot's error at the corrected joints.
    pub true_after: Option<PoseError>,
}

/// Compensates every configured target.
pub fn compensate_targets(
    setup: &Setup,
    fit: &Fit,
    baseline: &Estimate,
    truth: Option<&Truth>,
) -> Result<Vec<Compensated>, RunError> {
    let Some(c) = &setup.compensation else {
        return Ok(Vec::new());
    };
    let cal = &fit.calibration;
    let compensator = Compensator::new(
        baseline,
        &cal.estimate,
        cal.covariance.as_ref(),
        c.frame,
        Controlled::Marker(0),
        c.joints.clone(),
    )
    .map_err(RunError::Compensator)?;
    let truth = truth.map(|t| Estimate {
        model: t.model.clone(),
        frames: t.frames.clone(),
    });
    let true_robot = truth
        .as_ref()
        .filter(|t| !t.frames.markers.is_empty())
        .map(|t| place(t, c.frame, Controlled::Marker(0)));
    let start = default_start(setup.nominal());
    let mut out = Vec::new();
    for target in &c.targets {
        let q_nominal = compensator
            .nominal_ik(target, &start, true)
            .map_err(|cause| RunError::Unreachable {
                path: setup.config_path.clone(),
                target_m: target.position().into(),
                cause,
            })?;
        let solution = compensator.correct(target, &q_nominal, None);
        let pose = matches!(target, Target::Pose(_));
        let q = solution.q_corrected.as_slice();
        let (position, turn) = compensator
            .uncertainties(&[q], pose)
            .map_or((None, None), |(p, t)| {
                (p.first().copied(), t.and_then(|t| t.first().copied()))
            });
        out.push(Compensated {
            predicted: solution.predicted,
            uncertainty_m: position,
            orientation_uncertainty_rad: turn,
            true_before: true_robot.map(|t| target_error(&t, target, &q_nominal)),
            true_after: true_robot.map(|t| target_error(&t, target, q)),
            solved: Compensation {
                target: *target,
                residual_m: solution.predicted.position_m,
                q_nominal,
                q_corrected: solution.q_corrected,
            },
        });
    }
    Ok(out)
}
