//! Forward kinematics and Jacobians of a [`KinematicModel`], as free
//! functions on the immutable model and a caller-owned [`Workspace`]
//! (Pinocchio's Model/Data split): no allocation per call.
//!
//! Jacobians are 6 × k: rows 0–2 the derivative of the position of a point
//! fixed on the tip link (m per unit), rows 3–5 the angular derivative ω of
//! the tip orientation, dR = \[ω\]× R (rad per unit), both in the base link
//! frame. Every column is one elementary motion of the product
//! B · Π A_i · T: a rotation about a unit axis w through a point o gives
//! (w × (p − o), w); a translation along w gives (w, 0).
//!
//! The kernel works on rotation matrices, a column at a time. With
//! (x, y, z) the axes of frame i−1 in the base link frame and c, s the
//! cosine and sine of θ_i + q_i:
//!
//! ```text
//! after Rz(θ):  x1 = c·x + s·y,         y1 = c·y − s·x
//! after Rx(α):  y2 = cα·y1 + sα·z,      z2 = cα·z − sα·y1
//! after Ry(β):  x3 = cβ·x1 − sβ·z2,     z3 = sβ·x1 + cβ·z2    (hayati rows)
//! origin:       o_i = o_{i−1} + d·z + a·x1
//! ```
//!
//! so a joint costs one `sincos` (inline, in the crate's trig module) and 30
//! multiplications (42 for a hayati row), and the Jacobians reuse the frames of that one pass.
//! Everything constant per model (the sines and cosines of α and β, the
//! base and tool rotations, the axes their rpy coordinates turn about) is
//! computed once and kept in the workspace beside the angles it came from;
//! each call compares those angles with the model's (2n + 6 comparisons,
//! one branch), so a workspace used with a changed model recomputes them
//! and is never stale.

use nalgebra::{DMatrix, Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

use crate::chain::JointKind;
use crate::dh::{Convention, KinematicModel};

/// What a row contributes that does not depend on its joint value.
#[derive(Clone, Copy, Debug)]
struct RowConstants {
    /// The α and β they were computed from.
    source: [f64; 2],
    /// cos α, sin α, cos β, sin β.
    ca: f64,
    sa: f64,
    cb: f64,
    sb: f64,
}

impl RowConstants {
    fn new(source: [f64; 2]) -> RowConstants {
        let [alpha, beta] = source;
        let (sa, ca) = alpha.sin_cos();
        let (sb, cb) = beta.sin_cos();
        RowConstants {
            source,
            ca,
            sa,
            cb,
            sb,
        }
    }
}

/// The rotation of a base or tool transform (Trans · Rz(yaw) · Ry(pitch) ·
/// Rx(roll)) as a matrix, with the axes its rx, ry, rz coordinates turn
/// about, in its outer frame: x after the yaw and pitch, y after the yaw,
/// z. (The translation is read from the model on each call.)
#[derive(Clone, Copy, Debug)]
struct FrameConstants {
    /// The rpy they were computed from.
    source: [f64; 3],
    rotation: Matrix3<f64>,
    axes: [Vector3<f64>; 3],
}

impl FrameConstants {
    fn new(source: [f64; 3]) -> FrameConstants {
        let [roll, pitch, yaw] = source;
        let (sy, cy) = yaw.sin_cos();
        let (sp, cp) = pitch.sin_cos();
        let (sr, cr) = roll.sin_cos();
        #[rustfmt::skip]
        let rotation = Matrix3::new(
            cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,
            sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,
            -sp,     cp * sr,                cp * cr,
        );
        FrameConstants {
            source,
            rotation,
            axes: [
                Vector3::new(cy * cp, sy * cp, -sp),
                Vector3::new(-sy, cy, 0.0),
                Vector3::z(),
            ],
        }
    }
}

/// Scratch and results of one kinematics evaluation, owned by the caller.
#[derive(Clone, Debug)]
pub struct Workspace {
    rows: Vec<RowConstants>,
    base: FrameConstants,
    tool: FrameConstants,
    /// rot[0], origin[0]: frame 0 (the base); rot[i], origin[i]: frame i;
    /// in the base link frame.
    rot: Vec<Matrix3<f64>>,
    origin: Vec<Vector3<f64>>,
    /// x of frame i−1 after Rz(θ_i): row i's a and α direction.
    x_axis: Vec<Vector3<f64>>,
    /// y of frame i−1 after Rz(θ_i)·Rx(α_i): row i's β axis.
    beta_axis: Vec<Vector3<f64>>,
    /// Tip link rotation and origin.
    tip_rot: Matrix3<f64>,
    tip_origin: Vector3<f64>,
}

fn row_source(row: &crate::dh::DhRow) -> [f64; 2] {
    [row.alpha, row.beta]
}

impl Workspace {
    /// A workspace sized for `model`.
    pub fn new(model: &KinematicModel) -> Workspace {
        let n = model.dof();
        Workspace {
            rows: model
                .rows
                .iter()
                .map(|r| RowConstants::new(row_source(r)))
                .collect(),
            base: FrameConstants::new(model.base.rpy),
            tool: FrameConstants::new(model.tool.rpy),
            rot: vec![Matrix3::identity(); n + 1],
            origin: vec![Vector3::zeros(); n + 1],
            x_axis: vec![Vector3::zeros(); n],
            beta_axis: vec![Vector3::zeros(); n],
            tip_rot: Matrix3::identity(),
            tip_origin: Vector3::zeros(),
        }
    }

    /// Frame i (0 = base frame, n = last DH frame) from the last
    /// [`all_frames`] or Jacobian evaluation.
    pub fn frame(&self, i: usize) -> Option<Isometry3<f64>> {
        Some(isometry(self.rot.get(i)?, self.origin.get(i)?))
    }

    /// Brings the constants up to date with `model`: nothing to do unless
    /// one of the angles they come from changed since. The comparison is of
    /// bit patterns, OR-ed together, so that it costs one branch.
    fn refresh(&mut self, model: &KinematicModel) {
        let differ = |a: &[f64], b: &[f64]| {
            a.iter()
                .zip(b)
                .fold(0, |acc, (x, y)| acc | (x.to_bits() ^ y.to_bits()))
        };
        let mut changed =
            differ(&self.base.source, &model.base.rpy) | differ(&self.tool.source, &model.tool.rpy);
        for (c, r) in self.rows.iter().zip(&model.rows) {
            changed |= differ(&c.source, &row_source(r));
        }
        if changed != 0 {
            for (c, r) in self.rows.iter_mut().zip(&model.rows) {
                *c = RowConstants::new(row_source(r));
            }
            self.base = FrameConstants::new(model.base.rpy);
            self.tool = FrameConstants::new(model.tool.rpy);
        }
    }
}

fn isometry(rot: &Matrix3<f64>, origin: &Vector3<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(*origin),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*rot)),
    )
}

