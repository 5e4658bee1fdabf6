//! Inverse kinematics and joint-space compensation (paper eqs. 11–13, iterated).
//!
//! Numeric IK for any chain by damped least squares: with e the position (or
//! pose) error of the controlled frame and J the geometric Jacobian columns
//! of the joints allowed to move,
//!
//! ```text
//! Δq = Jᵀ (J Jᵀ + λ² I)⁻¹ e,
//! ```
//!
//! λ adapted so that every accepted step lowers ‖e‖, joint values clamped to
//! their limits. Compensation runs the same iteration on the identified
//! model, starting from the nominal model's IK solution, moving only the
//! chosen joints: the paper's single step Δq = J⁻¹Δx (eq. 11), repeated until
//! the identified model reaches the target.
//!
//! Targets are given in some frame (the base link frame, or the
//! measurement frame when the base link's placement is only known through
//! an instrument); each model is seen from that frame through its own
//! [`Placement`]: the pose of its base link there and the controlled frame
//! on its tip link. The nominal IK uses the nominal placement, the
//! correction the identified one.

use nalgebra::{DMatrix, DVector, Isometry3, Point3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use robocal_model::{joint_jacobian, tip_pose, KinematicModel, Workspace};

use crate::simulate::random_configuration;

mod compensator;

pub use compensator::{
    place, reach_bound, Compensator, CompensatorError, Controlled, Flag, Solution, TargetFrame,
    SINGULAR_RATIO,
};

/// How far a controlled frame is from its target: a position error (m) and,
/// for pose targets, an orientation error (rad; 0 for position targets).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PoseError {
    /// Distance of the controlled point from the target position, m.
    pub position_m: f64,
    /// Rotation angle between the controlled frame and the target's, rad.
    pub orientation_rad: f64,
}

impl PoseError {
    /// √(position² + orientation²), metres and radians weighed alike as
    /// the inverse kinematics weighs them.
    pub fn combined(&self) -> f64 {
        self.position_m.hypot(self.orientation_rad)
    }
}

/// What the controlled frame should reach, in the frame targets are given in
/// (the base link frame, or the measurement frame: see [`Placement`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Target {
    /// A position, m.
    Position(Vector3<f64>),
    /// A full pose.
    Pose(Isometry3<f64>),
}

impl Target {
    /// The target position, m.
    pub fn position(&self) -> Vector3<f64> {
        match self {
            Target::Position(p) => *p,
            Target::Pose(t) => t.translation.vector,
        }
    }

    /// The same target expressed in frame B, given `b_from_a` (this target in A).
    pub fn seen_from(&self, b_from_a: &Isometry3<f64>) -> Target {
        match self {
            Target::Position(p) => Target::Position((b_from_a * Point3::from(*p)).coords),
            Target::Pose(t) => Target::Pose(b_from_a * t),
        }
    }
}

/// A robot seen from the frame its targets are given in.
#[derive(Clone, Copy, Debug)]
pub struct Placement<'a> {
    /// Its kinematic model.
    pub model: &'a KinematicModel,
    /// Pose of its base link in the target frame.
    pub base: Isometry3<f64>,
    /// The controlled frame on its tip link.
    pub marker: Isometry3<f64>,
}

impl Placement<'_> {
    /// The controlled frame's pose in the target frame at `q`.
    pub fn pose(&self, q: &[f64], ws: &mut Workspace) -> Isometry3<f64> {
        self.base * tip_pose(self.model, q, ws) * self.marker
    }
}

/// IK failure.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum IkError {
    /// No start converged to the target.
    #[error("no joint configuration within the limits reaches the target (closest: {:.3} mm away)", distance_m * 1e3)]
    Unreachable {
        /// Smallest remaining position error, m.
        distance_m: f64,
        /// The configuration that came closest.
        closest: Vec<f64>,
    },
}

impl IkError {
    /// The configuration that came closest, and its position error (m).
    pub fn closest(&self) -> (&[f64], f64) {
        match self {
            IkError::Unreachable {
                distance_m,
                closest,
            } => (closest, *distance_m),
        }
    }
}

/// IK settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IkOptions {
    /// Most iterations per start.
    pub max_iterations: usize,
    /// Position tolerance, m.
    pub tolerance_m: f64,
    /// Orientation tolerance, rad.
    pub tolerance_rad: f64,
    /// Random starts tried after the first one.
    pub restarts: usize,
    /// Seed of the random starts.
    pub seed: u64,
}

impl Default for IkOptions {
    fn default() -> Self {
        IkOptions {
            max_iterations: 200,
            tolerance_m: 1e-10,
            tolerance_rad: 1e-10,
            restarts: 20,
            seed: 0,
        }
    }
}

