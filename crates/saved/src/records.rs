//! The parts of a saved calibration that report.json holds too, under the
//! same names: one definition each, serialised where it is defined (SI
//! units, every number's unit in its key or beside it).

use robocal_model::tables::{DhTable, UrdfJointTable};
use robocal_model::XyzRpy;
use robocal_solver::{Frames, MeasurementKind, Scheme, Unit};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// A file the run read.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct InputFile {
    /// Its path: the configuration by its file name, other files as the
    /// configuration names them (relative to its folder).
    pub path: String,
    /// sha256 of its bytes.
    pub sha256: String,
}

/// The files the run read.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Inputs {
    /// The configuration.
    pub config: InputFile,
    /// The robot description.
    pub urdf: InputFile,
    /// The data files: measurements, validation file, simulated poses
    /// file, the prior mean's calibration (calibration.json lists them;
    /// report.json names them where it describes each).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub data: Vec<InputFile>,
}

/// The chain calibrated.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ChainReport {
    /// Base link.
    pub base_link: String,
    /// Tip link.
    pub tip_link: String,
    /// The moving joints, base to tip.
    pub joints: Vec<String>,
    /// Every URDF joint of the path, fixed ones included, base to tip, as
    /// the URDF wrote it (what the exports rewrite).
    #[serde(default)]
    pub urdf_joints: Vec<UrdfJointTable>,
}

/// Where the measurements came from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SourceReport {
    /// A simulated campaign.
    Simulate {
        /// Seed of every random stream.
        seed: u64,
        /// Number of batches.
        batches: usize,
        /// Poses per batch.
        poses_per_batch: usize,
        /// `cumulative` or `newest`.
        fit: Scheme,
        /// Noise-free validation poses.
        validation_poses: usize,
        /// The `poses_file` measured at, as the configuration names it
        /// (absent for random poses).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        poses_file: Option<String>,
        /// Its sha256.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        poses_file_sha256: Option<String>,
    },
    /// A measurement file.
    File {
        /// The file.
        path: String,
        /// sha256 of its bytes.
        sha256: String,
        /// Data rows read (poses).
        rows: usize,
        /// Marker numbers used, as in the file's columns.
        markers: Vec<usize>,
    },
}

/// What was measured.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct MeasurementReport {
    /// `position` or `pose`.
    #[serde(rename = "type")]
    pub kind: MeasurementKind,
    /// The measured point on the tip link (known frames), m.
    pub point_m: Option<[f64; 3]>,
    /// Declared instrument σ per position axis, m.
    pub noise_position_m: f64,
    /// Declared σ per orientation axis, rad (pose data).
    pub noise_orientation_rad: Option<f64>,
    /// The source.
    pub source: SourceReport,
}

/// A pose in the report: translation (m) and roll, pitch, yaw (rad, URDF
/// convention R = Rz(yaw)·Ry(pitch)·Rx(roll)).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct PoseReport {
    /// Translation, m.
    pub xyz_m: [f64; 3],
    /// Roll, pitch, yaw, rad.
    pub rpy_rad: [f64; 3],
}

impl PoseReport {
    /// The transform as xyz (m) and URDF rpy (rad).
    pub fn of(t: &nalgebra::Isometry3<f64>) -> PoseReport {
        let f = XyzRpy::from_isometry(t);
        PoseReport {
            xyz_m: f.xyz,
            rpy_rad: f.rpy,
        }
    }
}

/// A rigid transform, exactly: translation (m) and unit quaternion.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct RigidReport {
    /// Translation, m.
    pub translation_m: [f64; 3],
    /// Rotation as a unit quaternion (w, x, y, z).
    pub quaternion_wxyz: [f64; 4],
}

impl RigidReport {
    /// The transform's report.
    pub fn of(t: &nalgebra::Isometry3<f64>) -> RigidReport {
        let q = t.rotation.quaternion();
        RigidReport {
            translation_m: t.translation.vector.into(),
            quaternion_wxyz: [q.w, q.i, q.j, q.k],
        }
    }

