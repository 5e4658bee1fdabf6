//! Reading URDF files into robocal's own [`RobotTree`].
//!
//! Real description files carry much that a strict parser rejects although
//! the kinematics are fine: empty `<texture/>` elements, meshes that do not
//! exist, `<gazebo>`, `<transmission>` and `<ros2_control>` blocks. robocal
//! therefore reads a file in two passes:
//!
//! 1. a tolerant XML pass (quick-xml) keeps only the kinematic skeleton
//!    (`<robot>`, `<link name>`, and each `<joint>` with its `origin`,
//!    `parent`, `child`, `axis`, `limit`, `mimic`), checks every number it
//!    keeps (finite, plausible) and records line numbers and byte spans, so
//!    errors can name a line and a calibrated URDF can later rewrite single
//!    `<origin>` elements in place;
//! 2. urdf-rs parses that skeleton into typed joints.
//!
//! Kinematics never depend on meshes, materials or anything else dropped in
//! pass 1. urdf-rs types appear in this module only.

use std::ops::Range;
use std::path::Path;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use quick_xml::events::{BytesStart, Event};
use quick_xml::Reader;

use crate::error::ModelError;
use crate::frame::rpy_rotation;
use crate::tree::check_tree;
pub use crate::tree::{RobotTree, UrdfJoint, UrdfJointType, UrdfLink};

/// Largest URDF accepted, bytes. Real arm descriptions are well below 1 MB.
pub const MAX_URDF_BYTES: usize = 32 * 1024 * 1024;

/// Largest magnitude accepted for a length (m) or angle (rad) in a URDF.
/// Anything larger is a unit mistake or garbage, and would overflow products.
pub const MAX_MAGNITUDE: f64 = 1.0e6;

/// Reads and checks a URDF file.
pub fn read_file(path: &Path) -> Result<RobotTree, ModelError> {
    parse_bytes(&read_bytes(path)?)
}

/// Reads a URDF file's bytes, refusing (without reading it all) a file
/// larger than [`MAX_URDF_BYTES`].
pub fn read_bytes(path: &Path) -> Result<Vec<u8>, ModelError> {
    use std::io::Read;
    let io = |source| ModelError::Io {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::open(path).map_err(io)?;
    let mut bytes = Vec::new();
    file.take(MAX_URDF_BYTES as u64 + 1)
        .read_to_end(&mut bytes)
        .map_err(io)?;
    if bytes.len() > MAX_URDF_BYTES {
        // A device or pipe reports no size: at least what was read, then.
        let size = std::fs::metadata(path)
            .map_or(0, |m| m.len())
            .max(bytes.len() as u64);
        return Err(ModelError::TooLarge {
            bytes: usize::try_from(size).unwrap_or(usize::MAX),
            limit: MAX_URDF_BYTES,
        });
    }
    Ok(bytes)
}

/// Reads and checks a URDF held in memory (any bytes: non-text is an error).
pub fn parse_bytes(bytes: &[u8]) -> Result<RobotTree, ModelError> {
    if bytes.len() > MAX_URDF_BYTES {
        return Err(ModelError::TooLarge {
            bytes: bytes.len(),
            limit: MAX_URDF_BYTES,
        });
    }
    let text = std::str::from_utf8(bytes).map_err(|e| ModelError::NotText {
        line: line_of(bytes, e.valid_up_to()),
    })?;
    if let Some(pos) = text.find('\0') {
        return Err(ModelError::NotText {
            line: line_of(bytes, pos),
        });
    }
    parse_str(text)
}

/// Reads and checks a URDF given as text.
pub fn parse_str(text: &str) -> Result<RobotTree, ModelError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let skeleton = Skeleton::extract(text)?;
    // Name the joint before urdf-rs gets to say "missing field `child`".
    for (joint, info) in &skeleton.joints {
        for (has, element) in [(info.has_parent, "parent"), (info.has_child, "child")] {
            if !has {
                return Err(ModelError::MissingElement {
                    line: info.line,
                    joint: joint.clone(),
                    element: element.into(),
                });
            }
        }
    }
    let robot = urdf_rs::read_from_string(&skeleton.xml).map_err(|e| ModelError::Urdf {
        message: e.to_string(),
    })?;
    let tree = build_tree(&skeleton, robot)?;
    check_tree(&tree)?;
    Ok(tree)
}

