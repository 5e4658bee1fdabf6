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

use std::ops::Range;

use faer::Mat;
use nalgebra::{DMatrix, DVector, Isometry3, Point3, UnitQuaternion, Vector3};
use rayon::prelude::*;
use robocal_model::{parameter_jacobian, FrameCoord, KinematicModel, Param, Workspace};

use crate::linalg::r_factor_in_place;

use crate::measurement::{
    par_chunks, predict, Frames, MeasurementKind, MeasurementSetup, Observation,
};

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

/// The unit of an unknown's value.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
pub enum Unit {
    /// Metres.
    #[serde(rename = "m")]
    Metre,
    /// Radians.
    #[serde(rename = "rad")]
    Radian,
}

impl Unit {
    /// `m` or `rad`.
    pub fn as_str(self) -> &'static str {
        match self {
            Unit::Metre => "m",
            Unit::Radian => "rad",
        }
    }
}

impl Unknown {
    /// Its unit: rad for an angle, m for a length.
    pub fn unit(self) -> Unit {
        if self.is_angle() {
            Unit::Radian
        } else {
            Unit::Metre
        }
    }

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

    /// The unknown with this id (the inverse of [`Unknown::id`]).
    pub fn from_id(id: &str, model: &KinematicModel) -> Result<Unknown, UnknownId> {
        let coord = |name: &str| {
            FrameCoord::ALL
                .iter()
                .copied()
                .find(|c| c.as_str() == name)
                .ok_or_else(|| UnknownId::Coordinate { id: id.to_string() })
        };
        if let Some(c) = id.strip_prefix("frame.") {
            return Ok(Unknown::Frame(coord(c)?));
        }
        if let Some((k, c)) = id
            .strip_prefix("marker")
            .and_then(|rest| rest.split_once('.'))
            .and_then(|(k, c)| Some((k.parse::<usize>().ok().filter(|&k| k >= 1)?, c)))
        {
            return Ok(Unknown::Marker(k - 1, coord(c)?));
        }
        Ok(Unknown::Model(model.param_by_id(id)?))
    }
}

/// An id that names no unknown of a model.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum UnknownId {
    /// A frame or marker id with a coordinate that is none of the six.
    #[error("'{id}': a frame has coordinates x, y, z, rx, ry, rz")]
    Coordinate {
        /// The id as given.
        id: String,
    },
    /// An id that is no parameter of the model.
    #[error(transparent)]
    Param(#[from] robocal_model::UnknownParam),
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

/// Number of equations of `observations`: 3 a reading, and 3 more a pose
/// reading with an orientation (a pose reading without one has 3 rows of
/// zeros in its place, [`rows`], which are no equations).
pub fn equations(setup: &MeasurementSetup, observations: &[Observation]) -> usize {
    let readings = observations.iter().flat_map(|o| &o.readings);
    match setup.kind {
        MeasurementKind::Position => 3 * readings.count(),
        MeasurementKind::Pose => readings
            .map(|r| if r.orientation.is_some() { 6 } else { 3 })
            .sum(),
    }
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
    let (model, frames) = (&estimate.model, &estimate.frames);
    let e = par_chunks(observations, |first, chunk| {
        let mut ws = Workspace::new(model);
        let mut e = vec![0.0; rows(setup, chunk)];
        let mut row = 0;
        for (i, o) in chunk.iter().enumerate() {
            let scale = weights.map_or(1.0, |w| w[first + i].sqrt());
            for r in &o.readings {
                // The linearisation's own formula, so that a step's trial
                // cost and the cost it is compared with differ by the step
                // alone, not by rounding.
                let pose = predict(model, frames, r.marker, &o.q, &mut ws);
                let out = &mut e[row..row + d];
                reading_residual(setup, &r.position, &r.orientation, &pose, scale, out);
                row += d;
            }
        }
        e
    });
    DVector::from_vec(e)
}

/// Weighted residuals and Jacobian w.r.t. `unknowns` (columns in that
/// order), all rows at once: for tests and small data. Identification
/// streams the rows instead ([`reduce`]), so that its memory does not grow
/// with the data's rows times the unknowns.
pub fn linearize(
    estimate: &Estimate,
    setup: &MeasurementSetup,
    observations: &[Observation],
    unknowns: &[Unknown],
    weights: Option<&[f64]>,
) -> Linearization {
    let m = rows(setup, observations);
    let p = unknowns.len();
    let mut e = DVector::zeros(m);
    let mut jac = DMatrix::zeros(m, p);
    Linearizer::new(estimate, setup, unknowns).fill(observations, weights, |i, j, v| {
        if j < p {
            jac[(i, j)] = v;
        } else {
            e[i] = v;
        }
    });
    Linearization {
        residuals: e,
        jacobian: jac,
    }
}

/// Everything constant over the rows of one linearisation.
pub(crate) struct Linearizer<'a> {
    estimate: &'a Estimate,
    setup: &'a MeasurementSetup,
    unknowns: &'a [Unknown],
    /// Each unknown's column in the model's parameter Jacobian, if a model parameter.
    model_cols: Vec<Option<usize>>,
    /// Whether any unknown is a model parameter.
    any_model: bool,
}

