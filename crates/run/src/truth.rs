//! What a simulated calibration should have found.
//!
//! A parameter's raw truth is its value on the true robot (frames and
//! markers relative to the start frames, like the estimates). When some
//! parameters of a redundant group are kept at their start, the estimated
//! ones absorb their effect, and the raw truth is not what an unbiased
//! estimate converges to. The *equivalent truth* is: the value that the
//! same identified set (same unknowns estimated, the others at the same
//! start) takes when fitted to noise-free readings of the true robot,
//! through the true frames, at the same poses. estimate − equivalent truth
//! is then pure estimation noise, so error/std is meaningful for every
//! estimated parameter. Under a prior (MAP) the raw truth is the reference.

use std::collections::BTreeMap;

use robocal_solver::calibrate::Fit;
use robocal_solver::identify::refit;
use robocal_solver::measurement::par_chunks;
use robocal_solver::simulate::measure;
use robocal_solver::{Estimate, Observation, Unknown};

use robocal_config::Setup;

use crate::measure::Truth;

/// The true value of `u` relative to the start frames of `fit`.
pub fn raw_truth(truth: &Truth, fit: &Fit, u: Unknown) -> f64 {
    let true_estimate = Estimate {
        model: truth.model.clone(),
        frames: truth.frames.clone(),
    };
    true_estimate.value(u, &fit.start)
}

