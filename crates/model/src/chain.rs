//! A serial chain between two links of a URDF tree, fixed joints folded in,
//! and its forward kinematics evaluated directly from the URDF transforms:
//!
//! ```text
//! base_from_tip(q) = Π_k [ origin_k · motion_k(q_k) ] · tip
//! ```
//!
//! where `origin_k` is the fixed transform from the previous moving joint's
//! frame (or the base link) to joint k's frame, including every fixed joint in
//! between, and `motion_k` rotates about or translates along the unit axis.

use nalgebra::{Isometry3, Translation3, Unit, Vector3};

use crate::error::ModelError;
use crate::urdf::{axis_rotation, RobotTree, UrdfJointType};

/// How a moving joint moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about the axis (revolute or continuous), variable in rad.
    Revolute,
    /// Translation along the axis, variable in m.
    Prismatic,
}

impl JointKind {
    /// `"revolute"` or `"prismatic"`.
    pub fn as_str(self) -> &'static str {
        match self {
            JointKind::Revolute => "revolute",
            JointKind::Prismatic => "prismatic",
        }
    }
}

/// A moving joint of a serial chain.
#[derive(Clone, Debug)]
pub struct ChainJoint {
    /// URDF joint name.
    pub name: String,
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// True for URDF `continuous` joints (no limits).
    pub continuous: bool,
    /// Pose of this joint's frame in the previous moving joint's child frame
    /// (or the base link for the first joint), fixed joints folded in.
    pub origin: Isometry3<f64>,
    /// Unit axis in the joint frame.
    pub axis: Unit<Vector3<f64>>,
    /// Lower limit (rad or m), `None` when unbounded.
    pub lower: Option<f64>,
    /// Upper limit (rad or m), `None` when unbounded.
    pub upper: Option<f64>,
    /// The URDF child link of this joint.
    pub child_link: String,
}

impl ChainJoint {
    /// The joint's motion: child frame in joint frame at value `q`.
    pub fn motion(&self, q: f64) -> Isometry3<f64> {
        match self.kind {
            JointKind::Revolute => {
                Isometry3::from_parts(Translation3::identity(), axis_rotation(&self.axis, q))
            }
            JointKind::Prismatic => Isometry3::from_parts(
                Translation3::from(self.axis.into_inner() * q),
                nalgebra::UnitQuaternion::identity(),
            ),
        }
    }

    /// Whether `q` lies within the joint's limits (always true when unbounded).
    pub fn within_limits(&self, q: f64) -> bool {
        self.lower.is_none_or(|l| q >= l) && self.upper.is_none_or(|u| q <= u)
    }
}

/// A serial chain of moving joints from a base link to a tip link.
#[derive(Clone, Debug)]
pub struct SerialChain {
    /// Robot name from the URDF.
    pub robot: String,
    /// The base link: poses are expressed in its frame.
    pub base_link: String,
    /// The tip link.
    pub tip_link: String,
    /// The moving joints, base to tip.
    pub joints: Vec<ChainJoint>,
    /// Tip link frame in the last moving joint's child frame (fixed joints folded).
    pub tip: Isometry3<f64>,
    /// Every URDF joint on the path, fixed ones included, base to tip.
    pub path: Vec<String>,
}

