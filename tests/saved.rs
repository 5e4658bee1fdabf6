//! A saved calibration read back (`Saved::read`, what compensate, export,
//! a prior mean and Python use): a run's folder, its calibration.json or,
//! as earlier releases saved it, a report.json alone, with a note. The
//! models read back reproduce the run's forward kinematics exactly; a
//! report.json beside a calibration.json is held to it; a later layout, a
//! damaged file or a bad value is refused, naming the file and the key.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic

mod support;
use std::path::{Path, PathBuf};

use nalgebra::Point3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use robocal_model::frame::pose_distance;
use robocal_model::{tip_pose, Workspace};
use robocal_pipeline::common::FindingKind;
use robocal_pipeline::saved::SavedError;
use robocal_pipeline::{calibrate, Run, Saved, Silent};
use robocal_solver::simulate::random_configuration;
use robocal_solver::Estimate;
use serde_json::Value;
use support::repo;

/// configs/puma-tool.yaml's run (frames known, a covariance) and a folder
/// holding its report.json and calibration.json as `robocal run` writes
/// them.
fn saved_run() -> (Run, tempfile::TempDir) {
    let run = calibrate(&repo().join("configs/puma-tool.yaml"), &Silent).unwrap();
    let dir = tempfile::tempdir().unwrap();
    write(&dir.path().join("report.json"), &run.report.to_json());
    write(
        &dir.path().join("calibration.json"),
        &run.calibration.to_json(),
    );
    (run, dir)
}