/// The equivalent truth of every estimated parameter: the fit's
/// identified set refitted to noise-free readings of `truth` at the poses
/// `fitted`.
pub fn equivalent_truth(
    setup: &Setup,
    fit: &Fit,
    truth: &Truth,
    fitted: &[Observation],
) -> BTreeMap<Unknown, f64> {
    let cal = &fit.calibration;
    // Under a prior the estimate is the parameter itself shrunk towards
    // the prior mean, not a group's value: an unpenalised refit would move
    // the directions the data do not see, so the raw truth stands (an
    // empty map: the report falls back to it).
    if cal.prior.is_some() {
        return BTreeMap::new();
    }
    let calibrator = &setup.calibrator;
    let setup = setup.setup();
    let clean: Vec<Observation> = par_chunks(fitted, |_, chunk| {
        let mut ws = robocal_model::Workspace::new(&truth.model);
        chunk
            .iter()
            .map(|o| {
                measure(
                    &truth.model,
                    &truth.frames,
                    setup,
                    o.q.clone(),
                    &mut ws,
                    None,
                )
            })
            .collect()
    });
    let problem = robocal_solver::Problem {
        start: Estimate {
            model: calibrator.nominal.clone(),
            frames: fit.start.clone(),
        },
        unknowns: cal.unknowns(),
        setup: setup.clone(),
    };
    let columns = &cal.identifiability.identifiable;
    // From the estimate: the noise-free optimum is next to it, so the
    // iterations are few (the same optimum as from the start).
    let values = refit(
        &problem,
        &cal.estimate,
        &clean,
        columns,
        &calibrator.options,
    );
    cal.parameters
        .iter()
        .zip(values)
        .filter(|(p, _)| p.status.is_estimated())
        .map(|(p, v)| (p.unknown, v))
        .collect()
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]

    use robocal_solver::prior::PriorFit;
    use robocal_solver::progress::Silent;
    use robocal_solver::Status;

    use super::*;
    use crate::fixture::{puma_tool, setup};

    /// configs/puma-tool.yaml's deviations (paper table 3), m and rad.
    const DEVIATIONS: [(&str, f64); 4] = [
        ("joint_1.theta", 3.1480e-3),
        ("joint_2.a", 2.5186e-3),
        ("joint_4.a", -0.1888e-3),
        ("joint_6.theta", 1.8491e-3),
    ];

    #[test]
    fn the_raw_truth_is_the_nominal_value_plus_the_injected_deviation() {
        let (setup, outcome) = puma_tool();
        let truth = outcome.measured.truth.as_ref().unwrap();
        for (id, deviation) in DEVIATIONS {
            let u = Unknown::from_id(id, setup.nominal()).unwrap();
            let Unknown::Model(p) = u else { panic!("{id}") };
            let raw = raw_truth(truth, &outcome.fit, u);
            let expected = setup.nominal().get(p) + deviation;
            assert!((raw - expected).abs() < 1e-15, "{id}: {raw} vs {expected}");
        }
    }

    #[test]
    fn with_every_parameter_identifiable_the_equivalent_truth_is_the_raw_truth() {
        // The tool point's lever arm makes all 12 identifiable: nothing is
        // kept at its start, so the noise-free refit lands on the truth.
        let (_, outcome) = puma_tool();
        let cal = &outcome.fit.calibration;
        assert!(cal
            .parameters
            .iter()
            .all(|p| p.status == Status::Identifiable));
        let truth = outcome.measured.truth.as_ref().unwrap();
        let eq = outcome.equivalent_truth.as_ref().unwrap();
        assert_eq!(eq.len(), cal.parameters.len());
        for p in &cal.parameters {
            let raw = raw_truth(truth, &outcome.fit, p.unknown);
            let e = eq[&p.unknown];
            assert!((e - raw).abs() < 1e-9, "{}: {e} vs {raw}", p.id);
        }
    }

    #[test]
    fn a_combined_estimate_carries_the_deviations_it_absorbs() {
        // base.z and joint_1.d both move the arm along the base z axis: one
        // of them is kept at its start, and the other, estimated, absorbs
        // it with factor 1: equivalent = truth_i + Σ factor·(truth_j − start_j).
        let s = setup(
            "robot: {urdf: ../robots/puma560.urdf}
parameters: {identify: [joints.theta, joints.a, base.z, joint_1.d]}
measurements:
  type: position
  point: 50 0 100 mm
  noise: {position: 0.01 mm}
  source:
    simulate:
      seed: 1
      poses: 20
      validation_poses: 0
      deviations:
        base.z: 1.5 mm
        joint_1.d: 2.5 mm
        joint_1.theta: 3.1480 mrad
        joint_2.a: 2.5186 mm
",
        )
        .unwrap();
        let outcome = crate::execute(&s, &Silent).unwrap();
        let cal = &outcome.fit.calibration;
        let truth = outcome.measured.truth.as_ref().unwrap();
        let eq = outcome.equivalent_truth.as_ref().unwrap();
        let raw = |u| raw_truth(truth, &outcome.fit, u);
        let start = |u| match u {
            Unknown::Model(p) => s.nominal().get(p),
            _ => 0.0,
        };
        let combined: Vec<_> = cal
            .parameters
            .iter()
            .filter(|p| p.status == Status::Combined)
            .collect();
        let ids: Vec<&str> = combined.iter().map(|p| p.id.as_str()).collect();
        assert!(ids == ["base.z"] || ids == ["joint_1.d"], "{ids:?}");
        let p = combined[0];
        assert_eq!(p.absorbs.len(), 1);
        let d = &p.absorbs[0];
        assert!((d.factor - 1.0).abs() < 1e-6, "{}", d.factor);
        // Both deviations end up in the estimated one: 1.5 + 2.5 mm.
        let expected = raw(p.unknown) + d.factor * (raw(d.unknown) - start(d.unknown));
        let e = eq[&p.unknown];
        assert!((e - expected).abs() < 1e-9, "{}: {e} vs {expected}", p.id);
        assert!((e - start(p.unknown) - 4e-3).abs() < 1e-8, "{e}");
        // A parameter kept at its start has no equivalent truth.
        assert!(!eq.contains_key(&d.unknown), "{}", d.id);
    }

    #[test]
    fn under_a_prior_the_raw_truth_stands() {
        let (setup, outcome) = puma_tool();
        let mut fit = outcome.fit.clone();
        fit.calibration.prior = Some(PriorFit {
            empirical: false,
            length_empirical: false,
            angle_empirical: false,
            length_m: Some(1e-3),
            angle_rad: Some(1e-3),
            effective_parameters: 12.0,
            log_evidence: 0.0,
        });
        let truth = outcome.measured.truth.as_ref().unwrap();
        let fitted = fit.calibration.fitted_poses(&outcome.measured.batches);
        assert!(equivalent_truth(setup, &fit, truth, &fitted).is_empty());
    }
}
