//! The report of a run: one typed value, serialised as report.json (SI
//! units, every number's unit in its key or beside it), and read back by
//! later tools. It holds only what the run knows: provenance of its inputs,
//! a truth column only for simulations, compensation figures that say
//! whether they come from the identified model or from a true robot.

use std::collections::BTreeMap;

use robocal_model::XyzRpy;
use robocal_solver::calibrate::{rms, ModelSelection};
use robocal_solver::compensate::{PoseError, Target};
use robocal_solver::measurement::{orientation_errors, position_errors, rms_max};
use robocal_solver::{
    Calibration, Dependence, Frames, Loss, MeasurementKind, RobustScale, Scheme, Status,
    Termination, Unknown,
};
use serde::{Deserialize, Serialize};

use crate::config::SelectModelConfig;
use crate::execute::Outcome;
use crate::notes::Note;
use crate::plan::{RunPlan, TargetFrame};
use crate::quality::{overfitting, Overfitting, Problem};
use crate::sources::Source;
use crate::stats::{paper_check, strong_correlations, Correlation, PaperCheck};
use crate::validation::ValidationKind;
use robocal_model::tables::{DhTable, UrdfJointTable};

/// Most per-reading errors of all iterations together that a report holds;
/// beyond, only the last iteration's (so that the report's size stays in
/// proportion to the data, not to iterations × data).
pub const MAX_REPORTED_READINGS: usize = 100_000;

/// The version of robocal that wrote a report.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// A finding with its message, as the report lists it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Said<T> {
    /// The finding, with its data.
    #[serde(flatten)]
    pub what: T,
    /// What it means, in words.
    pub message: String,
}

impl<T: std::fmt::Display> Said<T> {
    /// The finding and its message.
    pub fn new(what: T) -> Said<T> {
        let message = what.to_string();
        Said { what, message }
    }
}

/// A file the run read.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InputFile {
    /// Its path: the configuration by its file name, other files as the
    /// configuration names them (relative to its folder).
    pub path: String,
    /// sha256 of its bytes.
    pub sha256: String,
}

/// The files the run read.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Inputs {
    /// The configuration.
    pub config: InputFile,
    /// The robot description.
    pub urdf: InputFile,
}

/// The chain calibrated.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ChainReport {
    /// Base link.
    pub base_link: String,
    /// Tip link.
    pub tip_link: String,
    /// The moving joints, base to tip.
    pub joints: Vec<String>,
    /// Every URDF joint of the path, fixed ones included, base to tip, as
    /// the URDF wrote it (what the exports rewrite).
    #[serde(default)]
    pub urdf_joints: Vec<UrdfJointTable>,
}

/// Where the measurements came from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SourceReport {
    /// A simulated campaign.
    Simulate {
        /// Seed of every random stream.
        seed: u64,
        /// Number of batches.
        batches: usize,
        /// Poses per batch.
        poses_per_batch: usize,
        /// `cumulative` or `newest`.
        fit: Scheme,
        /// Noise-free validation poses.
        validation_poses: usize,
        /// The `poses_file` measured at, as the configuration names it
        /// (absent for random poses).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        poses_file: Option<String>,
        /// Its sha256.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        poses_file_sha256: Option<String>,
    },
    /// A measurement file.
    File {
        /// The file.
        path: String,
        /// sha256 of its bytes.
        sha256: String,
        /// Data rows read (poses).
        rows: usize,
        /// Marker numbers used, as in the file's columns.
        markers: Vec<usize>,
    },
}

/// What was measured.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MeasurementReport {
    /// `position` or `pose`.
    #[serde(rename = "type")]
    pub kind: MeasurementKind,
    /// The measured point on the tip link (known frames), m.
    pub point_m: Option<[f64; 3]>,
    /// Declared instrument σ per position axis, m.
    pub noise_position_m: f64,
    /// Declared σ per orientation axis, rad (pose data).
    pub noise_orientation_rad: Option<f64>,
    /// The source.
    pub source: SourceReport,
}

/// The unit of a parameter.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Unit {
    /// Metres.
    #[serde(rename = "m")]
    Metre,
    /// Radians.
    #[serde(rename = "rad")]
    Radian,
}

