//! robocal's own URDF tree: the links and joints of a robot description
//! as [`crate::urdf`] read them (names, types, origins exactly as written,
//! axes, limits, and where each joint stands in the file), and the check
//! that they form one tree.

use std::collections::HashMap;
use std::ops::Range;

use nalgebra::{Isometry3, Vector3};

use crate::error::ModelError;

/// The type of a URDF joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UrdfJointType {
    /// Rotation about the axis, within limits.
    Revolute,
    /// Rotation about the axis, unlimited.
    Continuous,
    /// Translation along the axis.
    Prismatic,
    /// No motion.
    Fixed,
    /// Six free degrees of freedom.
    Floating,
    /// Planar motion.
    Planar,
    /// Ball joint (URDF 1.2).
    Spherical,
}

impl UrdfJointType {
    /// The URDF spelling of the type.
    pub fn as_str(self) -> &'static str {
        match self {
            UrdfJointType::Revolute => "revolute",
            UrdfJointType::Continuous => "continuous",
            UrdfJointType::Prismatic => "prismatic",
            UrdfJointType::Fixed => "fixed",
            UrdfJointType::Floating => "floating",
            UrdfJointType::Planar => "planar",
            UrdfJointType::Spherical => "spherical",
        }
    }

    pub(crate) fn parse(s: &str) -> Option<UrdfJointType> {
        Some(match s {
            "revolute" => UrdfJointType::Revolute,
            "continuous" => UrdfJointType::Continuous,
            "prismatic" => UrdfJointType::Prismatic,
            "fixed" => UrdfJointType::Fixed,
            "floating" => UrdfJointType::Floating,
            "planar" => UrdfJointType::Planar,
            "spherical" => UrdfJointType::Spherical,
            _ => return None,
        })
    }
}

/// A link of the URDF (only its name matters to kinematics).
#[derive(Clone, Debug)]
pub struct UrdfLink {
    /// The link's name.
    pub name: String,
    /// 1-based line of its `<link>` element.
    pub line: usize,
}

/// A joint of the URDF.
#[derive(Clone, Debug)]
pub struct UrdfJoint {
    /// The joint's name.
    pub name: String,
    /// Its type.
    pub kind: UrdfJointType,
    /// Parent link name.
    pub parent: String,
    /// Child link name.
    pub child: String,
    /// Pose of the joint frame in the parent link frame (`<origin>`).
    pub origin: Isometry3<f64>,
    /// The same as the file wrote it: `origin` is built from these numbers,
    /// so writing them out reproduces it bit for bit.
    pub origin_xyz_rpy: crate::frame::XyzRpy,
    /// The axis as written (joint frame; not normalised). Default (1, 0, 0).
    pub axis: Vector3<f64>,
    /// Lower limit (rad or m), if the file gives one.
    pub lower: Option<f64>,
    /// Upper limit (rad or m), if the file gives one.
    pub upper: Option<f64>,
    /// The joint this one mimics, if any.
    pub mimic: Option<String>,
    /// 1-based line of the `<joint>` element.
    pub line: usize,
    /// Byte range of the whole `<joint>` element in the source text.
    pub span: Range<usize>,
    /// Byte range of the `<joint ...>` start tag.
    pub start_tag: Range<usize>,
    /// Byte range of its `<origin>` element, if it has one.
    pub origin_span: Option<Range<usize>>,
}

/// A robot as a tree of links and joints, checked to be a tree.
#[derive(Clone, Debug)]
pub struct RobotTree {
    /// The robot's name (`<robot name>`).
    pub name: String,
    /// All links, in file order.
    pub links: Vec<UrdfLink>,
    /// All joints, in file order.
    pub joints: Vec<UrdfJoint>,
}

impl RobotTree {
    /// The link with this name.
    pub fn link(&self, name: &str) -> Option<&UrdfLink> {
        self.links.iter().find(|l| l.name == name)
    }

