//! Statistics of a finished calibration: the validation error its
//! covariance predicts, strongly correlated estimates, and the paper's
//! stopping rule.

use robocal_solver::uncertainty::position_variances;
use robocal_solver::{Calibration, Observation, Status};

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
    let (data, new_noise): (Vec<Observation>, bool) = match (validation?, &setup.validation) {
        (v, _) if v.kind == ValidationKind::Simulated => (
            measured
                .truth
                .as_ref()
                .map(|t| t.validation.clone())
                .unwrap_or_default(),
            false,
        ),
        (_, Some(Validation::File(f))) => (f.data.observations.clone(), true),
        _ => (measured.all(), true),
    };
    let variances = position_variances(cal, &data)?;
    if variances.is_empty() {
        return None;
    }
    let propagated = variances.iter().sum::<f64>() / variances.len() as f64;
    let ratio = cal.sigma_hat?;
    let declared = setup.setup().noise.position_m;
    let noise = |sigma: f64| if new_noise { 3.0 * sigma * sigma } else { 0.0 };
    let estimated = (noise(ratio * declared) + propagated).sqrt();
    // The covariance is σ̂²·(JᵀJ)⁻¹ in units of the declared σ.
    let at_declared = if ratio > 0.0 {
        (noise(declared) + propagated / (ratio * ratio)).sqrt()
    } else {
        f64::NAN
    };
    Some((estimated, at_declared))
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