fn write(path: &Path, text: &str) {
    std::fs::write(path, text).unwrap();
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn write_json(path: &Path, value: &Value) {
    write(path, &serde_json::to_string_pretty(value).unwrap());
}

/// The largest difference (m, rad) between the marker poses of two
/// estimates over 50 random configurations.
fn largest_difference(a: &Estimate, b: &Estimate) -> (f64, f64) {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let (mut ws_a, mut ws_b) = (Workspace::new(&a.model), Workspace::new(&b.model));
    let (mut dp, mut dr) = (0.0_f64, 0.0_f64);
    for _ in 0..50 {
        let q = random_configuration(&a.model, &mut rng);
        let pa = a.frames.measurement_from_base
            * tip_pose(&a.model, &q, &mut ws_a)
            * a.frames.markers[0];
        let pb = b.frames.measurement_from_base
            * tip_pose(&b.model, &q, &mut ws_b)
            * b.frames.markers[0];
        let (p, r) = pose_distance(&pa, &pb);
        assert!((pa * Point3::origin()).coords.norm() > 0.0);
        dp = dp.max(p);
        dr = dr.max(r);
    }
    (dp, dr)
}

#[test]
fn calibration_json_alone_reproduces_the_run() {
    let (run, dir) = saved_run();
    // Both files: both read, no note.
    let both = Saved::read(dir.path()).unwrap();
    assert_eq!(both.path, dir.path().join("calibration.json"));
    assert_eq!(both.read.len(), 2, "{:?}", both.read);
    assert!(both.findings.is_empty(), "{:?}", both.findings);

    // report.json deleted: the folder and the file itself still read.
    std::fs::remove_file(dir.path().join("report.json")).unwrap();
    for path in [
        dir.path().to_path_buf(),
        dir.path().join("calibration.json"),
    ] {
        let saved = Saved::read(&path).unwrap();
        assert!(saved.findings.is_empty(), "{:?}", saved.findings);
        let fit = &run.outcome.fit.calibration;
        let (dp, dr) = largest_difference(&saved.calibrated, &fit.estimate);
        assert!(dp < 1e-12 && dr < 1e-12, "calibrated: {dp} m, {dr} rad");
        let nominal = Estimate {
            model: run.setup.calibrator.nominal.clone(),
            frames: saved.nominal.frames.clone(),
        };
        let (dp, dr) = largest_difference(&saved.nominal, &nominal);
        assert!(dp < 1e-12 && dr < 1e-12, "nominal: {dp} m, {dr} rad");
        // The covariance, by id, entry for entry.
        let (saved_c, run_c) = (
            saved.covariance.as_ref().unwrap(),
            fit.covariance.as_ref().unwrap(),
        );
        assert_eq!(saved_c.unknowns, run_c.unknowns);
        assert!((&saved_c.matrix - &run_c.matrix).amax() <= 1e-15 * run_c.matrix.amax());
        // The file's own hash.
        let text = std::fs::read(dir.path().join("calibration.json")).unwrap();
        assert_eq!(saved.sha256.len(), 64);
        assert_eq!(saved.sha256, robocal_pipeline::common::sha256_hex(&text));
    }
}

#[test]
fn a_report_json_alone_is_read_with_a_note() {
    let (_run, dir) = saved_run();
    let from_calibration = Saved::read(dir.path()).unwrap();
    std::fs::remove_file(dir.path().join("calibration.json")).unwrap();
    let saved = Saved::read(dir.path()).unwrap();
    assert_eq!(saved.path, dir.path().join("report.json"));
    assert!(
        saved
            .findings
            .iter()
            .any(|f| matches!(&f.kind, FindingKind::ReadFromReport { report } if report.ends_with("report.json"))),
        "{:?}",
        saved.findings
    );
    assert_eq!(saved.file.models, from_calibration.file.models);
    assert_eq!(saved.file.parameters, from_calibration.file.parameters);
    let (dp, dr) = largest_difference(&saved.calibrated, &from_calibration.calibrated);
    assert!(dp == 0.0 && dr < 1e-15, "{dp} m, {dr} rad");
}

#[test]
fn a_report_json_that_is_damaged_or_disagrees_is_refused() {
    let (_run, dir) = saved_run();
    let report = dir.path().join("report.json");
    let good = std::fs::read_to_string(&report).unwrap();

    // Damaged: cut in half.
    write(&report, &good[..good.len() / 2]);
    let e = Saved::read(dir.path()).unwrap_err();
    assert!(matches!(e, SavedError::DamagedReport { .. }), "{e}");
    assert!(e.to_string().contains(report.to_str().unwrap()), "{e}");

    // Disagreeing: one estimate moved by 1 µm, read through the folder,
    // the calibration.json and the report.json itself.
    let mut moved: Value = serde_json::from_str(&good).unwrap();
    let index = moved["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .position(|p| p["unit"] == "m" && p["status"] == "identifiable")
        .unwrap();
    let estimate = moved["parameters"][index]["estimate"].as_f64().unwrap();
    moved["parameters"][index]["estimate"] = Value::from(estimate + 1e-6);
    write_json(&report, &moved);
    for path in [
        dir.path().to_path_buf(),
        dir.path().join("calibration.json"),
        report.clone(),
    ] {
        let e = Saved::read(&path).unwrap_err();
        assert!(
            matches!(
                &e,
                SavedError::Disagree {
                    key: "parameters",
                    ..
                }
            ),
            "{}: {e}",
            path.display()
        );
        let text = e.to_string();
        assert!(
            text.contains("report.json") && text.contains("calibration.json"),
            "{text}"
        );
    }
    // Restored, all is well again.
    write(&report, &good);
    assert!(Saved::read(dir.path()).is_ok());
    // Another report, not this run's, named directly: read on its own.
    let other = dir.path().join("other.json");
    write_json(&other, &moved);
    let saved = Saved::read(&other).unwrap();
    assert_eq!(saved.path, other);
    assert_eq!(saved.file.parameters[index].estimate, estimate + 1e-6);
    assert!(saved
        .findings
        .iter()
        .any(|f| matches!(f.kind, FindingKind::ReadFromReport { .. })));
}

/// A damaged calibration: the key blamed, the damage, words of the message.
type Case = (&'static str, fn(&mut Value), &'static str);

/// `calibration.json` of `dir` with `edit` applied, read back.
fn read_edited(dir: &Path, edit: impl FnOnce(&mut Value)) -> Result<Saved, SavedError> {
    let path: PathBuf = dir.join("calibration.json");
    let mut value = json(&path);
    edit(&mut value);
    write_json(&path, &value);
    Saved::read(&path)
}

#[test]
fn a_later_layout_or_a_bad_value_is_refused_naming_the_key() {
    let (run, dir) = saved_run();
    std::fs::remove_file(dir.path().join("report.json")).unwrap();
    let good = run.calibration.to_json();
    let restore = || write(&dir.path().join("calibration.json"), &good);

    let e = read_edited(dir.path(), |v| v["schema_version"] = Value::from(2)).unwrap_err();
    assert!(
        matches!(
            e,
            SavedError::Newer {
                version: 2,
                supported: 1,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("schema_version 2"), "{e}");
    restore();

    let invalid = |e: SavedError| match e {
        SavedError::Invalid { key, problem, .. } => (key, problem.to_string()),
        other => panic!("not Invalid: {other}"),
    };
    let cases: [Case; 4] = [
        (
            "schema_version",
            |v| v["schema_version"] = Value::from(0),
            "versions start at 1",
        ),
        (
            "covariance.units",
            |v| {
                let units = v["covariance"]["units"].as_array_mut().unwrap();
                let at = units.iter().position(|u| u == "m").unwrap();
                units[at] = Value::from("rad");
            },
            "the unit of",
        ),
        (
            "chain.urdf_joints",
            |v| v["chain"]["urdf_joints"] = Value::Array(vec![]),
            "run `robocal run` again",
        ),
        (
            "models",
            |v| v["chain"]["joints"][0] = Value::from("elbow"),
            "elbow",
        ),
    ];
    for (key, edit, words) in cases {
        let (found, problem) = invalid(read_edited(dir.path(), edit).unwrap_err());
        assert!(found.starts_with(key), "{key}: {found}: {problem}");
        assert!(problem.contains(words), "{key}: {problem}");
        restore();
    }

    // Not JSON: the line; an empty folder: what is missing.
    write(
        &dir.path().join("calibration.json"),
        "{\n  \"schema_version\": 1,\n  oops\n}",
    );
    let e = Saved::read(dir.path()).unwrap_err();
    assert!(
        matches!(e, SavedError::NotJson { .. }) && e.to_string().contains("line 3"),
        "{e}"
    );
    let empty = tempfile::tempdir().unwrap();
    let e = Saved::read(empty.path()).unwrap_err();
    assert!(matches!(e, SavedError::Empty { .. }), "{e}");
}
