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
            noise_m: calibrator.setup.noise.position_m,
            fitted: false,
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

/// The re-registration of a validation file, if asked (only a file has
/// frames of its own).
pub(super) fn reregister(
    r: &Resolver,
    v: Option<&config::ValidationConfig>,
    validation: Option<&Validation>,
    calibrator: &Calibrator,
) -> Result<Option<robocal_solver::calibrate::reregister::Reregister>, ConfigError> {
    use robocal_solver::calibrate::reregister::{Reregister, REREGISTER_FOLDS};
    let Some(v) = v else { return Ok(None) };
    let Some(what) = v.reregister else {
        return Ok(None);
    };
    let (Some(Validation::File(file)), true) = (validation, v.file.is_some()) else {
        return Err(r.error("validation.reregister", Setting::ReregisterNeedsFile));
    };
    let what = match what {
        config::ReregisterConfig::Frame => Reregister::Frame,
        config::ReregisterConfig::FrameAndMarkers => Reregister::FrameAndMarkers,
    };
    // Each fold's frames are fitted to the other folds: they need more
    // equations than re-fitted unknowns.
    let unknowns = match what {
        Reregister::Frame => 6,
        Reregister::FrameAndMarkers => {
            robocal_solver::calibrate::frame_unknowns(calibrator.markers, calibrator.setup.kind)
                .len()
        }
    };
    let data = &file.data.observations;
    // The file's equations a pose, counted once.
    let per_pose = robocal_solver::problem::equations(&calibrator.setup, data) as f64
        / data.len().max(1) as f64;
    let trained = |n: usize| n - n.div_ceil(REREGISTER_FOLDS.min(n).max(1));
    let enough = |n: usize| trained(n) as f64 * per_pose > unknowns as f64;
    if !enough(data.len()) {
        let needed = (data.len() + 1..data.len() + 10 * unknowns + 10)
            .find(|&n| enough(n))
            .unwrap_or(unknowns + 1);
        return Err(r.error(
            "validation.reregister",
            Setting::ReregisterFewPoses {
                file: file.path.clone(),
                poses: data.len(),
                unknowns,
                needed,
            },
        ));
    }
    Ok(Some(what))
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
    let validation_poses = match source {
        Source::Simulated(s) => s.spec.validation_poses,
        Source::File(_) => 0,
    };
    let readings = (poses + validation_poses).saturating_mul(calibrator.markers);
    let residuals = readings as u64 * robocal_common::names::RESIDUAL_ROW_BYTES;
    if residuals > robocal_common::names::MAX_RESIDUALS_BYTES {
        return Err(refuse(Resource::Residuals {
            readings,
            bytes: residuals,
            limit: robocal_common::names::MAX_RESIDUALS_BYTES,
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

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]

    use super::*;
    use crate::fixtures::{self, setup};
    use crate::setup::Setup;

    /// The key and problem `text` is refused with.
    fn refused(text: &str) -> (String, Setting) {
        match setup(text) {
            Err(ConfigError::Setting { key, problem, .. }) => (key, *problem),
            Err(other) => panic!("{other}"),
            Ok(_) => panic!("accepted:\n{text}"),
        }
    }

    fn resource(text: &str) -> Resource {
        match setup(text) {
            Err(ConfigError::Resources { resource, .. }) => resource,
            Err(other) => panic!("{other}"),
            Ok(_) => panic!("accepted:\n{text}"),
        }
    }

    /// The PUMA simulated with `poses` poses, then `more`.
    fn puma(poses: usize, more: &str) -> String {
        format!(
            "{}{more}",
            fixtures::puma(&format!("{{simulate: {{seed: 1, poses: {poses}}}}}"))
        )
    }

    #[test]
    fn output_names_may_not_take_a_name_robocal_writes() {
        for (output, key, taken, other) in [
            (
                "report: calibration.json",
                "output.report",
                "calibration.json",
                "saved calibration",
            ),
            (
                "urdf: calibrated_dh.csv",
                "output.urdf",
                "calibrated_dh.csv",
                "dh",
            ),
            (
                "urdf: ur_kinematics.yaml",
                "output.urdf",
                "ur_kinematics.yaml",
                "ur-kinematics",
            ),
            (
                "{report: a.json, urdf: a.json}",
                "output.urdf",
                "a.json",
                "output.report",
            ),
        ] {
            let output = if output.starts_with('{') {
                format!("output: {output}\n")
            } else {
                format!("output: {{{output}}}\n")
            };
            match refused(&puma(10, &output)) {
                (k, Setting::OutputTaken { name, other: o }) => {
                    assert_eq!((k.as_str(), name.as_str(), o.as_str()), (key, taken, other));
                }
                (k, p) => panic!("{k}: {p}"),
            }
        }
        // A path is no file name in the output folder.
        let (key, problem) = refused(&puma(10, "output: {report: ../r.json}\n"));
        assert_eq!(key, "output.report");
        assert!(matches!(problem, Setting::OutputName(_)), "{problem}");
        assert!(setup(&puma(10, "output: {report: r.json, urdf: arm.urdf}\n")).is_ok());
    }

    #[test]
    fn formats_are_known_applicable_and_kept_once_in_order() {
        let s = setup(&puma(
            10,
            "output: {formats: [joint-origins, dh, joint-origins]}\n",
        ))
        .unwrap();
        assert_eq!(s.formats, [Format::JointOrigins, Format::Dh]);
        match refused(&puma(10, "output: {formats: [stl]}\n")) {
            (key, Setting::UnknownFormat { name, known }) => {
                assert_eq!(key, "output.formats");
                assert_eq!(name, "stl");
                assert_eq!(known, "dh, joint-origins, ur-kinematics");
            }
            (k, p) => panic!("{k}: {p}"),
        }
        // The PUMA's joints are not ur_description's.
        match refused(&puma(10, "output: {formats: [ur-kinematics]}\n")) {
            (key, Setting::Format { name, cause }) => {
                assert_eq!(
                    (key.as_str(), name.as_str()),
                    ("output.formats", "ur-kinematics")
                );
                assert_eq!(cause.joints.len(), 6);
            }
            (k, p) => panic!("{k}: {p}"),
        }
    }

    #[test]
    fn the_paper_tolerance_defaults_to_a_hundredth_and_must_be_positive() {
        assert_eq!(setup(&puma(10, "")).unwrap().paper_tolerance, 0.01);
        let s = setup(&puma(10, "solver: {paper_tolerance: 0.5}\n")).unwrap();
        assert_eq!(s.paper_tolerance, 0.5);
        for bad in ["0", "-1", ".nan", ".inf"] {
            match refused(&puma(10, &format!("solver: {{paper_tolerance: {bad}}}\n"))) {
                (key, Setting::PaperTolerance { value }) => {
                    assert_eq!(key, "solver.paper_tolerance");
                    assert!(!(value.is_finite() && value > 0.0), "{bad}: {value}");
                }
                (k, p) => panic!("{bad}: {k}: {p}"),
            }
        }
    }

    fn unused(s: &Setup) -> Vec<&str> {
        s.findings
            .iter()
            .filter_map(|f| match &f.kind {
                FindingKind::Unused { key, .. } => Some(key.as_str()),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn settings_the_run_will_not_use_are_noted_by_key() {
        let markers =
            fixtures::puma("{simulate: {seed: 1, poses: 10, markers: [0 0 0.1, 0 0.1 0]}}");
        assert_eq!(unused(&setup(&markers).unwrap()), ["measurements.point"]);
        let loo = setup(&puma(10, "validation: {loo: true, seed: 3}\n")).unwrap();
        assert_eq!(unused(&loo), ["validation.seed"]);
        // k-fold and hold-out draw their folds with the seed.
        let kfold = setup(&puma(10, "validation: {kfold: 2, seed: 3}\n")).unwrap();
        assert!(unused(&kfold).is_empty());
        assert!(unused(&setup(&puma(10, "")).unwrap()).is_empty());
    }

    #[test]
    fn a_validation_scheme_is_exactly_one_with_settings_that_fit_the_poses() {
        let v = |more: &str| refused(&puma(10, &format!("validation: {more}\n")));
        assert!(matches!(
            v("{loo: true, kfold: 3}"),
            (k, Setting::ExactlyOne { .. }) if k == "validation"
        ));
        assert!(matches!(v("{seed: 1}"), (k, Setting::ExactlyOne { .. }) if k == "validation"));
        assert!(matches!(v("{loo: false}"), (k, Setting::LooFalse) if k == "validation.loo"));
        assert!(matches!(
            v("{kfold: 1}"),
            (k, Setting::AtLeast { value: 1, min: 2 }) if k == "validation.kfold"
        ));
        assert!(matches!(
            v("{kfold: 11}"),
            (k, Setting::FoldsOverPoses { folds: 11, poses: 10 }) if k == "validation.kfold"
        ));
        for f in ["0", "1", "1.5", "-0.2"] {
            match v(&format!("{{holdout: {f}}}")) {
                (k, Setting::Fraction { value, open: true }) => {
                    assert_eq!(k, "validation.holdout");
                    assert_eq!(value, f.parse::<f64>().unwrap());
                }
                (k, p) => panic!("{f}: {k}: {p}"),
            }
        }
        assert!(matches!(
            v("{file: m.csv}"),
            (k, Setting::ValidationNeedsFile) if k == "validation.file"
        ));
        // Poses are counted over the batches: 2 × 5 take 10 folds.
        let batches = fixtures::puma("{simulate: {seed: 1, poses: 5, batches: 2}}")
            + "validation: {kfold: 10}\n";
        assert!(matches!(
            setup(&batches).unwrap().validation,
            Some(Validation::Kfold { k: 10, seed: 0 })
        ));
        let holdout = setup(&puma(10, "validation: {holdout: 0.25, seed: 4}\n")).unwrap();
        assert!(matches!(
            holdout.validation,
            Some(Validation::Holdout { fraction, seed: 4 }) if fraction == 0.25
        ));
    }

    #[test]
    fn a_validation_file_is_read_like_the_measurements() {
        let text =
            std::fs::read_to_string(fixtures::repo("configs").join("ur10-mocap.yaml")).unwrap();
        let text = text.replace(
            "  loo: true",
            "  file: ../tests/data/mocap/ur10_measurements.csv",
        );
        let s = setup(&text).unwrap();
        match (&s.validation, &s.source) {
            (Some(Validation::File(v)), Source::File(m)) => {
                // The same file: the same 23 rows and markers.
                assert_eq!(v.data.observations.len(), 23);
                assert_eq!(v.data.observations, m.data.observations);
                assert_eq!(v.data.markers, m.data.markers);
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn compensation_joints_and_targets_resolve_against_the_chain() {
        let c = |more: &str| puma(10, &format!("compensation: {more}\n"));
        let s = setup(&c(
            "{joints: [joint_3, joint_1], targets: [{position: 800 300 -300 mm}, {position: 0.5 0 0, rpy: 90 0 0 deg}]}",
        ))
        .unwrap();
        let comp = s.compensation.as_ref().unwrap();
        assert_eq!(comp.joints, [2, 0]);
        assert_eq!(comp.frame, TargetFrame::Base);
        assert_eq!(
            comp.targets[0],
            Target::Position(Vector3::new(0.8, 0.3, -0.3))
        );
        match comp.targets[1] {
            Target::Pose(t) => {
                assert!((t.translation.vector - Vector3::new(0.5, 0.0, 0.0)).norm() < 1e-15);
                // Roll 90°: y turns to z.
                let y = t.rotation * Vector3::y();
                assert!((y - Vector3::z()).norm() < 1e-12, "{y}");
            }
            other => panic!("{other:?}"),
        }
        // A pose target with position data: noted, by its index.
        assert!(s
            .findings
            .iter()
            .any(|f| f.kind == FindingKind::PoseTargetPositionData { target: 1 }));
        // Every joint by default; estimated frames put targets in the measurement frame.
        let all = setup(&c("{targets: [{position: 0.5 0 0}]}")).unwrap();
        assert_eq!(all.compensation.unwrap().joints, [0, 1, 2, 3, 4, 5]);
        let estimated = setup(&c("{targets: [{position: 0.5 0 0}]}").replace(
            "  type: position\n",
            "  type: position\n  frames: estimate\n",
        ))
        .unwrap();
        assert_eq!(
            estimated.compensation.unwrap().frame,
            TargetFrame::Measurement
        );
        let key = "compensation.joints";
        match refused(&c("{joints: [joint_1, elbow], targets: []}")) {
            (k, Setting::NotAJoint { joint, chain }) if k == key => {
                assert_eq!(joint, "elbow");
                assert_eq!(chain.len(), 6);
            }
            (k, p) => panic!("{k}: {p}"),
        }
        assert!(
            matches!(refused(&c("{joints: [], targets: []}")), (k, Setting::NoJoints) if k == key)
        );
        match refused(&c("{joints: [joint_2, joint_1, joint_2], targets: []}")) {
            (k, Setting::JointTwice { joint }) if k == key => assert_eq!(joint, "joint_2"),
            (k, p) => panic!("{k}: {p}"),
        }
    }

    #[test]
    fn work_beyond_the_limits_is_refused_before_it_starts() {
        let batches = fixtures::puma(&format!(
            "{{simulate: {{seed: 1, poses: 1, batches: {}}}}}",
            limits::MAX_BATCHES + 1
        ));
        assert!(matches!(
            resource(&batches),
            Resource::Batches { batches: b, limit: limits::MAX_BATCHES } if b == limits::MAX_BATCHES + 1
        ));
        let loo = puma(limits::MAX_LOO_POSES + 1, "validation: {loo: true}\n");
        assert!(matches!(
            resource(&loo),
            Resource::LeaveOneOut { poses, limit: limits::MAX_LOO_POSES } if poses == limits::MAX_LOO_POSES + 1
        ));
        assert!(setup(&puma(limits::MAX_LOO_POSES, "validation: {loo: true}\n")).is_ok());
        let folds = limits::MAX_FOLDS + 1;
        let kfold = puma(2 * folds, &format!("validation: {{kfold: {folds}}}\n"));
        assert!(matches!(
            resource(&kfold),
            Resource::Folds { folds: f, limit: limits::MAX_FOLDS } if f == folds
        ));
        // A million poses of 20 markers: 6·10⁷ residual rows of 64 bytes
        // alone are 3.84 GB, with 2 kB a pose 5.9 GB, over 4 GiB.
        let markers: Vec<String> = (0..20).map(|k| format!("0 0 0.{k:02}")).collect();
        let memory = fixtures::puma(&format!(
            "{{simulate: {{seed: 1, poses: 1000000, validation_poses: 0, markers: [{}]}}}}",
            markers.join(", ")
        ))
        .replace("  point: 50 0 100 mm\n", "");
        match resource(&memory) {
            Resource::Memory {
                poses,
                markers,
                bytes,
                limit,
                ..
            } => {
                assert_eq!((poses, markers), (1_000_000, 20));
                assert!(bytes > 5_880_000_000 && limit == 4 << 30, "{bytes}");
            }
            other => panic!("{other}"),
        }
    }
}