#[track_caller]
fn check_sizes(model: &KinematicModel, q: &[f64], ws: &Workspace) {
    assert_eq!(
        q.len(),
        model.dof(),
        "{} joint values for a model of {} joints",
        q.len(),
        model.dof()
    );
    assert_eq!(
        ws.rows.len(),
        model.dof(),
        "workspace made for {} joints, model has {}",
        ws.rows.len(),
        model.dof()
    );
}

/// a·u + b·v for 3-vectors as arrays (plain arithmetic the compiler keeps in registers).
#[inline(always)]
fn comb(a: f64, u: &[f64; 3], b: f64, v: &[f64; 3]) -> [f64; 3] {
    [
        a * u[0] + b * v[0],
        a * u[1] + b * v[1],
        a * u[2] + b * v[2],
    ]
}

/// Every frame of the chain at `q` into `ws` (the module's equations);
/// only the tip unless `FRAMES` (what the Jacobians need).
#[track_caller]
fn forward<const FRAMES: bool>(model: &KinematicModel, q: &[f64], ws: &mut Workspace) {
    check_sizes(model, q, ws);
    ws.refresh(model);
    let n = q.len();
    let b = &ws.base.rotation;
    let mut x = [b[(0, 0)], b[(1, 0)], b[(2, 0)]];
    let mut y = [b[(0, 1)], b[(1, 1)], b[(2, 1)]];
    let mut z = [b[(0, 2)], b[(1, 2)], b[(2, 2)]];
    let mut o = model.base.xyz;
    if FRAMES {
        ws.rot[0] = *b;
        ws.origin[0] = o.into();
    }
    // Slices of the one length n: the compiler drops the bounds checks.
    let (rows, consts) = (&model.rows[..n], &ws.rows[..n]);
    let (rot, origin) = (&mut ws.rot[1..=n], &mut ws.origin[1..=n]);
    let (x_axis, beta_axis) = (&mut ws.x_axis[..n], &mut ws.beta_axis[..n]);
    for i in 0..n {
        let (row, c) = (&rows[i], &consts[i]);
        let (s, co, d) = match row.kind {
            JointKind::Revolute => {
                let (s, co) = crate::trig::sin_cos(row.theta + q[i]);
                (s, co, row.d)
            }
            JointKind::Prismatic => {
                let (s, co) = crate::trig::sin_cos(row.theta);
                (s, co, row.d + q[i])
            }
        };
        let x1 = comb(co, &x, s, &y);
        let y1 = comb(co, &y, -s, &x);
        let y2 = comb(c.ca, &y1, c.sa, &z);
        let z2 = comb(c.ca, &z, -c.sa, &y1);
        o = [
            o[0] + d * z[0] + row.a * x1[0],
            o[1] + d * z[1] + row.a * x1[1],
            o[2] + d * z[2] + row.a * x1[2],
        ];
        (x, y, z) = if row.beta == 0.0 {
            (x1, y2, z2)
        } else {
            (comb(c.cb, &x1, -c.sb, &z2), y2, comb(c.sb, &x1, c.cb, &z2))
        };
        if FRAMES {
            x_axis[i] = x1.into();
            beta_axis[i] = y2.into();
            rot[i] = Matrix3::from_columns(&[x.into(), y.into(), z.into()]);
            origin[i] = o.into();
        }
    }
    let r = Matrix3::from_columns(&[x.into(), y.into(), z.into()]);
    ws.tip_rot = r * ws.tool.rotation;
    ws.tip_origin = Vector3::from(o) + r * Vector3::from(model.tool.xyz);
}

