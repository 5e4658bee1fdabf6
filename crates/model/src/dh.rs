//! Denavit–Hartenberg model of a serial chain, with Hayati rows for
//! (nearly) parallel consecutive axes, a base transform and a tool transform.
//!
//! Forward kinematics of the model:
//!
//! ```text
//! base_from_tip(q) = B · A_1(q_1) · … · A_n(q_n) · T
//! A_i(q) = Rz(θ_i + q) · Tz(d_i) · Tx(a_i) · Rx(α_i)     (dh row, revolute)
//! A_i(q) = Rz(θ_i + q) · Tx(a_i) · Rx(α_i) · Ry(β_i)     (hayati row, revolute)
//! ```
//!
//! For a prismatic joint the variable adds to the translation along z
//! instead: Rz(θ_i) · Tz(d_i + q) · … (a hayati row then has d_i ≡ 0).
//! B and T are URDF-style xyz + rpy transforms (6 parameters each).
//!
//! Row i relates the axis of joint i (z of frame i−1) to the axis of joint
//! i+1 (z of frame i). When the two axes are parallel or nearly so, the common
//! normal of standard DH slides away (d → ±∞ as the angle → 0), so the row
//! switches to Hayati & Mirmirani's parameterisation (Hayati 1983): frame i's
//! origin is where axis i+1 crosses the plane through frame i−1's origin
//! normal to axis i, and a rotation β about y replaces d. The switch happens
//! when sin(angle between the axes) < [`PARALLEL_SIN_THRESHOLD`].
//!
//! The table of a chain is not unique; robocal's choices, which make a table
//! written the usual way come back unchanged:
//! - z of frame i−1 points along joint i's URDF axis (never flipped), so joint
//!   values keep their URDF sign;
//! - x of frame i lies along the common normal (dh) or towards the crossing
//!   point (hayati), with the sign that keeps θ_i's offset within ±90°, so `a`
//!   may be negative (as in the published UR tables); for coincident axes x
//!   is kept (θ offset 0, a = 0);
//! - frame 0: z on joint 1's axis, origin at the foot of the perpendicular
//!   from the base link origin, x along the base link's x projected normal to
//!   the axis (its y when the axis is within 25.8° of x);
//! - the last row has d = a = 0, and θ, α that turn z of frame n onto the
//!   tip link's z (0 and 0 when they already agree, as on most flanges); the
//!   tool transform T carries the rest of the way to the tip link, its
//!   rotation a pure yaw, so its rpy stays far from gimbal lock;
//! - a prismatic joint's axis line is taken through its URDF joint origin
//!   (its position along the chain does not affect kinematics).

use nalgebra::{Isometry3, Translation3, Vector3};

use crate::chain::{JointKind, SerialChain};
use crate::frame::{rot_x, rot_y, rot_z, XyzRpy};

/// Rows whose two axes satisfy sin(angle) < this use Hayati's β instead of d.
///
/// 0.1 means angles below about 5.7°: there a standard-DH d would already be
/// ten times the perpendicular offset of the axes, and it grows without bound
/// as the axes become parallel; Hayati's β stays below 0.1 rad.
pub const PARALLEL_SIN_THRESHOLD: f64 = 0.1;

/// The parameterisation of a row.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Convention {
    /// Standard DH: θ, d, a, α.
    Dh,
    /// Hayati: θ, a, α, β (d fixed at 0).
    Hayati,
}

impl Convention {
    /// `"dh"` or `"hayati"`.
    pub fn as_str(self) -> &'static str {
        match self {
            Convention::Dh => "dh",
            Convention::Hayati => "hayati",
        }
    }
}

/// One row of the table: link i from frame i−1 to frame i.
#[derive(Clone, Debug, PartialEq)]
pub struct DhRow {
    /// URDF name of the joint that moves this row.
    pub joint: String,
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// Standard DH or Hayati.
    pub convention: Convention,
    /// Joint-angle offset θ, rad (the joint variable adds to it if revolute).
    pub theta: f64,
    /// Offset along z, m (0 for hayati rows; the variable adds if prismatic).
    pub d: f64,
    /// Link length along x, m.
    pub a: f64,
    /// Twist about x, rad.
    pub alpha: f64,
    /// Hayati rotation about y, rad (0 for dh rows).
    pub beta: f64,
    /// Lower joint limit (rad or m), if any.
    pub lower: Option<f64>,
    /// Upper joint limit (rad or m), if any.
    pub upper: Option<f64>,
}

