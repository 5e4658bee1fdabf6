//! The calibration in the forms other tools read (`robocal export`, and
//! `robocal run` with `output.formats`):
//!
//! - `dh`: the calibrated DH/Hayati table with base and tool, as YAML,
//!   JSON and CSV (calibrated_dh.*; SI units; the JSON is `robocal dh
//!   --json`'s layout).
//! - `joint-origins`: joint_origins.yaml, the new `<origin>` (x, y, z in m;
//!   roll, pitch, yaw in rad, URDF's R = Rz(yaw)·Ry(pitch)·Rx(roll)) of
//!   every joint of the chain whose origin the calibration changes, by
//!   joint name, for a xacro to read with `xacro.load_yaml`. The values are
//!   those the calibrated URDF writes (see robocal_model::export).
//! - `ur-kinematics`: ur_kinematics.yaml, Universal Robots' `kinematics:`
//!   file (`shoulder`, `upper_arm`, `forearm`, `wrist_1`..`wrist_3`, each x
//!   y z roll pitch yaw), which ur_description's xacro writes into the
//!   origins of shoulder_pan_joint .. wrist_3_joint. Only for a chain laid
//!   out as ur_description does (those six joints, any common prefix), and
//!   only when the calibration changes no other joint's origin.
//!
//! Every file is read back before it is written, the way its reader would
//! read it (the DH table into a model; the origins substituted into the
//! chain's URDF joints, which are then parsed as a URDF), and its forward
//! kinematics compared with the identified model's at 16 configurations:
//! more than 1e-9 m or 1e-9 rad apart, and nothing is written.
//!
//! Numbers are written in shortest round-trip form, always with a decimal
//! point and a signed exponent (`1.5e-05`), so that PyYAML (which xacro
//! uses, and which reads `1e-5` as a string) reads them as floats.

use std::collections::BTreeMap;

use nalgebra::Isometry3;
use robocal_model::export::{changed_origins, check_fk, ExportError};
use robocal_model::urdf::RobotTree;
use robocal_model::{chain_fk, tip_pose, KinematicModel, SerialChain, Workspace, XyzRpy};
use serde::Deserialize;

use robocal_model::tables::{chain_urdf, DhTable, FrameTable, RowTable, UrdfJointTable};

/// An export format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Format {
    /// The DH/Hayati table: YAML, JSON and CSV.
    Dh,
    /// The changed joint origins, for xacro.
    JointOrigins,
    /// Universal Robots' kinematics YAML.
    UrKinematics,
}

/// Every format.
pub const FORMATS: [Format; 3] = [Format::Dh, Format::JointOrigins, Format::UrKinematics];

impl Format {
    /// The format's name (`dh`, `joint-origins`, `ur-kinematics`).
    pub fn as_str(self) -> &'static str {
        match self {
            Format::Dh => "dh",
            Format::JointOrigins => "joint-origins",
            Format::UrKinematics => "ur-kinematics",
        }
    }

    /// The format named `name`.
    pub fn parse(name: &str) -> Option<Format> {
        FORMATS.into_iter().find(|f| f.as_str() == name)
    }

    /// Whether it can be written for `chain` at all (`ur-kinematics` needs
    /// ur_description's joints).
    pub fn applies_to(self, chain: &SerialChain) -> Result<(), String> {
        match self {
            Format::UrKinematics if ur_prefix(chain).is_none() => Err(format!(
                "for a chain laid out as ur_description's, moving [prefix]{}; this one moves {}",
                UR_JOINTS.map(|(_, j)| j).join(", "),
                chain.joint_names().join(", ")
            )),
            _ => Ok(()),
        }
    }

    /// The files it writes.
    pub fn files(self) -> &'static [&'static str] {
        match self {
            Format::Dh => &[
                "calibrated_dh.yaml",
                "calibrated_dh.json",
                "calibrated_dh.csv",
            ],
            Format::JointOrigins => &["joint_origins.yaml"],
            Format::UrKinematics => &["ur_kinematics.yaml"],
        }
    }
}

/// What an export is made from.
#[derive(Clone, Copy, Debug)]
pub struct Exportable<'a> {
    /// The URDF tree the chain comes from.
    pub tree: &'a RobotTree,
    /// The chain.
    pub chain: &'a SerialChain,
    /// The nominal model.
    pub nominal: &'a KinematicModel,
    /// The identified model.
    pub calibrated: &'a KinematicModel,
}

/// A number as PyYAML, serde_yaml and every CSV reader read it back exactly.
pub fn yaml_number(v: f64) -> String {
    let mut b = ryu::Buffer::new();
    let s = b.format(v).to_string();
    let (mantissa, exponent) = match s.split_once('e') {
        Some((m, e)) => (m.to_string(), Some(e.to_string())),
        None => (s, None),
    };
    let mantissa = if mantissa.contains('.') {
        mantissa
    } else {
        mantissa + ".0"
    };
    match exponent {
        None => mantissa,
        Some(e) if e.starts_with('-') => format!("{mantissa}e{e}"),
        Some(e) => format!("{mantissa}e+{e}"),
    }
}