/// Pose of the tip link in the base link frame at joint values `q` (rad, m).
///
/// ```
/// # use robocal_model::{KinematicModel, Workspace, tip_pose};
/// # let model = robocal_model::reference::puma560();
/// let mut ws = Workspace::new(&model);
/// let pose = tip_pose(&model, &[0.0; 6], &mut ws);
/// // PUMA 560 at zero: x = a2 + a3 = 0.615 m, y = d3 = 0.2 m, z = d4 = 0.5 m.
/// assert!((pose.translation.vector - nalgebra::Vector3::new(0.615, 0.2, 0.5)).norm() < 1e-12);
/// ```
#[track_caller]
pub fn tip_pose(model: &KinematicModel, q: &[f64], ws: &mut Workspace) -> Isometry3<f64> {
    forward::<false>(model, q, ws);
    isometry(&ws.tip_rot, &ws.tip_origin)
}

/// Every DH frame at `q` (then read them with [`Workspace::frame`]), and
/// the tip link pose. [`tip_pose`] and [`point_position`] skip storing the
/// frames; the Jacobians store them too.
#[track_caller]
pub fn all_frames(model: &KinematicModel, q: &[f64], ws: &mut Workspace) -> Isometry3<f64> {
    forward::<true>(model, q, ws);
    isometry(&ws.tip_rot, &ws.tip_origin)
}

/// Position (m, base link frame) of `point` (tip link frame) at `q`:
/// [`tip_pose`] without forming the orientation's quaternion.
#[track_caller]
pub fn point_position(
    model: &KinematicModel,
    q: &[f64],
    point: &Vector3<f64>,
    ws: &mut Workspace,
) -> Vector3<f64> {
    forward::<false>(model, q, ws);
    ws.tip_origin + ws.tip_rot * point
}

/// Geometric Jacobian (6 × n) of a point on the tip link w.r.t. the joint
/// variables at `q`; `point` is in the tip link frame (zero: its origin).
/// Returns the tip link pose, computed on the way.
///
/// # Panics
/// If `out` is not 6 × n or sizes disagree (programming errors).
#[track_caller]
pub fn joint_jacobian(
    model: &KinematicModel,
    q: &[f64],
    point: &Vector3<f64>,
    ws: &mut Workspace,
    out: &mut DMatrix<f64>,
) -> Isometry3<f64> {
    assert_eq!(
        out.shape(),
        (6, model.dof()),
        "joint Jacobian must be 6 × {}, got {:?}",
        model.dof(),
        out.shape()
    );
    forward::<true>(model, q, ws);
    let p = ws.tip_origin + ws.tip_rot * point;
    for (i, row) in model.rows.iter().enumerate() {
        let z = ws.rot[i].column(2).into_owned();
        match row.kind {
            JointKind::Revolute => set_column(out, i, &z.cross(&(p - ws.origin[i])), &z),
            JointKind::Prismatic => set_column(out, i, &z, &Vector3::zeros()),
        }
    }
    isometry(&ws.tip_rot, &ws.tip_origin)
}