fn error_vector(target: &Target, frame: &Isometry3<f64>) -> DVector<f64> {
    let dp = target.position() - frame.translation.vector;
    match target {
        Target::Position(_) => DVector::from_column_slice(dp.as_slice()),
        Target::Pose(t) => {
            let dr = (t.rotation * frame.rotation.inverse()).scaled_axis();
            DVector::from_iterator(6, dp.iter().chain(dr.iter()).copied())
        }
    }
}

fn converged(target: &Target, e: &DVector<f64>, opts: &IkOptions) -> bool {
    let pos = e.rows(0, 3).norm() <= opts.tolerance_m;
    match target {
        Target::Position(_) => pos,
        Target::Pose(_) => pos && e.rows(3, 3).norm() <= opts.tolerance_rad,
    }
}

fn clamp(model: &KinematicModel, q: &mut [f64]) {
    for (v, r) in q.iter_mut().zip(&model.rows) {
        if let Some(lo) = r.lower {
            *v = v.max(lo);
        }
        if let Some(hi) = r.upper {
            *v = v.min(hi);
        }
    }
}

/// Damped least squares from `start`, moving only `joints`; the controlled
/// frame is `marker` on the tip link. Returns the configuration reached and
/// its remaining error vector.
pub fn solve_from(
    model: &KinematicModel,
    marker: &Isometry3<f64>,
    target: &Target,
    start: &[f64],
    joints: &[usize],
    opts: &IkOptions,
) -> (Vec<f64>, DVector<f64>) {
    let mut ws = Workspace::new(model);
    let mut jac = DMatrix::zeros(6, model.dof());
    let rows = match target {
        Target::Position(_) => 3,
        Target::Pose(_) => 6,
    };
    let frame_at = |q: &[f64], ws: &mut Workspace| tip_pose(model, q, ws) * marker;
    let mut q = start.to_vec();
    clamp(model, &mut q);
    let mut e = error_vector(target, &frame_at(&q, &mut ws));
    let mut lambda = 1e-3;
    for _ in 0..opts.max_iterations {
        if converged(target, &e, opts) {
            break;
        }
        joint_jacobian(model, &q, &marker.translation.vector, &mut ws, &mut jac);
        let j = DMatrix::from_fn(rows, joints.len(), |r, c| jac[(r, joints[c])]);
        let jjt = &j * j.transpose();
        let mut improved = false;
        for _ in 0..12 {
            let damped = &jjt + DMatrix::identity(rows, rows) * (lambda * lambda);
            let Some(chol) = damped.cholesky() else {
                lambda *= 10.0;
                continue;
            };
            let dq = j.transpose() * chol.solve(&e);
            let mut trial = q.clone();
            for (c, &k) in joints.iter().enumerate() {
                trial[k] += dq[c];
            }
            clamp(model, &mut trial);
            let e_trial = error_vector(target, &frame_at(&trial, &mut ws));
            if e_trial.norm() < e.norm() {
                q = trial;
                e = e_trial;
                lambda = (lambda / 10.0).max(1e-12);
                improved = true;
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    (q, e)
}

/// Inverse kinematics with all joints: the first start is `start`, then
/// `opts.restarts` random configurations within the limits.
pub fn inverse_kinematics(
    model: &KinematicModel,
    marker: &Isometry3<f64>,
    target: &Target,
    start: &[f64],
    opts: &IkOptions,
) -> Result<Vec<f64>, IkError> {
    let joints: Vec<usize> = (0..model.dof()).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let mut best = (f64::INFINITY, start.to_vec());
    for attempt in 0..=opts.restarts {
        let seed_q = if attempt == 0 {
            start.to_vec()
        } else {
            random_configuration(model, &mut rng)
        };
        let (q, e) = solve_from(model, marker, target, &seed_q, &joints, opts);
        if converged(target, &e, opts) {
            return Ok(q);
        }
        if e.rows(0, 3).norm() < best.0 {
            best = (e.rows(0, 3).norm(), q);
        }
    }
    Err(IkError::Unreachable {
        distance_m: best.0,
        closest: best.1,
    })
}

/// Whether the IK error `e` (3 or 6 rows) is within `opts`' tolerances.
pub fn reached(e: &DVector<f64>, opts: &IkOptions) -> bool {
    e.rows(0, 3).norm() <= opts.tolerance_m
        && (e.len() < 6 || e.rows(3, 3).norm() <= opts.tolerance_rad)
}

/// How far from singular the controlled frame's motion is at `q`: the
/// smallest singular value of the Jacobian of the moving `joints` over its
/// largest, 1 when well conditioned, 0 at a singularity. Rows are the
/// position (m) and, for `pose`, the rotation times `reach` (m), so that both
/// weigh alike; the columns of prismatic joints (m per m) are multiplied by
/// the reach, so that they weigh like revolute ones (m per rad).
pub fn conditioning(
    model: &KinematicModel,
    marker: &Isometry3<f64>,
    q: &[f64],
    joints: &[usize],
    pose: bool,
    reach: f64,
) -> f64 {
    let mut ws = Workspace::new(model);
    let mut jac = DMatrix::zeros(6, model.dof());
    joint_jacobian(model, q, &marker.translation.vector, &mut ws, &mut jac);
    let rows = if pose { 6 } else { 3 };
    let j = DMatrix::from_fn(rows, joints.len(), |r, c| {
        let k = joints[c];
        let row = if r >= 3 { reach } else { 1.0 };
        let col = match model.rows[k].kind {
            robocal_model::JointKind::Revolute => 1.0,
            robocal_model::JointKind::Prismatic => reach,
        };
        jac[(r, k)] * row * col
    });
    let sv = j.singular_values();
    let (lo, hi) = sv.iter().fold((f64::INFINITY, 0.0_f64), |(lo, hi), &v| {
        (lo.min(v), hi.max(v))
    });
    if hi > 0.0 && sv.len() >= rows {
        lo / hi
    } else {
        0.0
    }
}

/// Whether any of `joints` sits on one of its limits at `q` (within 1e-12).
pub fn at_limit(model: &KinematicModel, q: &[f64], joints: &[usize]) -> bool {
    joints.iter().any(|&k| {
        let r = &model.rows[k];
        r.lower.is_some_and(|lo| q[k] <= lo + 1e-12) || r.upper.is_some_and(|hi| q[k] >= hi - 1e-12)
    })
}

/// The outcome of compensating one target.
#[derive(Clone, Debug, PartialEq)]
pub struct Compensation {
    /// The target.
    pub target: Target,
    /// Joint values of the nominal model's IK solution.
    pub q_nominal: Vec<f64>,
    /// Corrected joint values.
    pub q_corrected: Vec<f64>,
    /// Remaining position error (m) of the identified model at `q_corrected`.
    pub residual_m: f64,
}

impl Compensation {
    /// Correction of every joint (rad, m): corrected − nominal.
    pub fn correction(&self) -> Vec<f64> {
        self.q_corrected
            .iter()
            .zip(&self.q_nominal)
            .map(|(c, n)| c - n)
            .collect()
    }
}

/// Joint values an IK starts from without a seed: 0, or the value nearest
/// 0 within the limits (mid-range when both exist and exclude 0).
pub fn default_start(model: &KinematicModel) -> Vec<f64> {
    model
        .rows
        .iter()
        .map(|r| match (r.lower, r.upper) {
            (Some(lo), Some(hi)) if lo <= 0.0 && hi >= 0.0 => 0.0,
            (Some(lo), Some(hi)) => 0.5 * (lo + hi),
            (Some(lo), None) => lo.max(0.0),
            (None, Some(hi)) => hi.min(0.0),
            (None, None) => 0.0,
        })
        .collect()
}

/// Nominal IK for `target` (in the target frame), then correction of
/// `joints` on the identified model until it reaches the target.
pub fn compensate(
    nominal: &Placement<'_>,
    identified: &Placement<'_>,
    target: &Target,
    joints: &[usize],
    opts: &IkOptions,
) -> Result<Compensation, IkError> {
    let start = default_start(nominal.model);
    let in_nominal = target.seen_from(&nominal.base.inverse());
    let q_nominal = inverse_kinematics(nominal.model, &nominal.marker, &in_nominal, &start, opts)?;
    let in_identified = target.seen_from(&identified.base.inverse());
    let (q_corrected, e) = solve_from(
        identified.model,
        &identified.marker,
        &in_identified,
        &q_nominal,
        joints,
        opts,
    );
    Ok(Compensation {
        target: *target,
        q_nominal,
        q_corrected,
        residual_m: e.rows(0, 3).norm(),
    })
}

/// The error at `q` of the robot `placement` with respect to `target`, in
/// the target frame.
pub fn target_error(placement: &Placement<'_>, target: &Target, q: &[f64]) -> PoseError {
    let mut ws = Workspace::new(placement.model);
    let frame = placement.pose(q, &mut ws);
    let dp = (target.position() - (frame * Point3::origin()).coords).norm();
    let dr = match target {
        Target::Position(_) => 0.0,
        Target::Pose(t) => robocal_model::frame::rotation_distance(&t.rotation, &frame.rotation),
    };
    PoseError {
        position_m: dp,
        orientation_rad: dr,
    }
}

/// A pose target from a position (m) and URDF-style rpy (rad).
pub fn pose_target(position: Vector3<f64>, rpy: [f64; 3]) -> Target {
    Target::Pose(Isometry3::from_parts(
        position.into(),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use robocal_model::{reference, Param, RowParam};

    fn at(model: &KinematicModel, q: &[f64], marker: &Isometry3<f64>) -> Isometry3<f64> {
        let mut ws = Workspace::new(model);
        tip_pose(model, q, &mut ws) * marker
    }

    /// IK of a pose that forward kinematics made reaches it (a second
    /// formula: FK at the solution), from the default start.
    #[test]
    fn inverse_kinematics_reaches_what_forward_kinematics_made() {
        let model = reference::puma560();
        let marker = Isometry3::translation(0.0, 0.0, 0.05);
        let q = [0.3, -0.5, 0.4, 0.2, -0.7, 0.1];
        let goal = at(&model, &q, &marker);
        let opts = IkOptions::default();
        for target in [
            Target::Position(goal.translation.vector),
            Target::Pose(goal),
        ] {
            let solution =
                inverse_kinematics(&model, &marker, &target, &default_start(&model), &opts)
                    .unwrap();
            let reached_frame = at(&model, &solution, &marker);
            let placement = Placement {
                model: &model,
                base: Isometry3::identity(),
                marker,
            };
            let e = target_error(&placement, &target, &solution);
            assert!(e.position_m < 1e-9, "{e:?}");
            assert!((reached_frame.translation.vector - goal.translation.vector).norm() < 1e-9);
            if matches!(target, Target::Pose(_)) {
                assert!(e.orientation_rad < 1e-9, "{e:?}");
            }
        }
    }

    /// Compensation moves the joints so that the identified model reaches
    /// the target the nominal model was aimed at, moving only the joints
    /// allowed; the correction is small for a small deviation.
    #[test]
    fn compensation_reaches_the_target_on_the_identified_model() {
        let nominal = reference::puma560();
        let mut identified = nominal.clone();
        identified.set(Param::Row(1, RowParam::Theta), 2e-3);
        identified.set(
            Param::Row(2, RowParam::A),
            nominal.get(Param::Row(2, RowParam::A)) + 1e-3,
        );
        let marker = Isometry3::identity();
        let goal = at(&nominal, &[0.2, -0.6, 0.5, 0.3, 0.6, -0.2], &marker);
        let target = Target::Position(goal.translation.vector);
        let place = |m| Placement {
            model: m,
            base: Isometry3::identity(),
            marker,
        };
        let joints = [0, 1, 2];
        let c = compensate(
            &place(&nominal),
            &place(&identified),
            &target,
            &joints,
            &IkOptions::default(),
        )
        .unwrap();
        assert!(c.residual_m < 1e-9, "{}", c.residual_m);
        let e = target_error(&place(&identified), &target, &c.q_corrected);
        assert!(e.position_m < 1e-9);
        let d = c.correction();
        assert!(d[3..].iter().all(|&v| v == 0.0), "the wrist stays: {d:?}");
        assert!(d.iter().all(|v| v.abs() < 0.01), "{d:?}");
        // Without correction the identified model misses by about the
        // deviations' effect: millimetres.
        let before = target_error(&place(&identified), &target, &c.q_nominal);
        assert!(before.position_m > 5e-4, "{before:?}");
    }

    /// The PUMA's wrist is singular with joint 5 at 0 (axes 4 and 6
    /// aligned): the pose Jacobian loses rank there and not elsewhere; the
    /// limits are found where they are.
    #[test]
    fn conditioning_sees_the_wrist_singularity_and_limits_are_found() {
        let model = reference::puma560();
        let all: Vec<usize> = (0..6).collect();
        let marker = Isometry3::identity();
        let singular = conditioning(
            &model,
            &marker,
            &[0.1, -0.4, 0.3, 0.2, 0.0, 0.1],
            &all,
            true,
            1.0,
        );
        let regular = conditioning(
            &model,
            &marker,
            &[0.1, -0.4, 0.3, 0.2, 0.8, 0.1],
            &all,
            true,
            1.0,
        );
        assert!(singular < 1e-9, "{singular}");
        assert!(regular > 1e-3, "{regular}");
        let mut limited = model.clone();
        limited.rows[2].lower = Some(-1.0);
        limited.rows[2].upper = Some(1.5);
        let mut q = vec![0.0; 6];
        assert!(!at_limit(&limited, &q, &all));
        q[2] = 1.5;
        assert!(at_limit(&limited, &q, &all));
        assert!(!at_limit(&limited, &q, &[0, 1]));
        q[2] = -1.0;
        assert!(at_limit(&limited, &q, &[2]));
        let e = PoseError {
            position_m: 3.0,
            orientation_rad: 4.0,
        };
        assert_eq!(e.combined(), 5.0);
    }
}
