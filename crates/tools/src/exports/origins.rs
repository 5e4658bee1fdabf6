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
use robocal_model::export::{changed_origins, check_fk, ExportError};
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

fn origin_yaml(indent: &str, name: &str, t: &Isometry3<f64>) -> String {
    let f = XyzRpy::from_isometry(t);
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
            out += &origin_yaml("  ", &quoted(name), origin);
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
        body += &origin_yaml("  ", key, &origin_of(name));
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
