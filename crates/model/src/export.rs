//! The calibrated URDF: the input file with only the `<origin>` elements of
//! joints whose kinematics changed rewritten (by more than [`UNCHANGED`] in
//! an element of the translation or rotation matrix), in the rpy branch the
//! file wrote them in, every other byte unchanged.
//!
//! Each URDF link frame keeps its rigid relation to its calibrated DH frame.
//! Link k (child of moving joint k) sits on joint k's axis, so its DH frame
//! is the proximal one, P_k = frame_{k−1} · Rz(θ_k) · Tz(d_k): the frame of
//! row k after its joint-zero offset θ_k (and offset d_k along the axis),
//! before the link's own a, α, β. With C_k = P_k⁻¹·J_k from the nominal
//! model (J_k: joint k's URDF frame at q = 0), the calibrated joint frame is
//! J'_k = P'_k·C_k, and the new `<origin>` of joint k is its pose in its
//! (calibrated) parent link. Hence:
//! - joint axes stay as written (C_k maps the axis onto z of P_k);
//! - a joint-zero offset change Δθ_k appears in joint k's own origin as a
//!   rotation about its axis, right-handed: the new origin is the old one
//!   times Rot(axis, Δθ_k), so link k at joint value q sits where the nominal
//!   link k sat at q + Δθ_k;
//! - fixed joints between two moving joints keep their origins (their links
//!   stay rigid with the parent link); the fixed joint whose child is the tip
//!   link takes the calibrated tool transform.
//!
//! When the tip link is the child of the last moving joint itself, the tool
//! transform and the last row's a, α, β have no origin to go into;
//! [`non_exportable`] lists them so that a calibration can leave them out.
//! The result is re-parsed and its forward kinematics compared with the
//! calibrated model before it is returned.

use nalgebra::Isometry3;

use crate::chain::{chain_fk, SerialChain};
use crate::dh::KinematicModel;
use crate::error::ModelError;
use crate::frame::{pose_distance, rot_z, translation, XyzRpy};
use crate::kinematics::{all_frames, tip_pose, Workspace};
use crate::params::{FrameCoord, Param, RowParam};
use crate::urdf::{self, RobotTree, UrdfJointType};

/// Why a calibrated URDF could not be written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ExportError {
    /// The change cannot be expressed by rewriting joint origins.
    #[error("the calibrated model cannot be written as a URDF: {reason}")]
    NotRepresentable {
        /// Why.
        reason: String,
    },
    /// An export format that cannot hold this calibration, or this chain.
    #[error("{reason}")]
    Unsupported {
        /// Why.
        reason: String,
    },
    /// The rewritten file does not reproduce the calibrated model.
    #[error("internal check failed: the export read back differs from the calibrated model by {position_m:e} m, {rotation_rad:e} rad")]
    Mismatch {
        /// Position difference, m.
        position_m: f64,
        /// Rotation difference, rad.
        rotation_rad: f64,
    },
    /// An export written does not read back (a bug, not the input's fault).
    #[error("internal check failed: {what} does not read back: {reason}")]
    Unreadable {
        /// The file.
        what: String,
        /// Why.
        reason: String,
    },
    /// The rewritten file does not parse.
    #[error("internal check failed: the calibrated URDF does not parse: {0}")]
    Reparse(#[from] ModelError),
}

impl ExportError {
    /// Whether the request is at fault (a format that cannot hold this
    /// chain or calibration: the command line's exit 2), not the
    /// calibration or robocal.
    pub fn is_bad_request(&self) -> bool {
        matches!(self, ExportError::Unsupported { .. })
    }
}

/// Parameters whose change no joint origin can carry: the tool transform
/// and the last row's a, α, β when the tip link is the child of the last
/// moving joint (no fixed joint after it).
pub fn non_exportable(chain: &SerialChain, model: &KinematicModel) -> Vec<Param> {
    let last_is_moving = chain
        .path
        .last()
        .is_some_and(|j| chain.joints.last().is_some_and(|m| &m.name == j));
    if !last_is_moving {
        return Vec::new();
    }
    let n = model.dof() - 1;
    let mut out: Vec<Param> = [RowParam::A, RowParam::Alpha, RowParam::Beta]
        .into_iter()
        .map(|p| Param::Row(n, p))
        .filter(|&p| model.param_index(p).is_some())
        .collect();
    out.extend(FrameCoord::ALL.iter().map(|&c| Param::Tool(c)));
    out
}

/// Proximal DH frames P_k (q = 0) of every row, in the base link frame.
fn proximal_frames(model: &KinematicModel) -> Vec<Isometry3<f64>> {
    let mut ws = Workspace::new(model);
    all_frames(model, &vec![0.0; model.dof()], &mut ws);
    model
        .rows
        .iter()
        .enumerate()
        .map(|(i, row)| {
            let prev = ws.frame(i).unwrap_or_else(Isometry3::identity);
            prev * Isometry3::from_parts(Default::default(), rot_z(row.theta))
                * translation(0.0, 0.0, row.d)
        })
        .collect()
}

