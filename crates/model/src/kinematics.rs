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

use nalgebra::{DMatrix, Isometry3, Point3, UnitQuaternion, Vector3};

use crate::chain::JointKind;
use crate::dh::KinematicModel;
use crate::frame::{rot_y, rot_z};
use crate::params::FrameCoord;

/// Scratch and results of one kinematics evaluation, owned by the caller.
#[derive(Clone, Debug)]
pub struct Workspace {
    /// frames[0] = base (frame 0), frames[i] = frame i, in the base link frame.
    frames: Vec<Isometry3<f64>>,
    /// Rotation of frame i−1 after Rz(θ_i): its x is row i's a/α direction.
    after_theta: Vec<UnitQuaternion<f64>>,
    /// Rotation of row i after Rx(α_i): its y is row i's β axis.
    after_alpha: Vec<UnitQuaternion<f64>>,
    /// Tip link pose.
    tip: Isometry3<f64>,
}

impl Workspace {
    /// A workspace sized for `model`.
    pub fn new(model: &KinematicModel) -> Workspace {
        let n = model.dof();
        Workspace {
            frames: vec![Isometry3::identity(); n + 1],
            after_theta: vec![UnitQuaternion::identity(); n],
            after_alpha: vec![UnitQuaternion::identity(); n],
            tip: Isometry3::identity(),
        }
    }

    /// Frame i (0 = base frame, n = last DH frame) from the last evaluation.
    pub fn frame(&self, i: usize) -> Option<&Isometry3<f64>> {
        self.frames.get(i)
    }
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
        ws.frames.len(),
        model.dof() + 1,
        "workspace made for {} joints, model has {}",
        ws.frames.len().saturating_sub(1),
        model.dof()
    );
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
    check_sizes(model, q, ws);
    let mut t = model.base.to_isometry();
    ws.frames[0] = t;
    for (i, (row, &qi)) in model.rows.iter().zip(q).enumerate() {
        let theta = match row.kind {
            JointKind::Revolute => row.theta + qi,
            JointKind::Prismatic => row.theta,
        };
        let r1 = t.rotation * rot_z(theta);
        ws.after_theta[i] = r1;
        let r4 = r1 * crate::frame::rot_x(row.alpha);
        ws.after_alpha[i] = r4;
        t *= row.transform(qi);
        ws.frames[i + 1] = t;
    }
    ws.tip = t * model.tool.to_isometry();
    ws.tip
}

/// Geometric Jacobian (6 × n) of a point on the tip link w.r.t. the joint
/// variables at `q`; `point` is in the tip link frame (zero: its origin).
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
) {
    assert_eq!(
        out.shape(),
        (6, model.dof()),
        "joint Jacobian must be 6 × {}, got {:?}",
        model.dof(),
        out.shape()
    );
    let tip = tip_pose(model, q, ws);
    let p = tip.transform_point(&Point3::from(*point)).coords;
    for (i, row) in model.rows.iter().enumerate() {
        let f = &ws.frames[i];
        let z = f.rotation * Vector3::z();
        let (lin, ang) = match row.kind {
            JointKind::Revolute => (z.cross(&(p - f.translation.vector)), z),
            JointKind::Prismatic => (z, Vector3::zeros()),
        };
        set_column(out, i, &lin, &ang);
    }
}

/// Jacobian (6 × (12 + 4n)) of a point on the tip link w.r.t. every
/// kinematic parameter, columns in [`KinematicModel::parameters`] order.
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
) {
    assert_eq!(
        out.shape(),
        (6, model.n_params()),
        "parameter Jacobian must be 6 × {}, got {:?}",
        model.n_params(),
        out.shape()
    );
    let tip = tip_pose(model, q, ws);
    let p = tip.transform_point(&Point3::from(*point)).coords;
    let rotation = |axis: Vector3<f64>, through: Vector3<f64>| (axis.cross(&(p - through)), axis);
    let translation = |axis: Vector3<f64>| (axis, Vector3::zeros());

    // Base: Trans(xyz) · Rz(yaw) · Ry(pitch) · Rx(roll), axes in the base link frame.
    let base_origin = ws.frames[0].translation.vector;
    frame_columns(
        out,
        0,
        &UnitQuaternion::identity(),
        model.base.rpy,
        base_origin,
        &rotation,
        &translation,
    );

    // Rows: Rz(θ) · Tz(d) · Tx(a) · Rx(α) · Ry(β).
    for (i, row) in model.rows.iter().enumerate() {
        let f0 = &ws.frames[i];
        let z = f0.rotation * Vector3::z();
        let x = ws.after_theta[i] * Vector3::x();
        let origin_i = ws.frames[i + 1].translation.vector;
        let c = 6 + 4 * i;
        let (l, a) = rotation(z, f0.translation.vector);
        set_column(out, c, &l, &a);
        let (l, a) = match row.convention {
            crate::dh::Convention::Dh => translation(z),
            crate::dh::Convention::Hayati => rotation(ws.after_alpha[i] * Vector3::y(), origin_i),
        };
        set_column(out, c + 1, &l, &a);
        let (l, a) = translation(x);
        set_column(out, c + 2, &l, &a);
        let (l, a) = rotation(x, origin_i);
        set_column(out, c + 3, &l, &a);
    }

    // Tool: frame n · Trans(xyz) · Rz · Ry · Rx.
    let n = model.dof();
    let frame_n = ws.frames[n];
    frame_columns(
        out,
        6 + 4 * n,
        &frame_n.rotation,
        model.tool.rpy,
        tip.translation.vector,
        &rotation,
        &translation,
    );
}

/// Columns of the six coordinates of an xyz-rpy transform applied after a
/// frame of rotation `outer`; `origin` is the transform's origin in the base.
fn frame_columns(
    out: &mut DMatrix<f64>,
    first: usize,
    outer: &UnitQuaternion<f64>,
    rpy: [f64; 3],
    origin: Vector3<f64>,
    rotation: &dyn Fn(Vector3<f64>, Vector3<f64>) -> (Vector3<f64>, Vector3<f64>),
    translation: &dyn Fn(Vector3<f64>) -> (Vector3<f64>, Vector3<f64>),
) {
    let after_yaw = outer * rot_z(rpy[2]);
    let after_pitch = after_yaw * rot_y(rpy[1]);
    for (k, coord) in FrameCoord::ALL.iter().enumerate() {
        let (l, a) = match coord {
            FrameCoord::X => translation(outer * Vector3::x()),
            FrameCoord::Y => translation(outer * Vector3::y()),
            FrameCoord::Z => translation(outer * Vector3::z()),
            FrameCoord::Rz => rotation(outer * Vector3::z(), origin),
            FrameCoord::Ry => rotation(after_yaw * Vector3::y(), origin),
            FrameCoord::Rx => rotation(after_pitch * Vector3::x(), origin),
        };
        set_column(out, first + k, &l, &a);
    }
}

fn set_column(out: &mut DMatrix<f64>, c: usize, lin: &Vector3<f64>, ang: &Vector3<f64>) {
    for r in 0..3 {
        out[(r, c)] = lin[r];
        out[(r + 3, c)] = ang[r];
    }
}
