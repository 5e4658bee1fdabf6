//! A kinematic model as plain data: the DH/Hayati table with base and tool
//! (`robocal dh --json`, report.json's `models`, the `dh` export), and the
//! URDF joints of a chain (report.json's `chain.urdf_joints`), each read
//! back exactly: numbers are written in Rust's shortest round-trip form, so
//! a table read back is bit for bit the model it was written from.

use nalgebra::Vector3;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::tree::{UrdfJoint, UrdfJointType};
use crate::{Convention, DhRow, JointKind, KinematicModel, XyzRpy};

/// A rigid transform as URDF writes it: translation (m), roll, pitch, yaw
/// (rad, R = Rz(yaw)·Ry(pitch)·Rx(roll)).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct FrameTable {
    /// Translation, m.
    pub xyz: [f64; 3],
    /// Roll, pitch, yaw, rad.
    pub rpy: [f64; 3],
}

impl From<&XyzRpy> for FrameTable {
    fn from(f: &XyzRpy) -> FrameTable {
        FrameTable {
            xyz: f.xyz,
            rpy: f.rpy,
        }
    }
}

impl From<&FrameTable> for XyzRpy {
    fn from(f: &FrameTable) -> XyzRpy {
        XyzRpy {
            xyz: f.xyz,
            rpy: f.rpy,
        }
    }
}

/// One row of the table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct RowTable {
    /// The URDF joint that moves the row.
    pub joint: String,
    /// `revolute` or `prismatic`.
    pub kind: String,
    /// `dh` or `hayati`.
    pub convention: String,
    /// Joint-angle offset, rad.
    pub theta: f64,
    /// Offset along z, m (dh rows only).
    pub d: Option<f64>,
    /// Link length, m.
    pub a: f64,
    /// Twist, rad.
    pub alpha: f64,
    /// Rotation about y, rad (hayati rows only).
    pub beta: Option<f64>,
    /// Lower joint limit, rad or m.
    pub lower: Option<f64>,
    /// Upper joint limit, rad or m.
    pub upper: Option<f64>,
}

/// A whole model: `A = base · Π A_i(q_i) · tool`, SI units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct DhTable {
    /// Robot name.
    pub robot: String,
    /// The link poses are expressed in.
    pub base_link: String,
    /// The link whose pose the model gives.
    pub tip_link: String,
    /// `m, rad`.
    pub units: String,
    /// Frame 0 in the base link frame.
    pub base: FrameTable,
    /// Base to tip.
    pub rows: Vec<RowTable>,
    /// The tip link frame in frame n.
    pub tool: FrameTable,
}

/// What is wrong with a table read back.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{what}")]
pub struct TableError {
    /// What, naming the row and field.
    pub what: String,
}

impl DhTable {
    /// The table of `model`; `d` is absent on hayati rows, `beta` on dh rows.
    pub fn of(model: &KinematicModel) -> DhTable {
        DhTable {
            robot: model.robot.clone(),
            base_link: model.base_link.clone(),
            tip_link: model.tip_link.clone(),
            units: "m, rad".into(),
            base: (&model.base).into(),
            rows: model
                .rows
                .iter()
                .map(|r| RowTable {
                    joint: r.joint.clone(),
                    kind: r.kind.as_str().into(),
                    convention: r.convention.as_str().into(),
                    theta: r.theta,
                    d: (r.convention == Convention::Dh).then_some(r.d),
                    a: r.a,
                    alpha: r.alpha,
                    beta: (r.convention == Convention::Hayati).then_some(r.beta),
                    lower: r.lower,
                    upper: r.upper,
                })
                .collect(),
            tool: (&model.tool).into(),
        }
    }

