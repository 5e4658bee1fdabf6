//! Saved calibrations built by hand, for the tests of the layers that read
//! them. Not part of the API (hidden from the docs); compiled always, as
//! robocal-config's fixtures are, so the tests reuse the build of the run
//! command.

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use robocal_common::Verdict;
use robocal_model::tables::{DhTable, UrdfJointTable};
use robocal_model::{KinematicModel, RobotTree, SerialChain};
use robocal_solver::{Frames, MeasurementKind, Scheme};

use crate::records::{
    ChainReport, ExactFrames, InputFile, Inputs, MeasurementReport, ModelsReport, SourceReport,
};
use crate::{CalibrationFile, SCHEMA_VERSION};

/// The saved calibration of a position campaign of `chain` (from `tree`)
/// with the frames known: the base link frame and one marker at `point`
/// (m, tip link frame), noise 0.01 mm, the `nominal` and `calibrated`
/// models; no parameters, no covariance, σ̂ = 1, a good verdict (the test
/// fills in what it needs).
pub fn position_file(
    tree: &RobotTree,
    chain: &SerialChain,
    nominal: &KinematicModel,
    calibrated: &KinematicModel,
    point: [f64; 3],
) -> CalibrationFile {
    let frames = Frames::single_point(point.into());
    let input = |p: &str| InputFile {
        path: p.into(),
        sha256: String::new(),
    };
    CalibrationFile {
        schema_version: SCHEMA_VERSION,
        robocal_version: "test".into(),
        inputs: Inputs {
            config: input("t.yaml"),
            urdf: input("robot.urdf"),
            data: Vec::new(),
        },
        robot: chain.robot.clone(),
        chain: ChainReport {
            base_link: chain.base_link.clone(),
            tip_link: chain.tip_link.clone(),
            joints: chain.joint_names().iter().map(|n| n.to_string()).collect(),
            urdf_joints: chain
                .path
                .iter()
                .map(|j| UrdfJointTable::of(tree.joint(j).unwrap()))
                .collect(),
        },
        measurement: MeasurementReport {
            kind: MeasurementKind::Position,
            point_m: Some(point),
            noise_position_m: 1e-5,
            noise_orientation_rad: None,
            source: SourceReport::Simulate {
                seed: 1,
                batches: 1,
                poses_per_batch: 10,
                fit: Scheme::Cumulative,
                validation_poses: 0,
                poses_file: None,
                poses_file_sha256: None,
            },
        },
        frames_estimated: false,
        marker_numbers: vec![1],
        models: ModelsReport {
            nominal: DhTable::of(nominal),
            calibrated: DhTable::of(calibrated),
            nominal_frames: ExactFrames::of(&frames),
            calibrated_frames: ExactFrames::of(&frames),
        },
        parameters: Vec::new(),
        covariance: None,
        sigma_hat: Some(1.0),
        quality: Verdict::default(),
        outputs: None,
    }
}
