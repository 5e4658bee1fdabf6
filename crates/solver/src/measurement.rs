//! Measurements: what was measured at which joint values, and how precisely.
//!
//! A measurement is the position (and, for pose data, the orientation) of a
//! point fixed on the tip link, expressed in the base link frame.

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};
use robocal_model::{tip_pose, KinematicModel, Workspace};

/// What each measurement holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeasurementKind {
    /// Position of the measured point (3 equations a pose).
    Position,
    /// Position and orientation of the measured frame (6 equations a pose).
    Pose,
}

impl MeasurementKind {
    /// Equations contributed by one measurement.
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

/// How the measurements relate to the model.
#[derive(Clone, Debug, PartialEq)]
pub struct MeasurementSetup {
    /// Position or pose.
    pub kind: MeasurementKind,
    /// The measured frame on the tip link: its origin is the measured point.
    pub marker: Isometry3<f64>,
    /// Instrument noise, used to weight the equations.
    pub noise: Noise,
}

/// One measured configuration.
#[derive(Clone, Debug, PartialEq)]
pub struct Observation {
    /// Joint values (rad, m), chain order.
    pub q: Vec<f64>,
    /// Measured position, m, base link frame.
    pub position: Vector3<f64>,
    /// Measured orientation (pose data), base link frame.
    pub orientation: Option<UnitQuaternion<f64>>,
}

/// Pose of the measured frame predicted by `model` at `q`.
pub fn predict(
    model: &KinematicModel,
    setup: &MeasurementSetup,
    q: &[f64],
    ws: &mut Workspace,
) -> Isometry3<f64> {
    tip_pose(model, q, ws) * setup.marker
}

/// Position error (m) of each observation under `model`.
pub fn position_errors(
    model: &KinematicModel,
    setup: &MeasurementSetup,
    observations: &[Observation],
) -> Vec<f64> {
    let mut ws = Workspace::new(model);
    observations
        .iter()
        .map(|o| {
            let p = predict(model, setup, &o.q, &mut ws) * Point3::origin();
            (o.position - p.coords).norm()
        })
        .collect()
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