/// Jacobian (6 × (12 + 4n)) of a point on the tip link w.r.t. every
/// kinematic parameter, columns in [`KinematicModel::parameters`] order.
/// Returns the tip link pose, computed on the way.
///
/// # Panics
/// If `out` has the wrong shape or sizes disagree (programming errors).
#[track_caller]
pub fn parameter_jacobian(
    model: &KinematicModel,
    q: &[f64],
    point: &Vector3<f64>,
    ws: &mut Workspace,
    out: &mut DMatrix<f64>,
) -> Isometry3<f64> {
    assert_eq!(
        out.shape(),
        (6, model.n_params()),
        "parameter Jacobian must be 6 × {}, got {:?}",
        model.n_params(),
        out.shape()
    );
    forward::<true>(model, q, ws);
    let p = ws.tip_origin + ws.tip_rot * point;
    let zero = Vector3::zeros();
    let rotation =
        |out: &mut DMatrix<f64>, c: usize, axis: &Vector3<f64>, through: &Vector3<f64>| {
            set_column(out, c, &axis.cross(&(p - through)), axis);
        };
    // Base: Trans(xyz) · Rz(yaw) · Ry(pitch) · Rx(roll), axes in the base link frame.
    for k in 0..3 {
        set_column(out, k, &Vector3::ith(k, 1.0), &zero);
        rotation(out, 3 + k, &ws.base.axes[k], &ws.origin[0]);
    }
    // Rows: Rz(θ) · Tz(d) · Tx(a) · Rx(α) · Ry(β).
    for (i, row) in model.rows.iter().enumerate() {
        let c = 6 + 4 * i;
        let z = ws.rot[i].column(2).into_owned();
        rotation(out, c, &z, &ws.origin[i]);
        match row.convention {
            Convention::Dh => set_column(out, c + 1, &z, &zero),
            Convention::Hayati => rotation(out, c + 1, &ws.beta_axis[i], &ws.origin[i + 1]),
        }
        set_column(out, c + 2, &ws.x_axis[i], &zero);
        rotation(out, c + 3, &ws.x_axis[i], &ws.origin[i + 1]);
    }
    // Tool: frame n · Trans(xyz) · Rz · Ry · Rx, axes turned by frame n.
    let n = model.dof();
    let r_n = ws.rot[n];
    for k in 0..3 {
        set_column(out, 6 + 4 * n + k, &r_n.column(k).into_owned(), &zero);
        rotation(
            out,
            6 + 4 * n + 3 + k,
            &(r_n * ws.tool.axes[k]),
            &ws.tip_origin,
        );
    }
    isometry(&ws.tip_rot, &ws.tip_origin)
}

fn set_column(out: &mut DMatrix<f64>, c: usize, lin: &Vector3<f64>, ang: &Vector3<f64>) {
    for r in 0..3 {
        out[(r, c)] = lin[r];
        out[(r + 3, c)] = ang[r];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference;

    /// A workspace kept across a change of the model gives what a fresh one
    /// gives: its constants follow the model's angles.
    #[test]
    fn a_workspace_follows_a_changed_model() {
        let mut model = reference::puma560();
        let q = [0.3, -0.7, 1.1, 0.4, -0.9, 2.0];
        let mut ws = Workspace::new(&model);
        let before = tip_pose(&model, &q, &mut ws);
        model.rows[1].alpha += 0.01;
        model.rows[4].beta = 0.002;
        model.base.rpy[2] += 0.1;
        model.tool.rpy[0] -= 0.05;
        let kept = tip_pose(&model, &q, &mut ws);
        let fresh = tip_pose(&model, &q, &mut Workspace::new(&model));
        assert!((kept.translation.vector - fresh.translation.vector).norm() < 1e-15);
        assert!(kept.rotation.angle_to(&fresh.rotation) < 1e-15);
        assert!((kept.translation.vector - before.translation.vector).norm() > 1e-3);
    }

    /// The pose against the product of the rows' own transforms (a second
    /// formula: quaternions, glibc's sin and cos).
    #[test]
    fn the_kernel_equals_the_product_of_the_row_transforms() {
        let model = reference::puma560();
        let mut ws = Workspace::new(&model);
        for k in 0..50 {
            let q: Vec<f64> = (0..6)
                .map(|i| (0.37 * (k * 6 + i) as f64).sin() * 3.0)
                .collect();
            let mut t = model.base.to_isometry();
            for (row, &qi) in model.rows.iter().zip(&q) {
                t *= row.transform(qi);
            }
            t *= model.tool.to_isometry();
            let pose = tip_pose(&model, &q, &mut ws);
            assert!((pose.translation.vector - t.translation.vector).norm() < 1e-14);
            assert!(pose.rotation.angle_to(&t.rotation) < 1e-14);
            let p = point_position(&model, &q, &Vector3::new(0.1, -0.2, 0.3), &mut ws);
            assert!(
                (p - t
                    .transform_point(&nalgebra::Point3::new(0.1, -0.2, 0.3))
                    .coords)
                    .norm()
                    < 1e-14
            );
        }
    }
}