    /// The transform, or why it is not one (a quaternion whose norm is not 1
    /// within 1e-9, or a number that is not finite).
    pub fn to_isometry(&self) -> Result<nalgebra::Isometry3<f64>, NotRigid> {
        let [w, x, y, z] = self.quaternion_wxyz;
        let q = nalgebra::Quaternion::new(w, x, y, z);
        if !self
            .translation_m
            .iter()
            .chain(&self.quaternion_wxyz)
            .all(|v| v.is_finite())
            || (q.norm() - 1.0).abs() > 1e-9
        {
            return Err(NotRigid(*self));
        }
        Ok(nalgebra::Isometry3::from_parts(
            nalgebra::Vector3::from(self.translation_m).into(),
            // Unit within 1e-9 already: normalising again would change the
            // last bits of a quaternion that was written unit.
            nalgebra::UnitQuaternion::new_unchecked(q),
        ))
    }
}

/// A transform saved with a quaternion whose norm is not 1, or a number
/// that is not finite.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("translation {:?} m, quaternion {:?} is not a rigid transform", .0.translation_m, .0.quaternion_wxyz)]
pub struct NotRigid(pub RigidReport);

/// Measurement frame and markers, exactly.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ExactFrames {
    /// The base link's pose in the measurement frame.
    pub measurement_from_base: RigidReport,
    /// Each marker's pose on the tip link.
    pub markers: Vec<RigidReport>,
}

impl ExactFrames {
    /// The frames' report.
    pub fn of(f: &Frames) -> ExactFrames {
        ExactFrames {
            measurement_from_base: RigidReport::of(&f.measurement_from_base),
            markers: f.markers.iter().map(RigidReport::of).collect(),
        }
    }

    /// The frames.
    pub fn to_frames(&self) -> Result<Frames, NotRigid> {
        Ok(Frames {
            measurement_from_base: self.measurement_from_base.to_isometry()?,
            markers: self
                .markers
                .iter()
                .map(RigidReport::to_isometry)
                .collect::<Result<_, _>>()?,
        })
    }
}

/// The models and frames a later tool needs (`robocal compensate`,
/// `robocal export`), exactly: every number reads back bit for bit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ModelsReport {
    /// The nominal model, as converted from the URDF.
    pub nominal: DhTable,
    /// The identified model.
    pub calibrated: DhTable,
    /// The frames fitted to the nominal geometry (the "before" errors' frames;
    /// with known frames, the known ones).
    pub nominal_frames: ExactFrames,
    /// The identified frames.
    pub calibrated_frames: ExactFrames,
}

/// The covariance of the estimated parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct CovarianceReport {
    /// The estimated parameters, in matrix order.
    pub ids: Vec<String>,
    /// Their units, in the same order (entries are in unit_a × unit_b).
    pub units: Vec<Unit>,
    /// Row by row.
    pub matrix: Vec<Vec<f64>>,
}

/// The files a front end wrote for the run (none when the report comes
/// straight from the library).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Outputs {
    /// The report itself.
    pub report: String,
    /// The calibrated URDF, if written (not for a poor calibration).
    pub calibrated_urdf: Option<String>,
    /// Per-reading residuals.
    pub residuals: String,
    /// Wall-clock timings.
    pub timing: String,
    /// The HTML page.
    #[serde(default)]
    pub html: Option<String>,
    /// The exports (`output.formats`), if written (not for a poor calibration).
    #[serde(default)]
    pub exports: Vec<String>,
    /// The saved calibration (runs since it existed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration: Option<String>,
}

impl Outputs {
    /// Every file name it lists.
    pub fn names(&self) -> Vec<&str> {
        let mut out = vec![self.report.as_str(), &self.residuals, &self.timing];
        out.extend(self.calibrated_urdf.as_deref());
        out.extend(self.html.as_deref());
        out.extend(self.calibration.as_deref());
        out.extend(self.exports.iter().map(String::as_str));
        out
    }
}