impl<'a> Linearizer<'a> {
    pub(crate) fn new(
        estimate: &'a Estimate,
        setup: &'a MeasurementSetup,
        unknowns: &'a [Unknown],
    ) -> Linearizer<'a> {
        let model_cols: Vec<Option<usize>> = unknowns
            .iter()
            .map(|u| match u {
                Unknown::Model(p) => estimate.model.param_index(*p),
                _ => None,
            })
            .collect();
        Linearizer {
            estimate,
            setup,
            unknowns,
            any_model: model_cols.iter().any(Option::is_some),
            model_cols,
        }
    }

    /// Calls `put(row, column, value)` for every entry of the weighted
    /// Jacobian of `observations` (columns 0..p, in `unknowns` order) and of
    /// their weighted residuals (column p); rows count from 0 at the first
    /// observation, `weights` are theirs.
    pub(crate) fn fill(
        &self,
        observations: &[Observation],
        weights: Option<&[f64]>,
        mut put: impl FnMut(usize, usize, f64),
    ) {
        let (setup, model, frames) = (self.setup, &self.estimate.model, &self.estimate.frames);
        let d = setup.kind.equations();
        let p = self.unknowns.len();
        let mut ws = Workspace::new(model);
        let mut full = DMatrix::zeros(6, model.n_params());
        let mut e = [0.0; 6];
        let w_rot = frames.measurement_from_base.rotation;
        let w_mat = w_rot.to_rotation_matrix().into_inner();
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
                // The model's columns only when a model parameter is unknown.
                let tip = if self.any_model {
                    parameter_jacobian(model, &o.q, &marker.translation.vector, &mut ws, &mut full)
                } else {
                    robocal_model::tip_pose(model, &o.q, &mut ws)
                };
                let pose = frames.measurement_from_base * tip * marker;
                reading_residual(
                    setup,
                    &r.position,
                    &r.orientation,
                    &pose,
                    scale,
                    &mut e[..d],
                );
                for (k, &v) in e[..d].iter().enumerate() {
                    put(row + k, p, v);
                }
                let p_meas = pose.translation.vector;
                let tip_rot = (w_rot * tip.rotation).to_rotation_matrix().into_inner();
                for (c, u) in self.unknowns.iter().enumerate() {
                    let (lin, ang) = match *u {
                        Unknown::Model(_) => match self.model_cols[c] {
                            Some(col) => {
                                let v = |r: usize| {
                                    w_mat
                                        * Vector3::new(
                                            full[(r, col)],
                                            full[(r + 1, col)],
                                            full[(r + 2, col)],
                                        )
                                };
                                (v(0), if d == 6 { v(3) } else { Vector3::zeros() })
                            }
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
                        put(row + k, c, lin[k] * sp * scale);
                    }
                    if d == 6 {
                        for k in 0..3 {
                            put(row + 3 + k, c, ang[k] * sr * scale);
                        }
                    }
                }
                row += d;
            }
        }
    }
}

/// Rows of a block of the streamed linearisation: the rows are written into
/// a block of about this many and reduced by QR before the next block, so a
/// linearisation holds a few MB whatever the data (4 096 rows of 46 columns
/// are 1.5 MB). Measured (BENCHMARKS.md): faer reduces 300 000 rows of 47
/// columns in 0.14 s in blocks of 4 096, 0.30 s in blocks of 2 048, 0.16 s
/// in blocks of 8 192.
pub const BLOCK_ROWS: usize = 4096;

/// Blocks reduced one after the other by one thread: the unit of parallel
/// work. Fixed, so the order of every floating-point operation depends only
/// on the data, never on the number of threads.
pub(crate) const CHUNK_BLOCKS: usize = 4;