impl Unit {
    fn of(u: Unknown) -> Unit {
        if u.is_angle() {
            Unit::Radian
        } else {
            Unit::Metre
        }
    }
}

/// One term of a dependence: another parameter and its factor. In a
/// parameter's `absorbs` list the factor is in units of that parameter per
/// unit of the other (its estimate carries factor × the other's deviation);
/// in `trades_with` it is in units of the other per unit of this one (a
/// change of this one looks like factor × that change of the other).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Term {
    /// The other parameter.
    pub id: String,
    /// k of J_absorbed ≈ k·J_estimated (see the type's documentation).
    pub factor: f64,
}

impl Term {
    fn from(d: &Dependence) -> Term {
        Term {
            id: d.id.clone(),
            factor: d.factor,
        }
    }
}

/// One parameter: its values in its unit (m or rad).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParameterReport {
    /// Stable id.
    pub id: String,
    /// `m` or `rad`.
    pub unit: Unit,
    /// Start value (frame and marker rotations relative to the start: 0).
    pub nominal: f64,
    /// Estimate (the start for unidentifiable ones).
    pub estimate: f64,
    /// Standard deviation.
    pub std: Option<f64>,
    /// `identifiable`, `weak`, `combined`, `prior` or `unidentifiable`.
    pub status: Status,
    /// For `combined`: the unidentifiable parameters its estimate carries.
    pub absorbs: Vec<Term>,
    /// For `unidentifiable`: the estimated parameters it trades with.
    pub trades_with: Vec<Term>,
    /// An unidentifiable parameter with no effect at all.
    pub no_effect: bool,
    /// Simulations: what the estimate should equal up to its σ. For an
    /// estimated parameter its *equivalent truth*: the value the same
    /// identified set takes when fitted to noise-free readings of the true
    /// robot at the same poses (for a `combined` one this carries what it
    /// absorbs). For an unidentifiable one, its true value.
    pub truth: Option<f64>,
    /// Simulations: the parameter's value on the true robot (frames and
    /// markers relative to the start frames, like the estimates).
    pub raw_truth: Option<f64>,
    /// Its prior σ under a prior (robot parameters only), in `unit` (m or rad).
    #[serde(default)]
    pub prior_std: Option<f64>,
    /// Its prior mean under a prior, in `unit` (m or rad).
    #[serde(default)]
    pub prior_mean: Option<f64>,
}

/// The prior of a MAP identification (`parameters.prior`, or the
/// empirical-Bayes candidate chosen by `select_model: evidence`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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

/// One candidate of `select_model: evidence`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvidenceReport {
    /// `frames_only`, `sparse` (BIC forward) or `prior` (complete, under the prior).
    pub candidate: robocal_solver::calibrate::Candidate,
    /// Robot parameters it estimates.
    pub parameters: usize,
    /// Its effective number of parameters, frames and markers included.
    pub effective_parameters: Option<f64>,
    /// ln p(data | model); for `sparse` −BIC/2 − (m/2)(1 + ln 2π).
    pub log_evidence: Option<f64>,
    /// ln of its prior probability among the models of its size: −ln C(p, k).
    pub log_model_prior: f64,
    /// The score compared, log evidence + log model prior (higher is better).
    pub score: Option<f64>,
    /// Why its fit failed, if it did.
    pub failure: Option<String>,
    /// Whether it was chosen.
    pub chosen: bool,
}

/// Expected deviation sizes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scaling {
    /// Of a length, m.
    pub length_m: f64,
    /// Of an angle, rad.
    pub angle_rad: f64,
}

/// The rank analysis at the estimate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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

/// The covariance of the estimated parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CovarianceReport {
    /// The estimated parameters, in matrix order.
    pub ids: Vec<String>,
    /// Their units, in the same order (entries are in unit_a × unit_b).
    pub units: Vec<Unit>,
    /// Row by row.
    pub matrix: Vec<Vec<f64>>,
}

