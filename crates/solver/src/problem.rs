//! The identification problem: the unknowns, weighted residuals and their
//! Jacobian.
//!
//! Unknowns are kinematic parameters of the model, the six coordinates of
//! the measurement frame, and each marker's offset (3, or 6 for pose data).
//! Frame and marker rotations are updated on the manifold: a step δr
//! left-multiplies the rotation by exp(δr), about the measurement frame's
//! axes (frame) or the tip link's axes (marker), so no Euler-angle
//! singularity exists; the frame's translation adds in the measurement
//! frame, a marker's in the tip link frame. Rotations turn about the frame's
//! (or marker's) own origin, so translation and rotation are independent
//! coordinates: freezing one never lets a step of the other move it. Their ids: `frame.x|y|z|rx|ry|rz`,
//! `marker<k>.x|y|z|rx|ry|rz` (k from 1).
//!
//! For marker reading k with predicted pose (p_k, R_k) in the measurement
//! frame, weighted by the instrument σ and a robust weight w of its pose:
//!
//! ```text
//! e_k = √w · [ (p_meas − p_k) / σ_p ;  log(R_meas · R_kᵀ) / σ_r ]    (pose rows only for pose data)
//! J_k = √w · [  ∂p_k/∂ζ / σ_p       ;  ω_k(ζ) / σ_r           ]
//! ```
//!
//! so that e(ζ + δ) ≈ e(ζ) − J δ (paper eq. 7), and a Gauss–Newton step
//! solves J δ ≈ e in the least-squares sense (eq. 9).

use nalgebra::{DMatrix, DVector, Isometry3, Point3, UnitQuaternion, Vector3};
use robocal_model::{parameter_jacobian, FrameCoord, KinematicModel, Param, Workspace};

use crate::measurement::{predict, Frames, MeasurementKind, MeasurementSetup, Observation};

/// What to identify: the starting point (nominal model, starting frames),
/// the unknowns, and how measurements are weighted.
#[derive(Clone, Debug)]
pub struct Problem {
    /// Nominal model and starting frames.
    pub start: Estimate,
    /// The unknowns, in report order.
    pub unknowns: Vec<Unknown>,
    /// Measurement kind and noise.
    pub setup: MeasurementSetup,
}

/// One unknown of the identification.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Unknown {
    /// A kinematic parameter of the model.
    Model(Param),
    /// A coordinate of the measurement frame (base link pose in it).
    Frame(FrameCoord),
    /// A coordinate of marker k's offset on the tip link (0-based k).
    Marker(usize, FrameCoord),
}

impl Unknown {
    /// Whether the unknown is an angle (rad) rather than a length (m).
    pub fn is_angle(self) -> bool {
        match self {
            Unknown::Model(p) => p.is_angle(),
            Unknown::Frame(c) | Unknown::Marker(_, c) => c.is_angle(),
        }
    }

    /// The stable id (`joint_2.theta`, `frame.rx`, `marker1.x`).
    pub fn id(self, model: &KinematicModel) -> String {
        match self {
            Unknown::Model(p) => model.param_id(p),
            Unknown::Frame(c) => format!("frame.{}", c.as_str()),
            Unknown::Marker(k, c) => format!("marker{}.{}", k + 1, c.as_str()),
        }
    }
}

/// A point in the unknowns' space: the model and the frames.
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    /// The kinematic model.
    pub model: KinematicModel,
    /// Measurement frame and markers.
    pub frames: Frames,
}

fn rotation_vector(r: &UnitQuaternion<f64>) -> Vector3<f64> {
    r.scaled_axis()
}

impl Estimate {
    /// The estimate after step `step` (m, rad) of `unknowns`.
    pub fn apply(&self, unknowns: &[Unknown], step: &[f64]) -> Estimate {
        let mut out = self.clone();
        let mut frame_t = Vector3::zeros();
        let mut frame_r = Vector3::zeros();
        let mut marker_t = vec![Vector3::zeros(); out.frames.markers.len()];
        let mut marker_r = vec![Vector3::zeros(); out.frames.markers.len()];
        for (&u, &d) in unknowns.iter().zip(step) {
            if d == 0.0 {
                continue;
            }
            match u {
                Unknown::Model(p) => out.model.set(p, self.model.get(p) + d),
                Unknown::Frame(c) => slot(&mut frame_t, &mut frame_r, c, d),
                Unknown::Marker(k, c) => {
                    if k < marker_t.len() {
                        slot(&mut marker_t[k], &mut marker_r[k], c, d);
                    }
                }
            }
        }
        // Translation and rotation are separate coordinates: the rotation turns
        // about the frame's own origin, so it never moves the translation.
        let f = &mut out.frames.measurement_from_base;
        f.translation.vector += frame_t;
        f.rotation = UnitQuaternion::from_scaled_axis(frame_r) * f.rotation;
        for (k, m) in out.frames.markers.iter_mut().enumerate() {
            m.translation.vector += marker_t[k];
            m.rotation = UnitQuaternion::from_scaled_axis(marker_r[k]) * m.rotation;
        }
        out
    }