    /// The model the table describes, every field checked (kinds,
    /// conventions, finite numbers, the parameters each convention has).
    pub fn to_model(&self) -> Result<KinematicModel, TableError> {
        let bad = |what: String| TableError { what };
        // Finite, and no larger than a URDF may hold (its magnitude limit).
        let finite = |name: &str, v: f64| {
            if !v.is_finite() {
                Err(bad(format!("{name} = {v} is not a finite number")))
            } else if v.abs() > crate::urdf::MAX_MAGNITUDE {
                Err(bad(format!(
                    "{name} = {v:e} is larger than any URDF number robocal reads ({:e})",
                    crate::urdf::MAX_MAGNITUDE
                )))
            } else {
                Ok(v)
            }
        };
        for (name, f) in [("base", &self.base), ("tool", &self.tool)] {
            for (k, v) in f.xyz.iter().chain(&f.rpy).enumerate() {
                finite(&format!("{name}[{k}]"), *v)?;
            }
        }
        if self.rows.is_empty() {
            return Err(bad("the table has no rows".into()));
        }
        let mut rows = Vec::with_capacity(self.rows.len());
        for r in &self.rows {
            let at = |field: &str| format!("row '{}': {field}", r.joint);
            let kind = match r.kind.as_str() {
                "revolute" => JointKind::Revolute,
                "prismatic" => JointKind::Prismatic,
                k => {
                    return Err(bad(format!(
                        "{}: '{k}' (revolute or prismatic)",
                        at("kind")
                    )))
                }
            };
            let (convention, d, beta) = match (r.convention.as_str(), r.d, r.beta) {
                ("dh", Some(d), None) => (Convention::Dh, d, 0.0),
                ("hayati", None, Some(b)) => (Convention::Hayati, 0.0, b),
                ("dh", _, _) => return Err(bad(at("a dh row has d and no beta"))),
                ("hayati", _, _) => return Err(bad(at("a hayati row has beta and no d"))),
                (c, _, _) => {
                    return Err(bad(format!("{}: '{c}' (dh or hayati)", at("convention"))))
                }
            };
            let limit = |name: &str, v: Option<f64>| v.map(|v| finite(&at(name), v)).transpose();
            if let (Some(lo), Some(hi)) = (r.lower, r.upper) {
                if lo > hi {
                    return Err(bad(format!(
                        "{}: lower limit {lo} is above upper limit {hi}",
                        at("lower")
                    )));
                }
            }
            rows.push(DhRow {
                joint: r.joint.clone(),
                kind,
                convention,
                theta: finite(&at("theta"), r.theta)?,
                d: finite(&at("d"), d)?,
                a: finite(&at("a"), r.a)?,
                alpha: finite(&at("alpha"), r.alpha)?,
                beta: finite(&at("beta"), beta)?,
                lower: limit("lower", r.lower)?,
                upper: limit("upper", r.upper)?,
            });
        }
        Ok(KinematicModel {
            robot: self.robot.clone(),
            base_link: self.base_link.clone(),
            tip_link: self.tip_link.clone(),
            base: (&self.base).into(),
            rows,
            tool: (&self.tool).into(),
        })
    }
}

/// A URDF joint of the chain's path, as written (its `<origin>` as xyz and
/// rpy).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct UrdfJointTable {
    /// Joint name.
    pub name: String,
    /// URDF type (`revolute`, `continuous`, `prismatic`, `fixed`).
    #[serde(rename = "type")]
    pub kind: String,
    /// Parent link.
    pub parent: String,
    /// Child link.
    pub child: String,
    /// `<origin>`: the joint frame in the parent link frame.
    pub origin: FrameTable,
    /// `<axis>`, in the joint frame.
    pub axis: [f64; 3],
    /// Lower limit, rad or m.
    pub lower: Option<f64>,
    /// Upper limit, rad or m.
    pub upper: Option<f64>,
}