/// A YAML string scalar, double-quoted.
fn quoted(s: &str) -> String {
    serde_json::to_string(s).unwrap_or_default()
}

fn yaml_frame(name: &str, f: &FrameTable) -> String {
    let n = |v: &[f64; 3]| {
        format!(
            "[{}, {}, {}]",
            yaml_number(v[0]),
            yaml_number(v[1]),
            yaml_number(v[2])
        )
    };
    format!("{name}:\n  xyz: {}\n  rpy: {}\n", n(&f.xyz), n(&f.rpy))
}

fn optional(v: Option<f64>) -> String {
    v.map_or("null".into(), yaml_number)
}

/// The DH table as YAML (the JSON's layout, with a header comment).
fn dh_yaml(t: &DhTable) -> String {
    let mut out = format!(
        "# robocal: calibrated DH/Hayati table of {}, {} -> {}; m, rad.\n\
         # pose(q) = base * A_1(q_1) * ... * A_n(q_n) * tool, base and tool as URDF xyz/rpy;\n\
         # dh rows:     A = Rz(theta + q) Tz(d) Tx(a) Rx(alpha)\n\
         # hayati rows: A = Rz(theta + q) Tx(a) Rx(alpha) Ry(beta) (no d)\n\
         # prismatic rows add q to d instead of theta.\n",
        t.robot, t.base_link, t.tip_link
    );
    out += &format!(
        "robot: {}\nbase_link: {}\ntip_link: {}\nunits: {}\n",
        quoted(&t.robot),
        quoted(&t.base_link),
        quoted(&t.tip_link),
        quoted(&t.units)
    );
    out += &yaml_frame("base", &t.base);
    out += "rows:\n";
    for r in &t.rows {
        out += &format!(
            "  - joint: {}\n    kind: {}\n    convention: {}\n    theta: {}\n    d: {}\n    a: {}\n    alpha: {}\n    beta: {}\n    lower: {}\n    upper: {}\n",
            quoted(&r.joint),
            r.kind,
            r.convention,
            yaml_number(r.theta),
            optional(r.d),
            yaml_number(r.a),
            yaml_number(r.alpha),
            optional(r.beta),
            optional(r.lower),
            optional(r.upper)
        );
    }
    out + &yaml_frame("tool", &t.tool)
}

/// The CSV columns of the DH table: a row per joint, then base and tool.
const DH_CSV_HEADER: &str = "frame,kind,convention,theta_rad,d_m,a_m,alpha_rad,beta_rad,lower_rad_or_m,upper_rad_or_m,x_m,y_m,z_m,roll_rad,pitch_rad,yaw_rad";

/// The DH table as CSV: one row per joint (theta .. upper; the limits in
/// rad for revolute joints, m for prismatic ones), then a `base` and a
/// `tool` row (x .. yaw).
fn dh_csv(t: &DhTable) -> String {
    let mut out = format!(
        "# robocal: calibrated DH/Hayati table of {}, {} -> {}; see calibrated_dh.yaml for the row formulas\n{DH_CSV_HEADER}\n",
        t.robot, t.base_link, t.tip_link
    );
    let o = |v: Option<f64>| v.map(yaml_number).unwrap_or_default();
    for r in &t.rows {
        out += &format!(
            "{},{},{},{},{},{},{},{},{},{},,,,,,\n",
            crate::program::cell(&r.joint),
            r.kind,
            r.convention,
            yaml_number(r.theta),
            o(r.d),
            yaml_number(r.a),
            yaml_number(r.alpha),
            o(r.beta),
            o(r.lower),
            o(r.upper)
        );
    }
    for (name, f) in [("base", &t.base), ("tool", &t.tool)] {
        let v: Vec<String> = f
            .xyz
            .iter()
            .chain(&f.rpy)
            .map(|&x| yaml_number(x))
            .collect();
        out += &format!("{name},,,,,,,,,,{}\n", v.join(","));
    }
    out
}

fn mismatch(what: &str, why: impl std::fmt::Display) -> ExportError {
    ExportError::Unsupported {
        reason: format!("internal check failed: {what} does not read back: {why}"),
    }
}

