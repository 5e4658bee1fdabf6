//! How a run becomes its report: each part from the set-up and what the
//! run computed, judged.

use std::collections::BTreeSet;

use robocal_common::{Finding, FindingKind, Verdict};
use robocal_config::setup::Validation;
use robocal_config::sources::{MeasuredFile, Source};
use robocal_config::Setup;
use robocal_model::tables::{DhTable, UrdfJointTable};
use robocal_run::execute::Outcome;
use robocal_run::judge::overfitting;
use robocal_run::stats::{paper_check, strong_correlations};
use robocal_run::truth::raw_truth;
use robocal_run::Judged;
use robocal_saved::records::{
    ChainReport, CovarianceReport, ExactFrames, InputFile, Inputs, MeasurementReport, ModelsReport,
    PoseReport, SourceReport,
};
use robocal_solver::calibrate::{rms, ModelSelection};
use robocal_solver::compensate::{PoseError, Target};
use robocal_solver::measurement::{orientation_errors, position_errors, rms_max};
use robocal_solver::{Calibration, Iteration, MeasurementKind, RobustScale, Status, Unit, Unknown};

use super::*;

/// Most per-reading errors of all iterations together that a report holds;
/// beyond, only the last iteration's (so that the report's size stays in
/// proportion to the data, not to iterations × data).
pub const MAX_REPORTED_READINGS: usize = 100_000;

impl Report {
    /// The report of `setup` run and judged as `judged`.
    pub fn new(setup: &Setup, judged: &Judged) -> Report {
        let outcome = &judged.outcome;
        let cal = &outcome.fit.calibration;
        let chain = &setup.robot.chain;
        Report {
            robocal_version: VERSION.to_string(),
            inputs: inputs(setup),
            robot: chain.robot.clone(),
            chain: chain_report(setup),
            measurement: measurement(setup),
            notes: notes(setup, cal),
            findings: findings(judged),
            parameters: parameters(outcome),
            identifiability: identifiability(setup, cal),
            covariance: covariance(cal),
            sigma_hat: cal.sigma_hat,
            residual_dof: cal.residual_dof,
            noise_estimate: noise_estimate(setup, cal),
            iterations: iterations(cal),
            termination: cal.termination,
            paper_check: setup
                .simulation()
                .and_then(|s| paper_check(cal, s.spec.batches, setup.paper_tolerance)),
            fit: fit(setup, outcome),
            validation: validation(setup, outcome),
            frames: frames(setup, cal),
            models: Some(models(setup, outcome)),
            model_selection: model_selection(setup, outcome),
            prior: prior(setup, cal),
            uncertainty: UncertaintyReport {
                correlations_above_0_95: strong_correlations(cal),
                predicted_validation_rms_m: outcome.predicted_validation_rms_m,
                predicted_validation_rms_declared_m: outcome.predicted_validation_rms_declared_m,
                predicted_validation_orientation_rms_rad: outcome
                    .predicted_validation_orientation_rms_rad,
            },
            overfitting: overfitting(outcome)
                .into_iter()
                .map(Finding::from)
                .collect(),
            robust: robust(setup, outcome),
            compensation: compensation(setup, outcome),
            quality: Verdict::of(&judged.problems),
            outputs: None,
        }
    }
}

/// The chain and its URDF joints as the URDF wrote them.
pub(crate) fn chain_report(setup: &Setup) -> ChainReport {
    let chain = &setup.robot.chain;
    ChainReport {
        base_link: chain.base_link.clone(),
        tip_link: chain.tip_link.clone(),
        joints: chain.joint_names().iter().map(|s| s.to_string()).collect(),
        urdf_joints: chain
            .path
            .iter()
            .filter_map(|name| setup.robot.tree.joint(name))
            .map(UrdfJointTable::of)
            .collect(),
    }
}

/// The nominal and identified models and their frames, exactly.
pub(crate) fn models(setup: &Setup, outcome: &Outcome) -> ModelsReport {
    let cal = &outcome.fit.calibration;
    ModelsReport {
        nominal: DhTable::of(setup.nominal()),
        calibrated: DhTable::of(&cal.estimate.model),
        nominal_frames: ExactFrames::of(&outcome.baseline.frames),
        calibrated_frames: ExactFrames::of(&cal.estimate.frames),
    }
}

/// The markers' numbers: the file's, or 1, 2, … (`count` of them) for a
/// simulation.
pub(crate) fn marker_numbers(setup: &Setup, count: usize) -> Vec<usize> {
    match &setup.source {
        Source::File(file) => file.data.markers.clone(),
        Source::Simulated(_) => (1..=count).collect(),
    }
}