impl SerialChain {
    /// Extracts the chain from `base` (default: the tree's root) to `tip`
    /// (default: the unique leaf below the base).
    pub fn from_tree(
        tree: &RobotTree,
        base: Option<&str>,
        tip: Option<&str>,
    ) -> Result<SerialChain, ModelError> {
        let base = match base {
            Some(b) => known_link(tree, b)?,
            None => tree.root().to_string(),
        };
        let tip = match tip {
            Some(t) => known_link(tree, t)?,
            None => {
                let leaves = tree.leaves_below(&base);
                match leaves.as_slice() {
                    [only] => only.to_string(),
                    _ => {
                        return Err(ModelError::AmbiguousTip {
                            base,
                            count: leaves.len(),
                            leaves: leaves.join(", "),
                        })
                    }
                }
            }
        };
        let path = tree
            .path(&base, &tip)
            .ok_or_else(|| ModelError::TipNotBelowBase {
                base: base.clone(),
                tip: tip.clone(),
            })?;
        let mut joints = Vec::new();
        let mut pending = Isometry3::identity();
        for joint in &path {
            pending *= joint.origin;
            let kind = match joint.kind {
                UrdfJointType::Fixed => continue,
                UrdfJointType::Revolute | UrdfJointType::Continuous => JointKind::Revolute,
                UrdfJointType::Prismatic => JointKind::Prismatic,
                other => {
                    return Err(ModelError::UnsupportedJoint {
                        line: joint.line,
                        joint: joint.name.clone(),
                        kind: other.as_str().to_string(),
                    })
                }
            };
            if let Some(mimicked) = &joint.mimic {
                return Err(ModelError::Mimic {
                    line: joint.line,
                    joint: joint.name.clone(),
                    mimicked: mimicked.clone(),
                });
            }
            let norm = joint.axis.norm();
            if norm.is_nan() || norm <= 1e-12 {
                return Err(ModelError::ZeroAxis {
                    line: joint.line,
                    joint: joint.name.clone(),
                });
            }
            if let (Some(lower), Some(upper)) = (joint.lower, joint.upper) {
                if lower > upper {
                    return Err(ModelError::InvertedLimits {
                        line: joint.line,
                        joint: joint.name.clone(),
                        lower,
                        upper,
                    });
                }
            }
            let continuous = joint.kind == UrdfJointType::Continuous;
            joints.push(ChainJoint {
                name: joint.name.clone(),
                kind,
                continuous,
                origin: pending,
                axis: Unit::new_unchecked(joint.axis / norm),
                lower: if continuous { None } else { joint.lower },
                upper: if continuous { None } else { joint.upper },
                child_link: joint.child.clone(),
            });
            pending = Isometry3::identity();
        }
        if joints.is_empty() {
            return Err(ModelError::NoMovingJoint { base, tip });
        }
        Ok(SerialChain {
            robot: tree.name.clone(),
            base_link: base,
            tip_link: tip,
            joints,
            tip: pending,
            path: path.iter().map(|j| j.name.clone()).collect(),
        })
    }

    /// Number of moving joints.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// Names of the moving joints, base to tip.
    pub fn joint_names(&self) -> Vec<&str> {
        self.joints.iter().map(|j| j.name.as_str()).collect()
    }

    /// Sum of the chain's link lengths (m): the origin offsets of its moving
    /// joints and the tip transform. About 1–3 m for an arm; thousands of
    /// metres mean a URDF written in millimetres.
    pub fn reach(&self) -> f64 {
        self.joints
            .iter()
            .map(|j| j.origin.translation.vector.norm())
            .sum::<f64>()
            + self.tip.translation.vector.norm()
    }

    /// Largest reach (m) a URDF of a robot arm plausibly has: a gantry or a
    /// mobile base's offset can reach tens of metres, never hundreds.
    pub const PLAUSIBLE_REACH_M: f64 = 100.0;

    /// The frame of every moving joint in the base link frame at `q`
    /// (before its own motion), base to tip.
    pub fn joint_frames(&self, q: &[f64]) -> Vec<Isometry3<f64>> {
        let mut frames = Vec::with_capacity(self.joints.len());
        let mut t = Isometry3::identity();
        for (joint, &qi) in self.joints.iter().zip(q) {
            t *= joint.origin;
            frames.push(t);
            t *= joint.motion(qi);
        }
        frames
    }
}

fn known_link(tree: &RobotTree, name: &str) -> Result<String, ModelError> {
    if tree.link(name).is_some() {
        return Ok(name.to_string());
    }
    let mut known: Vec<&str> = tree.links.iter().map(|l| l.name.as_str()).collect();
    let suggestion = crate::suggest::did_you_mean(name, known.iter().copied()).map(String::from);
    let more = known.len().saturating_sub(20);
    known.truncate(20);
    let mut known = known.join(", ");
    if more > 0 {
        known.push_str(&format!(" and {more} more"));
    }
    Err(ModelError::UnknownLink {
        name: name.to_string(),
        suggestion,
        known,
    })
}

/// Pose of the tip link in the base link frame at joint values `q`,
/// straight from the URDF transforms.
///
/// # Panics
/// If `q.len()` differs from the chain's number of moving joints.
#[track_caller]
pub fn chain_fk(chain: &SerialChain, q: &[f64]) -> Isometry3<f64> {
    assert_eq!(
        q.len(),
        chain.joints.len(),
        "chain_fk: {} joint values for a chain of {} joints",
        q.len(),
        chain.joints.len()
    );
    let mut t = Isometry3::identity();
    for (joint, &qi) in chain.joints.iter().zip(q) {
        t = t * joint.origin * joint.motion(qi);
    }
    t * chain.tip
}
