//! Validation across campaigns (issue 25): a validation file recorded
//! after the tracker moved, re-registered or not, and frames-only
//! calibrations (`identify: frames`).

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic

mod support;

use std::fmt::Write;
use std::path::Path;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use robocal_common::FindingKind;
use robocal_model::KinematicModel;
use robocal_pipeline::config::params::param_set;
use robocal_solver::simulate::{simulate, RandomDeviations, Simulation, SimulationSpec};
use robocal_solver::{Frames, MeasurementKind, MeasurementSetup, Noise, Observation};
use support::{repo, run_file};

const NOISE_M: f64 = 0.02e-3;

fn setup() -> MeasurementSetup {
    MeasurementSetup {
        kind: MeasurementKind::Position,
        noise: Noise {
            position_m: NOISE_M,
            orientation_rad: 1.0,
        },
    }
}

/// The UR5e of robots/, a campaign of `poses` poses (seed `seed`) of a
/// robot whose joint parameters deviate (the same truth for every seed),
/// seen by a tracker at `frame`.
fn campaign(frame: Isometry3<f64>, poses: usize, seed: u64) -> (KinematicModel, Simulation) {
    let chain = robocal_model::load_chain(&repo().join("robots/ur5e.urdf"), None, None).unwrap();
    let nominal = KinematicModel::from_chain(&chain);
    let mut truth_spec = SimulationSpec {
        deviations: Vec::new(),
        random: Some(RandomDeviations {
            params: param_set(&nominal, "joints").unwrap(),
            length_m: 0.5e-3,
            angle_rad: 0.5e-3,
        }),
        seed: 11,
        noise_seed: None,
        batches: 1,
        poses_per_batch: 1,
        validation_poses: 0,
        outliers: None,
        configurations: Vec::new(),
    };
    let frames = Frames {
        measurement_from_base: frame,
        markers: vec![Isometry3::translation(0.03, -0.02, 0.08)],
    };
    // The truth of seed 11; the poses and noise of `seed`.
    let truth = simulate(&nominal, &frames, &setup(), &truth_spec).truth;
    truth_spec.random = None;
    truth_spec.deviations = nominal
        .parameters()
        .into_iter()
        .map(|p| (p, truth.get(p) - nominal.get(p)))
        .filter(|(_, d)| *d != 0.0)
        .collect();
    truth_spec.seed = seed;
    truth_spec.poses_per_batch = poses;
    (
        nominal.clone(),
        simulate(&nominal, &frames, &setup(), &truth_spec),
    )
}

fn write_csv(path: &Path, model: &KinematicModel, data: &[Observation]) {
    let mut text = String::new();
    for row in &model.rows {
        write!(text, "{},", row.joint).unwrap();
    }
    text.push_str("x1,y1,z1\n");
    for o in data {
        for q in &o.q {
            write!(text, "{q:.17e},").unwrap();
        }
        let p = o.readings[0].position;
        writeln!(text, "{:.17e},{:.17e},{:.17e}", p.x, p.y, p.z).unwrap();
    }
    std::fs::write(path, text).unwrap();
}

fn tracker() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(2.1, -0.5, 0.3),
        UnitQuaternion::from_euler_angles(0.0, 0.0, 2.6),
    )
}

/// The same tracker moved 1 m and turned 30° about a tilted axis.
fn moved() -> Isometry3<f64> {
    let turn = UnitQuaternion::from_axis_angle(
        &nalgebra::Unit::new_normalize(Vector3::new(0.2, -0.3, 1.0)),
        30f64.to_radians(),
    );
    Isometry3::from_parts(Translation3::new(0.6, 0.8, 0.0), turn) * tracker()
}

/// A run of the calibration campaign with the validation file `val`
/// (`reregister` its option, if any) and `identify` the parameters.
fn run_with(
    dir: &Path,
    val: &[Observation],
    reregister: Option<&str>,
    identify: &str,
) -> robocal_pipeline::Run {
    let (model, fit) = campaign(tracker(), 60, 3);
    write_csv(&dir.join("m.csv"), &model, &fit.batches[0]);
    write_csv(&dir.join("v.csv"), &model, val);
    let extra = reregister.map_or(String::new(), |r| format!("\n  reregister: {r}"));
    let config = format!(
        "robot:\n  urdf: {}\nparameters:\n  identify: [{identify}]\nmeasurements:\n  type: position\n  noise: {{position: 0.02 mm}}\n  frames: estimate\n  source:\n    file: {{path: m.csv}}\nvalidation:\n  file: v.csv{extra}\n",
        repo().join("robots/ur5e.urdf").display()
    );
    let path = dir.join("c.yaml");
    std::fs::write(&path, config).unwrap();
    run_file(&path)
}