/// Consecutive ranges of observations of about [`BLOCK_ROWS`] rows each
/// (at least one observation each).
pub(crate) fn blocks(setup: &MeasurementSetup, observations: &[Observation]) -> Vec<Range<usize>> {
    let d = setup.kind.equations();
    let mut out = Vec::new();
    let (mut start, mut rows) = (0, 0);
    for (i, o) in observations.iter().enumerate() {
        rows += d * o.readings.len();
        if rows >= BLOCK_ROWS {
            out.push(start..i + 1);
            (start, rows) = (i + 1, 0);
        }
    }
    if start < observations.len() {
        out.push(start..observations.len());
    }
    out
}

/// A linearisation reduced to the triangular factor of `[J | e]`.
///
/// With `[J | e] = Q·R̃`, R̃ upper triangular (k × (p+1), k = min(m, p+1)),
/// every inner product of the columns of J and e is one of the columns of
/// R̃: ‖J·y − e‖ = ‖R̃·[y; −1]‖ for every y. So the rank analysis, the
/// Gauss–Newton and Levenberg–Marquardt steps on any subset of columns,
/// the covariance and the projections of model selection, done on
/// `jacobian()` and `rhs()` in place of J and e, give what they would on
/// the m rows, in O(p²) memory. R̃ is accumulated block of rows by block of
/// rows (R̃ of [R̃_prev; next block]), in parallel over chunks of blocks.
#[derive(Clone, Debug)]
pub struct Reduced {
    /// R̃, k × (p+1).
    r: DMatrix<f64>,
    /// The weighted residuals e, m rows.
    pub residuals: DVector<f64>,
}

impl Reduced {
    /// The first p columns of R̃: stands for J.
    pub fn jacobian(&self) -> DMatrix<f64> {
        self.r.columns(0, self.r.ncols() - 1).into_owned()
    }

    /// The last column of R̃: stands for e.
    pub fn rhs(&self) -> DVector<f64> {
        self.r.column(self.r.ncols() - 1).into_owned()
    }

    /// The reduction of two linearisations of the same rows, each zero
    /// where the other is not (the position and the orientation rows of
    /// one campaign), `b`'s rows divided by `factor`: R̃ of [R̃_a; R̃_b/factor],
    /// residuals e_a + e_b/factor.
    pub fn merged(a: &Reduced, b: &Reduced, factor: f64) -> Reduced {
        let cols = a.r.ncols();
        let stacked = DMatrix::from_fn(a.r.nrows() + b.r.nrows(), cols, |i, j| {
            if i < a.r.nrows() {
                a.r[(i, j)]
            } else {
                b.r[(i - a.r.nrows(), j)] / factor
            }
        });
        Reduced {
            r: crate::linalg::r_factor(&stacked),
            residuals: &a.residuals + &b.residuals / factor,
        }
    }
}

/// [`linearize`] reduced by QR as it goes: see [`Reduced`].
pub fn reduce(
    estimate: &Estimate,
    setup: &MeasurementSetup,
    observations: &[Observation],
    unknowns: &[Unknown],
    weights: Option<&[f64]>,
) -> Reduced {
    let lin = Linearizer::new(estimate, setup, unknowns);
    let cols = unknowns.len() + 1;
    let blocks = blocks(setup, observations);
    let chunk = |ranges: &[Range<usize>]| {
        let mut r = Mat::<f64>::zeros(0, cols);
        let mut e = Vec::new();
        for range in ranges {
            let obs = &observations[range.clone()];
            let top = r.nrows();
            let mut a = Mat::<f64>::zeros(top + rows(setup, obs), cols);
            a.submatrix_mut(0, 0, top, cols).copy_from(&r);
            lin.fill(obs, weights.map(|w| &w[range.clone()]), |i, j, v| {
                a[(top + i, j)] = v;
            });
            e.extend_from_slice(&a.col_as_slice(cols - 1)[top..]);
            r = r_factor_in_place(a);
        }
        (r, e)
    };
    let parts: Vec<(Mat<f64>, Vec<f64>)> = if blocks.len() <= CHUNK_BLOCKS {
        // One chunk: no task for the thread pool.
        vec![chunk(&blocks)]
    } else {
        blocks.par_chunks(CHUNK_BLOCKS).map(chunk).collect()
    };
    let mut r = Mat::<f64>::zeros(0, cols);
    let mut e = Vec::with_capacity(rows(setup, observations));
    for (part_r, part_e) in parts {
        let mut a = Mat::<f64>::zeros(r.nrows() + part_r.nrows(), cols);
        a.submatrix_mut(0, 0, r.nrows(), cols).copy_from(&r);
        a.submatrix_mut(r.nrows(), 0, part_r.nrows(), cols)
            .copy_from(&part_r);
        r = r_factor_in_place(a);
        e.extend(part_e);
    }
    Reduced {
        r: DMatrix::from_fn(r.nrows(), cols, |i, j| r[(i, j)]),
        residuals: DVector::from_vec(e),
    }
}