impl DhRow {
    /// A_i(q): frame i in frame i−1.
    pub fn transform(&self, q: f64) -> Isometry3<f64> {
        let (theta, d) = match self.kind {
            JointKind::Revolute => (self.theta + q, self.d),
            JointKind::Prismatic => (self.theta, self.d + q),
        };
        let rotation = rot_z(theta);
        let x = rotation * Vector3::x();
        let origin = Vector3::new(0.0, 0.0, d) + x * self.a;
        let mut r = rotation * rot_x(self.alpha);
        if self.beta != 0.0 {
            r *= rot_y(self.beta);
        }
        Isometry3::from_parts(Translation3::from(origin), r)
    }

    /// Whether `q` lies within the joint's limits.
    pub fn within_limits(&self, q: f64) -> bool {
        self.lower.is_none_or(|l| q >= l) && self.upper.is_none_or(|u| q <= u)
    }
}

/// The kinematic model of a serial arm: base, DH/Hayati rows, tool.
///
/// All lengths in metres and angles in radians.
#[derive(Clone, Debug, PartialEq)]
pub struct KinematicModel {
    /// Robot name.
    pub robot: String,
    /// Link whose frame the poses are expressed in.
    pub base_link: String,
    /// Link whose pose the model gives.
    pub tip_link: String,
    /// Frame 0 in the base link frame.
    pub base: XyzRpy,
    /// One row per moving joint, base to tip.
    pub rows: Vec<DhRow>,
    /// Tip link frame in frame n.
    pub tool: XyzRpy,
}

impl KinematicModel {
    /// Converts a serial chain to its DH/Hayati model (exact: same FK).
    pub fn from_chain(chain: &SerialChain) -> KinematicModel {
        // Work in transforms between neighbouring frames, never in base link
        // coordinates: 0.615 − 0.6 is not 0.015 in floating point, but the
        // URDF's own 0.015 is. `rel` is joint k's URDF frame in DH frame k−1.
        let first = &chain.joints[0];
        let base = frame_zero(
            &first.origin.translation.vector,
            &(first.origin.rotation * first.axis),
        );
        let mut rel = base.to_isometry().inverse() * first.origin;
        let mut rows = Vec::with_capacity(chain.dof());
        for (i, joint) in chain.joints.iter().enumerate() {
            let mut row = DhRow {
                joint: joint.name.clone(),
                kind: joint.kind,
                convention: Convention::Dh,
                theta: 0.0,
                d: 0.0,
                a: 0.0,
                alpha: 0.0,
                beta: 0.0,
                lower: joint.lower,
                upper: joint.upper,
            };
            // What follows joint k's frame up to the next joint (or the tip).
            let next = match chain.joints.get(i + 1) {
                Some(next) => rel * next.origin,
                None => rel * chain.tip,
            };
            match chain.joints.get(i + 1) {
                Some(next_joint) => {
                    let dir = next.rotation * next_joint.axis;
                    row_towards(&mut row, &next.translation.vector, &dir);
                }
                None => last_row_towards(&mut row, &(next.rotation * Vector3::z())),
            }
            rel = row.transform(0.0).inverse() * next;
            rows.push(row);
        }
        let tool = snap_pose(XyzRpy::from_isometry(&rel));
        KinematicModel {
            robot: chain.robot.clone(),
            base_link: chain.base_link.clone(),
            tip_link: chain.tip_link.clone(),
            base,
            rows,
            tool,
        }
    }

    /// Number of moving joints.
    pub fn dof(&self) -> usize {
        self.rows.len()
    }

    /// Names of the moving joints, base to tip.
    pub fn joint_names(&self) -> Vec<&str> {
        self.rows.iter().map(|r| r.joint.as_str()).collect()
    }
}

