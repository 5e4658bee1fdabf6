//! The export formats of a calibration (robocal-tools writes them; the
//! configuration names them in `output.formats`, `robocal export` in
//! `--format`): their names, the files each writes, and whether a chain
//! can have one.

use std::fmt;

use robocal_model::SerialChain;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// An export format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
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
    pub fn applies_to(self, chain: &SerialChain) -> Result<(), NotUrChain> {
        match self {
            Format::UrKinematics if ur_prefix(chain).is_none() => Err(NotUrChain {
                joints: chain.joint_names().iter().map(|n| n.to_string()).collect(),
            }),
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

/// A chain that is not laid out as ur_description's, for `ur-kinematics`.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("for a chain laid out as ur_description's, moving [prefix]{}; this one moves {}", UR_JOINTS.map(|(_, j)| j).join(", "), joints.join(", "))]
pub struct NotUrChain {
    /// The chain's moving joints.
    pub joints: Vec<String>,
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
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
pub fn ur_prefix(chain: &SerialChain) -> Option<String> {
    let names = chain.joint_names();
    let first = names.first()?.strip_suffix(UR_JOINTS[0].1)?;
    (names.len() == 6
        && names
            .iter()
            .zip(UR_JOINTS)
            .all(|(n, (_, j))| n.strip_prefix(first) == Some(j)))
    .then(|| first.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_read_back_from_their_names_and_ur_needs_its_joints() {
        for f in FORMATS {
            assert_eq!(Format::parse(f.as_str()), Some(f));
            assert!(!f.files().is_empty());
        }
        assert_eq!(Format::parse("urdf"), None);
        let urdf = |prefix: &str| {
            let mut text = String::from("<robot name=\"r\"><link name=\"l0\"/>");
            for (k, (_, j)) in UR_JOINTS.iter().enumerate() {
                text += &format!(
                    "<link name=\"l{}\"/><joint name=\"{prefix}{j}\" type=\"continuous\"><parent link=\"l{k}\"/><child link=\"l{}\"/><origin xyz=\"0 0 0.1\"/><axis xyz=\"0 0 1\"/></joint>",
                    k + 1,
                    k + 1
                );
            }
            let tree = robocal_model::urdf::parse_str(&(text + "</robot>")).unwrap();
            SerialChain::from_tree(&tree, None, None).unwrap()
        };
        assert_eq!(ur_prefix(&urdf("left_")), Some("left_".to_string()));
        assert!(Format::UrKinematics.applies_to(&urdf("")).is_ok());
        let mut other = urdf("");
        other.joints.pop();
        let e = Format::UrKinematics.applies_to(&other).unwrap_err();
        assert!(e.to_string().contains("shoulder_pan_joint"), "{e}");
        assert!(Format::Dh.applies_to(&other).is_ok());
    }
}