    /// The value of an unknown relative to `start`: model parameters and
    /// translations as they are (m, rad); rotations as the rotation vector
    /// (rad) taking the start rotation to the current one.
    pub fn value(&self, u: Unknown, start: &Frames) -> f64 {
        match u {
            Unknown::Model(p) => self.model.get(p),
            Unknown::Frame(c) => coord(
                &self.frames.measurement_from_base,
                &start.measurement_from_base,
                c,
            ),
            Unknown::Marker(k, c) => match (self.frames.markers.get(k), start.markers.get(k)) {
                (Some(m), Some(s)) => coord(m, s, c),
                _ => 0.0,
            },
        }
    }

    /// Puts an unknown back to its value in `start`.
    pub fn reset(&mut self, u: Unknown, start: &Estimate) {
        match u {
            Unknown::Model(p) => self.model.set(p, start.model.get(p)),
            Unknown::Frame(c) => reset_coord(
                &mut self.frames.measurement_from_base,
                &start.frames.measurement_from_base,
                c,
            ),
            Unknown::Marker(k, c) => {
                if let (Some(m), Some(s)) =
                    (self.frames.markers.get_mut(k), start.frames.markers.get(k))
                {
                    reset_coord(m, s, c);
                }
            }
        }
    }
}

fn slot(t: &mut Vector3<f64>, r: &mut Vector3<f64>, c: FrameCoord, d: f64) {
    match c {
        FrameCoord::X => t.x += d,
        FrameCoord::Y => t.y += d,
        FrameCoord::Z => t.z += d,
        FrameCoord::Rx => r.x += d,
        FrameCoord::Ry => r.y += d,
        FrameCoord::Rz => r.z += d,
    }
}

fn coord(now: &Isometry3<f64>, start: &Isometry3<f64>, c: FrameCoord) -> f64 {
    let t = now.translation.vector;
    let r = rotation_vector(&(now.rotation * start.rotation.inverse()));
    match c {
        FrameCoord::X => t.x,
        FrameCoord::Y => t.y,
        FrameCoord::Z => t.z,
        FrameCoord::Rx => r.x,
        FrameCoord::Ry => r.y,
        FrameCoord::Rz => r.z,
    }
}

fn reset_coord(now: &mut Isometry3<f64>, start: &Isometry3<f64>, c: FrameCoord) {
    match c {
        FrameCoord::X => now.translation.vector.x = start.translation.vector.x,
        FrameCoord::Y => now.translation.vector.y = start.translation.vector.y,
        FrameCoord::Z => now.translation.vector.z = start.translation.vector.z,
        _ => {
            let mut r = rotation_vector(&(now.rotation * start.rotation.inverse()));
            match c {
                FrameCoord::Rx => r.x = 0.0,
                FrameCoord::Ry => r.y = 0.0,
                _ => r.z = 0.0,
            }
            now.rotation = UnitQuaternion::from_scaled_axis(r) * start.rotation;
        }
    }
}

/// Weighted residuals and Jacobian at one point.
#[derive(Clone, Debug)]
pub struct Linearization {
    /// Weighted residuals (dimensionless).
    pub residuals: DVector<f64>,
    /// Weighted Jacobian, rows × unknowns.
    pub jacobian: DMatrix<f64>,
}

/// Number of residual rows of `observations`.
pub fn rows(setup: &MeasurementSetup, observations: &[Observation]) -> usize {
    setup.kind.equations() * observations.iter().map(|o| o.readings.len()).sum::<usize>()
}

fn reading_residual(
    setup: &MeasurementSetup,
    position: &Vector3<f64>,
    orientation: &Option<UnitQuaternion<f64>>,
    pose: &Isometry3<f64>,
    scale: f64,
    out: &mut [f64],
) {
    let p = (pose * Point3::origin()).coords;
    let dp = (position - p) * (scale / setup.noise.position_m);
    out[..3].copy_from_slice(dp.as_slice());
    if setup.kind == MeasurementKind::Pose {
        let dr = match orientation {
            Some(r) => {
                (r * pose.rotation.inverse()).scaled_axis() * (scale / setup.noise.orientation_rad)
            }
            None => Vector3::zeros(),
        };
        out[3..6].copy_from_slice(dr.as_slice());
    }
}

