//! Whole programs compensated with a hand-made saved calibration of the
//! PUMA: targets and trajectories reached by the identified model, the
//! uncertainty propagated, rows flagged, settings refused.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::Point3;
use robocal_model::{tip_pose, KinematicModel, SerialChain, Workspace};
use robocal_saved::records::CovarianceReport;
use robocal_solver::Unit;

use super::*;

/// The tool point, m.
const POINT: [f64; 3] = [0.05, 0.0, 0.1];

/// The deviations of the calibration (id, added value, its σ).
const DEVIATIONS: [(&str, f64, f64); 3] = [
    ("joint_2.a", 1.5e-3, 2e-5),
    ("joint_3.theta", -2e-3, 3e-5),
    ("joint_5.a", 1e-3, 1e-5),
];

/// The PUMA's chain and nominal model, and the calibrated model.
fn models() -> (Arm, KinematicModel, KinematicModel) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/puma560.urdf");
    let tree = robocal_model::urdf::read_file(&path).unwrap();
    let chain = SerialChain::from_tree(&tree, None, None).unwrap();
    let nominal = KinematicModel::from_chain(&chain);
    let mut calibrated = nominal.clone();
    for (id, dv, _) in DEVIATIONS {
        let p = calibrated.param_by_id(id).unwrap();
        calibrated.set(p, calibrated.get(p) + dv);
    }
    (Arm { tree, chain }, nominal, calibrated)
}

/// The PUMA's URDF tree and chain.
struct Arm {
    tree: robocal_model::RobotTree,
    chain: SerialChain,
}

/// A saved calibration of the PUMA with the [`DEVIATIONS`], frames known
/// (the base link frame, one marker at [`POINT`]), their σ as a diagonal
/// covariance (none when `covariance` is false).
fn saved(covariance: bool, frames_estimated: bool) -> Saved {
    let (arm, nominal, calibrated) = models();
    let n = DEVIATIONS.len();
    let mut file =
        robocal_saved::fixtures::position_file(&arm.tree, &arm.chain, &nominal, &calibrated, POINT);
    file.frames_estimated = frames_estimated;
    file.covariance = covariance.then(|| CovarianceReport {
        ids: DEVIATIONS.iter().map(|(id, _, _)| id.to_string()).collect(),
        units: DEVIATIONS
            .iter()
            .map(|(id, _, _)| {
                if id.ends_with("theta") {
                    Unit::Radian
                } else {
                    Unit::Metre
                }
            })
            .collect(),
        matrix: (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| if i == j { DEVIATIONS[i].2.powi(2) } else { 0.0 })
                    .collect()
            })
            .collect(),
    });
    Saved::from_file(file, Path::new("calibration.json"), String::new()).unwrap()
}

/// The tool point of `model` at `q`, base link frame.
fn point(model: &KinematicModel, q: &[f64]) -> Vector3<f64> {
    let mut ws = Workspace::new(model);
    (tip_pose(model, q, &mut ws) * Point3::from(Vector3::from(POINT))).coords
}

/// Joint configurations well inside the PUMA's limits.
fn configurations() -> Vec<Vec<f64>> {
    (0..4)
        .map(|k| {
            (0..6)
                .map(|i| 0.2 + 0.15 * k as f64 - 0.1 * i as f64)
                .collect()
        })
        .collect()
}

fn csv(header: &str, rows: &[Vec<f64>]) -> String {
    let mut text = format!("{header}\n");
    for r in rows {
        let cells: Vec<String> = r.iter().map(|v| v.to_string()).collect();
        text += &(cells.join(",") + "\n");
    }
    text
}

fn run(saved: &Saved, text: &str, settings: &Settings) -> Program {
    compensate(saved, text, Path::new("program.csv"), settings).unwrap()
}

