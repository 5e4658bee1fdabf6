//! The exports that rewrite joint origins: `joint-origins` (for a xacro to
//! read with `xacro.load_yaml`) and `ur-kinematics` (Universal Robots'
//! kinematics file). Each is read back the way its reader reads it: the
//! origins substituted into the chain's URDF joints, parsed as a URDF, and
//! its forward kinematics compared with the identified model's.

use std::collections::BTreeMap;

use nalgebra::Isometry3;
use robocal_common::format::{ur_prefix, UR_JOINTS};
use robocal_common::input::sha256_hex;
use robocal_common::text::yaml_number;
use robocal_common::Format;
use robocal_model::export::{changed_origins, check_fk, written_like, ExportError};
use robocal_model::tables::{chain_urdf, FrameTable, UrdfJointTable};
use robocal_model::{chain_fk, SerialChain, XyzRpy};
use serde::Deserialize;

use super::{mismatch, quoted, Exportable};

/// One origin as x y z roll pitch yaw (what both YAML exports hold).
#[derive(Clone, Copy, Debug, Deserialize)]
struct Origin6 {
    x: f64,
    y: f64,
    z: f64,
    roll: f64,
    pitch: f64,
    yaw: f64,
}

impl Origin6 {
    fn to_frame(self) -> FrameTable {
        FrameTable {
            xyz: [self.x, self.y, self.z],
            rpy: [self.roll, self.pitch, self.yaw],
        }
    }
}

/// One origin as YAML, its rpy in the branch the URDF wrote it in (`written`).
fn origin_yaml(indent: &str, name: &str, t: &Isometry3<f64>, written: Option<&XyzRpy>) -> String {
    let f = written_like(t, written);
    let mut out = format!("{indent}{name}:\n");
    for (key, v) in ["x", "y", "z", "roll", "pitch", "yaw"]
        .iter()
        .zip(f.xyz.iter().chain(&f.rpy))
    {
        out += &format!("{indent}  {key}: {}\n", yaml_number(*v));
    }
    out
}

/// The chain's URDF joints with `origins` substituted (by joint name),
/// read back through the URDF parser, compared with `calibrated`.
pub(super) fn check_substituted(
    x: &Exportable<'_>,
    origins: &BTreeMap<String, FrameTable>,
) -> Result<(), ExportError> {
    let joints: Vec<UrdfJointTable> = x
        .chain
        .path
        .iter()
        .filter_map(|n| x.tree.joint(n))
        .map(|j| {
            let mut t = UrdfJointTable::of(j);
            if let Some(o) = origins.get(&j.name) {
                t.origin = *o;
            }
            t
        })
        .collect();
    let text = chain_urdf(&x.chain.robot, &joints);
    let tree = robocal_model::urdf::parse_str(&text)?;
    let chain = SerialChain::from_tree(&tree, Some(&x.chain.base_link), Some(&x.chain.tip_link))?;
    check_fk(|q| chain_fk(&chain, q), x.calibrated)
}

/// joint_origins.yaml.
pub(super) fn joint_origins(x: &Exportable<'_>) -> Result<String, ExportError> {
    let changed = changed_origins(x.tree, x.chain, x.nominal, x.calibrated)?;
    let mut out = format!(
        "# robocal: calibrated <origin> of every joint of {} ({} -> {}) whose origin the\n\
         # calibration changes, in its parent link's frame: x, y, z in m; roll, pitch, yaw in\n\
         # rad (URDF rpy). Joints not listed keep their origins. In a xacro:\n\
         #   <xacro:property name=\"cal\" value=\"${{xacro.load_yaml('joint_origins.yaml')['joints']}}\"/>\n\
         #   <origin xyz=\"${{cal['J']['x']}} ${{cal['J']['y']}} ${{cal['J']['z']}}\"\n\
         #           rpy=\"${{cal['J']['roll']}} ${{cal['J']['pitch']}} ${{cal['J']['yaw']}}\"/>\n\
         # (J: the joint's name).\n",
        x.chain.robot, x.chain.base_link, x.chain.tip_link
    );
    out += &format!(
        "robot: {}\nbase_link: {}\ntip_link: {}\n",
        quoted(&x.chain.robot),
        quoted(&x.chain.base_link),
        quoted(&x.chain.tip_link)
    );
    if changed.is_empty() {
        out += "joints: {}\n";
    } else {
        out += "joints:\n";
        for (name, origin) in &changed {
            let written = x.tree.joint(name).map(|j| &j.origin_xyz_rpy);
            out += &origin_yaml("  ", &quoted(name), origin, written);
        }
    }
    #[derive(Deserialize)]
    struct File {
        joints: BTreeMap<String, Origin6>,
    }
    let back: File = serde_yaml::from_str(&out).map_err(|e| mismatch("joint_origins.yaml", e))?;
    let origins = back
        .joints
        .into_iter()
        .map(|(k, v)| (k, v.to_frame()))
        .collect();
    check_substituted(x, &origins)?;
    Ok(out)
}