/// One iteration of the solver.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IterationReport {
    /// 1-based batch fitted (none in the refinement phase).
    pub batch: Option<usize>,
    /// Poses fitted.
    pub poses: usize,
    /// max_j |δ_j| / expected size_j of the step.
    pub step_norm: f64,
    /// RMS position error of the fitted poses after the step, m.
    pub rms_m: f64,
    /// Largest position error of the fitted poses after the step, m.
    pub max_m: f64,
    /// Levenberg–Marquardt damping, if the step was damped.
    pub lambda: Option<f64>,
    /// Every parameter's value after the step (m, rad), by id.
    pub estimates: BTreeMap<String, f64>,
    /// Position error of every marker reading of the campaign after the
    /// step, pose by pose (one a pose with one marker), m.
    pub reading_errors_m: Vec<f64>,
}

/// The uncalibrated reference that "before" errors are of.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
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
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Criterion {
    /// The Bayesian information criterion (dimensionless; lower is better).
    Bic,
    /// Cross-validated marker position RMS, m (lower is better).
    CvRmsM,
}

/// Errors of the fitted poses before and after calibration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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
    /// Cross-validation: the robot parameters each fold's selection kept.
    pub parameters_per_fold: Vec<usize>,
    /// Cross-validation with `select_model: evidence`: the candidate each
    /// fold chose (`frames_only`, `sparse`, `prior`).
    #[serde(default)]
    pub candidate_per_fold: Vec<robocal_solver::calibrate::Candidate>,
    /// Cross-validation: each fold's held-out RMS before calibration, m.
    #[serde(default)]
    pub fold_rms_before_m: Vec<f64>,
    /// Cross-validation: each fold's held-out RMS after calibration, m.
    #[serde(default)]
    pub fold_rms_after_m: Vec<f64>,
    /// A validation file: its path, sha256, rows and markers.
    pub source: Option<SourceReport>,
}

/// A pose in the report: translation (m) and roll, pitch, yaw (rad, URDF
/// convention R = Rz(yaw)·Ry(pitch)·Rx(roll)).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoseReport {
    /// Translation, m.
    pub xyz_m: [f64; 3],
    /// Roll, pitch, yaw, rad.
    pub rpy_rad: [f64; 3],
}

impl PoseReport {
    pub(crate) fn of(t: &nalgebra::Isometry3<f64>) -> PoseReport {
        let f = XyzRpy::from_isometry(t);
        PoseReport {
            xyz_m: f.xyz,
            rpy_rad: f.rpy,
        }
    }
}

/// The frames between the robot and the instrument, as identified.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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
}

/// A rigid transform, exactly: translation (m) and unit quaternion.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RigidReport {
    /// Translation, m.
    pub translation_m: [f64; 3],
    /// Rotation as a unit quaternion (w, x, y, z).
    pub quaternion_wxyz: [f64; 4],
}

impl RigidReport {
    /// The transform's report.
    pub fn of(t: &nalgebra::Isometry3<f64>) -> RigidReport {
        let q = t.rotation.quaternion();
        RigidReport {
            translation_m: t.translation.vector.into(),
            quaternion_wxyz: [q.w, q.i, q.j, q.k],
        }
    }

    /// The transform, or why it is not one (a quaternion whose norm is not 1
    /// within 1e-9, or a number that is not finite).
    pub fn to_isometry(&self) -> Result<nalgebra::Isometry3<f64>, String> {
        let [w, x, y, z] = self.quaternion_wxyz;
        let q = nalgebra::Quaternion::new(w, x, y, z);
        if !self
            .translation_m
            .iter()
            .chain(&self.quaternion_wxyz)
            .all(|v| v.is_finite())
            || (q.norm() - 1.0).abs() > 1e-9
        {
            return Err(format!(
                "translation {:?} m, quaternion {:?} is not a rigid transform",
                self.translation_m, self.quaternion_wxyz
            ));
        }
        Ok(nalgebra::Isometry3::from_parts(
            nalgebra::Vector3::from(self.translation_m).into(),
            // Unit within 1e-9 already: normalising again would change the
            // last bits of a quaternion that was written unit.
            nalgebra::UnitQuaternion::new_unchecked(q),
        ))
    }
}

/// Measurement frame and markers, exactly.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExactFrames {
    /// The base link's pose in the measurement frame.
    pub measurement_from_base: RigidReport,
    /// Each marker's pose on the tip link.
    pub markers: Vec<RigidReport>,
}

impl ExactFrames {
    /// The frames' report.
    pub fn of(f: &Frames) -> ExactFrames {
        ExactFrames {
            measurement_from_base: RigidReport::of(&f.measurement_from_base),
            markers: f.markers.iter().map(RigidReport::of).collect(),
        }
    }

