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

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]

    use nalgebra::{Point3, Vector3};
    use robocal_model::{tip_pose, Workspace};

    use super::*;
    use crate::fixture::puma_tool;
    use robocal_config::fixtures::{puma_sim, setup};

    /// Marker 0 at `q`, multiplied out by hand, in the base link frame.
    fn marker(e: &Estimate, q: &[f64]) -> Vector3<f64> {
        let mut ws = Workspace::new(&e.model);
        (tip_pose(&e.model, q, &mut ws) * e.frames.markers[0] * Point3::origin()).coords
    }

    /// configs/puma-tool.yaml's target, m.
    fn target() -> Vector3<f64> {
        Vector3::new(0.8, 0.3, -0.3)
    }

    #[test]
    fn the_target_is_reached_by_the_nominal_ik_and_by_the_identified_model_after() {
        let (setup, outcome) = puma_tool();
        assert_eq!(outcome.compensation.len(), 1);
        let c = &outcome.compensation[0];
        assert_eq!(c.solved.target, Target::Position(target()));
        // Frames known: the base link frame is the measurement frame.
        let frames = &setup.simulation().unwrap().frames;
        assert_eq!(
            frames.measurement_from_base,
            nalgebra::Isometry3::identity()
        );
        let nominal = Estimate {
            model: setup.nominal().clone(),
            frames: frames.clone(),
        };
        let q0 = &c.solved.q_nominal;
        assert!((marker(&nominal, q0) - target()).norm() < 1e-9);
        let q1 = &c.solved.q_corrected;
        let miss = (marker(&outcome.fit.calibration.estimate, q1) - target()).norm();
        assert!((c.predicted.position_m - miss).abs() < 1e-12, "{miss}");
        assert_eq!(c.solved.residual_m, c.predicted.position_m);
        assert!(miss < 1e-9, "{miss}");
        // compensation.joints: joint_1 .. joint_3 move, the wrist does not.
        assert_eq!(q1[3..], q0[3..]);
        assert_ne!(q1[..3], q0[..3]);
    }

    #[test]
    fn a_simulation_adds_the_true_robots_error_before_and_after() {
        let (_, outcome) = puma_tool();
        let c = &outcome.compensation[0];
        let t = outcome.measured.truth.as_ref().unwrap();
        let truth = Estimate {
            model: t.model.clone(),
            frames: t.frames.clone(),
        };
        let before = (marker(&truth, &c.solved.q_nominal) - target()).norm();
        let after = (marker(&truth, &c.solved.q_corrected) - target()).norm();
        let got = (c.true_before.unwrap(), c.true_after.unwrap());
        assert!((got.0.position_m - before).abs() < 1e-12, "{before}");
        assert!((got.1.position_m - after).abs() < 1e-12, "{after}");
        // The paper's mm-sized deviations, corrected to the noise's order.
        assert!(before > 1e-3 && after < 1e-4, "{before} → {after}");
        assert_eq!(got.0.orientation_rad, 0.0);
        assert!(c.orientation_uncertainty_rad.is_none(), "a position target");
    }

    #[test]
    fn the_uncertainty_is_the_covariance_propagated_by_finite_differences() {
        let (_, outcome) = puma_tool();
        let c = &outcome.compensation[0];
        let cal = &outcome.fit.calibration;
        let cov = cal.covariance.as_ref().unwrap();
        let q = &c.solved.q_corrected;
        let h = 1e-6;
        let columns: Vec<Vector3<f64>> = cov
            .unknowns
            .iter()
            .map(|&u| {
                let plus = marker(&cal.estimate.apply(&[u], &[h]), q);
                let minus = marker(&cal.estimate.apply(&[u], &[-h]), q);
                (plus - minus) / (2.0 * h)
            })
            .collect();
        let mut variance = 0.0;
        for (a, ja) in columns.iter().enumerate() {
            for (b, jb) in columns.iter().enumerate() {
                variance += ja.dot(jb) * cov.matrix[(a, b)];
            }
        }
        let expected = variance.sqrt();
        let got = c.uncertainty_m.unwrap();
        assert!(
            (got - expected).abs() < 1e-5 * expected,
            "{got} vs {expected}"
        );
    }

    #[test]
    fn no_targets_compensate_nothing_and_one_out_of_reach_is_named() {
        let (_, outcome) = puma_tool();
        let (fit, baseline) = (&outcome.fit, &outcome.baseline);
        let none = setup(&puma_sim()).unwrap();
        assert!(compensate_targets(&none, fit, baseline, None)
            .unwrap()
            .is_empty());
        let far = setup(&(puma_sim() + "compensation: {joints: [joint_1, joint_2, joint_3], targets: [{position: 5000 0 0 mm}]}\n"))
        .unwrap();
        match compensate_targets(&far, fit, baseline, None) {
            Err(e @ RunError::Unreachable { .. }) => {
                assert!(!e.is_bad_input());
                let RunError::Unreachable { target_m, .. } = e else {
                    unreachable!()
                };
                assert_eq!(target_m, [5.0, 0.0, 0.0]);
            }
            other => panic!("{other:?}"),
        }
    }
}
