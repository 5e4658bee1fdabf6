//! The checks of a set-up that span sections: output names and formats,
//! the paper's tolerance, settings the run will not use, the validation
//! scheme, and the compensation targets.

use std::path::Path;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use robocal_common::names::{CALIBRATION_FILE, HTML_FILE, RESIDUALS_FILE, TIMING_FILE};
use robocal_common::{FindingKind, Format, FORMATS};
use robocal_model::SerialChain;
use robocal_solver::calibrate::Calibrator;
use robocal_solver::compensate::{Target, TargetFrame};
use robocal_solver::MeasurementKind;

use super::{CompensationTargets, Validation};
use crate::error::{ConfigError, Resource, Setting};
use crate::limits;
use crate::resolve::Resolver;
use crate::schema::{self as config, Config};
use crate::sources::{self, Source};
use crate::units::Dimension;

/// `output.report` and `output.urdf` are plain file names inside the
/// output folder: a configuration cannot make robocal write elsewhere.
pub(super) fn output_names(r: &Resolver, output: &config::OutputConfig) -> Result<(), ConfigError> {
    let mut taken = vec![
        ("saved calibration", CALIBRATION_FILE.to_string()),
        ("residuals", RESIDUALS_FILE.to_string()),
        ("timing", TIMING_FILE.to_string()),
        ("HTML report", HTML_FILE.to_string()),
    ];
    for f in FORMATS {
        for name in f.files() {
            taken.push((f.as_str(), name.to_string()));
        }
    }
    for (key, name) in [
        ("output.report", &output.report),
        ("output.urdf", &output.urdf),
    ] {
        let Some(name) = name else { continue };
        robocal_outputs::check_name(name).map_err(|e| r.error(key, e))?;
        if let Some((other, _)) = taken.iter().find(|(_, n)| n == name) {
            return Err(r.error(
                key,
                Setting::OutputTaken {
                    name: name.clone(),
                    other: other.to_string(),
                },
            ));
        }
        taken.push((key, name.clone()));
    }
    Ok(())
}

/// `output.formats`, each known, applicable to the chain, and once.
pub(super) fn formats(
    r: &Resolver,
    output: &config::OutputConfig,
    chain: &SerialChain,
) -> Result<Vec<Format>, ConfigError> {
    let mut out = Vec::new();
    for name in &output.formats {
        let f = Format::parse(name).ok_or_else(|| {
            r.error(
                "output.formats",
                Setting::UnknownFormat {
                    name: name.clone(),
                    known: FORMATS.map(Format::as_str).join(", "),
                },
            )
        })?;
        f.applies_to(chain).map_err(|cause| {
            r.error(
                "output.formats",
                Setting::Format {
                    name: name.clone(),
                    cause,
                },
            )
        })?;
        if !out.contains(&f) {
            out.push(f);
        }
    }
    Ok(out)
}

/// `solver.paper_tolerance`: positive, mm and mrad (default 0.01).
pub(super) fn paper_tolerance(r: &Resolver, config: &Config) -> Result<f64, ConfigError> {
    match config.solver.paper_tolerance {
        None => Ok(0.01),
        Some(v) if v.is_finite() && v > 0.0 => Ok(v),
        Some(v) => Err(r.error(
            "solver.paper_tolerance",
            Setting::PaperTolerance { value: v },
        )),
    }
}

/// Notes for settings the run will not use.
pub(super) fn unused_settings(r: &mut Resolver, config: &Config) {
    let m = &config.measurements;
    let mut unused = |key: &str, why: &str| {
        r.note(FindingKind::Unused {
            key: key.into(),
            why: why.into(),
        })
    };
    let sim = m.source.simulate.as_ref();
    if m.point.is_some() && sim.is_some_and(|s| s.markers.is_some()) {
        unused(
            "measurements.point",
            "measurements.source.simulate.markers places the markers",
        );
    }
    if let Some(v) = &config.validation {
        if v.seed.is_some() && (v.loo.is_some() || v.file.is_some()) {
            unused(
                "validation.seed",
                "only kfold and holdout draw their folds at random",
            );
        }
    }
}

/// `validation:`, exactly one of its schemes.
pub(super) fn validation(
    r: &mut Resolver,
    v: &config::ValidationConfig,
    dir: &Path,
    chain: &SerialChain,
    calibrator: &Calibrator,
    config: &Config,
    source: &Source,
) -> Result<Validation, ConfigError> {
    let given = [
        v.loo.is_some(),
        v.kfold.is_some(),
        v.holdout.is_some(),
        v.file.is_some(),
    ];
    if given.iter().filter(|&&b| b).count() != 1 {
        return Err(r.error(
            "validation",
            Setting::ExactlyOne {
                options: "loo, kfold, holdout, file",
            },
        ));
    }
    let seed = v.seed.unwrap_or(0);
    let poses = match source {
        Source::Simulated(s) => s.spec.poses_per_batch.saturating_mul(s.spec.batches),
        Source::File(f) => f.data.observations.len(),
    };
    if let Some(loo) = v.loo {
        if !loo {
            return Err(r.error("validation.loo", Setting::LooFalse));
        }
        return Ok(Validation::Loo);
    }
    if let Some(k) = v.kfold {
        if k < 2 {
            return Err(r.error("validation.kfold", Setting::AtLeast { value: k, min: 2 }));
        }
        if k > poses {
            return Err(r.error(
                "validation.kfold",
                Setting::FoldsOverPoses { folds: k, poses },
            ));
        }
        return Ok(Validation::Kfold { k, seed });
    }
    if let Some(fraction) = v.holdout {
        if !(fraction > 0.0 && fraction < 1.0) {
            return Err(r.error(
                "validation.holdout",
                Setting::Fraction {
                    value: fraction,
                    open: true,
                },
            ));
        }
        return Ok(Validation::Holdout { fraction, seed });
    }
    let file = v.file.as_ref().ok_or_else(|| {
        r.error(
            "validation",
            Setting::ExactlyOne {
                options: "loo, kfold, holdout, file",
            },
        )
    })?;
    let f = config
        .measurements
        .source
        .file
        .as_ref()
        .ok_or_else(|| r.error("validation.file", Setting::ValidationNeedsFile))?;
    // A validation file is predicted, not fitted: its size does not count.
    let data = sources::read_measurement_file(
        r,
        &sources::FileRequest {
            dir,
            named: file,
            config: f,
            chain,
            kind: calibrator.setup.kind,
            key: "validation.file",
            robot_unknowns: 0,
            estimate_frames: false,
        },
    )?;
    let measured = match source {
        Source::File(f) => f.data.markers.as_slice(),
        Source::Simulated(_) => &[],
    };
    if data.data.markers != measured {
        return Err(r.error(
            "validation.file",
            Setting::ValidationMarkers {
                file: data.path.clone(),
                found: data.data.markers.clone(),
                expected: measured.to_vec(),
            },
        ));
    }
    Ok(Validation::File(data))
}

