//! Measurements: what was measured at which joint values, how precisely, and
//! the frames between the robot and the instrument.
//!
//! A marker k is a frame rigidly attached to the tip link (`markers[k]`, its
//! pose in the tip link frame). The instrument reports marker positions (and,
//! for pose data, orientations) in its own measurement frame;
//! `measurement_from_base` is the pose of the robot's base link in that
//! frame, so a marker's predicted pose is
//! `measurement_from_base · base_from_tip(q) · markers[k]`.

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};
use rayon::prelude::*;
use robocal_model::{point_position, tip_pose, KinematicModel, Workspace};

/// What each marker measurement holds.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum MeasurementKind {
    /// Marker positions (3 equations a marker).
    Position,
    /// Marker positions and orientations (6 equations a marker).
    Pose,
}

impl MeasurementKind {
    /// `position` or `pose`, as configurations write it.
    pub fn as_str(self) -> &'static str {
        match self {
            MeasurementKind::Position => "position",
            MeasurementKind::Pose => "pose",
        }
    }

    /// Equations contributed by one marker measurement.
    pub fn equations(self) -> usize {
        match self {
            MeasurementKind::Position => 3,
            MeasurementKind::Pose => 6,
        }
    }
}

/// Standard deviations of the instrument, per axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Noise {
    /// Position σ per axis, m.
    pub position_m: f64,
    /// Orientation σ per axis, rad (pose data).
    pub orientation_rad: f64,
}

/// How the measurements are weighted.
#[derive(Clone, Debug, PartialEq)]
pub struct MeasurementSetup {
    /// Position or pose.
    pub kind: MeasurementKind,
    /// Instrument noise, used to weight the equations.
    pub noise: Noise,
}

/// The frames between the robot model and the instrument.
#[derive(Clone, Debug, PartialEq)]
pub struct Frames {
    /// Pose of the robot's base link in the measurement frame.
    pub measurement_from_base: Isometry3<f64>,
    /// Each marker's pose in the tip link frame.
    pub markers: Vec<Isometry3<f64>>,
}

impl Frames {
    /// The instrument measures in the base link frame, one marker at `point`.
    pub fn single_point(point: Vector3<f64>) -> Frames {
        Frames {
            measurement_from_base: Isometry3::identity(),
            markers: vec![Isometry3::translation(point.x, point.y, point.z)],
        }
    }
}

/// One marker's measurement in one configuration.
#[derive(Clone, Debug, PartialEq)]
pub struct MarkerReading {
    /// Index of the marker in [`Frames::markers`].
    pub marker: usize,
    /// Measured position, m, measurement frame.
    pub position: Vector3<f64>,
    /// Measured orientation (pose data), measurement frame.
    pub orientation: Option<UnitQuaternion<f64>>,
}

/// One measured configuration.
#[derive(Clone, Debug, PartialEq)]
pub struct Observation {
    /// Joint values (rad, m), chain order.
    pub q: Vec<f64>,
    /// The markers measured in it.
    pub readings: Vec<MarkerReading>,
    /// Line of the measurement file it came from, if any.
    pub line: Option<usize>,
}

impl Observation {
    /// A single-marker observation (marker 0).
    pub fn single(
        q: Vec<f64>,
        position: Vector3<f64>,
        orientation: Option<UnitQuaternion<f64>>,
    ) -> Observation {
        Observation {
            q,
            readings: vec![MarkerReading {
                marker: 0,
                position,
                orientation,
            }],
            line: None,
        }
    }
}

/// Predicted pose of marker `marker` in the measurement frame at `q`.
pub fn predict(
    model: &KinematicModel,
    frames: &Frames,
    marker: usize,
    q: &[f64],
    ws: &mut Workspace,
) -> Isometry3<f64> {
    frames.measurement_from_base * tip_pose(model, q, ws) * frames.markers[marker]
}

/// Predicted position of marker `marker` in the measurement frame at `q`:
/// [`predict`]'s translation, without forming orientations.
pub fn predict_position(
    model: &KinematicModel,
    frames: &Frames,
    marker: usize,
    q: &[f64],
    ws: &mut Workspace,
) -> Vector3<f64> {
    let on_tip = point_position(model, q, &frames.markers[marker].translation.vector, ws);
    (frames.measurement_from_base * Point3::from(on_tip)).coords
}

/// Observations of one unit of parallel work.
pub const CHUNK_OBSERVATIONS: usize = 1024;

/// `f` on consecutive chunks of `observations` (each with its first
/// index), in parallel, the results concatenated in order: the same
/// whatever the number of threads.
pub fn par_chunks<T: Send>(
    observations: &[Observation],
    f: impl Fn(usize, &[Observation]) -> Vec<T> + Sync,
) -> Vec<T> {
    if observations.len() <= CHUNK_OBSERVATIONS {
        // One chunk: no task for the thread pool (small fits run many of
        // these, inside parallel folds).
        return f(0, observations);
    }
    let parts: Vec<Vec<T>> = observations
        .par_chunks(CHUNK_OBSERVATIONS)
        .enumerate()
        .map(|(k, chunk)| f(k * CHUNK_OBSERVATIONS, chunk))
        .collect();
    parts.into_iter().flatten().collect()
}

/// Position error (m) of every marker reading, observation by observation.
pub fn position_errors(
    model: &KinematicModel,
    frames: &Frames,
    observations: &[Observation],
) -> Vec<f64> {
    par_chunks(observations, |_, chunk| {
        let mut ws = Workspace::new(model);
        let mut out = Vec::new();
        for o in chunk {
            for r in &o.readings {
                let p = predict_position(model, frames, r.marker, &o.q, &mut ws);
                out.push((r.position - p).norm());
            }
        }
        out
    })
}

/// Orientation error (rad) of every marker reading that has an orientation.
pub fn orientation_errors(
    model: &KinematicModel,
    frames: &Frames,
    observations: &[Observation],
) -> Vec<f64> {
    let mut ws = Workspace::new(model);
    let mut out = Vec::new();
    for o in observations {
        for r in &o.readings {
            if let Some(measured) = &r.orientation {
                let pose = predict(model, frames, r.marker, &o.q, &mut ws);
                out.push(robocal_model::frame::rotation_distance(
                    measured,
                    &pose.rotation,
                ));
            }
        }
    }
    out
}

/// Root mean square and maximum of a list of errors (0 for none).
pub fn rms_max(errors: &[f64]) -> (f64, f64) {
    if errors.is_empty() {
        return (0.0, 0.0);
    }
    let rms = (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt();
    let max = errors.iter().copied().fold(0.0, f64::max);
    (rms, max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use robocal_model::reference;

    /// The position alone against the whole predicted pose (a second formula).
    #[test]
    fn the_predicted_position_is_the_predicted_pose_s_translation() {
        let model = reference::puma560();
        let frames = Frames {
            measurement_from_base: Isometry3::new(
                Vector3::new(2.1, -0.5, 0.3),
                Vector3::new(0.1, -0.2, 2.6),
            ),
            markers: vec![Isometry3::new(
                Vector3::new(0.03, -0.02, 0.08),
                Vector3::new(0.4, 0.0, -0.3),
            )],
        };
        let mut ws = Workspace::new(&model);
        for k in 0..20 {
            let q: Vec<f64> = (0..6)
                .map(|i| (1.3 * (k * 6 + i) as f64).sin() * 2.5)
                .collect();
            let pose = predict(&model, &frames, 0, &q, &mut ws);
            let p = predict_position(&model, &frames, 0, &q, &mut ws);
            assert!((p - pose.translation.vector).norm() < 1e-14, "{p} {pose}");
        }
    }
}
