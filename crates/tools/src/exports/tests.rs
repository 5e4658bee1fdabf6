//! The exports of a calibration: which files each format writes, what
//! writing them noticed, and a run's calibrated URDF beside them.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;

use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion};
use robocal_model::urdf::UrdfJointType;

use super::*;

/// A robot as an export sees it: its tree, chain and nominal model.
pub(super) struct Arm {
    pub tree: RobotTree,
    pub chain: SerialChain,
    pub nominal: KinematicModel,
}

impl Arm {
    /// The arm of URDF text `text` (its whole chain).
    pub fn of(text: &str) -> Arm {
        let tree = robocal_model::urdf::parse_str(text).unwrap();
        let chain = SerialChain::from_tree(&tree, None, None).unwrap();
        let nominal = KinematicModel::from_chain(&chain);
        Arm {
            tree,
            chain,
            nominal,
        }
    }

    /// The repository's robots/`name`.
    pub fn robot(name: &str) -> Arm {
        Arm::of(&robot_text(name))
    }

    /// The nominal model with the parameters `changes` (id, added value) moved.
    pub fn calibrated(&self, changes: &[(&str, f64)]) -> KinematicModel {
        let mut m = self.nominal.clone();
        for (id, dv) in changes {
            let p = m.param_by_id(id).unwrap();
            m.set(p, m.get(p) + dv);
        }
        m
    }

    /// What an export of `calibrated` is made from.
    pub fn exportable<'a>(&'a self, calibrated: &'a KinematicModel) -> Exportable<'a> {
        Exportable {
            tree: &self.tree,
            chain: &self.chain,
            nominal: &self.nominal,
            calibrated,
        }
    }

    /// The tip link's pose at `q`, multiplied out by hand along the chain's
    /// URDF joints, each joint's origin taken from `origins` (by name) when
    /// it is there, else from the URDF.
    pub fn fk_by_hand(
        &self,
        origins: &dyn Fn(&str) -> Option<Isometry3<f64>>,
        q: &[f64],
    ) -> Isometry3<f64> {
        let mut pose = Isometry3::identity();
        let mut k = 0;
        for name in &self.chain.path {
            let j = self.tree.joint(name).unwrap();
            pose *= origins(name).unwrap_or(j.origin);
            match j.kind {
                UrdfJointType::Fixed => {}
                UrdfJointType::Revolute | UrdfJointType::Continuous => {
                    let axis = Unit::new_normalize(j.axis);
                    pose *= UnitQuaternion::from_axis_angle(&axis, q[k]);
                    k += 1;
                }
                UrdfJointType::Prismatic => {
                    pose *= Translation3::from(j.axis.normalize() * q[k]);
                    k += 1;
                }
                other => panic!("{other:?}"),
            }
        }
        assert_eq!(k, q.len());
        pose
    }
}

/// The text of the repository's robots/`name`.
pub(super) fn robot_text(name: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../robots")
        .join(name);
    std::fs::read_to_string(path).unwrap()
}

/// A few spread joint configurations of `n` joints.
pub(super) fn configurations(n: usize) -> Vec<Vec<f64>> {
    (0..5)
        .map(|k| {
            (0..n)
                .map(|i| 0.3 * k as f64 - 0.7 + 0.45 * i as f64)
                .collect()
        })
        .collect()
}

/// Position (m) and rotation (rad) between two poses.
pub(super) fn distance(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    let d = a.inverse() * b;
    (d.translation.vector.norm(), d.rotation.angle())
}

#[test]
fn the_hand_multiplied_chain_is_the_nominal_model() {
    // The check the other tests rely on: the URDF's own origins, multiplied
    // out by hand, are the nominal model's forward kinematics.
    for robot in ["puma560.urdf", "ur5e.urdf"] {
        let arm = Arm::robot(robot);
        let mut ws = robocal_model::Workspace::new(&arm.nominal);
        for q in configurations(arm.nominal.dof()) {
            let model = robocal_model::tip_pose(&arm.nominal, &q, &mut ws);
            let (dp, dr) = distance(&arm.fk_by_hand(&|_| None, &q), &model);
            assert!(dp < 1e-12 && dr < 1e-12, "{robot}: {dp} m, {dr} rad");
        }
    }
}