/// Compensation targets and joints, resolved against the model.
pub(super) fn compensation(
    r: &mut Resolver,
    config: &Config,
    calibrator: &Calibrator,
    estimate_frames: bool,
) -> Result<Option<CompensationTargets>, ConfigError> {
    let Some(c) = &config.compensation else {
        return Ok(None);
    };
    let nominal = &calibrator.nominal;
    let names = nominal.joint_names();
    let joints = match &c.joints {
        Some(list) => list
            .iter()
            .map(|j| {
                names.iter().position(|n| n == j).ok_or_else(|| {
                    r.error(
                        "compensation.joints",
                        Setting::NotAJoint {
                            joint: j.clone(),
                            chain: names.iter().map(|n| n.to_string()).collect(),
                        },
                    )
                })
            })
            .collect::<Result<Vec<_>, ConfigError>>()?,
        None => (0..names.len()).collect(),
    };
    if joints.is_empty() {
        return Err(r.error("compensation.joints", Setting::NoJoints));
    }
    if let Some(k) = (1..joints.len()).find(|&k| joints[..k].contains(&joints[k])) {
        return Err(r.error(
            "compensation.joints",
            Setting::JointTwice {
                joint: names[joints[k]].to_string(),
            },
        ));
    }
    let mut targets = Vec::new();
    for (i, t) in c.targets.iter().enumerate() {
        let key = format!("compensation.targets[{i}]");
        let p = r.vector(&t.position, Dimension::Length, &format!("{key}.position"))?;
        let p = Vector3::new(p[0], p[1], p[2]);
        targets.push(match &t.rpy {
            Some(rpy) => {
                let a = r.vector(rpy, Dimension::Angle, &format!("{key}.rpy"))?;
                if calibrator.setup.kind == MeasurementKind::Position {
                    r.note(FindingKind::PoseTargetPositionData { target: i });
                }
                Target::Pose(Isometry3::from_parts(
                    Translation3::from(p),
                    UnitQuaternion::from_euler_angles(a[0], a[1], a[2]),
                ))
            }
            None => Target::Position(p),
        });
    }
    Ok(Some(CompensationTargets {
        targets,
        joints,
        frame: if estimate_frames {
            TargetFrame::Measurement
        } else {
            TargetFrame::Base
        },
    }))
}

/// Refuses, before any work, a set-up whose memory or time exceeds the limits.
pub(super) fn resources(
    r: &Resolver,
    calibrator: &Calibrator,
    source: &Source,
    validation: Option<&Validation>,
) -> Result<(), ConfigError> {
    let refuse = |resource| ConfigError::Resources {
        path: r.path.clone(),
        resource,
    };
    let (poses, batches) = match source {
        Source::Simulated(s) => (
            s.spec.poses_per_batch.saturating_mul(s.spec.batches),
            s.spec.batches,
        ),
        Source::File(f) => (f.data.observations.len(), 1),
    };
    if batches > limits::MAX_BATCHES {
        return Err(refuse(Resource::Batches {
            batches,
            limit: limits::MAX_BATCHES,
        }));
    }
    let unknowns = calibrator
        .unknowns(calibrator.candidates.len().saturating_sub(1))
        .len();
    let bytes = limits::working_bytes(
        poses as u64,
        calibrator.markers as u64,
        calibrator.setup.kind.equations() as u64,
        unknowns as u64,
    );
    if bytes > limits::MAX_WORKING_BYTES {
        return Err(refuse(Resource::Memory {
            file_key: None,
            unknowns,
            poses,
            markers: calibrator.markers,
            bytes,
            limit: limits::MAX_WORKING_BYTES,
        }));
    }
    match validation {
        Some(Validation::Loo) if poses > limits::MAX_LOO_POSES => {
            Err(refuse(Resource::LeaveOneOut {
                poses,
                limit: limits::MAX_LOO_POSES,
            }))
        }
        Some(Validation::Kfold { k, .. }) if *k > limits::MAX_FOLDS => {
            Err(refuse(Resource::Folds {
                folds: *k,
                limit: limits::MAX_FOLDS,
            }))
        }
        _ => Ok(()),
    }
}
