//! The report of a run: one typed value, serialised as report.json (SI
//! units, every number's unit in its key or beside it; its JSON Schema is
//! schemas/report.schema.json, generated from these types), and read back
//! by `robocal report` to draw the page again. It holds only what the run
//! knows: provenance of its inputs, a truth column only for simulations,
//! compensation figures that say whether they come from the identified
//! model or from a true robot.
//!
//! The parts a saved calibration holds too (chain, models, covariance,
//! inputs, verdict) are robocal-saved's types, and a parameter's estimate
//! is the solver's own: one definition each, serialised where it is
//! defined. [`Report::new`] (in `build`) makes the report from a run.

use std::ops::Deref;

use robocal_common::{Finding, ValidationKind, Verdict};
use robocal_config::schema::SelectModelConfig;
use robocal_run::stats::{Correlation, PaperCheck};
use robocal_saved::records::{
    ChainReport, CovarianceReport, Inputs, MeasurementReport, ModelsReport, Outputs, PoseReport,
    SourceReport,
};
use robocal_solver::calibrate::{Candidate, EvidenceScore};
use robocal_solver::compensate::TargetFrame;
use robocal_solver::{Iteration, Loss, ParameterEstimate, Termination, Unit};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

pub(crate) mod build;

pub use build::MAX_REPORTED_READINGS;

/// The version of robocal that wrote a report.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// One parameter: the solver's estimate, and for simulations what it
/// should have found.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ParameterRow {
    /// The estimate, σ, status and dependences (m or rad, per its unit).
    #[serde(flatten)]
    pub parameter: ParameterEstimate<()>,
    /// Simulations: what the estimate should equal up to its σ. For an
    /// estimated parameter its *equivalent truth*: the value the same
    /// identified set takes when fitted to noise-free readings of the true
    /// robot at the same poses (for a `combined` one this carries what it
    /// absorbs). For an unidentifiable one, its true value.
    pub truth: Option<f64>,
    /// Simulations: the parameter's value on the true robot (frames and
    /// markers relative to the start frames, like the estimates).
    pub raw_truth: Option<f64>,
}

impl Deref for ParameterRow {
    type Target = ParameterEstimate<()>;

    fn deref(&self) -> &ParameterEstimate<()> {
        &self.parameter
    }
}

/// The prior of a MAP identification (`parameters.prior`, or the
/// empirical-Bayes candidate chosen by `select_model: evidence`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct PriorReport {
    /// Whether a scale was estimated by maximising the marginal likelihood.
    pub empirical: bool,
    /// Whether the lengths' scale was.
    #[serde(default)]
    pub length_empirical: bool,
    /// Whether the angles' scale was.
    #[serde(default)]
    pub angle_empirical: bool,
    /// σ of the lengths without their own, m (none: unpenalised).
    pub length_m: Option<f64>,
    /// σ of the angles without their own, rad (none: unpenalised).
    pub angle_rad: Option<f64>,
    /// `nominal`, or the earlier calibration's report the mean came from
    /// (as `parameters.prior.mean` wrote it).
    pub mean: String,
    /// sha256 of that report's bytes.
    #[serde(default)]
    pub mean_sha256: Option<String>,
    /// The effective number of parameters γ (frame and markers count 1 each).
    pub effective_parameters: f64,
    /// ln p(data | model), residuals in units of the declared noise.
    pub log_evidence: f64,
    /// Parameters whose posterior σ is above 0.9 × their prior σ (status `prior`).
    pub prior_dominated: Vec<String>,
}

/// Expected deviation sizes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Scaling {
    /// Of a length, m.
    pub length_m: f64,
    /// Of an angle, rad.
    pub angle_rad: f64,
}

/// The rank analysis at the estimate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct IdentifiabilityReport {
    /// Numerical rank of the scaled identification Jacobian.
    pub rank: usize,
    /// Parameters asked for (with the frames and markers).
    pub n_params: usize,
    /// Condition number of the scaled identifiable columns.
    pub condition_number: Option<f64>,
    /// Ids kept at their start.
    pub unidentifiable: Vec<String>,
    /// Ids estimated with a large σ.
    pub weak: Vec<String>,
    /// Ids whose estimates stand for a redundant group.
    pub combined: Vec<String>,
    /// The columns' scale and the weak rule's unit.
    pub scaling: Scaling,
    /// Relative pivot tolerance of the rank decision.
    pub rank_tolerance: f64,
    /// Weak when σ > this × the expected size.
    pub weak_ratio: f64,
    /// Singular values of the scaled identification Jacobian at the
    /// final estimate (every unknown asked for, largest first; units of the
    /// instrument's σ per expected deviation size).
    #[serde(default)]
    pub singular_values: Vec<f64>,
}