/// A validation file too small to re-register fold by fold is refused
/// before anything runs, naming the key, the file and the poses it needs:
/// 3 poses of one marker's positions leave each fold 2 poses (6 equations)
/// for the frame and the marker (9 unknowns); 5 poses leave 4 (12).
#[test]
fn a_validation_file_too_small_to_re_register_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let (model, fit) = campaign(tracker(), 60, 3);
    let (_, few) = campaign(moved(), 3, 8);
    write_csv(&dir.path().join("m.csv"), &model, &fit.batches[0]);
    write_csv(&dir.path().join("v.csv"), &model, &few.batches[0]);
    let config = format!(
        "robot:\n  urdf: {}\nparameters:\n  identify: [joints]\nmeasurements:\n  type: position\n  noise: {{position: 0.02 mm}}\n  frames: estimate\n  source:\n    file: {{path: m.csv}}\nvalidation:\n  file: v.csv\n  reregister: frame_and_markers\n",
        repo().join("robots/ur5e.urdf").display()
    );
    let path = dir.path().join("c.yaml");
    std::fs::write(&path, config).unwrap();
    let file = robocal_pipeline::ConfigFile::read(&path).unwrap();
    let e = robocal_pipeline::Setup::new(file).unwrap_err().to_string();
    assert!(
        e.contains("validation.reregister")
            && e.contains("v.csv has 3 poses")
            && e.contains("9 frame and marker unknowns")
            && e.contains("needs at least 5"),
        "{e}"
    );
}

/// Validation poses taken after the tracker moved 1 m and 30°:
/// re-registered, the held-out error is within 1.1× that of the same poses
/// (same noise) had the tracker stayed; seen through the calibration's
/// frames, they miss by far, and the warning says the tracker may have
/// moved and how to re-register.
#[test]
fn a_moved_tracker_is_re_registered_or_named() {
    let dir = tempfile::tempdir().unwrap();
    let (_, stayed) = campaign(tracker(), 60, 8);
    let (_, after_move) = campaign(moved(), 60, 8);
    let reference = run_with(dir.path(), &stayed.batches[0], None, "joints");
    let reference_rms = reference.report.validation.as_ref().unwrap().rms_after_m;
    let moved_run = run_with(dir.path(), &after_move.batches[0], Some("frame"), "joints");
    let v = moved_run.report.validation.as_ref().unwrap();
    assert_eq!(v.reregistered.as_deref(), Some("frame"));
    eprintln!(
        "validation RMS: tracker unmoved {:.4} mm; moved and re-registered {:.4} mm (before calibration {:.4} mm)",
        reference_rms * 1e3,
        v.rms_after_m * 1e3,
        v.rms_before_m * 1e3
    );
    assert!(
        v.rms_after_m <= 1.1 * reference_rms,
        "re-registered {} m against {} m",
        v.rms_after_m,
        reference_rms
    );
    let warned = |run: &robocal_pipeline::Run| {
        run.findings
            .iter()
            .any(|f| matches!(f.kind, FindingKind::InstrumentMoved { .. }))
    };
    assert!(!warned(&moved_run) && !warned(&reference));
    let unregistered = run_with(dir.path(), &after_move.batches[0], None, "joints");
    let rms = unregistered.report.validation.as_ref().unwrap().rms_after_m;
    eprintln!("moved, not re-registered: {:.1} mm", rms * 1e3);
    assert!(rms > 0.1, "metres off: {rms} m");
    assert!(warned(&unregistered), "{:?}", unregistered.findings);
    let message = unregistered
        .findings
        .iter()
        .find(|f| matches!(f.kind, FindingKind::InstrumentMoved { .. }))
        .unwrap()
        .kind
        .to_string();
    assert!(message.contains("reregister: frame"), "{message}");
}

/// `identify: frames` fits the measurement frame and markers alone: the
/// calibrated model is the nominal one, no robot parameter is estimated,
/// and validation equal before and after raises no overfitting warning.
#[test]
fn frames_only_has_its_own_spelling_and_no_overfitting_warning() {
    let dir = tempfile::tempdir().unwrap();
    let (_, later) = campaign(moved(), 30, 9);
    let run = run_with(
        dir.path(),
        &later.batches[0],
        Some("frame_and_markers"),
        "frames",
    );
    assert_eq!(run.outcome.fit.model_size, 0);
    assert_eq!(
        run.outcome.fit.calibration.estimate.model,
        run.setup.calibrator.nominal
    );
    let v = run.report.validation.as_ref().unwrap();
    assert!((v.rms_after_m - v.rms_before_m).abs() <= 1e-12 * v.rms_before_m);
    assert!(
        !run.findings.iter().any(|f| f.kind.is_overfitting()),
        "{:?}",
        run.findings
    );
}