fn axis(c: FrameCoord) -> Vector3<f64> {
    match c {
        FrameCoord::X | FrameCoord::Rx => Vector3::x(),
        FrameCoord::Y | FrameCoord::Ry => Vector3::y(),
        FrameCoord::Z | FrameCoord::Rz => Vector3::z(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measurement::Noise;
    use crate::simulate::{simulate, SimulationSpec};
    use robocal_model::{reference, RowParam};

    #[test]
    fn every_unknown_reads_back_from_its_id() {
        let model = reference::puma560();
        let mut all: Vec<Unknown> = model.parameters().into_iter().map(Unknown::Model).collect();
        for c in FrameCoord::ALL {
            all.push(Unknown::Frame(c));
            all.push(Unknown::Marker(0, c));
            all.push(Unknown::Marker(11, c));
        }
        for u in all {
            assert_eq!(Unknown::from_id(&u.id(&model), &model), Ok(u));
        }
        for bad in ["frame.q", "marker0.x", "markerx.y", "joint_9.a", "nothing"] {
            assert!(Unknown::from_id(bad, &model).is_err(), "{bad}");
        }
    }

    /// The reduced problem against the m rows it stands for (a second
    /// formula: the Gram matrix and the least-squares solution of the full
    /// Jacobian), over several blocks and chunks, for position and pose data.
    #[test]
    fn the_reduced_problem_keeps_every_inner_product_of_the_rows() {
        for kind in [MeasurementKind::Position, MeasurementKind::Pose] {
            let nominal = reference::puma560();
            let setup = MeasurementSetup {
                kind,
                noise: Noise {
                    position_m: 1e-4,
                    orientation_rad: 1e-3,
                },
            };
            let frames = Frames::single_point(Vector3::new(0.05, 0.0, 0.1));
            let spec = SimulationSpec {
                deviations: vec![(Param::Row(1, RowParam::A), 1e-3)],
                random: None,
                seed: 3,
                noise_seed: None,
                batches: 1,
                // 6 000 rows of pose data: two blocks of one chunk; 3 000
                // rows of positions: one block.
                poses_per_batch: 1000 * 6 / kind.equations() * 2,
                validation_poses: 1,
                outliers: None,
                configurations: Vec::new(),
            };
            let sim = simulate(&nominal, &frames, &setup, &spec);
            let data = &sim.batches[0];
            let estimate = Estimate {
                model: nominal.clone(),
                frames,
            };
            let mut unknowns: Vec<Unknown> = (0..6)
                .flat_map(|i| {
                    [RowParam::Theta, RowParam::A].map(|p| Unknown::Model(Param::Row(i, p)))
                })
                .collect();
            // (Not the frame's rz nor the marker's x: they trade exactly
            // with joint 1's θ and joint 6's a.)
            unknowns.push(Unknown::Frame(FrameCoord::Z));
            unknowns.push(Unknown::Marker(0, FrameCoord::Z));
            let weights: Vec<f64> = (0..data.len())
                .map(|i| 0.5 + (i % 7) as f64 / 7.0)
                .collect();
            let full = linearize(&estimate, &setup, data, &unknowns, Some(&weights));
            let red = reduce(&estimate, &setup, data, &unknowns, Some(&weights));
            assert_eq!(
                red.residuals, full.residuals,
                "the same residuals, row by row"
            );
            let (j, e) = (red.jacobian(), red.rhs());
            assert_eq!(j.shape(), (unknowns.len() + 1, unknowns.len()));
            let gram = full.jacobian.transpose() * &full.jacobian;
            let scale = gram.amax();
            assert!((j.transpose() * &j - &gram).amax() < 1e-12 * scale);
            let jte = full.jacobian.transpose() * &full.residuals;
            assert!(
                (j.transpose() * &e - &jte).amax() < 1e-12 * scale.sqrt() * full.residuals.norm()
            );
            assert!((e.norm() - full.residuals.norm()).abs() < 1e-12 * full.residuals.norm());
            let (x_full, _) = crate::linalg::least_squares(&full.jacobian, &full.residuals);
            let (x_red, _) = crate::linalg::least_squares(&j, &e);
            let diff = (&x_full - x_red).amax();
            assert!(
                diff < 1e-9 * x_full.amax(),
                "{kind:?}: {diff} of {}",
                x_full.amax()
            );
        }
    }
}