/// The uncalibrated reference that "before" errors are of.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Baseline {
    /// The nominal model through the known frames.
    Nominal,
    /// The nominal geometry with the frames fitted to the data.
    NominalFramesFitted,
}

impl std::fmt::Display for Baseline {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Baseline::Nominal => "nominal",
            Baseline::NominalFramesFitted => "nominal geometry, frames fitted",
        })
    }
}

/// What a model-selection score is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Criterion {
    /// The Bayesian information criterion (dimensionless; lower is better).
    Bic,
    /// Cross-validated marker position RMS, m (lower is better).
    CvRmsM,
}

/// Errors of the fitted poses before and after calibration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct FitReport {
    /// Poses fitted.
    pub poses: usize,
    /// Marker readings fitted.
    pub readings: usize,
    /// What "before" is.
    pub before: Baseline,
    /// Position RMS before, m.
    pub rms_before_m: f64,
    /// Position RMS after, m.
    pub rms_after_m: f64,
    /// Largest position error before, m.
    pub max_before_m: f64,
    /// Largest position error after, m.
    pub max_after_m: f64,
    /// Orientation RMS before, rad (pose data).
    pub orientation_rms_before_rad: Option<f64>,
    /// Orientation RMS after, rad (pose data).
    pub orientation_rms_after_rad: Option<f64>,
}

/// Held-out errors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ValidationReport {
    /// `simulated`, `loo`, `kfold`, `holdout` or `file`.
    pub kind: ValidationKind,
    /// Held-out poses.
    pub poses: usize,
    /// Held-out marker readings.
    pub readings: usize,
    /// Position RMS before calibration, m.
    pub rms_before_m: f64,
    /// Position RMS after calibration, m.
    pub rms_after_m: f64,
    /// Largest position error before, m.
    pub max_before_m: f64,
    /// Largest position error after, m.
    pub max_after_m: f64,
    /// Pose data: the orientation RMS before calibration, rad.
    #[serde(default)]
    pub orientation_rms_before_rad: Option<f64>,
    /// Pose data: the orientation RMS after calibration, rad.
    #[serde(default)]
    pub orientation_rms_after_rad: Option<f64>,
    /// Pose data: the largest orientation error before, rad.
    #[serde(default)]
    pub orientation_max_before_rad: Option<f64>,
    /// Pose data: the largest orientation error after, rad.
    #[serde(default)]
    pub orientation_max_after_rad: Option<f64>,
    /// Cross-validation: the robot parameters each fold's selection kept.
    pub parameters_per_fold: Vec<usize>,
    /// Cross-validation with `select_model: evidence`: the candidate each
    /// fold chose (`frames_only`, `sparse`, `prior`).
    #[serde(default)]
    pub candidate_per_fold: Vec<Candidate>,
    /// Cross-validation: each fold's held-out RMS before calibration, m.
    #[serde(default)]
    pub fold_rms_before_m: Vec<f64>,
    /// Cross-validation: each fold's held-out RMS after calibration, m.
    #[serde(default)]
    pub fold_rms_after_m: Vec<f64>,
    /// A validation file: its path, sha256, rows and markers.
    pub source: Option<SourceReport>,
    /// A re-registered validation file: what was re-fitted on its data
    /// (`frame`, `frame_and_markers`), each fold through frames fitted to
    /// the others.
    #[serde(default)]
    pub reregistered: Option<String>,
}

/// The frames between the robot and the instrument, as identified.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct FramesReport {
    /// Whether they were estimated (else known).
    pub estimated: bool,
    /// The base link's pose in the measurement frame.
    pub base_in_measurement_frame: PoseReport,
    /// Its inverse.
    pub measurement_frame_in_base: PoseReport,
    /// Each marker's pose on the tip link.
    pub markers_in_tip: Vec<PoseReport>,
    /// The markers' numbers, as in the measurement file.
    pub marker_numbers: Vec<usize>,
    /// The base link's physical pose in the measurement frame: the
    /// measurement frame composed with the identified `base.*` parameters
    /// (where the drawn base link sits for the calibrated robot); equal to
    /// `base_in_measurement_frame` when no `base.*` is identified.
    #[serde(default)]
    pub physical_base_in_measurement_frame: Option<PoseReport>,
    /// Each marker's physical pose on the drawn tip link (flange): the
    /// identified `tool.*` parameters composed with the marker's offset;
    /// equal to `markers_in_tip` when no `tool.*` is identified.
    #[serde(default)]
    pub physical_markers_in_tip: Vec<PoseReport>,
}

/// The noise estimated from the residuals, each kind's from its own
/// residuals (pose data: variance components).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct NoiseEstimate {
    /// Per position coordinate, m.
    pub position_m: Option<f64>,
    /// Per orientation axis, rad (pose data).
    pub orientation_rad: Option<f64>,
    /// Each measured kind's noise, estimated beside its declared value.
    #[serde(default)]
    pub kinds: Vec<NoiseLevel>,
}