fn noise_estimate(setup: &Setup, cal: &Calibration) -> NoiseEstimate {
    use robocal_solver::identify::components::NoiseKind;
    let noise = setup.setup().noise;
    let kinds: Vec<NoiseLevel> = cal
        .noise
        .iter()
        .map(|c| {
            let (declared, unit) = match c.kind {
                NoiseKind::Position => (noise.position_m, "m"),
                NoiseKind::Orientation => (noise.orientation_rad, "rad"),
            };
            NoiseLevel {
                kind: c.kind,
                unit: unit.to_string(),
                declared,
                estimated: c.sigma_hat.map(|s| s * declared),
                ratio: c.sigma_hat,
                equations: c.equations,
                residual_dof: c.dof,
            }
        })
        .collect();
    let of = |kind: NoiseKind| {
        kinds
            .iter()
            .find(|k| k.kind == kind)
            .and_then(|k| k.estimated)
    };
    NoiseEstimate {
        position_m: of(NoiseKind::Position),
        orientation_rad: of(NoiseKind::Orientation),
        kinds,
    }
}

fn prior(setup: &Setup, cal: &Calibration) -> Option<PriorReport> {
    let p = cal.prior.as_ref()?;
    Some(PriorReport {
        empirical: p.empirical,
        length_empirical: p.length_empirical,
        angle_empirical: p.angle_empirical,
        length_m: p.length_m,
        angle_rad: p.angle_rad,
        mean: setup
            .prior_mean
            .as_ref()
            .map_or("nominal".to_string(), |m| m.written.display().to_string()),
        mean_sha256: setup.prior_mean.as_ref().map(|m| m.sha256.clone()),
        effective_parameters: p.effective_parameters,
        log_evidence: p.log_evidence,
        prior_dominated: cal
            .ids_with(Status::Prior)
            .into_iter()
            .map(String::from)
            .collect(),
    })
}

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// The files read, named so that the report does not depend on the
/// working folder: the configuration by its file name, the others as the
/// configuration names them (relative to its folder).
pub(crate) fn inputs(setup: &Setup) -> Inputs {
    Inputs {
        config: InputFile {
            path: setup
                .config_path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default(),
            sha256: setup.config_sha256.clone(),
        },
        urdf: InputFile {
            path: setup.robot.urdf_named.clone(),
            sha256: setup.robot.urdf.sha256.clone(),
        },
        data: Vec::new(),
    }
}

pub(crate) fn measurement(setup: &Setup) -> MeasurementReport {
    let what = setup.setup();
    let pose = what.kind == MeasurementKind::Pose;
    let source = match &setup.source {
        Source::Simulated(s) => SourceReport::Simulate {
            seed: s.spec.seed,
            batches: s.spec.batches,
            poses_per_batch: s.spec.poses_per_batch,
            fit: setup.calibrator.options.scheme,
            validation_poses: s.spec.validation_poses,
            poses_file: s.poses_file.as_ref().map(|f| f.path.display().to_string()),
            poses_file_sha256: s.poses_file.as_ref().map(|f| f.sha256.clone()),
        },
        Source::File(f) => file_source(f),
    };
    MeasurementReport {
        kind: what.kind,
        point_m: setup
            .calibrator
            .known_frames
            .as_ref()
            .and_then(|f| f.markers.first())
            .map(|m| m.translation.vector.into()),
        noise_position_m: what.noise.position_m,
        noise_orientation_rad: pose.then_some(what.noise.orientation_rad),
        source,
    }
}

pub(crate) fn file_source(f: &MeasuredFile) -> SourceReport {
    SourceReport::File {
        path: f.named.clone(),
        sha256: f.sha256.clone(),
        rows: f.data.observations.len(),
        markers: f.data.markers.clone(),
    }
}

fn parameters(outcome: &Outcome) -> Vec<ParameterRow> {
    let cal = &outcome.fit.calibration;
    let truth = outcome.measured.truth.as_ref();
    cal.parameters
        .iter()
        .map(|p| ParameterRow {
            parameter: p.detached(),
            raw_truth: truth.map(|t| raw_truth(t, &outcome.fit, p.unknown)),
            truth: truth.map(|t| {
                outcome
                    .equivalent_truth
                    .as_ref()
                    .and_then(|e| e.get(&p.unknown).copied())
                    .unwrap_or_else(|| raw_truth(t, &outcome.fit, p.unknown))
            }),
        })
        .collect()
}

