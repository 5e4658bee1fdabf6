//! Statistics of a finished calibration: the validation error its
//! covariance predicts, strongly correlated estimates, and the paper's
//! stopping rule.

use std::borrow::Cow;

use robocal_solver::identify::components::NoiseKind;
use robocal_solver::uncertainty::{orientation_variances, position_variances};
use robocal_solver::{Calibration, MeasurementKind, Observation, Status};

use robocal_common::ValidationKind;
use robocal_config::setup::Validation;
use robocal_config::Setup;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::measure::Measured;
use crate::validation::Validated;

/// |ρ| above which a pair of estimates is reported as strongly correlated.
pub const STRONG_CORRELATION: f64 = 0.95;

/// The held-out marker position RMS (m) the covariance predicts: per
/// reading, 3·σ̂_p² (a new measurement's noise, σ̂_p the noise per
/// coordinate estimated from the residuals; none for a simulation's
/// noise-free validation poses) plus trace(J·C·Jᵀ) (the estimate's
/// uncertainty propagated to the predicted position), averaged over the
/// validation readings (the fitted ones for cross-validation); and the
/// same at the declared noise σ_p instead of σ̂_p (C scaled by (σ_p/σ̂_p)²),
/// which depends on the poses alone, not on one noise draw: what
/// `robocal plan` predicts. `None` without a validation to predict, or
/// without a covariance.
pub fn predicted_validation_rms(
    setup: &Setup,
    cal: &Calibration,
    measured: &Measured,
    validation: Option<&Validated>,
) -> Option<(f64, f64)> {
    let (data, new_noise) = validation_data(setup, measured, validation?);
    let variances = position_variances(cal, &data)?;
    if variances.is_empty() {
        return None;
    }
    let propagated = variances.iter().sum::<f64>() / variances.len() as f64;
    let ratio = cal.sigma_hat?;
    let declared = setup.setup().noise.position_m;
    let noise = |sigma: f64| if new_noise { 3.0 * sigma * sigma } else { 0.0 };
    // The position's own noise level (its variance component).
    let position = cal
        .noise_of(NoiseKind::Position)
        .and_then(|c| c.sigma_hat)
        .unwrap_or(ratio);
    let estimated = (noise(position * declared) + propagated).sqrt();
    // The covariance is σ̂²·(JᵀJ)⁻¹ in units of the declared σ.
    let at_declared = if ratio > 0.0 {
        (noise(declared) + propagated / (ratio * ratio)).sqrt()
    } else {
        f64::NAN
    };
    Some((estimated, at_declared))
}

/// The held-out orientation RMS (rad) the covariance predicts for pose
/// data, as [`predicted_validation_rms`] does for positions: per reading
/// 3·σ̂_o² (σ̂_o = σ̂ × the declared orientation noise; none for a
/// simulation's noise-free poses) plus the trace of the covariance of the
/// predicted frame's small rotation. `None` for position data, without a
/// validation or without a covariance.
pub fn predicted_validation_orientation_rms(
    setup: &Setup,
    cal: &Calibration,
    measured: &Measured,
    validation: Option<&Validated>,
) -> Option<f64> {
    if setup.setup().kind != MeasurementKind::Pose {
        return None;
    }
    let (data, new_noise) = validation_data(setup, measured, validation?);
    let variances = orientation_variances(cal, &data)?;
    if variances.is_empty() {
        return None;
    }
    let propagated = variances.iter().sum::<f64>() / variances.len() as f64;
    // The orientation's own noise level (its variance component).
    let sigma = cal
        .noise_of(NoiseKind::Orientation)
        .and_then(|c| c.sigma_hat)
        .or(cal.sigma_hat)?
        * setup.setup().noise.orientation_rad;
    let noise = if new_noise { 3.0 * sigma * sigma } else { 0.0 };
    Some((noise + propagated).sqrt())
}

/// The observations a validation predicts, and whether they carry a new
/// measurement's noise (not a simulation's noise-free poses).
fn validation_data<'a>(
    setup: &'a Setup,
    measured: &'a Measured,
    validation: &Validated,
) -> (Cow<'a, [Observation]>, bool) {
    match (validation, &setup.validation) {
        (v, _) if v.kind == ValidationKind::Simulated => (
            measured
                .truth
                .as_ref()
                .map_or(Cow::Borrowed(&[][..]), |t| Cow::Borrowed(&t.validation[..])),
            false,
        ),
        (_, Some(Validation::File(f))) => (Cow::Borrowed(&f.data.observations[..]), true),
        _ => match &measured.batches[..] {
            [one] => (Cow::Borrowed(&one[..]), true),
            _ => (Cow::Owned(measured.all()), true),
        },
    }
}

