//! Errors raised while reading a robot description or building its model.

use std::path::PathBuf;

/// Everything that can go wrong between a URDF file and a [`crate::KinematicModel`].
///
/// Every variant names what is wrong and where (line, joint or link), so that
/// the message alone lets a user fix the input.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ModelError {
    /// The file could not be read.
    #[error("cannot read {}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// The file is not text (binary garbage, or another encoding than UTF-8).
    #[error("line {line}: the file is not UTF-8 text; is it a URDF file?")]
    NotText {
        /// Line of the first offending byte.
        line: usize,
    },
    /// The file is larger than any robot description robocal accepts.
    #[error("the file is {bytes} bytes, more than the {limit} bytes a URDF may have")]
    TooLarge {
        /// Size of the input.
        bytes: usize,
        /// The accepted maximum.
        limit: usize,
    },
    /// The XML itself is malformed.
    #[error("line {line}: malformed XML: {message}")]
    Xml {
        /// Line where the parser stopped.
        line: usize,
        /// The XML parser's explanation.
        message: String,
    },
    /// The document has no `<robot>` root element.
    #[error("no <robot> root element (found {found})")]
    NoRobot {
        /// What the document holds instead.
        found: String,
    },
    /// The file still contains xacro macros or substitutions.
    #[error(
        "line {line}: unexpanded xacro ({snippet}); expand it first, e.g. `xacro robot.urdf.xacro > robot.urdf`"
    )]
    Xacro {
        /// Line of the xacro construct.
        line: usize,
        /// The construct, shortened.
        snippet: String,
    },
    /// An attribute is missing or has a value robocal cannot use.
    #[error("line {line}: <{element}> attribute '{attribute}': {problem}")]
    BadAttribute {
        /// Line of the element.
        line: usize,
        /// Element name (`origin`, `axis`, ...).
        element: String,
        /// Attribute name (`xyz`, `rpy`, ...).
        attribute: String,
        /// What is wrong with it.
        problem: String,
    },
    /// A link or joint element lacks a required child element.
    #[error("line {line}: joint '{joint}' has no <{element} link=\"...\"/>")]
    MissingElement {
        /// Line of the joint.
        line: usize,
        /// The joint.
        joint: String,
        /// The missing child (`parent`, `child`).
        element: String,
    },
    /// urdf-rs rejected the kinematic skeleton robocal extracted.
    #[error("invalid URDF: {message}")]
    Urdf {
        /// urdf-rs's explanation.
        message: String,
    },
    /// Two links share a name.
    #[error("duplicate link name '{name}' (lines {first} and {second})")]
    DuplicateLink {
        /// The repeated name.
        name: String,
        /// Line of the first definition.
        first: usize,
        /// Line of the second definition.
        second: usize,
    },
    /// Two joints share a name.
    #[error("duplicate joint name '{name}' (lines {first} and {second})")]
    DuplicateJoint {
        /// The repeated name.
        name: String,
        /// Line of the first definition.
        first: usize,
        /// Line of the second definition.
        second: usize,
    },
    /// A joint names a link that the file does not define.
    #[error("line {line}: joint '{joint}' refers to {role} link '{link}', which is not defined")]
    MissingLink {
        /// Line of the joint.
        line: usize,
        /// The joint.
        joint: String,
        /// `parent` or `child`.
        role: &'static str,
        /// The undefined link.
        link: String,
    },
    /// A link is the child of two joints, so the links do not form a tree.
    #[error(
        "link '{link}' is the child of two joints, '{first}' and '{second}': a URDF must be a tree"
    )]
    TwoParents {
        /// The link.
        link: String,
        /// First parent joint.
        first: String,
        /// Second parent joint.
        second: String,
    },
    /// The joints form a closed loop.
    #[error("the joints form a cycle through links {links}: a URDF must be a tree")]
    Cycle {
        /// The links on the cycle, comma separated.
        links: String,
    },
    /// The file has no root link, or several.
    #[error("the URDF must have exactly one root link, found {count}: {roots}")]
    Roots {
        /// How many roots there are.
        count: usize,
        /// Their names, comma separated.
        roots: String,
    },
    /// A link name asked for does not exist.
    #[error("unknown link '{name}'{}; the file defines: {known}", suggestion.as_ref().map(|s| format!(" (did you mean '{s}'?)")).unwrap_or_default())]
    UnknownLink {
        /// The requested name.
        name: String,
        /// The defined link nearest it, if it looks like a typo of one.
        suggestion: Option<String>,
        /// Some of the defined link names.
        known: String,
    },
    /// The requested tip is not a descendant of the requested base.
    #[error("tip link '{tip}' is not below base link '{base}'")]
    TipNotBelowBase {
        /// The base link.
        base: String,
        /// The tip link.
        tip: String,
    },
    /// No tip was given and the tree below the base has several leaves.
    #[error("no tip link given and the tree below '{base}' has {count} leaves; choose the tip link: {leaves}")]
    AmbiguousTip {
        /// The base link.
        base: String,
        /// Number of leaves.
        count: usize,
        /// Their names, comma separated.
        leaves: String,
    },
    /// A joint type that a serial kinematic chain cannot hold.
    #[error("line {line}: joint '{joint}' is {kind}; robocal models revolute, continuous, prismatic and fixed joints only")]
    UnsupportedJoint {
        /// Line of the joint.
        line: usize,
        /// The joint.
        joint: String,
        /// Its type.
        kind: String,
    },
    /// A mimic joint inside the chain: its motion is not independent.
    #[error("line {line}: joint '{joint}' mimics '{mimicked}'; mimic joints inside the chain are not supported")]
    Mimic {
        /// Line of the joint.
        line: usize,
        /// The joint.
        joint: String,
        /// The joint it follows.
        mimicked: String,
    },
    /// A moving joint whose axis has zero length.
    #[error("line {line}: joint '{joint}' has a zero-length axis")]
    ZeroAxis {
        /// Line of the joint.
        line: usize,
        /// The joint.
        joint: String,
    },
    /// A moving joint whose lower limit exceeds its upper limit.
    #[error(
        "line {line}: joint '{joint}' has its lower limit {lower} above its upper limit {upper}"
    )]
    InvertedLimits {
        /// Line of the joint.
        line: usize,
        /// The joint.
        joint: String,
        /// The lower limit (rad or m).
        lower: f64,
        /// The upper limit (rad or m).
        upper: f64,
    },
    /// The chain between base and tip has no revolute or prismatic joint.
    #[error("the chain from '{base}' to '{tip}' has no moving joint")]
    NoMovingJoint {
        /// The base link.
        base: String,
        /// The tip link.
        tip: String,
    },
}