    /// The frames.
    pub fn to_frames(&self) -> Result<Frames, String> {
        Ok(Frames {
            measurement_from_base: self.measurement_from_base.to_isometry()?,
            markers: self
                .markers
                .iter()
                .map(RigidReport::to_isometry)
                .collect::<Result<_, _>>()?,
        })
    }
}

/// The models and frames a later tool needs (`robocal compensate`,
/// `robocal export`), exactly: every number reads back bit for bit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelsReport {
    /// The nominal model, as converted from the URDF.
    pub nominal: DhTable,
    /// The identified model.
    pub calibrated: DhTable,
    /// The frames fitted to the nominal geometry (the "before" errors' frames;
    /// with known frames, the known ones).
    pub nominal_frames: ExactFrames,
    /// The identified frames.
    pub calibrated_frames: ExactFrames,
}

/// The noise estimated from the residuals: σ̂ × the declared noise.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NoiseEstimate {
    /// Per position coordinate, m.
    pub position_m: Option<f64>,
    /// Per orientation axis, rad (pose data).
    pub orientation_rad: Option<f64>,
}

/// One step of model selection.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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
    pub evidence: Vec<EvidenceReport>,
}

/// The estimate's uncertainty, propagated.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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
}

/// A pose the robust loss down-weighted.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DownWeighted {
    /// 1-based pose of the fitted set.
    pub pose: usize,
    /// Its line in the measurement file.
    pub line: Option<usize>,
    /// Its weight, 0..1.
    pub weight: f64,
}

/// The scale of a robust loss.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobustReport {
    /// `huber` or `cauchy`; none for plain least squares.
    pub loss: Option<Loss>,
    /// Its scale.
    pub scale: Option<ScaleReport>,
    /// Poses with a weight below 0.99.
    pub down_weighted: Vec<DownWeighted>,
}

/// A joint of the chain and its unit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointUnit {
    /// The joint.
    pub name: String,
    /// `rad` (revolute) or `m` (prismatic).
    pub unit: Unit,
}

/// One compensated target.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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

/// The verdict.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct QualityReport {
    /// Whether any problem holds.
    pub poor: bool,
    /// The problems.
    pub problems: Vec<Said<Problem>>,
}

/// The files a front end wrote for the run (none when the report comes
/// straight from the library).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Outputs {
    /// The report itself.
    pub report: String,
    /// The calibrated URDF, if written (not for a poor calibration).
    pub calibrated_urdf: Option<String>,
    /// Per-reading residuals.
    pub residuals: String,
    /// Wall-clock timings.
    pub timing: String,
    /// The HTML page.
    #[serde(default)]
    pub html: Option<String>,
    /// The exports (`output.formats`), if written (not for a poor calibration).
    #[serde(default)]
    pub exports: Vec<String>,
}

/// Everything a run knows, SI units throughout.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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
    /// Notes: legal but suspicious settings and data.
    pub notes: Vec<Said<Note>>,
    /// Every parameter.
    pub parameters: Vec<ParameterReport>,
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
    pub iterations: Vec<IterationReport>,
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
    /// Signs of overfitting.
    pub overfitting: Vec<Said<Overfitting>>,
    /// The robust loss.
    pub robust: RobustReport,
    /// The compensation.
    pub compensation: Option<CompensationReport>,
    /// The verdict.
    pub quality: QualityReport,
    /// The files written (set by the front end that writes them).
    pub outputs: Option<Outputs>,
}

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