/// One measured kind's noise level.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct NoiseLevel {
    /// `position` (per coordinate) or `orientation` (per axis).
    pub kind: robocal_solver::identify::components::NoiseKind,
    /// Its unit: `m` or `rad`.
    pub unit: String,
    /// The declared σ (measurements.noise), in `unit`.
    pub declared: f64,
    /// σ̂ of this kind from its residuals, in `unit`; `None` without redundancy.
    pub estimated: Option<f64>,
    /// estimated / declared (dimensionless): 1 when declared right.
    pub ratio: Option<f64>,
    /// Its equations.
    pub equations: usize,
    /// Its residual degrees of freedom (equations minus its share of the
    /// estimated parameters).
    pub residual_dof: f64,
}

/// One step of model selection.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct StepReport {
    /// The robot parameters this step adds.
    pub added: Vec<String>,
    /// Robot parameters in the model after this step.
    pub parameters: usize,
    /// Its score (see `criterion`); none when its fit failed.
    pub score: Option<f64>,
    /// Why its fit failed, if it did.
    pub failure: Option<String>,
    /// Whether the chosen model contains this step.
    pub in_model: bool,
}

/// How the parameters were chosen.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ModelSelectionReport {
    /// The configuration's word: `none`, `bic`, `bic-forward`, `cv` or `evidence`.
    pub method: SelectModelConfig,
    /// What a step's score is; none without selection (`bic` for
    /// `evidence`, whose steps are its sparse candidate's forward path).
    pub criterion: Option<Criterion>,
    /// The steps, in order (for `evidence`, the sparse candidate's forward
    /// path: `in_model` refers to that candidate, whether or not it was chosen).
    pub steps: Vec<StepReport>,
    /// Robot parameters in the chosen model.
    pub chosen_parameters: usize,
    /// `evidence`: its candidates and their scores (empty otherwise).
    #[serde(default)]
    pub evidence: Vec<EvidenceScore>,
}

/// The estimate's uncertainty, propagated.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct UncertaintyReport {
    /// Pairs of estimates correlated with |ρ| > 0.95.
    pub correlations_above_0_95: Vec<Correlation>,
    /// The validation RMS the covariance predicts, m (none without a
    /// validation or a covariance); it scales with the noise σ̂ estimated
    /// from the residuals.
    pub predicted_validation_rms_m: Option<f64>,
    /// The same at the declared noise, m: a function of the poses alone.
    /// For a simulation's noise-free validation poses it is the model error
    /// alone, what `robocal plan` predicts for the poses; with measured
    /// validation readings it adds their declared noise (3σ² a reading).
    #[serde(default)]
    pub predicted_validation_rms_declared_m: Option<f64>,
    /// Pose data: the validation orientation RMS the covariance predicts,
    /// rad (σ̂ times the declared orientation noise for a new reading's
    /// noise, plus the estimate's uncertainty propagated).
    #[serde(default)]
    pub predicted_validation_orientation_rms_rad: Option<f64>,
}

/// A pose the robust loss down-weighted.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct DownWeighted {
    /// 1-based pose of the fitted set.
    pub pose: usize,
    /// Its line in the measurement file.
    pub line: Option<usize>,
    /// Its weight, 0..1.
    pub weight: f64,
}

/// The scale of a robust loss.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ScaleReport {
    /// A multiple of the median pose's RMS residual.
    MedianMultiple {
        /// The multiple.
        factor: f64,
    },
    /// An absolute residual size.
    Absolute {
        /// Per coordinate, m.
        scale_m: f64,
    },
}

/// The robust loss and what it did.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct RobustReport {
    /// `huber` or `cauchy`; none for plain least squares.
    pub loss: Option<Loss>,
    /// Its scale.
    pub scale: Option<ScaleReport>,
    /// Poses with a weight below 0.99.
    pub down_weighted: Vec<DownWeighted>,
}

/// A joint of the chain and its unit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct JointUnit {
    /// The joint.
    pub name: String,
    /// `rad` (revolute) or `m` (prismatic).
    pub unit: Unit,
}