/// 1-based line of a byte offset.
fn line_of(bytes: &[u8], offset: usize) -> usize {
    1 + bytes[..offset.min(bytes.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
}

/// What pass 1 learnt about one joint besides the skeleton XML.
#[derive(Default)]
struct JointInfo {
    line: usize,
    span: Range<usize>,
    start_tag: Range<usize>,
    origin_span: Option<Range<usize>>,
    has_lower: bool,
    has_upper: bool,
    has_parent: bool,
    has_child: bool,
}

/// Pass 1: the kinematic skeleton of a URDF as XML, with source positions.
struct Skeleton {
    xml: String,
    links: Vec<UrdfLink>,
    joints: Vec<(String, JointInfo)>,
}

/// Joint child elements that carry kinematics, with the attributes kept and
/// whether each attribute is a number list to check (and how many numbers).
const JOINT_CHILDREN: &[(&str, &[(&str, usize)])] = &[
    ("origin", &[("xyz", 3), ("rpy", 3), ("quat_xyzw", 4)]),
    ("parent", &[("link", 0)]),
    ("child", &[("link", 0)]),
    ("axis", &[("xyz", 3)]),
    (
        "limit",
        &[("lower", 1), ("upper", 1), ("effort", 1), ("velocity", 1)],
    ),
    ("mimic", &[("joint", 0), ("multiplier", 1), ("offset", 1)]),
];

/// Where the tolerant pass is in the document.
#[derive(Default)]
struct Walk {
    /// Element nesting below the document: names of open elements.
    stack: Vec<String>,
    saw_robot: bool,
    current_joint: Option<(String, JointInfo)>,
    /// An `<origin>` written with an end tag: its span ends at `</origin>`.
    open_origin: bool,
}

impl Walk {
    /// An element starts (or is empty) at `span`, on `line`.
    fn start(
        &mut self,
        out: &mut Skeleton,
        e: &BytesStart<'_>,
        is_empty: bool,
        line: usize,
        span: Range<usize>,
    ) -> Result<(), ModelError> {
        let name = element_name(e);
        check_xacro(e, &name, line)?;
        let depth = self.stack.len();
        if depth == 0 {
            out.open_robot(e, &name, line)?;
            self.saw_robot = true;
        } else if depth == 1 && name == "link" {
            let link = required_name(e, &name, line)?;
            out.xml.push_str("<link");
            push_attr(&mut out.xml, "name", &link);
            out.xml.push_str("/>");
            out.links.push(UrdfLink { name: link, line });
        } else if depth == 1 && name == "joint" {
            let joint = out.open_joint(e, &name, line, span)?;
            if is_empty {
                out.xml.push_str("</joint>");
                out.joints.push(joint);
            } else {
                self.current_joint = Some(joint);
            }
        } else if depth == 2 && self.stack[1] == "joint" {
            if let Some((_, info)) = self.current_joint.as_mut() {
                out.keep_joint_child(e, &name, line, info)?;
                if name == "origin" && info.origin_span.is_none() {
                    info.origin_span = Some(span);
                    self.open_origin = !is_empty;
                }
            }
        }
        if !is_empty {
            self.stack.push(name);
        }
        Ok(())
    }

    /// An element ends at byte `end`.
    fn end(&mut self, out: &mut Skeleton, end: usize) {
        let closed = self.stack.pop();
        if self.open_origin && self.stack.len() == 2 && closed.as_deref() == Some("origin") {
            if let Some(span) = self
                .current_joint
                .as_mut()
                .and_then(|(_, i)| i.origin_span.as_mut())
            {
                span.end = end;
            }
            self.open_origin = false;
        }
        if self.stack.len() == 1 && closed.as_deref() == Some("joint") {
            if let Some((joint, mut info)) = self.current_joint.take() {
                info.span.end = end;
                out.xml.push_str("</joint>");
                out.joints.push((joint, info));
            }
        }
        if self.stack.is_empty() && closed.is_some() {
            out.xml.push_str("</robot>");
        }
    }
}

impl Skeleton {
    fn extract(text: &str) -> Result<Skeleton, ModelError> {
        let lines = LineIndex::new(text);
        let mut reader = Reader::from_str(text);
        let mut out = Skeleton {
            xml: String::with_capacity(text.len() / 4),
            links: Vec::new(),
            joints: Vec::new(),
        };
        let mut walk = Walk::default();
        loop {
            let start = reader.buffer_position() as usize;
            let event = reader.read_event().map_err(|e| ModelError::Xml {
                line: lines.line(reader.buffer_position() as usize),
                message: e.to_string(),
            })?;
            let end = reader.buffer_position() as usize;
            let line = lines.line(start);
            match event {
                Event::Start(ref e) | Event::Empty(ref e) => {
                    let is_empty = matches!(event, Event::Empty(_));
                    walk.start(&mut out, e, is_empty, line, start..end)?;
                }
                Event::End(_) => walk.end(&mut out, end),
                Event::Text(ref t) => {
                    if walk.stack.is_empty() && !t.iter().all(|b| b.is_ascii_whitespace()) {
                        return Err(ModelError::Xml {
                            line,
                            message: "text outside the root element".into(),
                        });
                    }
                    if t.windows(2).any(|w| w == b"${") {
                        return Err(ModelError::Xacro {
                            line,
                            snippet: shorten(&String::from_utf8_lossy(t)),
                        });
                    }
                }
                Event::Eof => break,
                _ => {}
            }
        }
        if !walk.saw_robot {
            return Err(ModelError::NoRobot {
                found: "an empty document".into(),
            });
        }
        if !walk.stack.is_empty() {
            return Err(ModelError::Xml {
                line: lines.line(text.len()),
                message: format!("unexpected end of file inside <{}>", walk.stack.join("> <")),
            });
        }
        Ok(out)
    }

    /// The root element: it must be `<robot>`; its name and version are kept.
    fn open_robot(&mut self, e: &BytesStart, name: &str, line: usize) -> Result<(), ModelError> {
        if name != "robot" {
            return Err(ModelError::NoRobot {
                found: format!("<{name}> at line {line}"),
            });
        }
        self.xml.push_str("<robot");
        for key in ["name", "version"] {
            if let Some(v) = attribute(e, key, name, line)? {
                push_attr(&mut self.xml, key, &v);
            }
        }
        self.xml.push('>');
        Ok(())
    }

    /// A `<joint>` start tag at `tag` (byte span): its name and type kept,
    /// the type checked.
    fn open_joint(
        &mut self,
        e: &BytesStart,
        name: &str,
        line: usize,
        tag: Range<usize>,
    ) -> Result<(String, JointInfo), ModelError> {
        let joint = required_name(e, name, line)?;
        let kind = required(e, "type", name, line)?;
        if UrdfJointType::parse(&kind).is_none() {
            return Err(ModelError::BadAttribute {
                line,
                element: name.to_string(),
                attribute: "type".into(),
                problem: format!("unknown joint type \"{kind}\""),
            });
        }
        self.xml.push_str("<joint");
        push_attr(&mut self.xml, "name", &joint);
        push_attr(&mut self.xml, "type", &kind);
        self.xml.push('>');
        let info = JointInfo {
            line,
            span: tag.clone(),
            start_tag: tag,
            ..JointInfo::default()
        };
        Ok((joint, info))
    }

    /// Copies a kinematic child of a joint into the skeleton, checking numbers.
    fn keep_joint_child(
        &mut self,
        e: &BytesStart<'_>,
        name: &str,
        line: usize,
        info: &mut JointInfo,
    ) -> Result<(), ModelError> {
        let Some((_, attrs)) = JOINT_CHILDREN.iter().find(|(n, _)| *n == name) else {
            return Ok(());
        };
        let mut kept = String::new();
        for &(key, count) in attrs.iter() {
            let Some(value) = attribute(e, key, name, line)? else {
                continue;
            };
            let value = if count > 0 {
                let numbers = parse_numbers(&value, count, name, key, line)?;
                numbers
                    .iter()
                    .map(|v| format!("{v:e}"))
                    .collect::<Vec<_>>()
                    .join(" ")
            } else {
                value
            };
            match (name, key) {
                ("limit", "lower") => info.has_lower = true,
                ("limit", "upper") => info.has_upper = true,
                ("parent", _) => info.has_parent = true,
                ("child", _) => info.has_child = true,
                _ => {}
            }
            push_attr(&mut kept, key, &value);
        }
        if name == "limit" {
            // urdf-rs wants a velocity; it is irrelevant to kinematics.
            for key in ["effort", "velocity"] {
                if !kept.contains(&format!(" {key}=")) {
                    push_attr(&mut kept, key, "0");
                }
            }
        }
        self.xml.push('<');
        self.xml.push_str(name);
        self.xml.push_str(&kept);
        self.xml.push_str("/>");
        Ok(())
    }
}

fn element_name(e: &BytesStart<'_>) -> String {
    String::from_utf8_lossy(e.name().as_ref()).into_owned()
}

fn check_xacro(e: &BytesStart<'_>, name: &str, line: usize) -> Result<(), ModelError> {
    if name.starts_with("xacro:") {
        return Err(ModelError::Xacro {
            line,
            snippet: format!("<{name}>"),
        });
    }
    for attr in e.attributes().flatten() {
        let value = String::from_utf8_lossy(&attr.value);
        if value.contains("${") || value.contains("$(") {
            return Err(ModelError::Xacro {
                line,
                snippet: shorten(&format!(
                    "{}=\"{}\"",
                    String::from_utf8_lossy(attr.key.as_ref()),
                    value
                )),
            });
        }
    }
    Ok(())
}

fn shorten(s: &str) -> String {
    let s = s.trim();
    if s.chars().count() > 60 {
        format!("{}...", s.chars().take(60).collect::<String>())
    } else {
        s.to_string()
    }
}

/// The unescaped value of attribute `key`, if present.
fn attribute(
    e: &BytesStart<'_>,
    key: &str,
    element: &str,
    line: usize,
) -> Result<Option<String>, ModelError> {
    for attr in e.attributes() {
        let attr = attr.map_err(|err| ModelError::Xml {
            line,
            message: format!("<{element}>: {err}"),
        })?;
        if attr.key.as_ref() == key.as_bytes() {
            let value = attr
                .unescape_value()
                .map_err(|err| ModelError::BadAttribute {
                    line,
                    element: element.to_string(),
                    attribute: key.to_string(),
                    problem: err.to_string(),
                })?;
            return Ok(Some(value.into_owned()));
        }
    }
    Ok(None)
}

/// A link's or joint's `name`: required, and one robocal's outputs can
/// carry ([`crate::suggest::unwritable`]).
fn required_name(e: &BytesStart<'_>, element: &str, line: usize) -> Result<String, ModelError> {
    let name = required(e, "name", element, line)?;
    match crate::suggest::unwritable(&name) {
        Some(why) => Err(ModelError::BadAttribute {
            line,
            element: element.to_string(),
            attribute: "name".into(),
            problem: format!("{name:?} {why}; rename it"),
        }),
        None => Ok(name),
    }
}

fn required(
    e: &BytesStart<'_>,
    key: &str,
    element: &str,
    line: usize,
) -> Result<String, ModelError> {
    match attribute(e, key, element, line)? {
        Some(v) if !v.trim().is_empty() => Ok(v),
        _ => Err(ModelError::BadAttribute {
            line,
            element: element.to_string(),
            attribute: key.to_string(),
            problem: "missing or empty".into(),
        }),
    }
}

/// Parses `count` whitespace-separated finite numbers of plausible size.
fn parse_numbers(
    value: &str,
    count: usize,
    element: &str,
    key: &str,
    line: usize,
) -> Result<Vec<f64>, ModelError> {
    let bad = |problem: String| ModelError::BadAttribute {
        line,
        element: element.to_string(),
        attribute: key.to_string(),
        problem,
    };
    let words: Vec<&str> = value.split_whitespace().collect();
    if words.len() != count {
        return Err(bad(format!(
            "expected {count} number(s), found {} in \"{}\"",
            words.len(),
            shorten(value)
        )));
    }
    words
        .iter()
        .map(|w| {
            let v: f64 = w
                .parse()
                .map_err(|_| bad(format!("\"{w}\" is not a number")))?;
            if !v.is_finite() {
                return Err(bad(format!("\"{w}\" is not finite")));
            }
            // Limits may legitimately be huge ("unbounded"), lengths and angles not.
            if element != "limit" && v.abs() > MAX_MAGNITUDE {
                return Err(bad(format!(
                    "{w} is implausibly large (more than {MAX_MAGNITUDE:e} m or rad)"
                )));
            }
            Ok(v)
        })
        .collect()
}

fn push_attr(xml: &mut String, key: &str, value: &str) {
    xml.push(' ');
    xml.push_str(key);
    xml.push_str("=\"");
    xml.push_str(&quick_xml::escape::escape(value));
    xml.push('"');
}

/// Byte offset to line number.
struct LineIndex {
    starts: Vec<usize>,
}

impl LineIndex {
    fn new(text: &str) -> LineIndex {
        let mut starts = vec![0];
        starts.extend(text.match_indices('\n').map(|(i, _)| i + 1));
        LineIndex { starts }
    }

    fn line(&self, offset: usize) -> usize {
        match self.starts.binary_search(&offset) {
            Ok(i) => i + 1,
            Err(i) => i,
        }
    }
}

/// Pass 2 result plus pass 1 positions into robocal's tree.
fn build_tree(skeleton: &Skeleton, robot: urdf_rs::Robot) -> Result<RobotTree, ModelError> {
    let mut joints = Vec::with_capacity(robot.joints.len());
    for (joint, (name, info)) in robot.joints.into_iter().zip(&skeleton.joints) {
        debug_assert_eq!(&joint.name, name);
        let kind = match joint.joint_type {
            urdf_rs::JointType::Revolute => UrdfJointType::Revolute,
            urdf_rs::JointType::Continuous => UrdfJointType::Continuous,
            urdf_rs::JointType::Prismatic => UrdfJointType::Prismatic,
            urdf_rs::JointType::Fixed => UrdfJointType::Fixed,
            urdf_rs::JointType::Floating => UrdfJointType::Floating,
            urdf_rs::JointType::Planar => UrdfJointType::Planar,
            urdf_rs::JointType::Spherical => UrdfJointType::Spherical,
        };
        let o = &joint.origin;
        let origin = Isometry3::from_parts(
            Translation3::new(o.xyz[0], o.xyz[1], o.xyz[2]),
            rpy_rotation([o.rpy[0], o.rpy[1], o.rpy[2]]),
        );
        let axis = Vector3::new(joint.axis.xyz[0], joint.axis.xyz[1], joint.axis.xyz[2]);
        let limited = matches!(kind, UrdfJointType::Revolute | UrdfJointType::Prismatic);
        let finite = |v: f64| v.is_finite().then_some(v);
        joints.push(UrdfJoint {
            name: joint.name,
            kind,
            parent: joint.parent.link,
            child: joint.child.link,
            origin,
            origin_xyz_rpy: crate::frame::XyzRpy {
                xyz: [o.xyz[0], o.xyz[1], o.xyz[2]],
                rpy: [o.rpy[0], o.rpy[1], o.rpy[2]],
            },
            axis,
            lower: (limited && info.has_lower)
                .then_some(joint.limit.lower)
                .and_then(finite),
            upper: (limited && info.has_upper)
                .then_some(joint.limit.upper)
                .and_then(finite),
            mimic: joint.mimic.map(|m| m.joint),
            line: info.line,
            span: info.span.clone(),
            start_tag: info.start_tag.clone(),
            origin_span: info.origin_span.clone(),
        });
    }
    Ok(RobotTree {
        name: robot.name,
        links: skeleton.links.clone(),
        joints,
    })
}

/// A rotation about `axis` (unit) by `angle`.
pub(crate) fn axis_rotation(axis: &Vector3<f64>, angle: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_scaled_axis(axis * angle)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_link(joint_extra: &str, origin: &str) -> String {
        format!(
            r#"<?xml version="1.0"?>
<robot name="r">
  <link name="a"/>
  <link name="b"/>
  <joint name="j" type="revolute">{origin}
    <parent link="a"/><child link="b"/>
    <axis xyz="0 0 1"/>{joint_extra}
  </joint>
</robot>"#
        )
    }

    #[test]
    fn lines_and_spans_point_at_the_source() {
        let text = two_link("", r#"<origin xyz=" 1  -.884e-3 2 " rpy="0 0 0"/>"#);
        let tree = parse_str(&text).unwrap();
        let j = &tree.joints[0];
        assert_eq!(j.line, 5);
        assert!((j.origin.translation.vector.y + 0.884e-3).abs() < 1e-18);
        let span = j.origin_span.clone().unwrap();
        assert!(text[span].starts_with("<origin xyz="));
        assert!(text[j.span.clone()].starts_with("<joint name=\"j\""));
        assert!(text[j.span.clone()].ends_with("</joint>"));
    }

    #[test]
    fn numbers_are_checked_with_their_line() {
        let text = two_link("", r#"<origin xyz="0 nan 0"/>"#);
        let err = parse_str(&text).unwrap_err().to_string();
        assert!(err.contains("line 5") && err.contains("xyz"), "{err}");
        let text = two_link("", r#"<origin xyz="0 0 1e300"/>"#);
        let err = parse_str(&text).unwrap_err().to_string();
        assert!(err.contains("implausibly large"), "{err}");
    }

    fn tree(body: &str) -> Result<RobotTree, ModelError> {
        parse_str(&format!("<robot name=\"r\">\n{body}\n</robot>"))
    }

    fn joint(name: &str, parent: &str, child: &str) -> String {
        format!(
            r#"<joint name="{name}" type="fixed"><parent link="{parent}"/><child link="{child}"/></joint>"#
        )
    }

    #[test]
    fn tree_errors_say_what_and_where() {
        let err = |body: &str| tree(body).unwrap_err().to_string();
        let e = err("<link name=\"a\"/>\n<link name=\"a\"/>");
        assert!(e.contains("duplicate link name 'a' (lines 2 and 3)"), "{e}");
        let e = err(&format!(
            "<link name=\"a\"/><link name=\"b\"/>\n{}\n{}",
            joint("j", "a", "b"),
            joint("j", "a", "b")
        ));
        assert!(
            e.contains("duplicate joint name 'j' (lines 3 and 4)"),
            "{e}"
        );
        let e = err(&format!("<link name=\"a\"/>\n{}", joint("j", "a", "ghost")));
        assert!(
            e.contains("line 3") && e.contains("child link 'ghost'"),
            "{e}"
        );
        let e = err(&format!(
            "<link name=\"a\"/><link name=\"b\"/><link name=\"c\"/>{}{}",
            joint("j1", "a", "c"),
            joint("j2", "b", "c")
        ));
        assert!(e.contains("'c' is the child of two joints"), "{e}");
        let e = err(&format!(
            "<link name=\"r\"/><link name=\"a\"/><link name=\"b\"/>{}{}",
            joint("j1", "a", "b"),
            joint("j2", "b", "a")
        ));
        assert!(e.contains("cycle"), "{e}");
        let e = err("<link name=\"a\"/><link name=\"b\"/>");
        assert!(e.contains("exactly one root link, found 2: a, b"), "{e}");
        let e = err("");
        assert!(e.contains("found 0"), "{e}");
        let e = parse_str("").unwrap_err().to_string();
        assert!(e.contains("no <robot>"), "{e}");
        let e = parse_bytes(&[0xff, 0xfe, 0x00, 0x41])
            .unwrap_err()
            .to_string();
        assert!(e.contains("not UTF-8"), "{e}");
        let e = err(&format!(
            "<link name=\"a\"/><link name=\"b\"/>{}",
            r#"<joint name="j" type="screw"><parent link="a"/><child link="b"/></joint>"#
        ));
        assert!(e.contains("unknown joint type \"screw\""), "{e}");
        let e = err(r#"<link name="a" value="${pi}"/>"#);
        assert!(e.contains("xacro") && e.contains("line 2"), "{e}");
    }

    #[test]
    fn line_index_counts_from_one() {
        let idx = LineIndex::new("a\nb\nc");
        assert_eq!(idx.line(0), 1);
        assert_eq!(idx.line(2), 2);
        assert_eq!(idx.line(4), 3);
    }
}
