//! Executing a plan: measure (or read), fit, validate, compensate, export.
//!
//! One function, [`execute`], in the order the results depend on each
//! other; each step is a function of its own module, so a front end or a
//! test can also run one alone. Nothing here writes a file or prints: the
//! outcome is returned whole, and a front end decides what to keep.

use std::time::Instant;

use robocal_model::export::calibrated_urdf;
use robocal_solver::calibrate::{Fit, ModelSelection};
use robocal_solver::progress::Progress;
use robocal_solver::{Estimate, IdentifyError, Observation};

use crate::compensation::{compensate_all, Compensated};
use crate::error::Error;
use crate::exports::{export, Exportable};
use crate::measured::{measure, Measured};
use crate::plan::RunPlan;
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
    /// The compensated targets.
    pub compensation: Vec<Compensated>,
    /// The calibrated URDF text.
    pub calibrated_urdf: String,
    /// The exports `output.formats` asks for: file name and text.
    pub exports: Vec<(String, String)>,
    /// Wall-clock time of each stage (not part of the report: it changes
    /// from run to run).
    pub timing: Timing,
}

/// Wall-clock seconds of the stages of [`execute`]; timing.json holds them.
/// Identification and the baseline run at the same time, and so do the
/// validation and the equivalent truth: their times overlap.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Timing {
    /// Simulating the campaign (0 for a file, read with the plan).
    pub measure_s: f64,
    /// Identification: the start frames, the iterations, model selection.
    pub identify_s: f64,
    /// The uncalibrated reference (frames fitted on nominal geometry).
    pub baseline_s: f64,
    /// Validation (cross-validation refits, or predictions).
    pub validate_s: f64,
    /// The equivalent truth (simulations) and the predicted validation RMS.
    pub truth_s: f64,
    /// Compensation and the calibrated URDF.
    pub compensate_s: f64,
}

impl Outcome {
    /// The poses of the final fit (all of them, or the newest batch, unless
    /// the iterations stopped early): what its statistics describe.
    pub fn fitted(&self) -> std::borrow::Cow<'_, [Observation]> {
        self.fit.calibration.fitted_poses(&self.measured.batches)
    }
}

fn identify_error(plan: &RunPlan) -> impl Fn(IdentifyError) -> Error + '_ {
    |cause| Error::Identify {
        path: plan.config_path.clone(),
        cause,
    }
}

/// `f`'s result and its wall-clock time, s.
fn timed<T>(f: impl FnOnce() -> T) -> (T, f64) {
    let t = Instant::now();
    (f(), t.elapsed().as_secs_f64())
}

/// Measures (or reads), identifies, validates, compensates and exports.
pub fn execute(plan: &RunPlan, progress: &dyn Progress) -> Result<Outcome, Error> {
    let simulated = plan.simulation().is_some();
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
    let measured = measure(plan);
    if simulated {
        progress.end();
    }
    timing.measure_s = lap();
    // Model selection reports its own steps; a single fit is one task.
    let single = plan.identification.selection == ModelSelection::None;
    if single {
        progress.begin("identification", None);
    }
    // Identification and the baseline are independent: together, each
    // core fills the other's serial stretches. (The first error is the
    // identification's, as when they ran one after the other.)
    let ((fit, identify_s), (baseline, baseline_s)) = rayon::join(
        || timed(|| plan.identification.fit_with(&measured.batches, progress)),
        || timed(|| plan.identification.baseline(&measured.batches)),
    );
    if single {
        progress.end();
    }
    let fit = fit.map_err(identify_error(plan))?;
    let baseline = baseline.map_err(identify_error(plan))?;
    (timing.identify_s, timing.baseline_s) = (identify_s, baseline_s);
    lap();
    // Validation and the equivalent truth, likewise.
    let fitted = fit.calibration.fitted_poses(&measured.batches);
    let ((validation, validate_s), (equivalent_truth, truth_s)) = rayon::join(
        || timed(|| validate(plan, &measured, &fit, &baseline, progress)),
        || {
            timed(|| {
                let truth = measured.truth.as_ref()?;
                Some(crate::truth::equivalent_truth(plan, &fit, truth, &fitted))
            })
        },
    );
    let validation = validation?;
    let predicted = crate::stats::predicted_validation_rms(
        plan,
        &fit.calibration,
        &measured,
        validation.as_ref(),
    );
    let predicted_validation_rms_m = predicted.map(|p| p.0);
    let predicted_validation_rms_declared_m = predicted.map(|p| p.1).filter(|v| v.is_finite());
    (timing.validate_s, timing.truth_s) = (validate_s, truth_s);
    lap();
    let compensation = compensate_all(plan, &fit, &baseline, measured.truth.as_ref())?;
    let urdf = &plan.robot;
    let calibrated_urdf = calibrated_urdf(
        &urdf.urdf.text,
        &urdf.tree,
        &urdf.chain,
        plan.nominal(),
        &fit.calibration.estimate.model,
    )
    .map_err(|cause| Error::Export {
        path: urdf.urdf.path.clone(),
        cause,
    })?;
    let exportable = Exportable {
        tree: &urdf.tree,
        chain: &urdf.chain,
        nominal: plan.nominal(),
        calibrated: &fit.calibration.estimate.model,
    };
    let mut exports = Vec::new();
    for &format in &plan.formats {
        exports.extend(export(&exportable, format).map_err(|cause| Error::Export {
            path: urdf.urdf.path.clone(),
            cause,
        })?);
    }
    timing.compensate_s = lap();
    Ok(Outcome {
        measured,
        fit,
        baseline,
        equivalent_truth,
        validation,
        predicted_validation_rms_m,
        predicted_validation_rms_declared_m,
        compensation,
        calibrated_urdf,
        exports,
        timing,
    })
}