impl Report {
    /// The report of `plan` executed as `outcome`, judged `problems`.
    pub fn new(plan: &RunPlan, outcome: &Outcome, problems: &[Problem]) -> Report {
        let cal = &outcome.fit.calibration;
        let chain = &plan.robot.chain;
        let noise = plan.setup().noise;
        let pose = plan.setup().kind == MeasurementKind::Pose;
        Report {
            robocal_version: VERSION.to_string(),
            inputs: inputs(plan),
            robot: chain.robot.clone(),
            chain: ChainReport {
                base_link: chain.base_link.clone(),
                tip_link: chain.tip_link.clone(),
                joints: chain.joint_names().iter().map(|s| s.to_string()).collect(),
                urdf_joints: chain
                    .path
                    .iter()
                    .filter_map(|name| plan.robot.tree.joint(name))
                    .map(UrdfJointTable::of)
                    .collect(),
            },
            measurement: measurement(plan),
            notes: notes(plan, cal),
            parameters: parameters(outcome),
            identifiability: identifiability(plan, cal),
            covariance: covariance(cal),
            sigma_hat: cal.sigma_hat,
            residual_dof: cal.residual_dof,
            noise_estimate: NoiseEstimate {
                position_m: cal.sigma_hat.map(|s| s * noise.position_m),
                orientation_rad: cal
                    .sigma_hat
                    .filter(|_| pose)
                    .map(|s| s * noise.orientation_rad),
            },
            iterations: iterations(cal),
            termination: cal.termination,
            paper_check: plan
                .simulation()
                .and_then(|s| paper_check(cal, s.spec.batches, plan.paper_tolerance)),
            fit: fit(plan, outcome),
            validation: validation(plan, outcome),
            frames: frames(plan, cal),
            models: Some(ModelsReport {
                nominal: DhTable::of(plan.nominal()),
                calibrated: DhTable::of(&cal.estimate.model),
                nominal_frames: ExactFrames::of(&outcome.baseline.frames),
                calibrated_frames: ExactFrames::of(&cal.estimate.frames),
            }),
            model_selection: model_selection(plan, outcome),
            prior: cal.prior.as_ref().map(|p| PriorReport {
                empirical: p.empirical,
                length_empirical: p.length_empirical,
                angle_empirical: p.angle_empirical,
                length_m: p.length_m,
                angle_rad: p.angle_rad,
                mean: plan
                    .prior_mean
                    .as_ref()
                    .map_or("nominal".to_string(), |m| m.written.display().to_string()),
                mean_sha256: plan.prior_mean.as_ref().map(|m| m.sha256.clone()),
                effective_parameters: p.effective_parameters,
                log_evidence: p.log_evidence,
                prior_dominated: cal
                    .ids_with(Status::Prior)
                    .into_iter()
                    .map(String::from)
                    .collect(),
            }),
            uncertainty: UncertaintyReport {
                correlations_above_0_95: strong_correlations(cal),
                predicted_validation_rms_m: outcome.predicted_validation_rms_m,
                predicted_validation_rms_declared_m: outcome.predicted_validation_rms_declared_m,
            },
            overfitting: overfitting(outcome).into_iter().map(Said::new).collect(),
            robust: robust(plan, outcome),
            compensation: compensation(plan, outcome),
            quality: QualityReport {
                poor: !problems.is_empty(),
                problems: problems.iter().cloned().map(Said::new).collect(),
            },
            outputs: None,
        }
    }

    /// The parameter with id `id`.
    pub fn parameter(&self, id: &str) -> Option<&ParameterReport> {
        self.parameters.iter().find(|p| p.id == id)
    }

    /// report.json's text: pretty JSON and a final newline.
    pub fn to_json(&self) -> String {
        let mut text = serde_json::to_string_pretty(self).unwrap_or_default();
        text.push('\n');
        text
    }
}

/// The files read, named so that the report does not depend on the
/// working folder: the configuration by its file name, the others as the
/// configuration names them (relative to its folder).
fn inputs(plan: &RunPlan) -> Inputs {
    Inputs {
        config: InputFile {
            path: plan
                .config_path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default(),
            sha256: plan.config_sha256.clone(),
        },
        urdf: InputFile {
            path: plan.robot.urdf_named.clone(),
            sha256: plan.robot.urdf.sha256.clone(),
        },
    }
}

fn measurement(plan: &RunPlan) -> MeasurementReport {
    let setup = plan.setup();
    let pose = setup.kind == MeasurementKind::Pose;
    let source = match &plan.source {
        Source::Simulated(s) => SourceReport::Simulate {
            seed: s.spec.seed,
            batches: s.spec.batches,
            poses_per_batch: s.spec.poses_per_batch,
            fit: plan.identification.options.scheme,
            validation_poses: s.spec.validation_poses,
            poses_file: s.poses_file.as_ref().map(|f| f.path.display().to_string()),
            poses_file_sha256: s.poses_file.as_ref().map(|f| f.sha256.clone()),
        },
        Source::File(f) => file_source(f),
    };
    MeasurementReport {
        kind: setup.kind,
        point_m: plan
            .identification
            .known_frames
            .as_ref()
            .and_then(|f| f.markers.first())
            .map(|m| m.translation.vector.into()),
        noise_position_m: setup.noise.position_m,
        noise_orientation_rad: pose.then_some(setup.noise.orientation_rad),
        source,
    }
}