/// A pair of estimates correlated with |ρ| above [`STRONG_CORRELATION`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Correlation {
    /// One parameter's id.
    pub a: String,
    /// The other's.
    pub b: String,
    /// Their correlation coefficient.
    pub rho: f64,
}

/// Pairs of estimated parameters whose estimates correlate strongly.
pub fn strong_correlations(cal: &Calibration) -> Vec<Correlation> {
    let Some(covariance) = &cal.covariance else {
        return Vec::new();
    };
    let c = &covariance.matrix;
    let ids: Vec<String> = covariance
        .unknowns
        .iter()
        .map(|u| {
            cal.parameters
                .iter()
                .find(|p| p.unknown == *u)
                .map(|p| p.id.clone())
                .unwrap_or_default()
        })
        .collect();
    let mut out = Vec::new();
    for a in 0..ids.len() {
        for b in a + 1..ids.len() {
            let rho = c[(a, b)] / (c[(a, a)] * c[(b, b)]).sqrt();
            if rho.abs() > STRONG_CORRELATION {
                out.push(Correlation {
                    a: ids[a].clone(),
                    b: ids[b].clone(),
                    rho,
                });
            }
        }
    }
    out
}

/// The paper's stopping rule (dζ < tolerance in mm and mrad), applied to
/// the parameters that end `identifiable`, for multi-batch campaigns.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct PaperCheck {
    /// The tolerance, mm or mrad.
    pub tolerance_mm_mrad: f64,
    /// Largest step (mm or mrad) of those parameters, per iteration.
    pub steps_mm_mrad: Vec<f64>,
    /// Largest step at the last batch's iteration, mm or mrad.
    pub last_batch_step_mm_mrad: f64,
    /// First 1-based iteration whose step is below the tolerance.
    pub first_iteration_below: Option<usize>,
    /// Whether any iteration met the rule.
    pub met: bool,
}