fn identifiability(setup: &Setup, cal: &Calibration) -> IdentifiabilityReport {
    let opts = &setup.calibrator.options;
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

pub(crate) fn covariance(cal: &Calibration) -> Option<CovarianceReport> {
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
        units: c.unknowns.iter().map(|&u| u.unit()).collect(),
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

/// The report's own finding: details it leaves out.
fn summary_note(cal: &Calibration) -> Option<Finding> {
    summarised(cal).then(|| {
        FindingKind::Summarised {
            what: "iterations[].reading_errors_m".into(),
            limit: MAX_REPORTED_READINGS,
        }
        .into()
    })
}

/// The notes: the set-up's findings, and the report's own.
fn notes(setup: &Setup, cal: &Calibration) -> Vec<Finding> {
    let mut out = setup.findings.clone();
    out.extend(summary_note(cal));
    out
}

/// The run's findings, and the report's own.
fn findings(judged: &Judged) -> Vec<Finding> {
    let mut out = judged.findings.clone();
    out.extend(summary_note(&judged.outcome.fit.calibration));
    out
}

fn iterations(cal: &Calibration) -> Vec<Iteration> {
    let last = cal.iterations.len().saturating_sub(1);
    let short = summarised(cal);
    cal.iterations
        .iter()
        .enumerate()
        .map(|(k, it)| Iteration {
            reading_errors_m: if short && k != last {
                Vec::new()
            } else {
                it.reading_errors_m.clone()
            },
            ..it.clone()
        })
        .collect()
}

fn fit(setup: &Setup, outcome: &Outcome) -> FitReport {
    let fitted = outcome.fitted();
    let (b, a) = (&outcome.baseline, &outcome.fit.calibration.estimate);
    let (rb, mb) = rms_max(&position_errors(&b.model, &b.frames, &fitted));
    let (ra, ma) = rms_max(&position_errors(&a.model, &a.frames, &fitted));
    let orientation = (setup.setup().kind == MeasurementKind::Pose).then(|| {
        (
            rms(&orientation_errors(&b.model, &b.frames, &fitted)),
            rms(&orientation_errors(&a.model, &a.frames, &fitted)),
        )
    });
    FitReport {
        poses: fitted.len(),
        readings: fitted.iter().map(|o| o.readings.len()).sum(),
        before: if setup.frames_estimated() {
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

fn validation(setup: &Setup, outcome: &Outcome) -> Option<ValidationReport> {
    let v = outcome.validation.as_ref()?;
    let (rb, mb) = rms_max(&v.held_out.before_errors());
    let (ra, ma) = rms_max(&v.held_out.after_errors());
    let ob = v.held_out.orientation_before_errors();
    let oa = v.held_out.orientation_after_errors();
    let orientation = (!ob.is_empty()).then(|| (rms_max(&ob), rms_max(&oa)));
    let poses: BTreeSet<usize> = v.held_out.readings.iter().map(|r| r.pose).collect();
    let folds = v
        .held_out
        .readings
        .iter()
        .map(|r| r.fold + 1)
        .max()
        .unwrap_or(0);
    let cross = v.kind.is_cross_validation();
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
        orientation_rms_before_rad: orientation.map(|o| o.0 .0),
        orientation_rms_after_rad: orientation.map(|o| o.1 .0),
        orientation_max_before_rad: orientation.map(|o| o.0 .1),
        orientation_max_after_rad: orientation.map(|o| o.1 .1),
        parameters_per_fold: v.held_out.model_sizes.clone(),
        candidate_per_fold: v.held_out.candidates.clone(),
        source: match &setup.validation {
            Some(Validation::File(f)) => Some(file_source(f)),
            _ => None,
        },
        reregistered: setup
            .reregister
            .filter(|_| v.kind == ValidationKind::File)
            .map(|w| w.as_str().to_string()),
    })
}

fn frames(setup: &Setup, cal: &Calibration) -> FramesReport {
    let f = &cal.estimate.frames;
    let (nominal, model) = (setup.nominal(), &cal.estimate.model);
    // The calibrated base and tool transforms against the drawn ones.
    let base = model.base.to_isometry() * nominal.base.to_isometry().inverse();
    let tool = nominal.tool.to_isometry().inverse() * model.tool.to_isometry();
    FramesReport {
        estimated: setup.frames_estimated(),
        base_in_measurement_frame: PoseReport::of(&f.measurement_from_base),
        measurement_frame_in_base: PoseReport::of(&f.measurement_from_base.inverse()),
        markers_in_tip: f.markers.iter().map(PoseReport::of).collect(),
        marker_numbers: marker_numbers(setup, f.markers.len()),
        physical_base_in_measurement_frame: Some(PoseReport::of(&(f.measurement_from_base * base))),
        physical_markers_in_tip: f
            .markers
            .iter()
            .map(|m| PoseReport::of(&(tool * m)))
            .collect(),
    }
}

fn model_selection(setup: &Setup, outcome: &Outcome) -> ModelSelectionReport {
    let nominal = setup.nominal();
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
    let criterion = match setup.calibrator.selection {
        ModelSelection::None => None,
        ModelSelection::Cv(_) => Some(Criterion::CvRmsM),
        ModelSelection::Bic | ModelSelection::Forward | ModelSelection::Evidence => {
            Some(Criterion::Bic)
        }
    };
    ModelSelectionReport {
        method: setup.select_model,
        criterion,
        steps,
        chosen_parameters: outcome.fit.model_size,
        evidence: outcome.fit.evidence.clone(),
    }
}

fn robust(setup: &Setup, outcome: &Outcome) -> RobustReport {
    let fitted = outcome.fitted();
    RobustReport {
        loss: setup.calibrator.options.robust.map(|r| r.loss),
        scale: setup.calibrator.options.robust.map(|r| match r.scale {
            RobustScale::Median(factor) => ScaleReport::MedianMultiple { factor },
            RobustScale::Sigma(k) => ScaleReport::Absolute {
                scale_m: k * setup.setup().noise.position_m,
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

fn compensation(setup: &Setup, outcome: &Outcome) -> Option<CompensationReport> {
    let c = setup.compensation.as_ref()?;
    let model = setup.nominal();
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
        marker: marker_numbers(setup, 1).first().copied().unwrap_or(1),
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