fn file_source(f: &crate::sources::MeasuredFile) -> SourceReport {
    SourceReport::File {
        path: f.named.clone(),
        sha256: f.sha256.clone(),
        rows: f.data.observations.len(),
        markers: f.data.markers.clone(),
    }
}

fn parameters(outcome: &Outcome) -> Vec<ParameterReport> {
    let cal = &outcome.fit.calibration;
    let truth = outcome.measured.truth.as_ref();
    cal.parameters
        .iter()
        .map(|p| ParameterReport {
            id: p.id.clone(),
            unit: Unit::of(p.unknown),
            nominal: p.nominal,
            estimate: p.estimate,
            std: p.std,
            status: p.status,
            absorbs: p.absorbs.iter().map(Term::from).collect(),
            trades_with: p.trades_with.iter().map(Term::from).collect(),
            no_effect: p.no_effect,
            raw_truth: truth.map(|t| crate::truth::raw_truth(t, &outcome.fit, p.unknown)),
            prior_std: p.prior_std,
            prior_mean: p.prior_mean,
            truth: truth.map(|t| {
                outcome
                    .equivalent_truth
                    .as_ref()
                    .and_then(|e| e.get(&p.unknown).copied())
                    .unwrap_or_else(|| crate::truth::raw_truth(t, &outcome.fit, p.unknown))
            }),
        })
        .collect()
}

fn identifiability(plan: &RunPlan, cal: &Calibration) -> IdentifiabilityReport {
    let opts = &plan.identification.options;
    let ids = |s| cal.ids_with(s).iter().map(|i| i.to_string()).collect();
    IdentifiabilityReport {
        rank: cal.identifiability.rank,
        n_params: cal.parameters.len(),
        condition_number: finite(cal.identifiability.condition_number),
        unidentifiable: ids(Status::Unidentifiable),
        weak: ids(Status::Weak),
        combined: ids(Status::Combined),
        scaling: Scaling {
            length_m: opts.expected.length_m,
            angle_rad: opts.expected.angle_rad,
        },
        rank_tolerance: opts.rank_tolerance,
        weak_ratio: opts.weak_ratio,
        singular_values: cal.identifiability.singular_values.clone(),
    }
}

fn covariance(cal: &Calibration) -> Option<CovarianceReport> {
    let c = cal.covariance.as_ref()?;
    let id = |u: &Unknown| {
        cal.parameters
            .iter()
            .find(|p| p.unknown == *u)
            .map(|p| p.id.clone())
            .unwrap_or_default()
    };
    Some(CovarianceReport {
        ids: c.unknowns.iter().map(id).collect(),
        units: c.unknowns.iter().map(|&u| Unit::of(u)).collect(),
        matrix: (0..c.matrix.nrows())
            .map(|i| c.matrix.row(i).iter().copied().collect())
            .collect(),
    })
}

fn summarised(cal: &Calibration) -> bool {
    let total: usize = cal
        .iterations
        .iter()
        .map(|it| it.reading_errors_m.len())
        .sum();
    total > MAX_REPORTED_READINGS
}

fn notes(plan: &RunPlan, cal: &Calibration) -> Vec<Said<Note>> {
    let mut notes = plan.notes.clone();
    if summarised(cal) {
        notes.push(Note::Summarised {
            what: "iterations[].reading_errors_m".into(),
            limit: MAX_REPORTED_READINGS,
        });
    }
    notes.into_iter().map(Said::new).collect()
}