/// A number for an `<origin>`: 16 significant digits (a relative change of at
/// most 5e-16, far inside the 1e-9 re-parse check, so 0.19999999999999998
/// reads 0.2), exact quarter turns in full, rounding noise below 1e-15
/// written as 0, exponent form when tiny.
fn number(v: f64) -> String {
    if v.abs() < 1e-15 {
        return "0".into();
    }
    let quarter = std::f64::consts::FRAC_PI_2;
    if v == (v / quarter).round() * quarter {
        return format!("{v}");
    }
    let rounded: f64 = format!("{v:.15e}").parse().unwrap_or(v);
    if rounded.abs() < 1e-4 {
        format!("{rounded:e}")
    } else {
        format!("{rounded}")
    }
}

/// `t` as xyz and rpy, the rpy in the branch of `written` (the origin as
/// the file wrote it): of the two roll-pitch-yaw triples of a rotation,
/// (r, p, y) and (r + π, π − p, y + π), the one nearer the written angles,
/// each angle then taken within π of its written value. A joint written
/// "1.5708 3.14159 3.14159" keeps that form rather than turning into the
/// equivalent "-1.5708 0 0". Angles within rounding of a quarter turn are
/// that quarter turn.
pub fn written_like(t: &Isometry3<f64>, written: Option<&XyzRpy>) -> XyzRpy {
    use std::f64::consts::{PI, TAU};
    let f = XyzRpy::from_isometry(t);
    let wrap = |a: f64| a - TAU * (a / TAU).round();
    let rpy = match written {
        Some(w) => {
            let [r, p, y] = f.rpy;
            let other = [r + PI, PI - p, y + PI];
            let far = |c: &[f64; 3]| -> f64 {
                c.iter().zip(&w.rpy).map(|(a, b)| wrap(a - b).abs()).sum()
            };
            let best = if far(&other) < far(&f.rpy) {
                other
            } else {
                f.rpy
            };
            let mut out = [0.0; 3];
            for k in 0..3 {
                out[k] = w.rpy[k] + wrap(best[k] - w.rpy[k]);
            }
            out
        }
        None => f.rpy,
    };
    let quarter = std::f64::consts::FRAC_PI_2;
    let rpy = rpy.map(|a| {
        let k = (a / quarter).round();
        if (a - k * quarter).abs() < 1e-15 {
            k * quarter
        } else {
            a
        }
    });
    XyzRpy { xyz: f.xyz, rpy }
}

fn origin_element(t: &Isometry3<f64>, written: Option<&XyzRpy>) -> String {
    let f = written_like(t, written);
    format!(
        "<origin xyz=\"{} {} {}\" rpy=\"{} {} {}\"/>",
        number(f.xyz[0]),
        number(f.xyz[1]),
        number(f.xyz[2]),
        number(f.rpy[0]),
        number(f.rpy[1]),
        number(f.rpy[2])
    )
}

/// Origins that differ by less than this in every element of their
/// translation (m) and rotation matrix are left as written.
pub const UNCHANGED: f64 = 1e-12;

/// Whether two origins differ by more than [`UNCHANGED`] in any element of
/// their translation or rotation matrix.
fn changed(a: &Isometry3<f64>, b: &Isometry3<f64>) -> bool {
    let dt = (a.translation.vector - b.translation.vector).amax();
    let dr = (a.rotation.to_rotation_matrix().into_inner()
        - b.rotation.to_rotation_matrix().into_inner())
    .amax();
    dt > UNCHANGED || dr > UNCHANGED
}