impl UrdfJointTable {
    /// The table row of a parsed joint.
    pub fn of(j: &UrdfJoint) -> UrdfJointTable {
        UrdfJointTable {
            name: j.name.clone(),
            kind: j.kind.as_str().into(),
            parent: j.parent.clone(),
            child: j.child.clone(),
            origin: (&j.origin_xyz_rpy).into(),
            axis: j.axis.into(),
            lower: j.lower,
            upper: j.upper,
        }
    }

    /// The joint's `<origin>` as a transform.
    pub fn origin(&self) -> nalgebra::Isometry3<f64> {
        XyzRpy::from(&self.origin).to_isometry()
    }

    /// The `<axis>` vector.
    pub fn axis(&self) -> Vector3<f64> {
        Vector3::from(self.axis)
    }

    /// Whether the joint moves.
    pub fn is_moving(&self) -> bool {
        self.kind != UrdfJointType::Fixed.as_str()
    }
}

/// A URDF of just these joints and the links they join, each number in
/// shortest round-trip form (what [`UrdfJointTable`]s are read back
/// through, so that the URDF parser checks them).
pub fn chain_urdf(robot: &str, joints: &[UrdfJointTable]) -> String {
    let mut links: Vec<&str> = Vec::new();
    for j in joints {
        for l in [&j.parent, &j.child] {
            if !links.contains(&l.as_str()) {
                links.push(l);
            }
        }
    }
    let mut out = format!("<robot name=\"{}\">\n", xml_escape(robot));
    for l in links {
        out += &format!("  <link name=\"{}\"/>\n", xml_escape(l));
    }
    let v3 = |v: &[f64; 3]| format!("{} {} {}", v[0], v[1], v[2]);
    for j in joints {
        out += &format!(
            "  <joint name=\"{}\" type=\"{}\">\n    <parent link=\"{}\"/>\n    <child link=\"{}\"/>\n    <origin xyz=\"{}\" rpy=\"{}\"/>\n    <axis xyz=\"{}\"/>\n",
            xml_escape(&j.name),
            xml_escape(&j.kind),
            xml_escape(&j.parent),
            xml_escape(&j.child),
            v3(&j.origin.xyz),
            v3(&j.origin.rpy),
            v3(&j.axis)
        );
        if j.lower.is_some() || j.upper.is_some() {
            let lower = j
                .lower
                .map(|v| format!(" lower=\"{v}\""))
                .unwrap_or_default();
            let upper = j
                .upper
                .map(|v| format!(" upper=\"{v}\""))
                .unwrap_or_default();
            out += &format!("    <limit{lower}{upper} effort=\"0\" velocity=\"0\"/>\n");
        }
        out += "  </joint>\n";
    }
    out + "</robot>\n"
}

/// `s` with XML's five special characters escaped.
fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
        .replace('\'', "&apos;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_table_reads_back_as_the_same_model() {
        let model = crate::reference::puma560();
        let table = DhTable::of(&model);
        let json = serde_json::to_string(&table).unwrap();
        let back: DhTable = serde_json::from_str(&json).unwrap();
        assert_eq!(back.to_model().unwrap(), model);
        let yaml = serde_yaml::to_string(&table).unwrap();
        let back: DhTable = serde_yaml::from_str(&yaml).unwrap();
        assert_eq!(back.to_model().unwrap(), model);
    }

    #[test]
    fn bad_tables_name_the_row_and_field() {
        let mut table = DhTable::of(&crate::reference::puma560());
        table.rows[1].convention = "dh".into();
        let e = table.to_model().unwrap_err().to_string();
        assert!(e.contains("joint_2") && e.contains("dh row"), "{e}");
        let mut table = DhTable::of(&crate::reference::puma560());
        table.rows[0].a = f64::NAN;
        let e = table.to_model().unwrap_err().to_string();
        assert!(e.contains("joint_1") && e.contains(": a"), "{e}");
        table.rows[0].a = 0.0;
        table.rows[0].kind = "spherical".into();
        let e = table.to_model().unwrap_err().to_string();
        assert!(e.contains("spherical"), "{e}");
    }
}