fn iterations(cal: &Calibration) -> Vec<IterationReport> {
    let last = cal.iterations.len().saturating_sub(1);
    let short = summarised(cal);
    cal.iterations
        .iter()
        .enumerate()
        .map(|(k, it)| IterationReport {
            batch: it.batch,
            poses: it.poses,
            step_norm: it.step_norm,
            rms_m: it.rms_m,
            max_m: it.max_m,
            lambda: it.lambda,
            estimates: it.estimates.clone(),
            reading_errors_m: if short && k != last {
                Vec::new()
            } else {
                it.reading_errors_m.clone()
            },
        })
        .collect()
}

fn fit(plan: &RunPlan, outcome: &Outcome) -> FitReport {
    let fitted = outcome.fitted();
    let (b, a) = (&outcome.baseline, &outcome.fit.calibration.estimate);
    let (rb, mb) = rms_max(&position_errors(&b.model, &b.frames, &fitted));
    let (ra, ma) = rms_max(&position_errors(&a.model, &a.frames, &fitted));
    let orientation = (plan.setup().kind == MeasurementKind::Pose).then(|| {
        (
            rms(&orientation_errors(&b.model, &b.frames, &fitted)),
            rms(&orientation_errors(&a.model, &a.frames, &fitted)),
        )
    });
    FitReport {
        poses: fitted.len(),
        readings: fitted.iter().map(|o| o.readings.len()).sum(),
        before: if plan.frames_estimated() {
            Baseline::NominalFramesFitted
        } else {
            Baseline::Nominal
        },
        rms_before_m: rb,
        rms_after_m: ra,
        max_before_m: mb,
        max_after_m: ma,
        orientation_rms_before_rad: orientation.map(|o| o.0),
        orientation_rms_after_rad: orientation.map(|o| o.1),
    }
}

fn validation(plan: &RunPlan, outcome: &Outcome) -> Option<ValidationReport> {
    let v = outcome.validation.as_ref()?;
    let (rb, mb) = rms_max(&v.held_out.before_errors());
    let (ra, ma) = rms_max(&v.held_out.after_errors());
    let poses: std::collections::BTreeSet<usize> =
        v.held_out.readings.iter().map(|r| r.pose).collect();
    let folds = v
        .held_out
        .readings
        .iter()
        .map(|r| r.fold + 1)
        .max()
        .unwrap_or(0);
    let cross = !matches!(
        v.kind,
        crate::validation::ValidationKind::Simulated | crate::validation::ValidationKind::File
    );
    // One pass: each fold's sum of squared errors and its readings.
    let fold_rms = |after: bool| -> Vec<f64> {
        if !cross {
            return Vec::new();
        }
        let mut sums = vec![(0.0, 0usize); folds];
        for r in &v.held_out.readings {
            let e = (r.measured - if after { r.after } else { r.before }).norm();
            sums[r.fold].0 += e * e;
            sums[r.fold].1 += 1;
        }
        sums.iter()
            .map(|&(s, n)| {
                if n > 0 {
                    (s / n as f64).sqrt()
                } else {
                    f64::NAN
                }
            })
            .collect()
    };
    Some(ValidationReport {
        fold_rms_before_m: fold_rms(false),
        fold_rms_after_m: fold_rms(true),
        kind: v.kind,
        poses: poses.len(),
        readings: v.held_out.readings.len(),
        rms_before_m: rb,
        rms_after_m: ra,
        max_before_m: mb,
        max_after_m: ma,
        parameters_per_fold: v.held_out.model_sizes.clone(),
        candidate_per_fold: v.held_out.candidates.clone(),
        source: match &plan.validation {
            Some(crate::plan::Validation::File(f)) => Some(file_source(f)),
            _ => None,
        },
    })
}

fn frames(plan: &RunPlan, cal: &Calibration) -> FramesReport {
    let f = &cal.estimate.frames;
    FramesReport {
        estimated: plan.frames_estimated(),
        base_in_measurement_frame: PoseReport::of(&f.measurement_from_base),
        measurement_frame_in_base: PoseReport::of(&f.measurement_from_base.inverse()),
        markers_in_tip: f.markers.iter().map(PoseReport::of).collect(),
        marker_numbers: match &plan.source {
            Source::File(file) => file.data.markers.clone(),
            Source::Simulated(_) => (1..=f.markers.len()).collect(),
        },
    }
}