/// The new `<origin>` of every joint of `chain`'s path whose origin the
/// calibration changes, in path order: what the calibrated URDF writes
/// (and the `joint-origins` export lists). An error when a change has no
/// origin to go into.
pub fn changed_origins(
    tree: &RobotTree,
    chain: &SerialChain,
    nominal: &KinematicModel,
    calibrated: &KinematicModel,
) -> Result<Vec<(String, Isometry3<f64>)>, ExportError> {
    let n = chain.dof();
    let zero = vec![0.0; n];
    let nominal_joints = chain.joint_frames(&zero);
    let p_nominal = proximal_frames(nominal);
    let p_calibrated = proximal_frames(calibrated);
    let joint_frames: Vec<Isometry3<f64>> = (0..n)
        .map(|k| p_calibrated[k] * (p_nominal[k].inverse() * nominal_joints[k]))
        .collect();
    let mut ws = Workspace::new(calibrated);
    let tip = tip_pose(calibrated, &zero, &mut ws);

    // Walk the URDF path, tracking the calibrated frame of each link at q = 0.
    let mut rewrites: Vec<(String, Isometry3<f64>)> = Vec::new();
    let mut link = Isometry3::identity();
    let mut moving = 0;
    let path: Vec<&urdf::UrdfJoint> = chain
        .path
        .iter()
        .filter_map(|name| tree.joint(name))
        .collect();
    for (idx, joint) in path.iter().enumerate() {
        let is_moving = joint.kind != UrdfJointType::Fixed;
        let is_last = idx + 1 == path.len();
        let new_frame = if is_moving {
            let f = joint_frames[moving];
            moving += 1;
            f
        } else if is_last && moving == n {
            tip
        } else {
            link * joint.origin
        };
        let origin = link.inverse() * new_frame;
        if changed(&origin, &joint.origin) {
            rewrites.push((joint.name.clone(), origin));
            link = new_frame;
        } else {
            // Kept as written: the next origin is taken from the link as
            // the file places it, so what is left out does not add up.
            link *= joint.origin;
        }
    }
    let (dp, dr) = pose_distance(&link, &tip);
    if dp > 1e-12 || dr > 1e-12 {
        let last = chain.path.last().cloned().unwrap_or_default();
        return Err(ExportError::NotRepresentable {
            reason: format!(
                "the tip link '{}' is the child of moving joint '{last}', so a change of the tool \
                 transform or of that row's a, alpha, beta ({:.3} mm, {:.3} mrad here) has no \
                 <origin> to go into; choose a tip link below a fixed joint, or leave those \
                 parameters out",
                chain.tip_link,
                dp * 1e3,
                dr * 1e3
            ),
        });
    }

    Ok(rewrites)
}

/// Writes the calibrated URDF: `source` (the text `tree` was parsed from)
/// with the joint origins of `chain` rewritten for `calibrated`.
pub fn calibrated_urdf(
    source: &str,
    tree: &RobotTree,
    chain: &SerialChain,
    nominal: &KinematicModel,
    calibrated: &KinematicModel,
) -> Result<String, ExportError> {
    let rewrites = changed_origins(tree, chain, nominal, calibrated)?;
    // Splice the new origins into the text, back to front.
    let mut edits: Vec<(std::ops::Range<usize>, String)> = rewrites
        .iter()
        .filter_map(|(name, origin)| {
            let joint = tree.joint(name)?;
            Some(match &joint.origin_span {
                Some(span) => (
                    span.clone(),
                    origin_element(origin, Some(&joint.origin_xyz_rpy)),
                ),
                None => {
                    let at = joint.start_tag.end;
                    let indent = line_indent(source, joint.start_tag.start);
                    (
                        at..at,
                        format!("\n{indent}  {}", origin_element(origin, None)),
                    )
                }
            })
        })
        .collect();
    edits.sort_by_key(|(span, _)| std::cmp::Reverse(span.start));
    let mut out = source.to_string();
    for (span, text) in edits {
        out.replace_range(span, &text);
    }
    verify(&out, chain, calibrated)?;
    Ok(out)
}

fn line_indent(source: &str, at: usize) -> String {
    let line_start = source[..at].rfind('\n').map_or(0, |i| i + 1);
    source[line_start..at]
        .chars()
        .take_while(|c| c.is_whitespace())
        .collect()
}

/// Re-parses `text` and compares its FK with `model` at a spread of configurations.
fn verify(text: &str, chain: &SerialChain, model: &KinematicModel) -> Result<(), ExportError> {
    let tree = urdf::parse_str(text)?;
    let again = SerialChain::from_tree(&tree, Some(&chain.base_link), Some(&chain.tip_link))?;
    check_fk(|q| chain_fk(&again, q), model)
}

/// Most a rebuilt model may differ from the one it was written from, m and rad.
pub const FK_TOLERANCE: f64 = 1e-9;

/// Compares `fk` with `model`'s forward kinematics at 16 well spread
/// configurations (q = 0 among them): an error when they differ by more
/// than [`FK_TOLERANCE`] in position (m) or rotation (rad).
pub fn check_fk(
    mut fk: impl FnMut(&[f64]) -> Isometry3<f64>,
    model: &KinematicModel,
) -> Result<(), ExportError> {
    let mut ws = Workspace::new(model);
    let mut worst = (0.0_f64, 0.0_f64);
    for k in 0..16 {
        // Deterministic, well spread joint values (radians or metres).
        let q: Vec<f64> = (0..model.dof())
            .map(|i| {
                if k == 0 {
                    0.0
                } else {
                    (1.7 * k as f64 + 2.3 * i as f64).sin()
                }
            })
            .collect();
        let (dp, dr) = pose_distance(&fk(&q), &tip_pose(model, &q, &mut ws));
        worst = (worst.0.max(dp), worst.1.max(dr));
    }
    if !(worst.0 <= FK_TOLERANCE && worst.1 <= FK_TOLERANCE) {
        return Err(ExportError::Mismatch {
            position_m: worst.0,
            rotation_rad: worst.1,
        });
    }
    Ok(())
}