/// ur_kinematics.yaml.
pub(super) fn ur_kinematics(x: &Exportable<'_>) -> Result<String, ExportError> {
    Format::UrKinematics
        .applies_to(x.chain)
        .map_err(|e| ExportError::Unsupported {
            reason: format!("ur-kinematics is {e}"),
        })?;
    let prefix = ur_prefix(x.chain).unwrap_or_default();
    let changed = changed_origins(x.tree, x.chain, x.nominal, x.calibrated)?;
    let ur_names: Vec<String> = UR_JOINTS
        .iter()
        .map(|(_, j)| format!("{prefix}{j}"))
        .collect();
    let others: Vec<&str> = changed
        .iter()
        .map(|(n, _)| n.as_str())
        .filter(|n| !ur_names.iter().any(|u| u == n))
        .collect();
    if !others.is_empty() {
        return Err(ExportError::Unsupported {
            reason: format!(
                "the calibration changes the origin of {}, which UR's kinematics file does not hold (a tool or base change); use the joint-origins export or the calibrated URDF, or leave those parameters out",
                others.join(", ")
            ),
        });
    }
    let origin_of = |name: &str| -> Isometry3<f64> {
        changed
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, o)| *o)
            .or_else(|| x.tree.joint(name).map(|j| j.origin))
            .unwrap_or_else(Isometry3::identity)
    };
    let mut body = String::from("kinematics:\n");
    for ((key, _), name) in UR_JOINTS.iter().zip(&ur_names) {
        let written = x.tree.joint(name).map(|j| &j.origin_xyz_rpy);
        body += &origin_yaml("  ", key, &origin_of(name), written);
    }
    let digest = sha256_hex(body.as_bytes());
    let mut out = format!(
        "# robocal: calibrated kinematics of {} ({} -> {}) in Universal Robots' format, for\n\
         # ur_description's kinematics_parameters_file (each entry is the <origin> of a joint:\n\
         # shoulder -> {p}shoulder_pan_joint, upper_arm -> {p}shoulder_lift_joint, forearm ->\n\
         # {p}elbow_joint, wrist_1..3 -> {p}wrist_1_joint..{p}wrist_3_joint; m, rad, URDF rpy).\n\
         # hash: the controller's checksum of its own factory calibration, which only the robot\n\
         # knows. This file is robocal's calibration, not the controller's, so the hash below is\n\
         # robocal's own (of these values): ur_robot_driver will report that it does not match\n\
         # the robot's calibration, which is expected and harmless here.\n",
        x.chain.robot,
        x.chain.base_link,
        x.chain.tip_link,
        p = prefix
    );
    out += &body;
    out += &format!("  hash: \"calib_robocal_{}\"\n", &digest[..16]);
    #[derive(Deserialize)]
    struct File {
        kinematics: BTreeMap<String, serde_yaml::Value>,
    }
    let back: File = serde_yaml::from_str(&out).map_err(|e| mismatch("ur_kinematics.yaml", e))?;
    let mut origins = BTreeMap::new();
    for ((key, _), name) in UR_JOINTS.iter().zip(&ur_names) {
        let v = back
            .kinematics
            .get(*key)
            .cloned()
            .ok_or_else(|| mismatch("ur_kinematics.yaml", format!("no {key}")))?;
        let o: Origin6 =
            serde_yaml::from_value(v).map_err(|e| mismatch("ur_kinematics.yaml", e))?;
        origins.insert(name.clone(), o.to_frame());
    }
    check_substituted(x, &origins)?;
    Ok(out)
}