/// The DH table of a CSV written by [`dh_csv`] (robot and link names from `like`).
fn dh_from_csv(text: &str, like: &DhTable) -> Result<DhTable, String> {
    let mut table = robocal_solver::csv::Table::new(text).map_err(|e| e.to_string())?;
    let col = |name: &str| table.column(name).ok_or(format!("no column {name}"));
    let cols: Vec<usize> = DH_CSV_HEADER
        .split(',')
        .map(col)
        .collect::<Result<_, _>>()?;
    let mut t = DhTable {
        rows: Vec::new(),
        ..like.clone()
    };
    for row in table.rows() {
        let row = row.map_err(|e| e.to_string())?;
        let cell = |k: usize| row.text(cols[k]);
        let num = |k: usize| -> Result<Option<f64>, String> {
            let c = cell(k);
            if c.is_empty() {
                Ok(None)
            } else {
                c.parse()
                    .map(Some)
                    .map_err(|_| format!("line {}: {c}", row.line()))
            }
        };
        let need = |k: usize| num(k)?.ok_or(format!("line {}: column {} empty", row.line(), k + 1));
        match cell(0) {
            f @ ("base" | "tool") => {
                let frame = FrameTable {
                    xyz: [need(10)?, need(11)?, need(12)?],
                    rpy: [need(13)?, need(14)?, need(15)?],
                };
                if f == "base" {
                    t.base = frame;
                } else {
                    t.tool = frame;
                }
            }
            joint => t.rows.push(RowTable {
                joint: joint.into(),
                kind: cell(1).into(),
                convention: cell(2).into(),
                theta: need(3)?,
                d: num(4)?,
                a: need(5)?,
                alpha: need(6)?,
                beta: num(7)?,
                lower: num(8)?,
                upper: num(9)?,
            }),
        }
    }
    Ok(t)
}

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
fn check_substituted(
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
fn joint_origins(x: &Exportable<'_>) -> Result<String, ExportError> {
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

/// UR's six kinematics keys and the joint (after the prefix) each sets.
pub const UR_JOINTS: [(&str, &str); 6] = [
    ("shoulder", "shoulder_pan_joint"),
    ("upper_arm", "shoulder_lift_joint"),
    ("forearm", "elbow_joint"),
    ("wrist_1", "wrist_1_joint"),
    ("wrist_2", "wrist_2_joint"),
    ("wrist_3", "wrist_3_joint"),
];

/// The joint-name prefix of a chain laid out as ur_description's, if it is.
fn ur_prefix(chain: &SerialChain) -> Option<String> {
    let names = chain.joint_names();
    let first = names.first()?.strip_suffix(UR_JOINTS[0].1)?;
    (names.len() == 6
        && names
            .iter()
            .zip(UR_JOINTS)
            .all(|(n, (_, j))| n.strip_prefix(first) == Some(j)))
    .then(|| first.to_string())
}

/// ur_kinematics.yaml.
fn ur_kinematics(x: &Exportable<'_>) -> Result<String, ExportError> {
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
    let digest = crate::inputs::sha256_hex(body.as_bytes());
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

/// The DH files.
fn dh(x: &Exportable<'_>) -> Result<Vec<(String, String)>, ExportError> {
    let table = DhTable::of(x.calibrated);
    let json =
        serde_json::to_string_pretty(&table).map_err(|e| mismatch("calibrated_dh.json", e))? + "\n";
    let yaml = dh_yaml(&table);
    let csv = dh_csv(&table);
    let check = |t: DhTable, what: &str| -> Result<(), ExportError> {
        let model = t.to_model().map_err(|e| mismatch(what, e))?;
        let mut ws = Workspace::new(&model);
        check_fk(|q| tip_pose(&model, q, &mut ws), x.calibrated)
    };
    check(
        serde_json::from_str(&json).map_err(|e| mismatch("calibrated_dh.json", e))?,
        "calibrated_dh.json",
    )?;
    check(
        serde_yaml::from_str(&yaml).map_err(|e| mismatch("calibrated_dh.yaml", e))?,
        "calibrated_dh.yaml",
    )?;
    check(
        dh_from_csv(&csv, &table).map_err(|e| mismatch("calibrated_dh.csv", e))?,
        "calibrated_dh.csv",
    )?;
    let names = Format::Dh.files();
    Ok(vec![
        (names[0].into(), yaml),
        (names[1].into(), json),
        (names[2].into(), csv),
    ])
}

/// The files of `format` (name, text), each checked.
pub fn export(x: &Exportable<'_>, format: Format) -> Result<Vec<(String, String)>, ExportError> {
    Ok(match format {
        Format::Dh => dh(x)?,
        Format::JointOrigins => vec![(Format::JointOrigins.files()[0].into(), joint_origins(x)?)],
        Format::UrKinematics => vec![(Format::UrKinematics.files()[0].into(), ur_kinematics(x)?)],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_read_back_exactly_and_as_pyyaml_floats() {
        for v in [
            0.0,
            -0.0,
            1.0,
            1e-5,
            -2.5e-12,
            123456.789,
            1e21,
            std::f64::consts::PI,
            0.1 + 0.2,
        ] {
            let s = yaml_number(v);
            assert_eq!(s.parse::<f64>().unwrap().to_bits(), v.to_bits(), "{s}");
            // PyYAML's float: digits, a point, digits, an optional signed exponent.
            let (m, e) = s.split_once('e').unwrap_or((&s, ""));
            assert!(m.trim_start_matches('-').contains('.'), "{s}");
            assert!(
                e.is_empty() || e.starts_with('+') || e.starts_with('-'),
                "{s}"
            );
        }
    }
}