#[test]
fn targets_are_reached_by_the_identified_model_at_the_corrected_joints() {
    let s = saved(true, false);
    let (_, nominal, calibrated) = models();
    let qs = configurations();
    let rows: Vec<Vec<f64>> = qs
        .iter()
        .enumerate()
        .map(|(k, q)| {
            let p = point(&nominal, q);
            vec![k as f64, p.x, p.y, p.z]
        })
        .collect();
    let p = run(
        &s,
        &csv("point,x,y,z", &rows),
        &Settings::new(Input::Targets),
    );
    assert_eq!(p.carried, ["point", "x", "y", "z"]);
    assert_eq!(p.frame, TargetFrame::Base);
    assert!(!p.pose);
    assert_eq!(p.rows.len(), qs.len());
    for (row, input) in p.rows.iter().zip(&rows) {
        assert_eq!(row.flag, None, "{}", row.message);
        let sol = row.solution.as_ref().unwrap();
        let target = Vector3::new(input[1], input[2], input[3]);
        // The nominal IK puts the nominal model's point on the target ...
        assert!((point(&nominal, &sol.q_nominal) - target).norm() < 1e-9);
        // ... and the corrected joints the calibrated model's.
        let miss = (point(&calibrated, &sol.q_corrected) - target).norm();
        assert!(miss < 1e-9, "{miss}");
        assert!((sol.predicted.position_m - miss).abs() < 1e-9);
        // The deviations are mm-sized: so is the correction.
        let dq = sol
            .q_corrected
            .iter()
            .zip(&sol.q_nominal)
            .map(|(c, n)| (c - n).abs())
            .fold(0.0, f64::max);
        assert!(dq > 1e-5 && dq < 0.05, "{dq}");
    }
}

#[test]
fn the_uncertainty_is_the_covariance_propagated_by_finite_differences() {
    let s = saved(true, false);
    let (_, _, calibrated) = models();
    let q = configurations()[1].clone();
    let p = point(&calibrated, &q);
    let text = csv("x,y,z", &[vec![p.x, p.y, p.z]]);
    let program = run(&s, &text, &Settings::new(Input::Targets));
    let row = &program.rows[0];
    let qc = &row.solution.as_ref().unwrap().q_corrected;
    // √(Σ σ_a² |∂p/∂ζ_a|²) at the corrected joints: C is diagonal.
    let mut variance = 0.0;
    for (id, _, sigma) in DEVIATIONS {
        let h = 1e-6;
        let moved = |d: f64| {
            let mut m = calibrated.clone();
            let par = m.param_by_id(id).unwrap();
            m.set(par, m.get(par) + d);
            point(&m, qc)
        };
        let derivative = (moved(h) - moved(-h)) / (2.0 * h);
        variance += sigma * sigma * derivative.norm_squared();
    }
    let expected = variance.sqrt();
    let got = row.uncertainty_m.unwrap();
    assert!(
        (got - expected).abs() < 1e-6 * expected,
        "{got} vs {expected}"
    );
    // No covariance, no uncertainty.
    let bare = run(&saved(false, false), &text, &Settings::new(Input::Targets));
    assert_eq!(bare.rows[0].uncertainty_m, None);
    assert!(bare.rows[0].solution.is_some());
}

#[test]
fn a_trajectory_keeps_its_nominal_cartesian_path() {
    let s = saved(true, false);
    let (_, nominal, calibrated) = models();
    let qs = configurations();
    let header = s.calibrated.model.joint_names().join(",");
    let p = run(&s, &csv(&header, &qs), &Settings::new(Input::Trajectory));
    assert!(p.carried.is_empty(), "{:?}", p.carried);
    for (row, q) in p.rows.iter().zip(&qs) {
        let sol = row.solution.as_ref().unwrap();
        assert_eq!(&sol.q_nominal, q);
        let miss = (point(&calibrated, &sol.q_corrected) - point(&nominal, q)).norm();
        assert!(miss < 1e-9, "{miss}");
    }
}