/// Frame 0: on joint 1's axis, x from the base link's x (or y).
fn frame_zero(point: &Vector3<f64>, axis: &Vector3<f64>) -> XyzRpy {
    let z = *axis;
    let origin = point - z * point.dot(&z);
    // |z·x| < 0.9 keeps the projection well conditioned (and rpy's pitch
    // away from ±90°); otherwise the base y is nearly normal to the axis.
    let reference = if z.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let x = (reference - z * reference.dot(&z)).normalize();
    let y = z.cross(&x);
    let rotation = nalgebra::Rotation3::from_basis_unchecked(&[x, y, z]);
    snap_pose(XyzRpy::from_isometry(&Isometry3::from_parts(
        Translation3::from(origin),
        nalgebra::UnitQuaternion::from_rotation_matrix(&rotation),
    )))
}

/// Lengths below this (m) are rounding noise and become exactly 0.
const SNAP_LENGTH: f64 = 1e-14;
/// Angles this close (rad) to a multiple of π/2 become that multiple.
const SNAP_ANGLE: f64 = 1e-14;
/// Below this distance (m) from frame i−1's origin, a hayati crossing point
/// counts as on the axis (coincident axes): x is kept.
const COINCIDENT: f64 = 1e-13;

fn snap_length(v: f64) -> f64 {
    if v.abs() < SNAP_LENGTH {
        0.0
    } else {
        v + 0.0
    }
}

fn snap_angle(v: f64) -> f64 {
    let quarter = std::f64::consts::FRAC_PI_2;
    let k = (v / quarter).round();
    // `+ 0.0` turns −0 into +0, so tables never show "-0".
    if (v - k * quarter).abs() < SNAP_ANGLE {
        k * quarter + 0.0
    } else {
        v
    }
}

fn snap_pose(p: XyzRpy) -> XyzRpy {
    XyzRpy {
        xyz: p.xyz.map(snap_length),
        rpy: p.rpy.map(snap_angle),
    }
}

/// The last row has no next axis: θ and α turn z of frame n onto the tip
/// link's z (`dir`, in frame n−1), so that the tool rotation is a pure yaw
/// and its rpy never reaches the ±90° pitch where roll and yaw coincide.
fn last_row_towards(row: &mut DhRow, dir: &Vector3<f64>) {
    let sin = dir.x.hypot(dir.y);
    row.convention = Convention::Dh;
    (row.d, row.a, row.beta) = (0.0, 0.0, 0.0);
    if sin < 1e-12 {
        row.theta = 0.0;
        row.alpha = if dir.z > 0.0 {
            0.0
        } else {
            std::f64::consts::PI
        };
        return;
    }
    let mut x = Vector3::new(-dir.y, dir.x, 0.0) / sin;
    if x.x < -1e-12 || (x.x.abs() <= 1e-12 && x.y < 0.0) {
        x = -x;
    }
    row.theta = snap_angle(x.y.atan2(x.x));
    row.alpha = snap_angle(Vector3::z().cross(dir).dot(&x).atan2(dir.z));
}