/// One compensated target.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct TargetReport {
    /// Target position in the compensation frame, m.
    pub target_m: [f64; 3],
    /// Target orientation (roll, pitch, yaw), rad, for pose targets.
    pub target_rpy_rad: Option<[f64; 3]>,
    /// Joint values of the nominal IK (units of `joints`).
    pub joints_nominal: Vec<f64>,
    /// Corrected joint values.
    pub joints_corrected: Vec<f64>,
    /// Correction: corrected − nominal.
    pub joint_correction: Vec<f64>,
    /// Position error the identified model predicts at the corrected joints, m.
    pub predicted_error_m: f64,
    /// Orientation error the identified model predicts, rad (pose targets).
    pub predicted_orientation_error_rad: Option<f64>,
    /// 1σ position uncertainty of the compensated point, √trace(J·C·Jᵀ), m
    /// (none without a covariance: a fit with no redundancy).
    pub uncertainty_m: Option<f64>,
    /// Pose targets: 1σ orientation uncertainty of the compensated frame, rad.
    pub orientation_uncertainty_rad: Option<f64>,
    /// Simulations: the true robot's position error at the nominal joints, m.
    pub true_error_before_m: Option<f64>,
    /// Simulations: the true robot's position error at the corrected joints, m.
    pub true_error_after_m: Option<f64>,
    /// Simulations, pose targets: orientation error before, rad.
    pub true_orientation_error_before_rad: Option<f64>,
    /// Simulations, pose targets: orientation error after, rad.
    pub true_orientation_error_after_rad: Option<f64>,
}

/// The compensation of the configured targets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct CompensationReport {
    /// The frame targets are given, compensated and judged in.
    pub frame: TargetFrame,
    /// The compensated point: this marker (its number as in the file; 1
    /// for simulations and known frames).
    pub marker: usize,
    /// The chain's joints, with units.
    pub joints: Vec<JointUnit>,
    /// The joints the compensation could move.
    pub moved: Vec<String>,
    /// The targets.
    pub targets: Vec<TargetReport>,
}

/// Everything a run knows, SI units throughout.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Report {
    /// The robocal version that wrote it.
    pub robocal_version: String,
    /// The files read, with their hashes.
    pub inputs: Inputs,
    /// The robot's name.
    pub robot: String,
    /// The chain.
    pub chain: ChainReport,
    /// What was measured, and where it came from.
    pub measurement: MeasurementReport,
    /// Notes: legal but suspicious settings and data (the set-up's
    /// findings).
    pub notes: Vec<Finding>,
    /// Everything the run noticed, each with its severity and kind: the
    /// notes, parameters kept nominal or standing for a group, weak ones,
    /// signs of overfitting, details left out of the report.
    #[serde(default)]
    pub findings: Vec<Finding>,
    /// Every parameter.
    pub parameters: Vec<ParameterRow>,
    /// The rank analysis.
    pub identifiability: IdentifiabilityReport,
    /// Covariance of the estimated parameters (none without redundancy).
    pub covariance: Option<CovarianceReport>,
    /// σ̂: the residuals' RMS in units of the declared noise (none without redundancy).
    pub sigma_hat: Option<f64>,
    /// The residual's degrees of freedom: equations − estimated parameters.
    pub residual_dof: usize,
    /// The noise per coordinate estimated from the residuals.
    pub noise_estimate: NoiseEstimate,
    /// The solver's iterations.
    pub iterations: Vec<Iteration>,
    /// Why the solver stopped.
    pub termination: Termination,
    /// The paper's stopping rule, for multi-batch campaigns.
    pub paper_check: Option<PaperCheck>,
    /// Errors of the fitted poses.
    pub fit: FitReport,
    /// Held-out errors.
    pub validation: Option<ValidationReport>,
    /// The frames, as identified.
    pub frames: FramesReport,
    /// The models and frames exactly, for later tools (absent from reports
    /// written before `robocal compensate` existed).
    #[serde(default)]
    pub models: Option<ModelsReport>,
    /// How the parameters were chosen.
    pub model_selection: ModelSelectionReport,
    /// The prior of a MAP identification (none for least squares).
    #[serde(default)]
    pub prior: Option<PriorReport>,
    /// Propagated uncertainty.
    pub uncertainty: UncertaintyReport,
    /// Signs of overfitting (warnings; also among `findings`).
    pub overfitting: Vec<Finding>,
    /// The robust loss.
    pub robust: RobustReport,
    /// The compensation.
    pub compensation: Option<CompensationReport>,
    /// The verdict.
    pub quality: Verdict,
    /// The files written (set by the front end that writes them).
    pub outputs: Option<Outputs>,
}

impl Report {
    /// The parameter with id `id`.
    pub fn parameter(&self, id: &str) -> Option<&ParameterRow> {
        self.parameters.iter().find(|p| p.id == id)
    }

    /// report.json's text: pretty JSON and a final newline.
    pub fn to_json(&self) -> String {
        let mut text = serde_json::to_string_pretty(self).unwrap_or_default();
        text.push('\n');
        text
    }

    /// The JSON Schema of report.json, generated from this type (the text of
    /// `schemas/report.schema.json`).
    pub fn json_schema() -> String {
        let schema = schemars::schema_for!(Report);
        let mut text = serde_json::to_string_pretty(&schema).unwrap_or_default();
        text.push('\n');
        text
    }
}

#[cfg(test)]
mod tests;