#[test]
fn only_the_joints_named_move() {
    let s = saved(true, false);
    let (_, nominal, _) = models();
    let q = configurations()[2].clone();
    let t = point(&nominal, &q);
    let mut settings = Settings::new(Input::Targets);
    settings.joints = Some(vec!["joint_1".into(), "joint_2".into(), "joint_3".into()]);
    let p = run(&s, &csv("x,y,z", &[vec![t.x, t.y, t.z]]), &settings);
    assert_eq!(p.moved, ["joint_1", "joint_2", "joint_3"]);
    let sol = p.rows[0].solution.as_ref().unwrap();
    assert_eq!(sol.q_corrected[3..], sol.q_nominal[3..]);
    assert_ne!(sol.q_corrected[..3], sol.q_nominal[..3]);
}

#[test]
fn rows_out_of_limits_or_reach_are_flagged_and_unreadable_ones_kept() {
    let s = saved(true, false);
    let names = s.calibrated.model.joint_names().join(",");
    // joint_2 at 10 rad is beyond any limit.
    let mut q = configurations()[0].clone();
    q[1] = 10.0;
    let p = run(&s, &csv(&names, &[q]), &Settings::new(Input::Trajectory));
    assert_eq!(p.rows[0].flag, Some(Flag::Limits));
    assert!(
        p.rows[0].message.contains("joint_2 = 10 rad"),
        "{}",
        p.rows[0].message
    );
    // A target 10 m away: unreached, and the message suspects the units.
    let text = "x,y,z\n10,0,0\nabc,0,0\n";
    let p = run(&s, text, &Settings::new(Input::Targets));
    assert_eq!(p.rows[0].flag, Some(Flag::Unreached));
    assert!(
        p.rows[0].message.contains("in metres"),
        "{}",
        p.rows[0].message
    );
    assert_eq!(p.rows[1].flag, Some(Flag::Invalid));
    assert!(p.rows[1].solution.is_none());
    assert_eq!(p.rows[1].line, 3);
}

#[test]
fn settings_the_calibration_cannot_honour_are_refused() {
    let s = saved(true, false);
    let text = "x,y,z\n0.5,0,0\n";
    let setting = |settings: &Settings| match compensate(&s, text, Path::new("p.csv"), settings) {
        Err(ProgramError::Setting { setting, problem }) => (setting, *problem),
        other => panic!("{other:?}"),
    };
    let mut bad = Settings::new(Input::Targets);
    bad.seed = Some(vec![0.0; 5]);
    match setting(&bad) {
        (
            "seed joints",
            SettingProblem::Count {
                given: 5,
                joints: 6,
                ..
            },
        ) => {}
        other => panic!("{other:?}"),
    }
    bad.seed = Some(vec![0.0, 0.0, f64::NAN, 0.0, 0.0, 0.0]);
    match setting(&bad) {
        ("seed joints", SettingProblem::NotFinite { joint, value }) => {
            assert_eq!(joint, "joint_3");
            assert!(value.is_nan());
        }
        other => panic!("{other:?}"),
    }
    let mut bad = Settings::new(Input::Targets);
    bad.joints = Some(vec!["joint_1".into(), "elbow".into()]);
    match setting(&bad) {
        ("joints", SettingProblem::NotAJoint { joint, chain }) => {
            assert_eq!(joint, "elbow");
            assert_eq!(chain.len(), 6);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn base_frame_targets_of_an_estimated_frame_are_noted() {
    let s = saved(true, true);
    let text = "x,y,z\n0.5,0.2,0.1\n";
    let p = run(&s, text, &Settings::new(Input::Targets));
    // Frames estimated: the measurement frame by default, nothing to say.
    assert_eq!(p.frame, TargetFrame::Measurement);
    assert!(!p
        .findings
        .iter()
        .any(|f| f.kind == FindingKind::BaseFrameEstimated));
    let mut base = Settings::new(Input::Targets);
    base.frame = Some(TargetFrame::Base);
    let p = run(&s, text, &base);
    assert!(p
        .findings
        .iter()
        .any(|f| f.kind == FindingKind::BaseFrameEstimated));
}