/// Weighted residuals only (no Jacobian). `weights` are per observation.
pub fn residuals(
    estimate: &Estimate,
    setup: &MeasurementSetup,
    observations: &[Observation],
    weights: Option<&[f64]>,
) -> DVector<f64> {
    let d = setup.kind.equations();
    let mut ws = Workspace::new(&estimate.model);
    let mut e = DVector::zeros(rows(setup, observations));
    let mut row = 0;
    for (i, o) in observations.iter().enumerate() {
        let scale = weights.map_or(1.0, |w| w[i].sqrt());
        for r in &o.readings {
            let pose = predict(&estimate.model, &estimate.frames, r.marker, &o.q, &mut ws);
            reading_residual(
                setup,
                &r.position,
                &r.orientation,
                &pose,
                scale,
                &mut e.as_mut_slice()[row..row + d],
            );
            row += d;
        }
    }
    e
}

/// Weighted residuals and Jacobian w.r.t. `unknowns` (columns in that order).
pub fn linearize(
    estimate: &Estimate,
    setup: &MeasurementSetup,
    observations: &[Observation],
    unknowns: &[Unknown],
    weights: Option<&[f64]>,
) -> Linearization {
    let d = setup.kind.equations();
    let model = &estimate.model;
    let frames = &estimate.frames;
    let m = rows(setup, observations);
    let mut ws = Workspace::new(model);
    let mut full = DMatrix::zeros(6, model.n_params());
    let model_cols: Vec<Option<usize>> = unknowns
        .iter()
        .map(|u| match u {
            Unknown::Model(p) => model.param_index(*p),
            _ => None,
        })
        .collect();
    let mut e = DVector::zeros(m);
    let mut jac = DMatrix::zeros(m, unknowns.len());
    let w_rot = frames.measurement_from_base.rotation;
    let frame_origin = frames.measurement_from_base.translation.vector;
    let (sp, sr) = (
        1.0 / setup.noise.position_m,
        1.0 / setup.noise.orientation_rad,
    );
    let mut row = 0;
    for (i, o) in observations.iter().enumerate() {
        let scale = weights.map_or(1.0, |w| w[i].sqrt());
        for r in &o.readings {
            let marker = frames.markers[r.marker];
            // The marker is rigid on the tip link: its origin moves like that
            // point, its frame turns with the tip.
            parameter_jacobian(model, &o.q, &marker.translation.vector, &mut ws, &mut full);
            let tip = robocal_model::tip_pose(model, &o.q, &mut ws);
            let pose = frames.measurement_from_base * tip * marker;
            reading_residual(
                setup,
                &r.position,
                &r.orientation,
                &pose,
                scale,
                &mut e.as_mut_slice()[row..row + d],
            );
            let p_meas = pose.translation.vector;
            let tip_rot = w_rot * tip.rotation;
            for (c, u) in unknowns.iter().enumerate() {
                let (lin, ang) = match *u {
                    Unknown::Model(_) => match model_cols[c] {
                        Some(col) => (
                            w_rot * Vector3::new(full[(0, col)], full[(1, col)], full[(2, col)]),
                            w_rot * Vector3::new(full[(3, col)], full[(4, col)], full[(5, col)]),
                        ),
                        None => (Vector3::zeros(), Vector3::zeros()),
                    },
                    Unknown::Frame(fc) => {
                        let e_k = axis(fc);
                        if fc.is_angle() {
                            (e_k.cross(&(p_meas - frame_origin)), e_k)
                        } else {
                            (e_k, Vector3::zeros())
                        }
                    }
                    Unknown::Marker(k, fc) if k == r.marker => {
                        let dir = tip_rot * axis(fc);
                        if fc.is_angle() {
                            (Vector3::zeros(), dir)
                        } else {
                            (dir, Vector3::zeros())
                        }
                    }
                    Unknown::Marker(..) => (Vector3::zeros(), Vector3::zeros()),
                };
                for k in 0..3 {
                    jac[(row + k, c)] = lin[k] * sp * scale;
                }
                if d == 6 {
                    for k in 0..3 {
                        jac[(row + 3 + k, c)] = ang[k] * sr * scale;
                    }
                }
            }
            row += d;
        }
    }
    Linearization {
        residuals: e,
        jacobian: jac,
    }
}

fn axis(c: FrameCoord) -> Vector3<f64> {
    match c {
        FrameCoord::X | FrameCoord::Rx => Vector3::x(),
        FrameCoord::Y | FrameCoord::Ry => Vector3::y(),
        FrameCoord::Z | FrameCoord::Rz => Vector3::z(),
    }
}