#[test]
fn each_format_writes_its_named_files() {
    let arm = Arm::robot("puma560.urdf");
    let calibrated = arm.calibrated(&[("joint_2.a", 1e-3), ("joint_3.theta", 2e-3)]);
    let x = arm.exportable(&calibrated);
    let dh = export(&x, Format::Dh).unwrap();
    let names: Vec<&str> = dh.files.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names,
        [
            "calibrated_dh.yaml",
            "calibrated_dh.json",
            "calibrated_dh.csv"
        ]
    );
    assert!(dh.findings.is_empty(), "{:?}", dh.findings);
    let origins = export(&x, Format::JointOrigins).unwrap();
    assert_eq!(origins.files.len(), 1);
    assert_eq!(origins.files[0].0, "joint_origins.yaml");
    assert!(origins.findings.is_empty(), "{:?}", origins.findings);
}

#[test]
fn an_unchanged_model_lists_no_origin_and_says_so() {
    let arm = Arm::robot("puma560.urdf");
    let x = arm.exportable(&arm.nominal);
    let e = export(&x, Format::JointOrigins).unwrap();
    let kinds: Vec<&FindingKind> = e.findings.iter().map(|f| &f.kind).collect();
    assert_eq!(kinds, [&FindingKind::NoOriginChanged]);
    let back: serde_yaml::Value = serde_yaml::from_str(&e.files[0].1).unwrap();
    assert_eq!(back["joints"].as_mapping().map(|m| m.len()), Some(0));
}

#[test]
fn ur_kinematics_always_notes_its_hash_and_refuses_other_chains() {
    let ur = Arm::of(&super::origins::tests::ur_named(
        &robot_text("ur5e.urdf"),
        "ur_",
    ));
    let e = export(&ur.exportable(&ur.nominal), Format::UrKinematics).unwrap();
    let kinds: Vec<&FindingKind> = e.findings.iter().map(|f| &f.kind).collect();
    assert_eq!(kinds, [&FindingKind::UrHash]);
    assert_eq!(e.files[0].0, "ur_kinematics.yaml");
    let puma = Arm::robot("puma560.urdf");
    match export(&puma.exportable(&puma.nominal), Format::UrKinematics) {
        Err(ExportError::Unsupported { reason }) => {
            assert!(reason.contains("shoulder_pan_joint"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_run_writes_its_calibrated_urdf_and_the_formats_it_asks_for_in_order() {
    let text = robocal_config::fixtures::puma_sim()
        + "output: {formats: [joint-origins, dh, joint-origins]}\n";
    let setup = robocal_config::fixtures::setup(&text).unwrap();
    let mut calibrated = setup.nominal().clone();
    let p = calibrated.param_by_id("joint_2.a").unwrap();
    calibrated.set(p, calibrated.get(p) + 1e-3);
    let run = of_run(&setup, &calibrated).unwrap();
    let names: Vec<&str> = run.export.files.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names,
        [
            "joint_origins.yaml",
            "calibrated_dh.yaml",
            "calibrated_dh.json",
            "calibrated_dh.csv"
        ]
    );
    // The calibrated URDF, parsed, is the calibrated model.
    let urdf = Arm::of(&run.calibrated_urdf);
    let mut ws = robocal_model::Workspace::new(&calibrated);
    for q in configurations(6) {
        let (dp, dr) = distance(
            &urdf.fk_by_hand(&|_| None, &q),
            &robocal_model::tip_pose(&calibrated, &q, &mut ws),
        );
        assert!(dp < 1e-9 && dr < 1e-9, "{dp} m, {dr} rad");
    }
}
