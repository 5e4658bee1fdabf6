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

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]

    use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};

    use super::*;

    /// A pose with all three angles non-zero, built from its parts.
    fn pose() -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(0.25, -1.5, 3.0e-4),
            UnitQuaternion::from_euler_angles(0.3, -0.7, 2.1),
        )
    }

    #[test]
    fn a_pose_report_holds_the_translation_and_the_urdf_angles() {
        let r = PoseReport::of(&pose());
        assert_eq!(r.xyz_m, [0.25, -1.5, 3.0e-4]);
        // R = Rz(yaw)·Ry(pitch)·Rx(roll), multiplied by hand.
        let [roll, pitch, yaw] = r.rpy_rad;
        let by_hand = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
            * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), pitch)
            * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), roll);
        assert!(by_hand.angle_to(&pose().rotation) < 1e-14);
        for (got, built) in r.rpy_rad.iter().zip([0.3, -0.7, 2.1]) {
            assert!((got - built).abs() < 1e-14, "{got} vs {built}");
        }
    }

    #[test]
    fn a_rigid_report_reads_back_bit_for_bit_through_json() {
        let t = pose();
        let r = RigidReport::of(&t);
        let q = t.rotation.quaternion();
        assert_eq!(r.quaternion_wxyz, [q.w, q.i, q.j, q.k]);
        let json = serde_json::to_string(&r).unwrap();
        let back: RigidReport = serde_json::from_str(&json).unwrap();
        assert_eq!(back, r);
        assert_eq!(back.to_isometry().unwrap(), t);
        let frames = Frames {
            measurement_from_base: t,
            markers: vec![Isometry3::translation(0.05, 0.0, 0.1), t.inverse()],
        };
        let exact: ExactFrames =
            serde_json::from_str(&serde_json::to_string(&ExactFrames::of(&frames)).unwrap())
                .unwrap();
        assert_eq!(exact.to_frames().unwrap(), frames);
    }

    #[test]
    fn only_a_unit_quaternion_and_finite_numbers_are_a_rigid_transform() {
        let at = |q: [f64; 4], t: [f64; 3]| RigidReport {
            translation_m: t,
            quaternion_wxyz: q,
        };
        // Norm 1 + 5e-10: within 1e-9, kept as written (not renormalised).
        let s = (1.0 + 5e-10) / 2f64.sqrt();
        let near = at([s, s, 0.0, 0.0], [1.0, 2.0, 3.0]).to_isometry().unwrap();
        assert_eq!(near.rotation.quaternion(), &Quaternion::new(s, s, 0.0, 0.0));
        assert_eq!(near.translation.vector, Vector3::new(1.0, 2.0, 3.0));
        for bad in [
            at([1.0 + 2e-9, 0.0, 0.0, 0.0], [0.0; 3]),
            at([0.5, 0.5, 0.0, 0.0], [0.0; 3]),
            at([f64::NAN, 0.0, 0.0, 0.0], [0.0; 3]),
            at([1.0, 0.0, 0.0, 0.0], [0.0, f64::INFINITY, 0.0]),
        ] {
            // The error carries the transform as written (NaN compared by bits).
            let NotRigid(back) = bad.to_isometry().unwrap_err();
            let bits = |r: &RigidReport| {
                r.translation_m
                    .iter()
                    .chain(&r.quaternion_wxyz)
                    .map(|v| v.to_bits())
                    .collect::<Vec<_>>()
            };
            assert_eq!(bits(&back), bits(&bad));
        }
        let frames = ExactFrames {
            measurement_from_base: at([1.0, 0.0, 0.0, 0.0], [0.0; 3]),
            markers: vec![at([2.0, 0.0, 0.0, 0.0], [0.0; 3])],
        };
        assert!(
            frames.to_frames().is_err(),
            "a bad marker spoils the frames"
        );
    }

    #[test]
    fn outputs_name_every_file_written_once() {
        let mut o = Outputs {
            report: "report.json".into(),
            calibrated_urdf: None,
            residuals: "residuals.csv".into(),
            timing: "timing.json".into(),
            html: None,
            exports: Vec::new(),
            calibration: None,
        };
        assert_eq!(o.names(), ["report.json", "residuals.csv", "timing.json"]);
        o.calibrated_urdf = Some("arm.urdf".into());
        o.html = Some("report.html".into());
        o.calibration = Some("calibration.json".into());
        o.exports = vec!["calibrated_dh.yaml".into(), "joint_origins.yaml".into()];
        let names = o.names();
        assert_eq!(names.len(), 8);
        for n in [
            "report.json",
            "residuals.csv",
            "timing.json",
            "arm.urdf",
            "report.html",
            "calibration.json",
            "calibrated_dh.yaml",
            "joint_origins.yaml",
        ] {
            assert_eq!(names.iter().filter(|m| **m == n).count(), 1, "{n}");
        }
    }

    #[test]
    fn records_serialise_under_their_documented_names() {
        let file = SourceReport::File {
            path: "m.csv".into(),
            sha256: "ab".into(),
            rows: 23,
            markers: vec![1, 3],
        };
        let m = MeasurementReport {
            kind: MeasurementKind::Pose,
            point_m: None,
            noise_position_m: 2e-3,
            noise_orientation_rad: Some(1e-2),
            source: file,
        };
        let v = serde_json::to_value(&m).unwrap();
        assert_eq!(v["type"], "pose");
        assert_eq!(v["source"]["kind"], "file");
        assert_eq!(v["source"]["markers"], serde_json::json!([1, 3]));
        assert_eq!(serde_json::from_value::<MeasurementReport>(v).unwrap(), m);
        let sim = SourceReport::Simulate {
            seed: 7,
            batches: 4,
            poses_per_batch: 10,
            fit: Scheme::Newest,
            validation_poses: 100,
            poses_file: None,
            poses_file_sha256: None,
        };
        let v = serde_json::to_value(&sim).unwrap();
        assert_eq!(v["kind"], "simulate");
        assert!(v.get("poses_file").is_none(), "absent, not null");
        assert_eq!(serde_json::from_value::<SourceReport>(v).unwrap(), sim);
        // An input list without data files leaves the key out, and reads back.
        let file = |p: &str| InputFile {
            path: p.into(),
            sha256: String::new(),
        };
        let inputs = Inputs {
            config: file("c.yaml"),
            urdf: file("r.urdf"),
            data: Vec::new(),
        };
        let v = serde_json::to_value(&inputs).unwrap();
        assert!(v.get("data").is_none());
        assert_eq!(serde_json::from_value::<Inputs>(v).unwrap(), inputs);
    }
}
