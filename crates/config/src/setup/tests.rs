//! The set-up of a run from configuration text: SI values, the parameters
//! and frames it decides, the files it reads, the names it writes.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use super::*;
use crate::error::Setting;
use crate::fixtures::{puma_sim, repo, setup};

fn configs() -> PathBuf {
    repo("configs")
}

fn same_file(a: &Path, b: &Path) -> bool {
    std::fs::canonicalize(a).unwrap() == std::fs::canonicalize(b).unwrap()
}

#[test]
fn a_simulated_campaign_resolves_to_si_values_and_names() {
    let s = setup(&puma_sim()).unwrap();
    let ids: Vec<String> = s.parameters().iter().map(|u| u.id(s.nominal())).collect();
    let thetas = ids.iter().filter(|id| id.ends_with(".theta")).count();
    assert_eq!(thetas, 6, "{ids:?}");
    assert!(
        ids.iter()
            .all(|id| id.ends_with(".theta") || id.ends_with(".a")),
        "{ids:?}"
    );
    assert!(ids.contains(&"joint_2.a".to_string()), "{ids:?}");
    assert!((s.setup().noise.position_m - 1e-5).abs() < 1e-20);
    assert_eq!(s.setup().kind, robocal_solver::MeasurementKind::Position);
    assert!(!s.frames_estimated(), "a simulation knows its frames");
    let marker = s.simulation().unwrap().frames.markers[0].translation.vector;
    assert!((marker - nalgebra::Vector3::new(0.05, 0.0, 0.1)).norm() < 1e-15);
    let inputs = s.input_paths();
    assert_eq!(inputs.len(), 2, "{inputs:?}");
    assert_eq!(inputs[0], configs().join("t.yaml"));
    assert!(same_file(
        &inputs[1],
        &configs().join("../robots/puma560.urdf")
    ));
    assert_eq!(s.urdf_name(), "puma560_calibrated.urdf");
    assert_eq!(s.report_name(), "report.json");
    assert!(s.validation.is_none() && s.compensation.is_none());
    assert!(s.findings.is_empty(), "{:?}", s.findings);
    assert_eq!(s.robot.chain.joints.len(), 6);
}

#[test]
fn output_names_follow_the_configuration_and_never_name_a_path() {
    let named = setup(&format!(
        "{}output: {{urdf: arm.urdf, report: r.json}}\n",
        puma_sim()
    ))
    .unwrap();
    assert_eq!(
        (named.urdf_name(), named.report_name()),
        ("arm.urdf".into(), "r.json".into())
    );
    let mut s = setup(&puma_sim()).unwrap();
    for (robot, file) in [
        ("../evil arm", "_evil_arm_calibrated.urdf"),
        ("...", "robot_calibrated.urdf"),
        ("a/b\\c", "a_b_c_calibrated.urdf"),
        ("ur10e", "ur10e_calibrated.urdf"),
    ] {
        s.robot.chain.robot = robot.into();
        assert_eq!(s.urdf_name(), file, "{robot}");
    }
}

#[test]
fn frames_are_estimated_for_a_measurement_file_unless_known() {
    let ur10 = std::fs::read_to_string(configs().join("ur10-mocap.yaml")).unwrap();
    let s = setup(&ur10).unwrap();
    assert!(s.frames_estimated());
    assert_eq!(s.setup().kind, robocal_solver::MeasurementKind::Pose);
    let inputs = s.input_paths();
    assert!(same_file(
        inputs.last().unwrap(),
        &configs().join("../tests/data/mocap/ur10_measurements.csv")
    ));
    assert!(matches!(s.validation, Some(Validation::Loo)));
    // A point is of no use when the markers are estimated: a note says so.
    let with_point = ur10.replace("  type: pose\n", "  type: pose\n  point: 0 0 0.1\n");
    let s = setup(&with_point).unwrap();
    assert!(
        s.findings
            .iter()
            .any(|f| f.kind == FindingKind::PointUnused),
        "{:?}",
        s.findings
    );
    // A simulation told to estimate them does.
    let estimated = puma_sim().replace(
        "  type: position\n",
        "  type: position\n  frames: estimate\n",
    );
    assert!(setup(&estimated).unwrap().frames_estimated());
    // A guess of frames that are known is refused, naming the key.
    let guess = puma_sim().replace(
        "  type: position\n",
        "  type: position\n  frame_guess: {xyz: 0 0 0, rpy: 0 0 0}\n",
    );
    match setup(&guess).unwrap_err() {
        ConfigError::Setting { key, problem, .. } => {
            assert_eq!(key, "measurements.frame_guess");
            assert!(matches!(*problem, Setting::GuessOfKnownFrames));
        }
        other => panic!("{other}"),
    }
}

#[test]
fn validation_folds_partition_the_poses() {
    let partition = |folds: &[Vec<usize>], n: usize| {
        let mut all: Vec<usize> = folds.concat();
        all.sort_unstable();
        assert_eq!(all, (0..n).collect::<Vec<_>>());
    };
    let kfold = Validation::Kfold { k: 3, seed: 1 }.folds(10);
    assert_eq!(kfold.len(), 3);
    partition(&kfold, 10);
    assert!(
        kfold.iter().all(|f| f.len() == 3 || f.len() == 4),
        "{kfold:?}"
    );
    assert_ne!(
        kfold,
        Validation::Kfold { k: 3, seed: 2 }.folds(10),
        "the seed permutes"
    );
    let loo = Validation::Loo.folds(5);
    assert_eq!(loo, (0..5).map(|i| vec![i]).collect::<Vec<_>>());
    let holdout = Validation::Holdout {
        fraction: 0.3,
        seed: 1,
    }
    .folds(10);
    assert_eq!(holdout.len(), 1);
    assert_eq!(holdout[0].len(), 3);
    // And the configuration's word for each.
    let kf = setup(&format!(
        "{}validation: {{kfold: 5, seed: 9}}\n",
        puma_sim()
    ))
    .unwrap();
    assert!(matches!(
        kf.validation,
        Some(Validation::Kfold { k: 5, seed: 9 })
    ));
}