fn model_selection(plan: &RunPlan, outcome: &Outcome) -> ModelSelectionReport {
    let nominal = plan.nominal();
    // Each step's model is every step before it plus its own addition
    // (nested candidates; forward selection's rejected step is its last).
    let mut count = 0;
    let steps = outcome
        .fit
        .steps
        .iter()
        .map(|s| {
            count += s.added.len();
            StepReport {
                added: s.added.iter().map(|u| u.id(nominal)).collect(),
                parameters: count,
                score: s.score,
                failure: s.failure.as_ref().map(ToString::to_string),
                in_model: s.in_model,
            }
        })
        .collect();
    let criterion = match plan.identification.selection {
        ModelSelection::None => None,
        ModelSelection::Cv(_) => Some(Criterion::CvRmsM),
        ModelSelection::Bic | ModelSelection::Forward | ModelSelection::Evidence => {
            Some(Criterion::Bic)
        }
    };
    let evidence = outcome
        .fit
        .evidence
        .iter()
        .map(|e| EvidenceReport {
            candidate: e.candidate,
            parameters: e.parameters,
            effective_parameters: e.effective_parameters,
            log_evidence: e.log_evidence,
            log_model_prior: e.log_model_prior,
            score: e.score,
            failure: e.failure.as_ref().map(ToString::to_string),
            chosen: e.chosen,
        })
        .collect();
    ModelSelectionReport {
        method: plan.select_model,
        criterion,
        steps,
        chosen_parameters: outcome.fit.model_size,
        evidence,
    }
}

fn robust(plan: &RunPlan, outcome: &Outcome) -> RobustReport {
    let fitted = outcome.fitted();
    RobustReport {
        loss: plan.identification.options.robust.map(|r| r.loss),
        scale: plan.identification.options.robust.map(|r| match r.scale {
            RobustScale::Median(factor) => ScaleReport::MedianMultiple { factor },
            RobustScale::Sigma(k) => ScaleReport::Absolute {
                scale_m: k * plan.setup().noise.position_m,
            },
        }),
        down_weighted: outcome
            .fit
            .calibration
            .weights
            .iter()
            .enumerate()
            .filter(|(_, &w)| w < 0.99)
            .map(|(i, &w)| DownWeighted {
                pose: i + 1,
                line: fitted.get(i).and_then(|o| o.line),
                weight: w,
            })
            .collect(),
    }
}

fn compensation(plan: &RunPlan, outcome: &Outcome) -> Option<CompensationReport> {
    let c = plan.compensation.as_ref()?;
    let model = plan.nominal();
    let names = model.joint_names();
    let targets = outcome
        .compensation
        .iter()
        .map(|t| {
            let rpy = match t.solved.target {
                Target::Pose(p) => Some(robocal_model::frame::rotation_rpy(&p.rotation)),
                Target::Position(_) => None,
            };
            let orientation = |e: PoseError| rpy.map(|_| e.orientation_rad);
            TargetReport {
                target_m: t.solved.target.position().into(),
                target_rpy_rad: rpy,
                joints_nominal: t.solved.q_nominal.clone(),
                joints_corrected: t.solved.q_corrected.clone(),
                joint_correction: t.solved.correction(),
                predicted_error_m: t.predicted.position_m,
                predicted_orientation_error_rad: orientation(t.predicted),
                uncertainty_m: t.uncertainty_m,
                orientation_uncertainty_rad: t.orientation_uncertainty_rad,
                true_error_before_m: t.true_before.map(|e| e.position_m),
                true_error_after_m: t.true_after.map(|e| e.position_m),
                true_orientation_error_before_rad: t.true_before.and_then(orientation),
                true_orientation_error_after_rad: t.true_after.and_then(orientation),
            }
        })
        .collect();
    Some(CompensationReport {
        frame: c.frame,
        marker: match &plan.source {
            Source::File(f) => f.data.markers.first().copied().unwrap_or(1),
            Source::Simulated(_) => 1,
        },
        joints: model
            .rows
            .iter()
            .zip(&names)
            .map(|(r, n)| JointUnit {
                name: n.to_string(),
                unit: match r.kind {
                    robocal_model::JointKind::Revolute => Unit::Radian,
                    robocal_model::JointKind::Prismatic => Unit::Metre,
                },
            })
            .collect(),
        moved: c.joints.iter().map(|&i| names[i].to_string()).collect(),
        targets,
    })
}