/// Fills the parameters of a row so that frame i (in frame i−1 = identity,
/// joint i's axis = z through the origin) has its z along the next axis
/// `dir` (unit) through `point`.
fn row_towards(row: &mut DhRow, point: &Vector3<f64>, dir: &Vector3<f64>) {
    let sin = dir.x.hypot(dir.y);
    if sin >= PARALLEL_SIN_THRESHOLD {
        // Common normal between z (through 0) and the line point + t·dir.
        let cos = dir.z;
        let denom = 1.0 - cos * cos;
        let e = -dir.dot(point);
        let s = (cos * e + point.z) / denom;
        let t = (e + cos * point.z) / denom;
        let foot = point + dir * t;
        let mut x = Vector3::new(-dir.y, dir.x, 0.0) / sin;
        let along = foot - Vector3::new(0.0, 0.0, s);
        let choose_flip = if x.x.abs() > 1e-12 {
            x.x < 0.0
        } else {
            let a = along.dot(&x);
            if a.abs() > SNAP_LENGTH {
                a < 0.0
            } else {
                x.y < 0.0
            }
        };
        if choose_flip {
            x = -x;
        }
        row.convention = Convention::Dh;
        row.theta = snap_angle(x.y.atan2(x.x));
        row.d = snap_length(s);
        row.a = snap_length(along.dot(&x));
        row.alpha = snap_angle(Vector3::z().cross(dir).dot(&x).atan2(dir.z));
        row.beta = 0.0;
    } else {
        // Where the next axis crosses the plane z = 0.
        let crossing = point - dir * (point.z / dir.z);
        let radius = crossing.x.hypot(crossing.y);
        let theta = if radius > COINCIDENT {
            let (mut cx, mut cy) = (crossing.x / radius, crossing.y / radius);
            if cx < -1e-12 {
                cx = -cx;
                cy = -cy;
            }
            snap_angle(cy.atan2(cx))
        } else {
            0.0
        };
        let (st, ct) = theta.sin_cos();
        let a = crossing.x * ct + crossing.y * st;
        // The next axis seen from Rz(θ): (sin β, −sin α cos β, cos α cos β).
        let ux = dir.x * ct + dir.y * st;
        let uy = -dir.x * st + dir.y * ct;
        row.convention = Convention::Hayati;
        row.theta = theta;
        row.d = 0.0;
        row.a = snap_length(a);
        row.alpha = snap_angle((-uy).atan2(dir.z));
        row.beta = snap_angle(ux.clamp(-1.0, 1.0).asin());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn revolute(joint: &str) -> DhRow {
        DhRow {
            joint: joint.into(),
            kind: JointKind::Revolute,
            convention: Convention::Dh,
            theta: 0.0,
            d: 0.0,
            a: 0.0,
            alpha: 0.0,
            beta: 0.0,
            lower: None,
            upper: None,
        }
    }

    #[test]
    fn dh_row_matches_paper_matrix() {
        // Paper eq. 1, written out element by element.
        let (th, d, a, al) = (0.4_f64, 0.2, 0.6, -0.9_f64);
        let mut row = revolute("j");
        (row.theta, row.d, row.a, row.alpha) = (0.0, d, a, al);
        let m = row.transform(th).to_homogeneous();
        let (ct, st, ca, sa) = (th.cos(), th.sin(), al.cos(), al.sin());
        let expected = nalgebra::Matrix4::new(
            ct,
            -st * ca,
            st * sa,
            a * ct,
            st,
            ct * ca,
            -ct * sa,
            a * st,
            0.0,
            sa,
            ca,
            d,
            0.0,
            0.0,
            0.0,
            1.0,
        );
        assert!((m - expected).abs().max() < 1e-15);
    }

    #[test]
    fn hayati_row_for_parallel_offset_axis() {
        // Next axis parallel to z, 0.6 m along x and 0.3 m up: a = 0.6, no d.
        let mut row = revolute("j");
        row_towards(
            &mut row,
            &Vector3::new(0.6, 0.0, 0.3),
            &Vector3::new(0.0, 0.0, 1.0),
        );
        assert_eq!(row.convention, Convention::Hayati);
        assert_eq!(
            (row.theta, row.a, row.alpha, row.beta),
            (0.0, 0.6, 0.0, 0.0)
        );
    }

    #[test]
    fn skew_axes_give_common_normal() {
        // Axis along y through (0, 0, 0.5) + (0.3, 0, 0): common normal along x
        // at height 0.5, length 0.3, twist −90° (z to y about x).
        let mut row = revolute("j");
        row_towards(
            &mut row,
            &Vector3::new(0.3, 7.0, 0.5),
            &Vector3::new(0.0, 1.0, 0.0),
        );
        assert_eq!(row.convention, Convention::Dh);
        assert!((row.d - 0.5).abs() < 1e-15);
        assert!((row.a - 0.3).abs() < 1e-15);
        assert!(row.theta.abs() < 1e-15);
        assert!((row.alpha + std::f64::consts::FRAC_PI_2).abs() < 1e-15);
    }
}