#[cfg(test)]
pub(super) mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]

    use nalgebra::{Translation3, UnitQuaternion};

    use super::*;
    use crate::exports::tests::{configurations, distance, robot_text, Arm};

    /// `urdf` (robots/ur5e.urdf's text) with joint_1..joint_6 named as
    /// ur_description names them, after `prefix`.
    pub(in crate::exports) fn ur_named(urdf: &str, prefix: &str) -> String {
        let mut text = urdf.to_string();
        for (k, (_, j)) in UR_JOINTS.iter().enumerate() {
            text = text.replace(
                &format!("name=\"joint_{}\"", k + 1),
                &format!("name=\"{prefix}{j}\""),
            );
        }
        text
    }

    /// x y z roll pitch yaw as a pose, R = Rz(yaw)·Ry(pitch)·Rx(roll).
    fn pose(o: &Origin6) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(o.x, o.y, o.z),
            UnitQuaternion::from_euler_angles(o.roll, o.pitch, o.yaw),
        )
    }

    #[derive(Deserialize)]
    struct JointOrigins {
        robot: String,
        base_link: String,
        tip_link: String,
        joints: BTreeMap<String, Origin6>,
    }

    fn assert_reproduces(
        arm: &Arm,
        calibrated: &robocal_model::KinematicModel,
        origins: &BTreeMap<String, Origin6>,
    ) {
        let mut ws = robocal_model::Workspace::new(calibrated);
        for q in configurations(arm.chain.dof()) {
            let by_hand = arm.fk_by_hand(&|name| origins.get(name).map(pose), &q);
            let model = robocal_model::tip_pose(calibrated, &q, &mut ws);
            let (dp, dr) = distance(&by_hand, &model);
            assert!(dp < 1e-9 && dr < 1e-9, "{dp} m, {dr} rad");
        }
    }

    #[test]
    fn joint_origins_multiplied_out_are_the_calibrated_model() {
        let arm = Arm::robot("puma560.urdf");
        let calibrated = arm.calibrated(&[
            ("joint_2.a", 1e-3),
            ("joint_3.theta", 2e-3),
            ("joint_4.alpha", -1.5e-3),
        ]);
        let text = joint_origins(&arm.exportable(&calibrated)).unwrap();
        let back: JointOrigins = serde_yaml::from_str(&text).unwrap();
        assert_eq!(
            (&*back.robot, &*back.base_link, &*back.tip_link),
            (
                &*arm.chain.robot,
                &*arm.chain.base_link,
                &*arm.chain.tip_link
            )
        );
        assert!(!back.joints.is_empty());
        assert!(back.joints.keys().all(|j| arm.chain.path.contains(j)));
        assert_reproduces(&arm, &calibrated, &back.joints);
    }

    #[test]
    fn a_tool_change_moves_only_the_fixed_flange_origin_by_as_much() {
        // tool.z + 0.1 m: the flange's origin (identity in the URDF) becomes
        // (t, R)⁻¹·(t + 0.1 z, R) = a pure 0.1 m translation.
        let arm = Arm::robot("puma560.urdf");
        let calibrated = arm.calibrated(&[("tool.z", 0.1)]);
        let text = joint_origins(&arm.exportable(&calibrated)).unwrap();
        let back: JointOrigins = serde_yaml::from_str(&text).unwrap();
        let listed: Vec<&str> = back.joints.keys().map(String::as_str).collect();
        assert_eq!(listed, ["flange_joint"]);
        let flange = pose(&back.joints["flange_joint"]);
        assert!((flange.translation.vector.norm() - 0.1).abs() < 1e-12);
        assert!(flange.rotation.angle() < 1e-12);
        assert_reproduces(&arm, &calibrated, &back.joints);
    }

    #[test]
    fn origins_that_do_not_reproduce_the_model_are_refused_by_how_far() {
        let arm = Arm::robot("puma560.urdf");
        let x = arm.exportable(&arm.nominal);
        let shifted: BTreeMap<String, FrameTable> = [(
            "flange_joint".to_string(),
            FrameTable {
                xyz: [0.0, 0.0, 1e-3],
                rpy: [0.0; 3],
            },
        )]
        .into();
        match check_substituted(&x, &shifted) {
            // A 1 mm shift of the last frame moves the tip 1 mm everywhere.
            Err(ExportError::Mismatch { position_m, .. }) => {
                assert!((position_m - 1e-3).abs() < 1e-12, "{position_m}");
            }
            other => panic!("{other:?}"),
        }
        assert!(check_substituted(&x, &BTreeMap::new()).is_ok());
    }

    #[derive(Deserialize)]
    struct UrFile {
        kinematics: BTreeMap<String, serde_yaml::Value>,
    }

    /// The six UR entries of `text` by joint name, and its hash.
    fn ur_entries(text: &str, prefix: &str) -> (BTreeMap<String, Origin6>, String) {
        let back: UrFile = serde_yaml::from_str(text).unwrap();
        assert_eq!(back.kinematics.len(), 7, "six joints and the hash");
        let origins = UR_JOINTS
            .iter()
            .map(|(key, j)| {
                let o: Origin6 = serde_yaml::from_value(back.kinematics[*key].clone()).unwrap();
                (format!("{prefix}{j}"), o)
            })
            .collect();
        let hash = back.kinematics["hash"].as_str().unwrap().to_string();
        (origins, hash)
    }

    #[test]
    fn ur_kinematics_hold_the_urdf_origins_of_an_uncalibrated_arm() {
        let arm = Arm::of(&ur_named(&robot_text("ur5e.urdf"), "left_"));
        let text = ur_kinematics(&arm.exportable(&arm.nominal)).unwrap();
        let (origins, _) = ur_entries(&text, "left_");
        // robots/ur5e.urdf's joint_2 and joint_6 origins.
        let upper_arm = &origins["left_shoulder_lift_joint"];
        let half_pi = std::f64::consts::FRAC_PI_2;
        for (v, e) in [
            (upper_arm.z, 0.1625),
            (upper_arm.roll, half_pi),
            (upper_arm.x, 0.0),
        ] {
            assert!((v - e).abs() < 1e-12, "{v} vs {e}");
        }
        let wrist_3 = &origins["left_wrist_3_joint"];
        assert!((wrist_3.z - 0.0997).abs() < 1e-12 && (wrist_3.roll + half_pi).abs() < 1e-12);
    }

    #[test]
    fn ur_kinematics_multiplied_out_are_the_calibrated_model_with_robocals_hash() {
        let arm = Arm::of(&ur_named(&robot_text("ur5e.urdf"), "ur_"));
        let calibrated = arm.calibrated(&[
            ("ur_shoulder_lift_joint.a", 1e-3),
            ("ur_elbow_joint.theta", 2e-3),
            ("ur_wrist_1_joint.alpha", -1e-3),
        ]);
        let text = ur_kinematics(&arm.exportable(&calibrated)).unwrap();
        let (origins, hash) = ur_entries(&text, "ur_");
        assert_reproduces(&arm, &calibrated, &origins);
        // The hash is sha256 of the kinematics block before it.
        let start = text.find("kinematics:\n").unwrap();
        let end = text.find("  hash:").unwrap();
        let digest = sha256_hex(&text.as_bytes()[start..end]);
        assert_eq!(hash, format!("calib_robocal_{}", &digest[..16]));
    }

    #[test]
    fn ur_kinematics_refuse_a_change_of_a_joint_they_do_not_hold() {
        let arm = Arm::of(&ur_named(&robot_text("ur5e.urdf"), "ur_"));
        let calibrated = arm.calibrated(&[("tool.z", 1e-3)]);
        match ur_kinematics(&arm.exportable(&calibrated)) {
            Err(ExportError::Unsupported { reason }) => {
                assert!(reason.contains("flange_joint"), "{reason}");
            }
            other => panic!("{other:?}"),
        }
    }
}