/// The paper's rule for a campaign of `batches` batches (none for one batch).
pub fn paper_check(cal: &Calibration, batches: usize, tolerance: f64) -> Option<PaperCheck> {
    if batches < 2 {
        return None;
    }
    let steps: Vec<f64> = cal
        .iterations
        .iter()
        .map(|it| {
            cal.parameters
                .iter()
                .filter(|p| p.status == Status::Identifiable)
                .filter_map(|p| it.steps.get(&p.id))
                .map(|d| d.abs() * 1e3)
                .fold(0.0, f64::max)
        })
        .collect();
    let last_batch = cal
        .iterations
        .iter()
        .rposition(|i| i.batch == Some(batches))?;
    let first = steps.iter().position(|&s| s < tolerance).map(|k| k + 1);
    Some(PaperCheck {
        tolerance_mm_mrad: tolerance,
        last_batch_step_mm_mrad: steps[last_batch],
        steps_mm_mrad: steps,
        first_iteration_below: first,
        met: first.is_some(),
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]

    use std::collections::BTreeMap;

    use nalgebra::{DMatrix, Vector3};
    use robocal_solver::calibrate::{predicted_positions, CrossValidation};
    use robocal_solver::{Covariance, Iteration};

    use super::*;
    use crate::fixture::puma_tool;

    /// Mean over the readings of `data` of trace(J·C·Jᵀ), J the
    /// central-difference derivative of the predicted positions.
    fn propagated_by_differences(cal: &Calibration, data: &[Observation]) -> f64 {
        let c = cal.covariance.as_ref().unwrap();
        let columns: Vec<Vec<Vector3<f64>>> = c
            .unknowns
            .iter()
            .map(|&u| {
                let h = 1e-6;
                let plus = predicted_positions(&cal.estimate.apply(&[u], &[h]), data);
                let minus = predicted_positions(&cal.estimate.apply(&[u], &[-h]), data);
                plus.iter()
                    .zip(&minus)
                    .map(|(p, m)| (p - m) / (2.0 * h))
                    .collect()
            })
            .collect();
        let readings = columns[0].len();
        let mut total = 0.0;
        for k in 0..readings {
            for (a, ja) in columns.iter().enumerate() {
                for (b, jb) in columns.iter().enumerate() {
                    total += ja[k].dot(&jb[k]) * c.matrix[(a, b)];
                }
            }
        }
        total / readings as f64
    }

    fn relative(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs()
    }

    #[test]
    fn a_simulated_validation_is_predicted_by_the_propagated_covariance_alone() {
        let (setup, outcome) = puma_tool();
        let cal = &outcome.fit.calibration;
        let validation = outcome.validation.as_ref().unwrap();
        assert_eq!(validation.kind, ValidationKind::Simulated);
        let (estimated, declared) =
            predicted_validation_rms(setup, cal, &outcome.measured, Some(validation)).unwrap();
        let fresh = &outcome.measured.truth.as_ref().unwrap().validation;
        let propagated = propagated_by_differences(cal, fresh);
        // Noise-free validation readings: no new noise term.
        assert!(relative(estimated, propagated.sqrt()) < 1e-4, "{estimated}");
        // At the declared noise the covariance is rescaled by 1/σ̂ratio².
        let ratio = cal.sigma_hat.unwrap();
        let expected = (propagated / (ratio * ratio)).sqrt();
        assert!(
            relative(declared, expected) < 1e-4,
            "{declared} vs {expected}"
        );
    }

    #[test]
    fn a_cross_validation_adds_three_new_noise_variances_per_reading() {
        let (setup, outcome) = puma_tool();
        let cal = &outcome.fit.calibration;
        // Not simulated and no validation file: the fitted poses are predicted.
        let loo = Validated {
            kind: ValidationKind::Loo,
            reregistered: false,
            held_out: CrossValidation::default(),
        };
        let (estimated, declared) =
            predicted_validation_rms(setup, cal, &outcome.measured, Some(&loo)).unwrap();
        let propagated = propagated_by_differences(cal, &outcome.measured.all());
        let sigma = setup.setup().noise.position_m;
        let ratio = cal.sigma_hat.unwrap();
        let sigma_hat = ratio * sigma;
        let expected = (3.0 * sigma_hat * sigma_hat + propagated).sqrt();
        assert!(
            relative(estimated, expected) < 1e-4,
            "{estimated} vs {expected}"
        );
        let expected = (3.0 * sigma * sigma + propagated / (ratio * ratio)).sqrt();
        assert!(
            relative(declared, expected) < 1e-4,
            "{declared} vs {expected}"
        );
    }

    #[test]
    fn nothing_is_predicted_without_a_validation_or_a_covariance() {
        let (setup, outcome) = puma_tool();
        let cal = &outcome.fit.calibration;
        assert!(predicted_validation_rms(setup, cal, &outcome.measured, None).is_none());
        let mut bare = cal.clone();
        bare.covariance = None;
        let v = outcome.validation.as_ref();
        assert!(predicted_validation_rms(setup, &bare, &outcome.measured, v).is_none());
    }

    /// The fixture's calibration with covariance `m` of its first three
    /// estimated parameters, and their ids.
    fn with_covariance(m: DMatrix<f64>) -> (Calibration, Vec<String>) {
        let mut cal = puma_tool().1.fit.calibration.clone();
        let first: Vec<_> = cal
            .parameters
            .iter()
            .filter(|p| p.status.is_estimated())
            .take(3)
            .map(|p| (p.unknown, p.id.clone()))
            .collect();
        cal.covariance = Some(Covariance {
            unknowns: first.iter().map(|(u, _)| *u).collect(),
            matrix: m,
        });
        (cal, first.into_iter().map(|(_, id)| id).collect())
    }

    #[test]
    fn only_pairs_correlated_beyond_the_threshold_are_reported_with_their_rho() {
        // σ = 1, 2, 3; ρ01 = 0.99, ρ02 = 0.95 (not beyond), ρ12 = −0.97.
        let (s0, s1, s2) = (1.0, 2.0, 3.0);
        let c01 = 0.99 * s0 * s1;
        let c02 = 0.95 * s0 * s2;
        let c12 = -0.97 * s1 * s2;
        let m = DMatrix::from_row_slice(
            3,
            3,
            &[s0 * s0, c01, c02, c01, s1 * s1, c12, c02, c12, s2 * s2],
        );
        let (cal, ids) = with_covariance(m);
        let found = strong_correlations(&cal);
        assert_eq!(found.len(), 2, "{found:?}");
        assert_eq!(
            (found[0].a.as_str(), found[0].b.as_str()),
            (&*ids[0], &*ids[1])
        );
        assert!((found[0].rho - 0.99).abs() < 1e-12);
        assert_eq!(
            (found[1].a.as_str(), found[1].b.as_str()),
            (&*ids[1], &*ids[2])
        );
        assert!((found[1].rho + 0.97).abs() < 1e-12);
    }

    #[test]
    fn no_covariance_or_independent_estimates_correlate_nothing() {
        let (cal, _) = with_covariance(DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![
            1e-8, 4e-6, 9e-10,
        ])));
        assert!(strong_correlations(&cal).is_empty());
        let mut bare = cal;
        bare.covariance = None;
        assert!(strong_correlations(&bare).is_empty());
    }

    fn iteration(batch: Option<usize>, steps: &[(&str, f64)]) -> Iteration {
        Iteration {
            batch,
            poses: 10,
            step_norm: 0.0,
            lambda: None,
            rms_m: 0.0,
            max_m: 0.0,
            estimates: BTreeMap::new(),
            steps: steps.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
            reading_errors_m: Vec::new(),
        }
    }

    /// The fixture's calibration with `a` and `b` identifiable, `weak`
    /// weak, and `iterations`.
    fn with_iterations(iterations: Vec<Iteration>) -> Calibration {
        let mut cal = puma_tool().1.fit.calibration.clone();
        for (p, (id, status)) in cal.parameters.iter_mut().zip([
            ("a", Status::Identifiable),
            ("b", Status::Identifiable),
            ("weak", Status::Weak),
        ]) {
            p.id = id.into();
            p.status = status;
        }
        for p in cal.parameters.iter_mut().skip(3) {
            p.status = Status::Unidentifiable;
        }
        cal.iterations = iterations;
        cal
    }

    #[test]
    fn the_paper_rule_takes_the_largest_identifiable_step_in_mm_or_mrad() {
        let cal = with_iterations(vec![
            iteration(Some(1), &[("a", 2e-3), ("b", -5e-3), ("weak", 1.0)]),
            iteration(Some(2), &[("a", -4e-5), ("b", 1e-5), ("weak", 1.0)]),
            iteration(Some(3), &[("a", 3e-6), ("b", -2e-6), ("weak", 1.0)]),
            iteration(None, &[("a", 1e-7)]),
        ]);
        let check = paper_check(&cal, 3, 0.01).unwrap();
        // Steps in mm / mrad: max(2, 5), max(0.04, 0.01), max(0.003, 0.002), 1e-4;
        // the weak parameter's 1000 never counts.
        let expected = [5.0, 0.04, 0.003, 1e-4];
        assert_eq!(check.steps_mm_mrad.len(), 4);
        for (s, e) in check.steps_mm_mrad.iter().zip(expected) {
            assert!((s - e).abs() < 1e-12 * e.max(1.0), "{s} vs {e}");
        }
        // The last batch's iteration is the third (the fourth refines).
        assert!((check.last_batch_step_mm_mrad - 0.003).abs() < 1e-15);
        assert_eq!(check.first_iteration_below, Some(3));
        assert!(check.met);
        assert_eq!(check.tolerance_mm_mrad, 0.01);
        // A looser tolerance is met at the second iteration, a tighter one never.
        assert_eq!(
            paper_check(&cal, 3, 0.1).unwrap().first_iteration_below,
            Some(2)
        );
        let strict = paper_check(&cal, 3, 1e-5).unwrap();
        assert_eq!(strict.first_iteration_below, None);
        assert!(!strict.met);
    }

    #[test]
    fn the_paper_rule_needs_two_batches_and_the_last_batch_fitted() {
        let cal = with_iterations(vec![
            iteration(Some(1), &[("a", 1e-3)]),
            iteration(Some(2), &[("a", 1e-6)]),
        ]);
        assert!(paper_check(&cal, 1, 0.01).is_none());
        assert!(paper_check(&cal, 0, 0.01).is_none());
        // Stopped before batch 3: no last-batch step.
        assert!(paper_check(&cal, 3, 0.01).is_none());
        let two = paper_check(&cal, 2, 0.01).unwrap();
        assert!((two.last_batch_step_mm_mrad - 1e-3).abs() < 1e-15);
    }
}