    /// The joint with this name.
    pub fn joint(&self, name: &str) -> Option<&UrdfJoint> {
        self.joints.iter().find(|j| j.name == name)
    }

    /// The joint whose child is `link`, if any (none for the root).
    pub fn parent_joint(&self, link: &str) -> Option<&UrdfJoint> {
        self.joints.iter().find(|j| j.child == link)
    }

    /// The root link (checked unique when the tree was built).
    pub fn root(&self) -> &str {
        self.links
            .iter()
            .find(|l| self.parent_joint(&l.name).is_none())
            .map(|l| l.name.as_str())
            .unwrap_or_default()
    }

    /// The leaves (links without child joints) below `link`, in file order.
    pub fn leaves_below(&self, link: &str) -> Vec<&str> {
        self.links
            .iter()
            .map(|l| l.name.as_str())
            .filter(|l| !self.joints.iter().any(|j| j.parent == *l))
            .filter(|l| self.path(link, l).is_some())
            .collect()
    }

    /// The joints from `base` down to `tip`, in order, or `None` when `tip`
    /// is not below `base` (an empty path when they are the same link).
    pub fn path(&self, base: &str, tip: &str) -> Option<Vec<&UrdfJoint>> {
        let mut path = Vec::new();
        let mut link = tip;
        while link != base {
            let joint = self.parent_joint(link)?;
            path.push(joint);
            link = &joint.parent;
        }
        path.reverse();
        Some(path)
    }
}

/// Checks that links and joints form one tree.
pub(crate) fn check_tree(tree: &RobotTree) -> Result<(), ModelError> {
    let mut links: HashMap<&str, usize> = HashMap::new();
    for link in &tree.links {
        if let Some(first) = links.insert(&link.name, link.line) {
            return Err(ModelError::DuplicateLink {
                name: link.name.clone(),
                first,
                second: link.line,
            });
        }
    }
    let mut joints: HashMap<&str, usize> = HashMap::new();
    let mut parent_of: HashMap<&str, &str> = HashMap::new();
    for joint in &tree.joints {
        if let Some(first) = joints.insert(&joint.name, joint.line) {
            return Err(ModelError::DuplicateJoint {
                name: joint.name.clone(),
                first,
                second: joint.line,
            });
        }
        for (role, link) in [("parent", &joint.parent), ("child", &joint.child)] {
            if !links.contains_key(link.as_str()) {
                return Err(ModelError::MissingLink {
                    line: joint.line,
                    joint: joint.name.clone(),
                    role,
                    link: link.clone(),
                });
            }
        }
        if let Some(first) = parent_of.insert(&joint.child, &joint.name) {
            return Err(ModelError::TwoParents {
                link: joint.child.clone(),
                first: first.to_string(),
                second: joint.name.clone(),
            });
        }
    }
    // With at most one parent per link, a cycle is a walk up that returns.
    let parent_link: HashMap<&str, &str> = tree
        .joints
        .iter()
        .map(|j| (j.child.as_str(), j.parent.as_str()))
        .collect();
    for link in &tree.links {
        let mut seen = vec![link.name.as_str()];
        let mut at = link.name.as_str();
        while let Some(&up) = parent_link.get(at) {
            if up == link.name {
                return Err(ModelError::Cycle {
                    links: seen.join(", "),
                });
            }
            if seen.len() > tree.links.len() {
                break; // a cycle not through this link: found from one of its own links
            }
            seen.push(up);
            at = up;
        }
    }
    let roots: Vec<&str> = tree
        .links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|l| !parent_of.contains_key(l))
        .collect();
    if roots.len() != 1 {
        return Err(ModelError::Roots {
            count: roots.len(),
            roots: if tree.links.is_empty() {
                "the file has no <link> element directly inside <robot>".into()
            } else if roots.is_empty() {
                "(none)".into()
            } else {
                roots.join(", ")
            },
        });
    }
    Ok(())
}
